"""A map built from the robot's own scans, and a guide that plans on it.

The paper's controller is reactive: its heading behaviour steers toward the goal bearing, and
a wall between the robot and the goal is a local minimum (the ``narrow_gap`` and ``corridor``
scenarios, docs/results.md "Acceptance"). :mod:`mobo.sim.guide` removes the minimum on BARN with
the *known* map; this module does it with what the sensor has seen, so nothing outside the
robot is assumed:

* :class:`OccupancyGrid` integrates range scans into a log-odds occupancy grid in the world
  frame: the cell of every trusted return (nearer than ``hit_range``) gains ``hit`` log-odds,
  every cell a ray passed through loses ``miss`` (the space was seen to be free: noise and
  moved obstacles are erased). Cells never seen count as free (optimistic planning).
* :class:`MapGuide` turns the occupied cells into an obstacle-distance field, runs
  :class:`~mobo.sim.guide.CostToGo` (Dijkstra from the goal, costmap inflation by the robot radius)
  on it whenever the occupied set changed (at most every ``replan_period`` seconds) and gives
  the controller a look-ahead waypoint on the shortest path instead of the goal::

      guide = MapGuide(bounds=(-1, -3, 6, 3), goal=(5.0, 0.0), radius=0.08)
      guide.update(t, sensor_pose, sensor.angles, ranges)   # every control period
      wx, wy = guide.waypoint(robot_pose)                   # world frame [m]

The behaviours, the decision method and the controller are unchanged: only ``theta_target``
(the goal bearing the heading behaviour sees) follows the path. Everything is deterministic.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mobo.exceptions import ConfigError
from mobo.sim import scan_kernels
from mobo.sim.guide import (
    INFLATED_FACTOR,
    INFLATION_GAIN,
    INFLATION_SCALE,
    CostToGo,
    GridSpec,
    obstacle_distance,
)

Pose = tuple[float, float, float]

#: Default cell side of the scan map [m] (about the infrared range error, 5.6 cm).
MAP_RESOLUTION = 0.05
#: Returns nearer than this are put in the map [m] (the infrared noise grows beyond its
#: 25-45 cm effective band, docs/plants.md).
HIT_RANGE = 0.6
#: Log-odds added per return, removed per pass-through, clamp, and the occupied threshold.
HIT = 1.0
MISS = 0.4
CLAMP = (-2.0, 3.0)
OCCUPIED = 0.5
#: Default guide look-ahead along the path [m], waypoint line-of-sight clearance beyond the
#: radius [m], shortest replanning interval [s], and the pad of the scenario bounds [m].
LOOKAHEAD = 1.0
SIGHT = 0.02
REPLAN_PERIOD = 0.5
BOUNDS_PAD = 1.0
#: When the guide takes over: ``"always"`` (from the start) or ``"stalled"`` (once the robot's
#: best goal distance has not improved by ``STALL_PROGRESS`` [m] for ``STALL_TIME`` [s]).
ENGAGE = ("always", "stalled")
STALL_TIME = 5.0
STALL_PROGRESS = 0.2
#: Most cells of one scan map (each cell holds a log-odds, a distance and a cost-to-go:
#: about 100 MB at this size).
MAX_MAP_CELLS = 4_000_000


def _positive(name: str, x: Any, strict: bool = True) -> float:
    if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x) \
            or x < 0 or (strict and x == 0):
        raise ConfigError(name, f"must be a finite number {'>' if strict else '>='} 0, got {x!r}")
    return float(x)


def _check_cells(field_name: str, bounds: tuple[float, float, float, float],
                 resolution: float) -> None:
    """Refuse a map over ``bounds`` [m] at ``resolution`` [m] with more than MAX_MAP_CELLS cells."""
    x0, y0, x1, y1 = bounds
    cells = ((x1 - x0) / resolution) * ((y1 - y0) / resolution)
    if not cells <= MAX_MAP_CELLS:
        raise ConfigError(field_name, f"a map of {x1 - x0:g} m x {y1 - y0:g} m at {resolution:g} m "
                                      f"has {cells:.3g} cells, more than the limit of "
                                      f"{MAX_MAP_CELLS:g}: use a coarser resolution or a "
                                      "smaller world")


def _checked_scan(sensor_pose: Pose, angles: np.ndarray, ranges: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray, tuple[float, float, float]]:
    """The scan as flat float arrays and the pose as floats, or :class:`ConfigError`."""
    a = np.asarray(angles, dtype=float).reshape(-1)
    r = np.asarray(ranges, dtype=float).reshape(-1)
    if a.shape != r.shape:
        raise ConfigError("ranges", f"need one range per angle, got {r.shape} for {a.shape}")
    sx, sy, sth = (float(p) for p in sensor_pose)
    if not (math.isfinite(sx) and math.isfinite(sy) and math.isfinite(sth)):
        raise ConfigError("sensor_pose", f"must be finite, got {sensor_pose!r}")
    if (r < 0).any() or not np.isfinite(a).all():
        raise ConfigError("ranges", "ranges must be >= 0 (inf or nan: no return) and "
                                    "angles finite")
    return a, r, (sx, sy, sth)


class OccupancyGrid:
    """Log-odds occupancy of square cells in the world frame, from range scans.

    Args:
        grid: the cells (:class:`~mobo.sim.guide.GridSpec`).
        hit_range: only returns nearer than this to the sensor are marked [m] (> 0).
        hit: log-odds added to a return's cell (> 0).
        miss: log-odds removed from every cell a ray crossed before its return (>= 0).
        clamp: (low, high) bounds of the log-odds (low < 0 < high).
        occupied: log-odds above which a cell is occupied (in (0, high)).

    Raises:
        ConfigError: a parameter out of range (the error names it).

    """

    def __init__(self, grid: GridSpec, hit_range: float = HIT_RANGE, hit: float = HIT,
                 miss: float = MISS, clamp: tuple[float, float] = CLAMP,
                 occupied: float = OCCUPIED) -> None:
        nx, ny = grid.shape
        if nx * ny > MAX_MAP_CELLS:
            raise ConfigError("grid", f"{nx} x {ny} cells, more than the limit of "
                                      f"{MAX_MAP_CELLS:g}")
        self.grid = grid
        self.hit_range = _positive("hit_range", hit_range)
        self.hit = _positive("hit", hit)
        self.miss = _positive("miss", miss, strict=False)
        lo, hi = (float(c) for c in clamp)
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < 0 < hi):
            raise ConfigError("clamp", f"must be (low < 0, high > 0), got {clamp!r}")
        self.clamp = (lo, hi)
        self.occupied = float(occupied)
        if not (0 < self.occupied < hi):
            raise ConfigError("occupied", f"must be in (0, {hi}), got {occupied!r}")
        self.log_odds = np.zeros(grid.shape)
        self.version = 0  # bumped whenever the occupied set changes

    def reset(self) -> None:
        """Forget everything (start of an episode)."""
        self.log_odds[:] = 0.0
        self.version += 1

    @property
    def occupied_mask(self) -> np.ndarray:
        """(nx, ny) boolean: cells above the occupied threshold."""
        return self.log_odds > self.occupied

    def _cells(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        g = self.grid
        i = np.floor((x - g.origin[0]) / g.resolution).astype(np.int64)
        j = np.floor((y - g.origin[1]) / g.resolution).astype(np.int64)
        inside = (i >= 0) & (i < g.shape[0]) & (j >= 0) & (j < g.shape[1])
        return i[inside], j[inside], inside

    def update(self, sensor_pose: Pose, angles: np.ndarray, ranges: np.ndarray) -> bool:
        """Integrate one scan taken from ``sensor_pose`` (world frame).

        Each ray clears the cells it crossed up to one cell before its return (or up to
        ``hit_range`` with no return, or a return beyond it), then the cell of each trusted
        return is marked. A cell is updated at most once per scan and outside the grid
        nothing happens.

        Args:
            sensor_pose: sensor (x [m], y [m], heading [rad]).
            angles: (n,) ray angles relative to the sensor heading [rad].
            ranges: (n,) measured ranges [m]; ``inf`` (or nan) for no return.

        Returns:
            Whether the set of occupied cells changed.

        Raises:
            ConfigError: mismatched ``angles`` / ``ranges``, a negative range, a non-finite
                angle or a non-finite pose.

        """
        a, r, (sx, sy, sth) = _checked_scan(sensor_pose, angles, ranges)
        if a.size == 0:
            return False
        free_codes, hit_codes = self._scan_cells(sx, sy, sth + a, r)
        return self._integrate(free_codes, hit_codes)

    def _scan_cells(self, sx: float, sy: float, ang: np.ndarray,
                    r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Flat codes of the cells the rays crossed (free) and of their trusted returns (hit).

        Args:
            sx: sensor x [m].
            sy: sensor y [m].
            ang: (n,) world-frame ray angles [rad].
            r: (n,) measured ranges [m] (``inf`` or nan: no return).

        Returns:
            Two disjoint arrays of unique flat cell codes (``i * ny + j``): the cells
            cleared, sampled every half cell up to one cell before the return (or up to
            ``hit_range``), and the cells of the returns within ``hit_range``.

        """
        fast = self._native_scan_cells(sx, sy, ang, r)
        if fast is not None:
            return fast
        (hi_, hj), (fi, fj) = self._ray_cells(sx, sy, ang, r)
        ny = self.grid.shape[1]
        hit_codes = np.unique(hi_ * ny + hj)
        free_codes = np.setdiff1d(np.unique(fi * ny + fj), hit_codes, assume_unique=True)
        return free_codes, hit_codes

    def _rays(self, sx: float, sy: float, ang: np.ndarray, r: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, int, tuple[np.ndarray, np.ndarray]]:
        """Cosines, sines, free length [m] and sample count of the rays, and the hit cells.

        A ray is sampled every half cell (``step k``, ``k < n``) up to its free length: one
        cell before its return, or ``hit_range`` with no trusted return.
        """
        res = self.grid.resolution
        hit = np.isfinite(r) & (r <= self.hit_range)
        free_len = np.where(hit, r - res, np.minimum(np.nan_to_num(r, nan=np.inf),
                                                     self.hit_range))
        ca, sa = np.cos(ang), np.sin(ang)
        n = int(math.ceil(max(float(free_len.max()), 0.0) / (0.5 * res))) + 1
        hi_, hj, _ = self._cells(sx + r[hit] * ca[hit], sy + r[hit] * sa[hit])
        return ca, sa, free_len, n, (hi_, hj)

    def _ray_cells(self, sx: float, sy: float, ang: np.ndarray,
                   r: np.ndarray) -> tuple[tuple[np.ndarray, np.ndarray],
                                           tuple[np.ndarray, np.ndarray]]:
        """Grid indices (i, j) of the returns within ``hit_range`` and of the ray samples.

        The samples are every half cell along each ray, up to one cell before its return
        (or up to ``hit_range``); see :meth:`_scan_cells`.
        """
        ca, sa, free_len, n, hits = self._rays(sx, sy, ang, r)
        s = 0.5 * self.grid.resolution * np.arange(n)
        along = s[None, :] <= free_len[:, None]
        xs = (sx + ca[:, None] * s[None, :])[along]
        ys = (sy + sa[:, None] * s[None, :])[along]
        fi, fj, _ = self._cells(xs, ys)
        return hits, (fi, fj)

    def _native_scan_cells(self, sx: float, sy: float, ang: np.ndarray, r: np.ndarray
                           ) -> tuple[np.ndarray, np.ndarray] | None:
        """:meth:`_scan_cells` with the ray samples marked by a C kernel, or ``None``.

        The same cells, bit for bit (:func:`mobo.sim.scan_kernels.ray_masks`: the same
        expressions on numpy's cosines and sines); ``None`` without the kernel.
        """
        ca, sa, free_len, n, (hi_, hj) = self._rays(sx, sy, ang, r)
        g = self.grid
        free_mask = scan_kernels.ray_masks(ca, sa, free_len, n, 0.5 * g.resolution, (sx, sy),
                                           (g.origin[0], g.origin[1]), g.resolution, g.shape)
        if free_mask is None:
            return None
        hit_mask = np.zeros_like(free_mask)
        hit_mask[hi_ * g.shape[1] + hj] = True
        free_mask &= ~hit_mask
        return np.flatnonzero(free_mask), np.flatnonzero(hit_mask)

    def _integrate(self, free_codes: np.ndarray, hit_codes: np.ndarray) -> bool:
        """Lower the free cells by ``miss``, raise the hit cells by ``hit`` (clamped).

        Returns:
            Whether a touched cell crossed the ``occupied`` threshold (then ``version``
            is incremented).

        """
        flat = self.log_odds.reshape(-1)
        lo, hi = self.clamp
        touched = np.concatenate((free_codes, hit_codes))  # disjoint: each updated once
        before = flat[touched] > self.occupied
        if self.miss > 0 and free_codes.size:
            flat[free_codes] = np.maximum(flat[free_codes] - self.miss, lo)
        if hit_codes.size:
            flat[hit_codes] = np.minimum(flat[hit_codes] + self.hit, hi)
        changed = bool(((flat[touched] > self.occupied) != before).any())
        if changed:
            self.version += 1
        return changed

    def occupied_centres(self) -> np.ndarray:
        """Centres (K, 2) [m] of the occupied cells."""
        i, j = np.nonzero(self.occupied_mask)
        g = self.grid
        return np.column_stack((g.origin[0] + g.resolution * (i + 0.5),
                                g.origin[1] + g.resolution * (j + 0.5)))

    def distance(self, cap: float) -> np.ndarray:
        """Distance [m] from every cell centre to the nearest occupied cell, capped at ``cap``.

        An occupied cell is a disc of half a cell inscribed in it, so occupied cells
        themselves get a negative distance (blocked for the planner).
        """
        c = self.occupied_centres()
        circles = np.column_stack((c, np.full(c.shape[0], 0.5 * self.grid.resolution)))
        return obstacle_distance(self.grid, circles, cap=cap)


@dataclass
class MapGuide:
    """Shortest paths on the scan map: the heading behaviour's target follows them.

    Args:
        bounds: (xmin, ymin, xmax, ymax) of the mapped area [m]; the robot is kept inside.
        goal: goal (x, y) in the world frame [m].
        radius: robot disc radius the paths are inflated by [m] (> 0).
        resolution: cell side [m] (> 0).
        lookahead: distance along the path to the waypoint [m] (> 0).
        sight: the waypoint is the farthest path point within ``lookahead`` whose straight
            segment from the robot keeps this clearance beyond ``radius`` on the map [m]
            (>= 0; ``None`` takes the look-ahead point itself).
        replan_period: shortest interval between two plans [s] (>= 0); a plan is made only
            when the occupied set changed since the last one.
        engage: ``"always"``: the waypoint replaces the goal from the start; ``"stalled"``:
            the goal itself is the target (the paper's reactive controller) until the
            robot's best goal distance has not improved by ``stall_progress`` for
            ``stall_time``, then the guide takes over for the rest of the episode (a
            local-minimum escape; the map is built from the start either way).
        stall_time: the stall window [s] (> 0).
        stall_progress: progress that resets the stall window [m] (> 0).
        hit_range, hit, miss: :class:`OccupancyGrid` parameters.
        gain, scale, inflated_factor: :class:`~mobo.sim.guide.CostToGo` costmap parameters.

    Attributes:
        occupancy: the :class:`OccupancyGrid`.
        plans: number of plans made this episode.
        engaged_at: time the guide took over [s] (``None`` while the goal is the target).
        cost_to_go: the current :class:`~mobo.sim.guide.CostToGo` (``None`` before the first plan).

    Raises:
        ConfigError: a parameter out of range or a goal outside the bounds.

    """

    bounds: tuple[float, float, float, float]
    goal: tuple[float, float]
    radius: float
    resolution: float = MAP_RESOLUTION
    lookahead: float = LOOKAHEAD
    sight: float | None = SIGHT
    replan_period: float = REPLAN_PERIOD
    hit_range: float = HIT_RANGE
    hit: float = HIT
    miss: float = MISS
    gain: float = INFLATION_GAIN
    scale: float = INFLATION_SCALE
    inflated_factor: float = INFLATED_FACTOR
    engage: str = "always"
    stall_time: float = STALL_TIME
    stall_progress: float = STALL_PROGRESS
    occupancy: OccupancyGrid = field(init=False, repr=False)
    plans: int = field(init=False, default=0)
    engaged_at: float | None = field(init=False, default=None)
    cost_to_go: CostToGo | None = field(init=False, default=None, repr=False)
    _planned_version: int = field(init=False, default=-1, repr=False)
    _planned_at: float = field(init=False, default=-math.inf, repr=False)
    _now: float = field(init=False, default=-math.inf, repr=False)
    _best: float = field(init=False, default=math.inf, repr=False)
    _best_at: float = field(init=False, default=0.0, repr=False)

    def __post_init__(self) -> None:
        self.radius = _positive("guide.radius", self.radius)
        self.resolution = _positive("guide.resolution", self.resolution)
        self.lookahead = _positive("guide.lookahead", self.lookahead)
        if self.sight is not None:
            self.sight = _positive("guide.sight", self.sight, strict=False)
        self.replan_period = _positive("guide.replan_period", self.replan_period, strict=False)
        if self.engage not in ENGAGE:
            raise ConfigError("guide.engage", f"must be one of {', '.join(ENGAGE)}, got "
                                              f"{self.engage!r}")
        self.stall_time = _positive("guide.stall_time", self.stall_time)
        self.stall_progress = _positive("guide.stall_progress", self.stall_progress)
        self.bounds = (float(self.bounds[0]), float(self.bounds[1]),
                       float(self.bounds[2]), float(self.bounds[3]))
        x0, y0, x1, y1 = self.bounds
        if x1 > x0 and y1 > y0:  # else GridSpec.covering says what is wrong
            _check_cells("guide.resolution", self.bounds, self.resolution)
        grid = GridSpec.covering(self.bounds, self.resolution)
        gx, gy = (float(g) for g in self.goal)
        if not (x0 <= gx <= x1 and y0 <= gy <= y1):
            raise ConfigError("guide.goal", f"{(gx, gy)} is outside the bounds {self.bounds}")
        self.goal = (gx, gy)
        self.occupancy = OccupancyGrid(grid, hit_range=self.hit_range, hit=self.hit,
                                       miss=self.miss)
        self.reset()

    @classmethod
    def around(cls, outlines: Any, start: tuple[float, float], goal: tuple[float, float],
               radius: float, pad: float = BOUNDS_PAD, **params: Any) -> MapGuide:
        """A guide whose bounds cover the start, the goal and every obstacle, plus ``pad``.

        Args:
            outlines: obstacle outlines ``(kind, xy, radius, moving)`` as
                :meth:`mobo.sim.scenario.World.obstacles_outline` gives them (only their extent
                is used: the map itself is built from scans).
            start: start (x, y) [m].
            goal: goal (x, y) [m].
            radius: robot radius [m].
            pad: margin added on every side [m].
            **params: other :class:`MapGuide` parameters.

        """
        xs, ys = [float(start[0]), float(goal[0])], [float(start[1]), float(goal[1])]
        for _kind, xy, rad, _moving in outlines:
            p = np.asarray(xy, float).reshape(-1, 2)
            xs += [float(p[:, 0].min() - rad), float(p[:, 0].max() + rad)]
            ys += [float(p[:, 1].min() - rad), float(p[:, 1].max() + rad)]
        pad = _positive("guide.pad", pad, strict=False)
        return cls((min(xs) - pad, min(ys) - pad, max(xs) + pad, max(ys) + pad),
                   goal, radius, **params)

    def reset(self) -> None:
        """Forget the map and the plan (start of an episode)."""
        self.occupancy.reset()
        self.plans = 0
        self.cost_to_go = None
        self._planned_version = -1
        self._planned_at = -math.inf
        self._now = -math.inf
        self.engaged_at = None
        self._best = math.inf
        self._best_at = 0.0

    def update(self, t: float, sensor_pose: Pose, angles: np.ndarray,
               ranges: np.ndarray) -> None:
        """Add one scan taken at time ``t`` [s] (non-decreasing) from ``sensor_pose``."""
        t = float(t)
        if not math.isfinite(t) or t < self._now:
            raise ConfigError("t", f"must be finite and not decrease (last {self._now}), got {t}")
        self._now = t
        self.occupancy.update(sensor_pose, angles, ranges)

    def _plan(self) -> None:
        occ = self.occupancy
        due = self._now - self._planned_at >= self.replan_period - 1e-9
        if self.cost_to_go is not None and (occ.version == self._planned_version or not due):
            return
        dist = occ.distance(cap=self.radius + 10.0 * self.scale)
        gi, gj = occ.grid.cell(*self.goal)
        dist[gi, gj] = max(dist[gi, gj], self.radius)  # the goal is never blocked by noise
        self.cost_to_go = CostToGo.from_distance(occ.grid, dist, self.goal, radius=self.radius,
                                            gain=self.gain, scale=self.scale,
                                            inflated_factor=self.inflated_factor,
                                            corner_cutting=False)
        self.plans += 1
        self._planned_version = occ.version
        self._planned_at = self._now

    def waypoint(self, pose: Pose) -> tuple[float, float]:
        """The look-ahead waypoint (x, y) [m] for a robot at ``pose`` (world frame).

        With ``engage="stalled"`` the goal itself until the robot stalls (``pose`` feeds
        the stall test, so call this once per control period). Replans first if the map
        changed (and ``replan_period`` has passed). With no
        finite path from the robot's neighbourhood (it is walled in on the map) the goal
        itself is returned, which is the reactive controller's behaviour.
        """
        x, y = float(pose[0]), float(pose[1])
        if self.engaged_at is None:
            d = math.hypot(self.goal[0] - x, self.goal[1] - y)
            if d < self._best - self.stall_progress or self._best == math.inf:
                self._best, self._best_at = d, self._now
            if self.engage == "always" or self._now - self._best_at >= self.stall_time - 1e-9:
                self.engaged_at = max(self._now, 0.0)
            else:
                return self.goal
        self._plan()
        f = self.cost_to_go
        assert f is not None
        if not f.reachable(x, y):
            return self.goal
        return f.waypoint(x, y, self.lookahead, self.sight)

    def params(self) -> dict[str, Any]:
        """The parameters (for an episode's record)."""
        return {k: getattr(self, k) for k in (
            "bounds", "radius", "resolution", "lookahead", "sight", "replan_period",
            "hit_range", "hit", "miss", "gain", "scale", "inflated_factor", "engage",
            "stall_time", "stall_progress")}
