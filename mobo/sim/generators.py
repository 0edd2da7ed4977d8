"""Seeded scenario generators: random clutter, cellular-automaton caves, thin posts; the registry.

The wall-built kinds (``corridor``, ``u_pocket``, ``gaps``) live in :mod:`mobo.sim.structures`
and are registered here with the rest.

A generator is a frozen, validated dataclass registered by its TOML ``type`` in
:data:`GENERATORS`; ``expand(rng, task)`` draws its obstacles (from
:mod:`mobo.sim.obstacles`) with a :class:`numpy.random.Generator`, keeping the task's start,
goal and static obstacles clear. :func:`mobo.sim.scenario.expand_generators` seeds them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from mobo.exceptions import ConfigError
from mobo.registry import Registry
from mobo.sim.genbase import (
    Task,
    bounded_integer,
    bounded_range,
    keepout_distance,
    region_value,
)
from mobo.sim.obstacles import Box, Circle, point_value, positive_value
from mobo.sim.structures import CorridorGenerator, GapsGenerator, UPocketGenerator

__all__ = ["GENERATORS", "MAX_ATTEMPTS", "MAX_CAVE_CELLS", "MAX_POST_RADIUS", "CaveGenerator",
           "ClutterGenerator", "CorridorGenerator", "GapsGenerator", "PostsGenerator", "Task",
           "UPocketGenerator"]

#: Most grid cells of one cave: the automaton, the flood fill and the box merge are linear in
#: the cells (1000 x 1000 cells: about 7 s and 60 000 boxes; 2000 x 2000: 33 s).
MAX_CAVE_CELLS = 1_000_000
#: Most rejection-sampling attempts of one clutter generator (each attempt is checked
#: against every obstacle placed so far, so the work grows with the square).
MAX_ATTEMPTS = 20_000
#: Largest post radius [m]: posts are the thin obstacles (larger discs are clutter).
MAX_POST_RADIUS = 0.25


# --------------------------------------------------------------------------- generators

_keepout_distance = keepout_distance
_region = region_value


@dataclass(frozen=True)
class ClutterGenerator:
    """Seeded random clutter: circles and boxes dropped in a region up to an area density.

    Obstacles keep a surface gap of at least ``min_gap`` to each other (measured between their
    bounding circles) and to the file's static obstacles, so the free space stays connected
    for any robot narrower than ``min_gap``.

    Args:
        region: (xmin, ymin, xmax, ymax) [m]; obstacle centres are drawn inside it.
        density: target fraction of the region's area covered (0 < density <= 0.5).
        radius: (min, max) obstacle size [m]: circle radius, or half the box's longer side.
        shapes: shape kinds to draw from, any of ``"circle"``, ``"box"``.
        keep_out: clear distance [m] around the start (and ``keep_out_behind`` behind it) and
            around the goal.
        keep_out_behind: length [m] behind the start pose also kept clear (room for a snake body).
        min_gap: smallest surface gap [m] between obstacles.
        max_attempts: rejection-sampling attempts before giving up on the density.

    """

    region: tuple[float, float, float, float]
    density: float
    radius: tuple[float, float] = (0.1, 0.25)
    shapes: tuple[str, ...] = ("circle", "box")
    keep_out: float = 0.5
    keep_out_behind: float = 1.0
    min_gap: float = 0.4
    max_attempts: int = 5000
    kind: ClassVar[str] = "clutter"

    def __post_init__(self) -> None:
        object.__setattr__(self, "region", _region("region", self.region))
        d = positive_value("density", self.density)
        if d > 0.5:
            raise ConfigError("density", f"must be <= 0.5, got {d}")
        object.__setattr__(self, "density", d)
        rmin, rmax = point_value("radius", self.radius)
        if not 0 < rmin <= rmax:
            raise ConfigError("radius", f"needs 0 < min <= max, got {self.radius!r}")
        object.__setattr__(self, "radius", (rmin, rmax))
        shapes = tuple(self.shapes)
        if not shapes or any(s not in ("circle", "box") for s in shapes):
            raise ConfigError("shapes", f"must list 'circle' and/or 'box', got {shapes!r}")
        object.__setattr__(self, "shapes", shapes)
        for name in ("keep_out", "keep_out_behind", "min_gap"):
            value = positive_value(name, getattr(self, name), allow_zero=True)
            object.__setattr__(self, name, value)
        if isinstance(self.max_attempts, bool) or not isinstance(self.max_attempts, int) \
                or not 1 <= self.max_attempts <= MAX_ATTEMPTS:
            raise ConfigError("max_attempts", f"must be an integer in [1, {MAX_ATTEMPTS}], got "
                                              f"{self.max_attempts!r}")

    def expand(self, rng: np.random.Generator, scenario: Task) -> list[Any]:
        """Draw the obstacles with ``rng`` (deterministic for a given generator state)."""
        x0, y0, x1, y1 = self.region
        target = self.density * (x1 - x0) * (y1 - y0)
        rmin, rmax = self.radius
        placed: list[tuple[float, float, float]] = []  # centre and bounding radius
        out: list[Any] = []
        area = 0.0
        for _ in range(self.max_attempts):
            if area >= target:
                break
            # every attempt draws the same numbers whether it is kept or not; the three tests
            # have no side effects, so the cheapest (plain floats) runs first and the shape is
            # built only once it is kept
            r = float(rng.uniform(rmin, rmax))
            kind = self.shapes[int(rng.integers(len(self.shapes)))]
            cx, cy = float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1))
            if kind == "circle":
                bound, a = r, math.pi * r * r
            else:
                w, h = 2 * r, 2 * r * float(rng.uniform(0.5, 1.0))
                angle = float(rng.uniform(0, math.pi))
                bound, a = math.hypot(w, h) / 2, w * h
            gap = self.min_gap + bound
            if any(math.hypot(cx - px, cy - py) < gap + pr for px, py, pr in placed):
                continue
            c = np.array([[cx, cy]])
            if _keepout_distance(c, scenario.start, scenario.goal, self.keep_out_behind)[0] \
                    < self.keep_out + bound:
                continue
            if any(o.distance(c)[0] < bound + self.min_gap for o in scenario.obstacles):
                continue
            placed.append((cx, cy, bound))
            out.append(Circle(cx, cy, r) if kind == "circle" else Box(cx, cy, w, h, angle))
            area += a
        return out


@dataclass(frozen=True)
class CaveGenerator:
    """A seeded cellular-automaton cave turned into box obstacles (one box per run of wall cells).

    Cells start as wall with probability ``fill``; each iteration a cell becomes wall when at
    least ``birth`` of its 8 neighbours are walls and stays wall when at least ``survive`` are
    (cells outside the region count as walls). Cells near the start and goal are carved open
    (the border ring, if any, is kept),
    the start and goal must be 4-connected through open cells (else the map is redrawn, up to
    ``max_tries`` times, then an L-shaped passage is carved), and with ``fill_pockets`` open
    cells not connected to the start are filled.

    Args:
        region: (xmin, ymin, xmax, ymax) [m] covered by the grid.
        cell: cell side [m] (also the narrowest passage).
        fill: initial wall probability in [0, 1).
        iterations: smoothing iterations (>= 0).
        birth: neighbour count at which an open cell becomes wall (1-8).
        survive: neighbour count at which a wall cell stays wall (1-8).
        border: make the outer ring of cells wall.
        keep_out: clear distance [m] around the start (and ``keep_out_behind`` behind it) and goal.
        keep_out_behind: length [m] behind the start pose also kept clear.
        fill_pockets: fill open cells unreachable from the start.
        max_tries: redraws before carving a passage.

    """

    region: tuple[float, float, float, float]
    cell: float = 0.4
    fill: float = 0.45
    iterations: int = 4
    birth: int = 5
    survive: int = 4
    border: bool = True
    keep_out: float = 0.6
    keep_out_behind: float = 1.0
    fill_pockets: bool = True
    max_tries: int = 30
    kind: ClassVar[str] = "cave"

    def __post_init__(self) -> None:
        object.__setattr__(self, "region", _region("region", self.region))
        object.__setattr__(self, "cell", positive_value("cell", self.cell))
        x0, y0, x1, y1 = self.region
        cells = ((x1 - x0) / self.cell) * ((y1 - y0) / self.cell)
        if not cells <= MAX_CAVE_CELLS:
            raise ConfigError("cell", f"{self.cell:g} m cells over the region {x1 - x0:g} m x "
                                      f"{y1 - y0:g} m make {cells:.3g} cells, more than the "
                                      f"limit of {MAX_CAVE_CELLS:g}: use larger cells or a "
                                      "smaller region")
        f = positive_value("fill", self.fill, allow_zero=True)
        if f >= 1:
            raise ConfigError("fill", f"must be in [0, 1), got {f}")
        object.__setattr__(self, "fill", f)
        for name, lo, hi in (("iterations", 0, 100), ("birth", 1, 8), ("survive", 1, 8),
                             ("max_tries", 1, 1000)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
                raise ConfigError(name, f"must be an integer in [{lo}, {hi}], got {v!r}")
        for name in ("keep_out", "keep_out_behind"):
            value = positive_value(name, getattr(self, name), allow_zero=True)
            object.__setattr__(self, name, value)
        for name in ("border", "fill_pockets"):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(name, f"must be true or false, got {getattr(self, name)!r}")

    def _grid(self) -> tuple[int, int, np.ndarray]:
        x0, y0, x1, y1 = self.region
        nx = max(1, math.ceil((x1 - x0) / self.cell - 1e-9))
        ny = max(1, math.ceil((y1 - y0) / self.cell - 1e-9))
        xs = x0 + (np.arange(nx) + 0.5) * self.cell
        ys = y0 + (np.arange(ny) + 0.5) * self.cell
        centres = np.stack(np.meshgrid(xs, ys), axis=-1)  # (ny, nx, 2)
        return nx, ny, centres

    def _cell_of(self, p: Sequence[float], nx: int, ny: int) -> tuple[int, int] | None:
        x0, y0 = self.region[0], self.region[1]
        i, j = int((p[1] - y0) // self.cell), int((p[0] - x0) // self.cell)
        return (i, j) if 0 <= i < ny and 0 <= j < nx else None

    @staticmethod
    def _component(open_: np.ndarray, seed: tuple[int, int]) -> np.ndarray:
        reach = np.zeros_like(open_)
        if not open_[seed]:
            return reach
        reach[seed] = True
        stack = [seed]
        ny, nx = open_.shape
        while stack:
            i, j = stack.pop()
            for a, b in ((i + 1, j), (i - 1, j), (i, j + 1), (i, j - 1)):
                if 0 <= a < ny and 0 <= b < nx and open_[a, b] and not reach[a, b]:
                    reach[a, b] = True
                    stack.append((a, b))
        return reach

    def cells(self, rng: np.random.Generator, scenario: Task) -> np.ndarray:
        """Wall mask (ny, nx), row 0 at ``ymin``, drawn with ``rng``."""
        nx, ny, centres = self._grid()
        # distance from each cell (as a square) to the keep-out set, via its centre minus
        # half its diagonal: conservative, so the carved disc is always clear of boxes
        d_keep = _keepout_distance(centres.reshape(-1, 2), scenario.start, scenario.goal,
                                   self.keep_out_behind).reshape(ny, nx)
        carve = d_keep < self.keep_out + self.cell * math.sqrt(0.5)
        s_cell = self._cell_of(scenario.start, nx, ny)
        g_cell = self._cell_of(scenario.goal, nx, ny)
        wall = np.zeros((ny, nx), dtype=bool)
        for _ in range(self.max_tries):
            wall = rng.random((ny, nx)) < self.fill
            for _ in range(self.iterations):
                padded = np.pad(wall, 1, constant_values=True).astype(int)
                n = sum(padded[1 + di:1 + di + ny, 1 + dj:1 + dj + nx]
                        for di in (-1, 0, 1) for dj in (-1, 0, 1) if (di, dj) != (0, 0))
                wall = np.where(wall, n >= self.survive, n >= self.birth)
            wall &= ~carve
            if self.border:
                wall[0, :] = wall[-1, :] = True
                wall[:, 0] = wall[:, -1] = True
            if s_cell is None or g_cell is None or self._component(~wall, s_cell)[g_cell]:
                break
        else:  # carve an L-shaped passage start -> goal
            assert s_cell is not None and g_cell is not None
            (si, sj), (gi, gj) = s_cell, g_cell
            wall[si, min(sj, gj):max(sj, gj) + 1] = False
            wall[min(si, gi):max(si, gi) + 1, gj] = False
        if self.fill_pockets and s_cell is not None:
            wall |= ~self._component(~wall, s_cell)
        return wall

    def expand(self, rng: np.random.Generator, scenario: Task) -> list[Any]:
        """Draw the cave with ``rng`` and return one :class:`Box` per horizontal run of walls."""
        wall = self.cells(rng, scenario)
        x0, y0 = self.region[0], self.region[1]
        c = self.cell
        out: list[Any] = []
        for i, row in enumerate(wall):
            j = 0
            while j < len(row):
                if not row[j]:
                    j += 1
                    continue
                k = j
                while k < len(row) and row[k]:
                    k += 1
                out.append(Box(x0 + (j + k) * c / 2, y0 + (i + 0.5) * c, (k - j) * c, c))
                j = k
        return out

@dataclass(frozen=True)
class PostsGenerator:
    """Seeded thin posts: a Poisson-disc set of small circles (dart throwing in a region).

    Each attempt draws a radius and a centre; a post is kept when its surface stays at least
    ``min_gap`` from every post kept so far and from the file's static obstacles, and
    ``keep_out`` from the start (and the ``keep_out_behind`` metres behind it) and the goal.
    With enough attempts the set is maximal (no further post fits). The default radii,
    2-8 cm, are thinner than the spacing of the suite's 15-ray 120 deg fan at its 0.8 m range
    (0.12 m): posts that fall between rays. Free space stays connected for any robot
    narrower than ``min_gap`` (disjoint discs in the plane).

    Args:
        region: (xmin, ymin, xmax, ymax) [m]; post centres are drawn inside it.
        radius: (min, max) post radius [m], 0 < min <= max <= :data:`MAX_POST_RADIUS`.
        min_gap: smallest surface gap [m] between posts (and to static obstacles).
        keep_out: clear distance [m] around the start and the goal.
        keep_out_behind: length [m] behind the start pose also kept clear.
        max_attempts: darts thrown (1-:data:`MAX_ATTEMPTS`).

    """

    region: tuple[float, float, float, float]
    radius: tuple[float, float] = (0.02, 0.08)
    min_gap: float = 0.45
    keep_out: float = 0.5
    keep_out_behind: float = 1.0
    max_attempts: int = 2000
    kind: ClassVar[str] = "posts"
    #: TOML key -> reader kind (:func:`mobo.sim.scenario.read_generator_keys`).
    toml_keys: ClassVar[dict[str, str]] = {
        "region": "region", "radius": "pair", "min_gap": "number", "keep_out": "number",
        "keep_out_behind": "number", "max_attempts": "integer"}

    def __post_init__(self) -> None:
        object.__setattr__(self, "region", region_value("region", self.region))
        object.__setattr__(self, "radius",
                           bounded_range("radius", self.radius, 0.0, MAX_POST_RADIUS))
        for name in ("min_gap", "keep_out", "keep_out_behind"):
            value = positive_value(name, getattr(self, name), allow_zero=True)
            object.__setattr__(self, name, value)
        object.__setattr__(self, "max_attempts",
                           bounded_integer("max_attempts", self.max_attempts, 1, MAX_ATTEMPTS))

    def expand(self, rng: np.random.Generator, scenario: Task) -> list[Any]:
        """Throw the darts with ``rng`` (three numbers per attempt, kept or not)."""
        x0, y0, x1, y1 = self.region
        n = self.max_attempts
        r = rng.uniform(self.radius[0], self.radius[1], n)
        cx, cy = rng.uniform(x0, x1, n), rng.uniform(y0, y1, n)
        centres = np.column_stack((cx, cy))
        free = keepout_distance(centres, scenario.start, scenario.goal, self.keep_out_behind) \
            >= self.keep_out + r
        for o in scenario.obstacles:
            free &= o.distance(centres) >= r + self.min_gap
        kept: list[int] = []
        for i in np.flatnonzero(free):
            if kept:
                k = np.asarray(kept)
                if np.any(np.hypot(cx[k] - cx[i], cy[k] - cy[i]) < r[k] + r[i] + self.min_gap):
                    continue
            kept.append(int(i))
        return [Circle(float(cx[i]), float(cy[i]), float(r[i])) for i in kept]


#: Registry of scenario generators by TOML ``type``.
GENERATORS: Registry = Registry("generator")
GENERATORS.add("clutter", ClutterGenerator)
GENERATORS.add("cave", CaveGenerator)
GENERATORS.add("posts", PostsGenerator)
GENERATORS.add("corridor", CorridorGenerator)
GENERATORS.add("u_pocket", UPocketGenerator)
GENERATORS.add("gaps", GapsGenerator)
