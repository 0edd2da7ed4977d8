"""A global guide for the reactive controller: shortest paths on an inflated occupancy grid.

A purely reactive controller steers toward the goal bearing and meets local minima in cluttered
worlds (the BARN benchmark, docs/barn.md). The guide turns a known map into a *look-ahead
waypoint*: the controller's goal becomes that waypoint (in the robot frame), so
``theta_target`` follows the shortest collision-free path instead of the straight line.

The map is an occupancy grid of square cells (default 5 cm) rasterised from disc obstacles.
Each free cell has a clearance ``c`` (distance from the cell centre to the nearest obstacle
surface minus the robot radius [m]); cells with ``c < 0`` are *inflated* (the robot's disc
would overlap an obstacle there) and cells inside an obstacle are blocked. The cost of moving
between neighbouring cells is their distance times ``1 + gain * exp(-max(c, 0) / scale)``
(a costmap-style inflation that keeps paths off the obstacles), times ``inflated_factor`` in
inflated cells (passable at a high price, so a robot pushed into an inflated cell still has a
way out). :class:`CostToGo` runs Dijkstra's algorithm (A* with a zero heuristic) once from
the goal over the whole grid: every cell then knows its shortest path, so the guide never
replans. :meth:`CostToGo.waypoint` follows the steepest descent from the robot's cell for
``lookahead`` metres and returns the point reached.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from mobo.control import native
from mobo.exceptions import ConfigError
from mobo.types import positive

#: Default grid resolution [m] (a third of a BARN cell).
RESOLUTION = 0.05
#: Default costmap inflation: gain and decay length [m] of the clearance penalty.
INFLATION_GAIN = 4.0
INFLATION_SCALE = 0.10
#: Cost multiplier of inflated cells (robot disc overlapping an obstacle).
INFLATED_FACTOR = 25.0
#: Default look-ahead distance [m] along the path.
LOOKAHEAD = 1.0

_NEIGHBOURS = ((-1, 0), (1, 0), (0, -1), (0, 1), (-1, -1), (-1, 1), (1, -1), (1, 1))

#: Most cells of one grid (the known-map A* field, :class:`CostToGo`): its build peaks at
#: about 41 bytes a cell (measured: 10^6 cells, 41 MB), so 10^7 cells stay near 0.4 GB, under
#: 1 GiB with the interpreter and the world; at the default 5 cm that is 158 m x 158 m (the
#: BARN field: 106 x 276 cells).
MAX_GRID_CELLS = 10_000_000


@dataclass(frozen=True)
class GridSpec:
    """Geometry of a square-cell grid (cell (i, j) has centre ``origin + resolution (i+.5, j+.5)``).

    Args:
        origin: (x, y) of the grid's lower-left corner [m].
        resolution: cell side [m].
        shape: (nx, ny) number of cells along x and y.

    """

    origin: tuple[float, float]
    resolution: float
    shape: tuple[int, int]

    def __post_init__(self) -> None:
        if not (self.resolution > 0 and math.isfinite(self.resolution)):
            raise ConfigError("resolution", f"must be > 0 [m], got {self.resolution!r}")
        if len(self.shape) != 2 or min(self.shape) < 1:
            raise ConfigError("shape", f"must be two positive integers, got {self.shape!r}")
        if self.shape[0] * self.shape[1] > MAX_GRID_CELLS:
            raise ConfigError("shape", f"{self.shape[0]} x {self.shape[1]} cells, more than "
                              f"the limit of {MAX_GRID_CELLS:g} (MAX_GRID_CELLS)")

    @classmethod
    def covering(cls, bounds: tuple[float, float, float, float],
                 resolution: float = RESOLUTION) -> GridSpec:
        """Grid covering ``bounds`` = (xmin, ymin, xmax, ymax) [m]."""
        x0, y0, x1, y1 = (float(b) for b in bounds)
        if not (x1 > x0 and y1 > y0):
            raise ConfigError("bounds", f"must be (xmin, ymin, xmax, ymax), got {bounds!r}")
        resolution = positive("resolution", resolution)
        cells = ((x1 - x0) / resolution) * ((y1 - y0) / resolution)
        if not cells <= MAX_GRID_CELLS:
            raise ConfigError("resolution", f"a grid of {x1 - x0:g} m x {y1 - y0:g} m at "
                              f"{resolution:g} m has {cells:.3g} cells, more than the limit of "
                              f"{MAX_GRID_CELLS:g}: use a coarser resolution or smaller bounds")
        nx = int(math.ceil((x1 - x0) / resolution))
        ny = int(math.ceil((y1 - y0) / resolution))
        return cls((x0, y0), float(resolution), (nx, ny))

    def centres(self) -> tuple[np.ndarray, np.ndarray]:
        """Cell-centre coordinates along x (nx,) and y (ny,) [m]."""
        r = self.resolution
        return (self.origin[0] + r * (np.arange(self.shape[0]) + 0.5),
                self.origin[1] + r * (np.arange(self.shape[1]) + 0.5))

    def cell(self, x: float, y: float) -> tuple[int, int]:
        """Cell (i, j) containing the point (x, y) [m], clipped to the grid."""
        i = int((x - self.origin[0]) / self.resolution)
        j = int((y - self.origin[1]) / self.resolution)
        return (min(max(i, 0), self.shape[0] - 1), min(max(j, 0), self.shape[1] - 1))

    def centre(self, i: int, j: int) -> tuple[float, float]:
        """Centre (x, y) [m] of cell (i, j)."""
        r = self.resolution
        return (self.origin[0] + r * (i + 0.5), self.origin[1] + r * (j + 0.5))


def obstacle_distance(grid: GridSpec, circles: Any, cap: float = 1.0) -> np.ndarray:
    """Distance [m] from every cell centre to the nearest disc surface, capped at ``cap``.

    Negative inside a disc. Each disc is stamped on the patch of cells within ``cap`` of its
    surface, so the cost is linear in the number of discs.

    Args:
        grid: the grid.
        circles: discs (K, 3) of (cx, cy, radius) [m].
        cap: largest distance computed [m]; farther cells get ``cap``.

    Returns:
        Array (nx, ny) [m].

    """
    c = np.asarray(circles, float).reshape(-1, 3)
    nx, ny = grid.shape
    out = np.full(nx * ny, float(cap))
    if c.shape[0] == 0:
        return out.reshape(nx, ny)
    res = grid.resolution
    reach = int(math.ceil((cap + float(c[:, 2].max())) / res)) + 1
    mi, mj = np.meshgrid(np.arange(-reach, reach + 1), np.arange(-reach, reach + 1),
                         indexing="ij")
    di, dj = mi.ravel(), mj.ravel()
    ci = np.floor((c[:, 0] - grid.origin[0]) / res).astype(int)
    cj = np.floor((c[:, 1] - grid.origin[1]) / res).astype(int)
    ii = ci[:, None] + di[None, :]
    jj = cj[:, None] + dj[None, :]
    inside = (ii >= 0) & (ii < nx) & (jj >= 0) & (jj < ny)
    px = grid.origin[0] + res * (ii + 0.5)
    py = grid.origin[1] + res * (jj + 0.5)
    d = np.hypot(px - c[:, :1], py - c[:, 1:2]) - c[:, 2:3]
    np.minimum.at(out, (ii * ny + jj)[inside], d[inside])
    return np.minimum(out, cap).reshape(nx, ny)


class CostToGo:
    """Shortest-path cost to the goal from every cell of an inflated occupancy grid.

    Args:
        circles: disc obstacles (K, 3) of (cx, cy, radius) [m] (the known map).
        goal: goal position (x, y) [m].
        bounds: (xmin, ymin, xmax, ymax) [m] of the grid.
        radius: robot disc radius [m] (the inflation).
        resolution: cell side [m].
        gain: clearance penalty gain (0: plain shortest paths).
        scale: clearance penalty decay length [m].
        inflated_factor: cost multiplier of cells where the robot disc overlaps an obstacle.

    Attributes:
        grid: the :class:`GridSpec`.
        clearance: (nx, ny) clearance of each cell centre [m] (obstacle distance - radius).
        cost: (nx, ny) cost-to-go [m-equivalent]; ``inf`` for blocked or unreachable cells.

    Raises:
        ConfigError: the goal lies outside the grid or inside an obstacle.

    """

    def __init__(self, circles: Any, goal: tuple[float, float],
                 bounds: tuple[float, float, float, float], *, radius: float,
                 resolution: float = RESOLUTION, gain: float = INFLATION_GAIN,
                 scale: float = INFLATION_SCALE,
                 inflated_factor: float = INFLATED_FACTOR) -> None:
        grid = GridSpec.covering(bounds, resolution)
        dist = obstacle_distance(grid, circles, cap=float(radius) + 1.0)
        self._build(grid, dist, goal, radius, gain, scale, inflated_factor)

    @classmethod
    def from_distance(cls, grid: GridSpec, distance: np.ndarray, goal: tuple[float, float], *,
                      radius: float, gain: float = INFLATION_GAIN,
                      scale: float = INFLATION_SCALE,
                      inflated_factor: float = INFLATED_FACTOR,
                      corner_cutting: bool = True) -> CostToGo:
        """The field of a grid whose obstacle distance is already known.

        Args:
            grid: the grid.
            distance: (nx, ny) distance [m] from every cell centre to the nearest obstacle
                surface (<= 0 inside an obstacle), e.g. from :func:`obstacle_distance` or
                an occupancy map (:class:`mobo.sim.mapping.MapGuide`).
            goal: goal position (x, y) [m].
            radius: robot disc radius [m].
            gain: clearance penalty gain.
            scale: clearance penalty decay length [m].
            inflated_factor: cost multiplier of cells where the robot disc overlaps an
                obstacle.
            corner_cutting: allow a diagonal move past a blocked orthogonal neighbour.
                ``False`` suits maps whose obstacles are one cell thick (a scan map): a
                diagonal line of blocked cells is then a wall, not a sieve.

        Raises:
            ConfigError: ``distance`` does not match the grid, or the goal lies outside the
                grid or inside an obstacle.

        """
        d = np.asarray(distance, float)
        if d.shape != tuple(grid.shape):
            raise ConfigError("distance", f"shape {d.shape} does not match the grid "
                                          f"{tuple(grid.shape)}")
        self = cls.__new__(cls)
        self._build(grid, d, goal, radius, gain, scale, inflated_factor, corner_cutting)
        return self

    def _build(self, grid: GridSpec, dist: np.ndarray, goal: tuple[float, float],
               radius: float, gain: float, scale: float, inflated_factor: float,
               corner_cutting: bool = True) -> None:
        self.corner_cutting = bool(corner_cutting)
        self.grid = grid
        self.radius = float(radius)
        self.goal = (float(goal[0]), float(goal[1]))
        x0, y0 = grid.origin
        x1 = x0 + grid.resolution * grid.shape[0]
        y1 = y0 + grid.resolution * grid.shape[1]
        if not (x0 <= self.goal[0] <= x1 and y0 <= self.goal[1] <= y1):
            raise ConfigError("goal", f"{self.goal} is outside the guide's grid "
                                      f"{(x0, y0, x1, y1)}")
        self.clearance = dist - self.radius
        step = 1.0 + float(gain) * np.exp(-np.maximum(self.clearance, 0.0) / float(scale))
        step = np.where(self.clearance < 0, step * float(inflated_factor), step)
        step = np.where(dist <= 0, np.inf, step)  # inside an obstacle: blocked
        self._step = step
        self._descent: dict[tuple[int, int, float], list[tuple[float, float]]] = {}
        gi, gj = self.grid.cell(*self.goal)
        if not math.isfinite(step[gi, gj]):
            raise ConfigError("goal", f"{self.goal} lies inside an obstacle")
        self.cost = self._dijkstra((gi, gj))

    def _moves(self) -> list[tuple[int, int, float]]:
        """The 8 moves (di, dj, half their length [m]) in the order they are relaxed."""
        res = self.grid.resolution
        return [(di, dj, res * math.hypot(di, dj) * 0.5) for di, dj in _NEIGHBOURS]

    def _dijkstra(self, source: tuple[int, int]) -> np.ndarray:
        """Cost-to-go (nx, ny) from ``source``: the C kernel, or the pure-Python loop.

        The kernel (:func:`mobo.control.native.dijkstra`) repeats :meth:`_dijkstra_python` step for
        step, with the edge factors computed here, so both give bit-identical fields.
        """
        moves = self._moves()
        out = native.dijkstra(self._step, source[0] * self.grid.shape[1] + source[1],
                              np.array([(di, dj) for di, dj, _ in moves], dtype=np.int64),
                              np.array([h for _, _, h in moves], dtype=np.float64),
                              self.corner_cutting)
        return self._dijkstra_python(source) if out is None else out

    def _dijkstra_python(self, source: tuple[int, int]) -> np.ndarray:
        """Pure-Python Dijkstra (heapq of (dist, flat index)); the reference of the kernel."""
        nx, ny = self.grid.shape
        step = self._step.ravel().tolist()
        dist = [math.inf] * (nx * ny)
        s = source[0] * ny + source[1]
        dist[s] = 0.0
        heap = [(0.0, s)]
        moves = self._moves()
        pop, push = heapq.heappop, heapq.heappush
        cut = self.corner_cutting
        while heap:
            d, u = pop(heap)
            if d > dist[u]:
                continue
            i, j = divmod(u, ny)
            su = step[u]
            for di, dj, half in moves:
                a, b = i + di, j + dj
                if 0 <= a < nx and 0 <= b < ny:
                    v = a * ny + b
                    sv = step[v]
                    if sv == math.inf:
                        continue
                    if not cut and di and dj and (step[a * ny + j] == math.inf
                                                  or step[i * ny + b] == math.inf):
                        continue
                    nd = d + half * (su + sv)
                    if nd < dist[v]:
                        dist[v] = nd
                        push(heap, (nd, v))
        return np.asarray(dist, float).reshape(nx, ny)

    def value(self, x: float, y: float) -> float:
        """Cost-to-go [m-equivalent] of the cell containing (x, y) [m]."""
        return float(self.cost[self.grid.cell(x, y)])

    def descent(self, x: float, y: float, length: float) -> list[tuple[float, float]]:
        """Steepest-descent path from (x, y) for up to ``length`` [m] (cell centres).

        From the cell containing the point (or, if it has no finite cost, the cheapest
        reachable cell within 0.5 m), move to the neighbour with the lowest cost-to-go
        until ``length`` metres were covered or the goal cell is reached. Paths are cached
        per cell.

        Returns:
            The visited cell centres, starting with the first cell [m].

        """
        i, j = self.grid.cell(x, y)
        key = (i, j, float(length))
        hit = self._descent.get(key)
        if hit is None:
            hit = self._descent[key] = self._descend(i, j, float(length))
        return list(hit)

    def _entry(self, i: int, j: int) -> tuple[int, int] | None:
        """The cell a descent from (i, j) starts in, or ``None`` (no way out).

        (i, j) itself if it has a finite cost, else the cheapest finite cell within 0.5 m.
        """
        cost = self.cost
        if math.isfinite(cost[i, j]):
            return i, j
        nx, ny = self.grid.shape
        k = int(math.ceil(0.5 / self.grid.resolution))
        a0, a1, b0, b1 = max(i - k, 0), min(i + k + 1, nx), max(j - k, 0), min(j + k + 1, ny)
        patch = cost[a0:a1, b0:b1]
        if not np.isfinite(patch).any():
            return None
        pi, pj = np.unravel_index(int(np.argmin(patch)), patch.shape)
        return a0 + int(pi), b0 + int(pj)

    def reachable(self, x: float, y: float) -> bool:
        """Whether a path to the goal starts at (x, y) [m] or within 0.5 m of it."""
        return self._entry(*self.grid.cell(x, y)) is not None

    def _descend(self, i: int, j: int, length: float) -> list[tuple[float, float]]:
        nx, ny = self.grid.shape
        cost = self.cost
        entry = self._entry(i, j)
        if entry is None:
            return [self.grid.centre(i, j)]
        i, j = entry
        out = [self.grid.centre(i, j)]
        res = self.grid.resolution
        travelled = 0.0
        while travelled < length:
            best, bi, bj, bl = cost[i, j], -1, -1, 0.0
            for di, dj in _NEIGHBOURS:
                a, b = i + di, j + dj
                if 0 <= a < nx and 0 <= b < ny and cost[a, b] < best:
                    best, bi, bj, bl = cost[a, b], a, b, res * math.hypot(di, dj)
            if bi < 0:
                break  # the goal cell (a local minimum of a Dijkstra field is the source)
            i, j = bi, bj
            travelled += bl
            out.append(self.grid.centre(i, j))
        return out

    def visible(self, x: float, y: float, px: float, py: float, clearance: float) -> bool:
        """Whether the segment (x, y) -> (px, py) [m] keeps at least ``clearance`` [m].

        The segment is sampled every half cell; each sample's cell clearance (obstacle
        distance minus the robot radius) must be at least ``clearance``.
        """
        n = max(2, int(math.ceil(math.hypot(px - x, py - y) / (0.5 * self.grid.resolution))) + 1)
        s = np.linspace(0.0, 1.0, n)
        g = self.grid
        i = np.clip(((x + s * (px - x)) - g.origin[0]) / g.resolution, 0, g.shape[0] - 1)
        j = np.clip(((y + s * (py - y)) - g.origin[1]) / g.resolution, 0, g.shape[1] - 1)
        return bool((self.clearance[i.astype(int), j.astype(int)] >= clearance).all())

    def waypoint(self, x: float, y: float, lookahead: float = LOOKAHEAD,
                 clearance: float | None = None) -> tuple[float, float]:
        """A look-ahead point on the shortest path from (x, y) [m].

        The path is followed for ``lookahead`` metres; with ``clearance`` [m] the farthest
        path point whose straight segment from (x, y) keeps that clearance (or as much
        as the robot has where it stands, if less) is returned instead (line of sight on
        the inflated map), so the straight arc toward the waypoint is free. Near the goal
        (less than ``lookahead`` of path left) the goal itself.
        """
        path = self.descent(x, y, lookahead)
        gi, gj = self.grid.cell(*self.goal)
        end = self.goal if self.grid.cell(*path[-1]) == (gi, gj) else path[-1]
        if clearance is None:
            return end
        here = float(self.clearance[self.grid.cell(x, y)])
        need = min(float(clearance), here) - 1e-9
        pts = [*path[1:-1], end]
        for k in range(len(pts) - 1, -1, -1):
            if self.visible(x, y, pts[k][0], pts[k][1], need):
                return pts[k]
        return pts[0] if pts else end

    def path(self, x: float, y: float, max_length: float = 1000.0) -> np.ndarray:
        """The whole shortest path (N, 2) [m] from (x, y) to the goal cell."""
        return np.asarray(self.descent(x, y, max_length), float)
