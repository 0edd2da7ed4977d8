"""Seeded wall-built generators: bent corridors, U-shaped pockets, walls with gaps.

Each kind is a frozen, validated dataclass with ``expand(rng, task) -> list[Wall]`` (walls are
capsules, :class:`~mobo.sim.obstacles.Wall`); :mod:`mobo.sim.generators` registers them by
TOML ``type``. Every attempt draws the same numbers whether it is kept or not, so a world is a
function of the seed alone. What each kind guarantees (a free start and goal, and a path of
a stated width between them) is in its docstring and in docs/scenarios.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from mobo.exceptions import ConfigError
from mobo.sim.genbase import (
    Task,
    bounded_integer,
    bounded_range,
    keepout_distance,
    region_value,
)
from mobo.sim.obstacles import Wall, positive_value

__all__ = ["MAX_SIZE", "MAX_TURN", "CorridorGenerator", "GapsGenerator", "UPocketGenerator"]

#: Largest corridor width, pocket side, wall half-span or bend offset [m] a generator accepts.
MAX_SIZE = 50.0
#: Sharpest turn of a corridor's centre line [rad] (120 deg): sharper bends are redrawn.
MAX_TURN = math.radians(120.0)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / float(np.hypot(v[0], v[1]))


def _offset_line(pts: np.ndarray, d: float) -> np.ndarray:
    """The polyline ``pts`` (N, 2) offset by ``d`` [m] to its left, with mitred joints."""
    seg = np.diff(pts, axis=0)
    nrm = np.column_stack((-seg[:, 1], seg[:, 0])) / np.hypot(seg[:, 0], seg[:, 1])[:, None]
    out = [pts[0] + d * nrm[0]]
    for i in range(1, len(pts) - 1):
        m = _unit(nrm[i - 1] + nrm[i])
        out.append(pts[i] + d * m / float(m @ nrm[i]))
    out.append(pts[-1] + d * nrm[-1])
    return np.array(out)


def _turns(pts: np.ndarray) -> np.ndarray:
    """Absolute turn angle [rad] at each interior vertex of a polyline."""
    seg = np.diff(pts, axis=0)
    ang = np.arctan2(seg[:, 1], seg[:, 0])
    return np.abs((np.diff(ang) + math.pi) % (2 * math.pi) - math.pi)


def _path_clearance(pts: np.ndarray, walls: list[Wall], step: float = 0.02) -> float:
    """Smallest distance [m] from the polyline ``pts`` (sampled every ``step``) to the walls."""
    samples = [pts[:1]]
    for a, b in zip(pts[:-1], pts[1:], strict=True):
        n = max(1, math.ceil(float(np.hypot(*(b - a))) / step))
        samples.append(a + np.linspace(0.0, 1.0, n + 1)[1:, None] * (b - a))
    p = np.vstack(samples)
    return float(min(w.distance(p).min() for w in walls)) if walls else math.inf


@dataclass(frozen=True)
class CorridorGenerator:
    """A walled corridor from the start to the goal with one or two bends, closed at both ends.

    The centre line runs from ``keep_out_behind`` + 0.2 m behind the start (along the start
    heading), through the start, the bend points and the goal, to ``end`` past the goal. One
    bend: a point at 30-70 % of the way, ``offset`` to a random side. Two bends: a point on the
    start-goal line at 20-45 % and one offset at 55-80 %, so the straight line to the goal
    crosses the inner wall. Walls (capsules of ``thickness``) follow the centre line at
    ``width / 2`` on either side with mitred joints; end caps close the tube. A draw whose turn
    exceeds :data:`MAX_TURN` or whose walls come closer than ``width / 2`` to the centre line is
    redrawn (up to ``max_tries``, then the corridor is straight). Solvable by design: the centre
    line from the start to the goal keeps ``width / 2`` from every wall (checked on a 2 cm
    sampling).

    Args:
        width: (min, max) free width [m] drawn per world.
        bends: (min, max) number of bends drawn per world, within 1-2.
        offset: (min, max) lateral offset [m] of the bend point from the start-goal line.
        thickness: wall thickness [m].
        keep_out_behind: length [m] of corridor behind the start (room for a snake body).
        end: length [m] of corridor past the goal (> 0).
        max_tries: draws before falling back to a straight corridor (1-1000).

    """

    width: tuple[float, float] = (0.5, 0.8)
    bends: tuple[int, int] = (1, 2)
    offset: tuple[float, float] = (0.8, 1.6)
    thickness: float = 0.06
    keep_out_behind: float = 1.0
    end: float = 0.5
    max_tries: int = 20
    kind: ClassVar[str] = "corridor"
    #: TOML key -> reader kind (:func:`mobo.sim.scenario.read_generator_keys`).
    toml_keys: ClassVar[dict[str, str]] = {
        "width": "pair", "bends": "integer_pair", "offset": "pair", "thickness": "number",
        "keep_out_behind": "number", "end": "number", "max_tries": "integer"}

    def __post_init__(self) -> None:
        object.__setattr__(self, "width", bounded_range("width", self.width, 0.0, MAX_SIZE))
        object.__setattr__(self, "offset",
                           bounded_range("offset", self.offset, 0.0, MAX_SIZE, open_low=False))
        b = self.bends
        if not isinstance(b, list | tuple) or len(b) != 2 \
                or any(isinstance(c, bool) or not isinstance(c, int | np.integer) for c in b) \
                or not 1 <= b[0] <= b[1] <= 2:
            raise ConfigError("bends", f"needs integers 1 <= min <= max <= 2, got {b!r}")
        object.__setattr__(self, "bends", (int(b[0]), int(b[1])))
        object.__setattr__(self, "thickness", positive_value("thickness", self.thickness))
        for name in ("keep_out_behind", "end"):
            value = positive_value(name, getattr(self, name), allow_zero=name != "end")
            if value > MAX_SIZE:
                raise ConfigError(name, f"must be <= {MAX_SIZE:g} m, got {value!r}")
            object.__setattr__(self, name, value)
        object.__setattr__(self, "max_tries",
                           bounded_integer("max_tries", self.max_tries, 1, 1000))

    def centre_line(self, rng: np.random.Generator, scenario: Task) -> tuple[np.ndarray, float]:
        """The corridor's centre line (N, 2) [m] and its width [m], drawn with ``rng``."""
        s, g = np.array(scenario.start[:2]), np.array(scenario.goal, float)
        heading = np.array([math.cos(scenario.start[2]), math.sin(scenario.start[2])])
        tail = s - (self.keep_out_behind + 0.2) * heading
        length = float(np.hypot(*(g - s)))
        e = _unit(g - s) if length > 0 else heading
        n = np.array([-e[1], e[0]])
        width = self.width[0]
        for _ in range(self.max_tries):
            width = float(rng.uniform(*self.width))
            nb = int(rng.integers(self.bends[0], self.bends[1] + 1))
            u = rng.uniform((0.3, 0.2, 0.55), (0.7, 0.45, 0.8))
            h = float(rng.uniform(*self.offset)) * (1.0 if rng.random() < 0.5 else -1.0)
            inner = [s + u[0] * (g - s) + h * n] if nb == 1 else \
                [s + u[1] * (g - s), s + u[2] * (g - s) + h * n]
            pts = np.array([tail, s, *inner, g, g + self.end * _unit(g - inner[-1])])
            if self._valid(pts, width):
                return pts, width
        return np.array([tail, s, g, g + self.end * e]), width

    def _valid(self, pts: np.ndarray, width: float) -> bool:
        seg = np.hypot(*np.diff(pts, axis=0).T)
        if np.any(seg[1:-1] <= 1e-9) or np.any(_turns(pts) > MAX_TURN):
            return False
        return _path_clearance(pts[1:-1], self.walls(pts, width)) >= width / 2 - 1e-9

    def walls(self, pts: np.ndarray, width: float) -> list[Wall]:
        """The side walls and end caps of the corridor along the centre line ``pts``."""
        off = width / 2 + self.thickness / 2
        left, right = _offset_line(pts, off), _offset_line(pts, -off)
        out = [Wall(tuple(a), tuple(b), self.thickness)
               for side in (left, right) for a, b in zip(side[:-1], side[1:], strict=True)]
        out += [Wall(tuple(left[0]), tuple(right[0]), self.thickness),
                Wall(tuple(left[-1]), tuple(right[-1]), self.thickness)]
        return out

    def expand(self, rng: np.random.Generator, scenario: Task) -> list[Any]:
        """Draw the corridor with ``rng``: its walls (side pieces, then the two end caps)."""
        if scenario.start[:2] == tuple(scenario.goal):
            return []
        pts, width = self.centre_line(rng, scenario)
        return list(self.walls(pts, width))


def _u_walls(cx: float, cy: float, phi: float, w: float, d: float, t: float) -> list[Wall]:
    """A U of inner width ``w`` and depth ``d`` [m] centred at (cx, cy), opening along ``phi``."""
    c, s = math.cos(phi), math.sin(phi)

    def at(x: float, y: float) -> tuple[float, float]:
        return (cx + c * x - s * y, cy + s * x + c * y)

    y = w / 2 + t / 2
    return [Wall(at(-d / 2, -y), at(-d / 2, y), t), Wall(at(-d / 2, y), at(d / 2, y), t),
            Wall(at(-d / 2, -y), at(d / 2, -y), t)]


@dataclass(frozen=True)
class UPocketGenerator:
    """Seeded U-shaped traps (three walls each) of random size and orientation in a region.

    Each attempt draws a centre in ``region``, an inner width, a depth and an orientation:
    with probability ``facing`` the opening faces the start (within +-30 deg: deadlock bait),
    else a uniform direction. A pocket is kept when its bounding circle keeps ``min_gap`` from
    the pockets kept so far and from the file's static obstacles, and ``keep_out`` from the
    start (and the metres behind it) and the goal; at most ``count`` are kept. Solvable by
    design for any robot narrower than ``min_gap``: the bounding circles are disjoint and
    ``min_gap`` apart in the open plane.

    Args:
        region: (xmin, ymin, xmax, ymax) [m]; pocket centres are drawn inside it.
        count: most pockets (1-100).
        width: (min, max) inner width of the opening [m].
        depth: (min, max) depth [m].
        thickness: wall thickness [m].
        facing: probability in [0, 1] that a pocket opens towards the start.
        min_gap: smallest gap [m] between bounding circles (and to static obstacles).
        keep_out: clear distance [m] around the start and the goal.
        keep_out_behind: length [m] behind the start pose also kept clear.
        max_attempts: attempts (1-10 000).

    """

    region: tuple[float, float, float, float]
    count: int = 3
    width: tuple[float, float] = (0.6, 1.2)
    depth: tuple[float, float] = (0.5, 1.0)
    thickness: float = 0.06
    facing: float = 0.5
    min_gap: float = 0.45
    keep_out: float = 0.6
    keep_out_behind: float = 1.0
    max_attempts: int = 200
    kind: ClassVar[str] = "u_pocket"
    #: TOML key -> reader kind (:func:`mobo.sim.scenario.read_generator_keys`).
    toml_keys: ClassVar[dict[str, str]] = {
        "region": "region", "count": "integer", "width": "pair", "depth": "pair",
        "thickness": "number", "facing": "number", "min_gap": "number", "keep_out": "number",
        "keep_out_behind": "number", "max_attempts": "integer"}

    def __post_init__(self) -> None:
        object.__setattr__(self, "region", region_value("region", self.region))
        object.__setattr__(self, "count", bounded_integer("count", self.count, 1, 100))
        for name in ("width", "depth"):
            object.__setattr__(self, name, bounded_range(name, getattr(self, name), 0.0,
                                                         MAX_SIZE))
        object.__setattr__(self, "thickness", positive_value("thickness", self.thickness))
        f = positive_value("facing", self.facing, allow_zero=True)
        if f > 1:
            raise ConfigError("facing", f"must be in [0, 1], got {self.facing!r}")
        object.__setattr__(self, "facing", f)
        for name in ("min_gap", "keep_out", "keep_out_behind"):
            value = positive_value(name, getattr(self, name), allow_zero=True)
            object.__setattr__(self, name, value)
        object.__setattr__(self, "max_attempts",
                           bounded_integer("max_attempts", self.max_attempts, 1, 10_000))

    def expand(self, rng: np.random.Generator, scenario: Task) -> list[Any]:
        """Draw the pockets with ``rng`` (seven numbers per attempt, kept or not)."""
        x0, y0, x1, y1 = self.region
        t = self.thickness
        placed: list[tuple[float, float, float]] = []
        out: list[Any] = []
        for _ in range(self.max_attempts):
            if len(placed) >= self.count:
                break
            cx, cy = float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1))
            w, d = float(rng.uniform(*self.width)), float(rng.uniform(*self.depth))
            face, jitter, phi = rng.random(), rng.uniform(-1, 1), rng.uniform(0, 2 * math.pi)
            if face < self.facing:
                phi = math.atan2(scenario.start[1] - cy, scenario.start[0] - cx) \
                    + math.radians(30.0) * float(jitter)
            bound = math.hypot(d / 2, w / 2 + t / 2) + t / 2
            if any(math.hypot(cx - px, cy - py) < bound + pr + self.min_gap
                   for px, py, pr in placed):
                continue
            c = np.array([[cx, cy]])
            if keepout_distance(c, scenario.start, scenario.goal, self.keep_out_behind)[0] \
                    < self.keep_out + bound:
                continue
            if any(o.distance(c)[0] < bound + self.min_gap for o in scenario.obstacles):
                continue
            placed.append((cx, cy, bound))
            out += _u_walls(cx, cy, float(phi), w, d, t)
        return out


@dataclass(frozen=True)
class GapsGenerator:
    """Seeded walls across the start-goal line, each with gaps of random width.

    ``walls`` walls stand across the line at evenly spaced stations (jittered by a quarter of
    the spacing) between ``keep_out`` from the start and from the goal, each reaching ``span``
    to either side of the line. Each wall is split into ``gaps`` equal slots with one gap in
    each, at a random place in its slot; the gap widths are drawn from ``gap_width`` (so some
    may be narrower than the robot), except one random gap per wall, drawn from
    [``passage``, max(``passage``, ``gap_width`` max)]. Solvable by design for any robot: the
    walls end ``span`` from the line in the open plane, and a robot narrower than ``passage``
    also fits through one gap of every wall.

    Args:
        walls: number of walls (1-20).
        gaps: gaps per wall (1-10).
        gap_width: (min, max) free gap width [m].
        passage: width [m] at least one gap of each wall has (0: no such gap).
        span: half-length [m] of each wall, measured from the start-goal line.
        thickness: wall thickness [m].
        keep_out: clear distance [m] of the walls from the start and the goal, along the line.

    Raises:
        ConfigError: a gap cannot fit its slot (``2 span / gaps - thickness``).

    """

    walls: int = 2
    gaps: int = 2
    gap_width: tuple[float, float] = (0.1, 0.5)
    passage: float = 0.4
    span: float = 2.0
    thickness: float = 0.06
    keep_out: float = 0.8
    kind: ClassVar[str] = "gaps"
    #: TOML key -> reader kind (:func:`mobo.sim.scenario.read_generator_keys`).
    toml_keys: ClassVar[dict[str, str]] = {
        "walls": "integer", "gaps": "integer", "gap_width": "pair", "passage": "number",
        "span": "number", "thickness": "number", "keep_out": "number"}

    def __post_init__(self) -> None:
        object.__setattr__(self, "walls", bounded_integer("walls", self.walls, 1, 20))
        object.__setattr__(self, "gaps", bounded_integer("gaps", self.gaps, 1, 10))
        object.__setattr__(self, "gap_width",
                           bounded_range("gap_width", self.gap_width, 0.0, MAX_SIZE))
        for name in ("passage", "span", "thickness", "keep_out"):
            value = positive_value(name, getattr(self, name), allow_zero=name == "passage")
            if value > MAX_SIZE:
                raise ConfigError(name, f"must be <= {MAX_SIZE:g} m, got {value!r}")
            object.__setattr__(self, name, value)
        room = 2 * self.span / self.gaps - self.thickness
        for name, value in (("gap_width", self.gap_width[1]), ("passage", self.passage)):
            if value >= room:
                raise ConfigError(name, f"{value:g} m does not fit a slot of the wall "
                                        f"(2 span / gaps - thickness = {room:.3g} m)")

    def _wall(self, rng: np.random.Generator, centre: np.ndarray,
              n: np.ndarray) -> list[Wall]:
        """One wall through ``centre`` along ``n``, with its gaps (``3 gaps + 1`` numbers)."""
        k, t = self.gaps, self.thickness
        slot = 2 * self.span / k
        wide = int(rng.integers(k))
        widths = rng.uniform(*self.gap_width, k)
        widths[wide] = rng.uniform(self.passage, max(self.passage, self.gap_width[1]))
        place = rng.random(k)
        edges = [-self.span]
        for j in range(k):
            lo = -self.span + j * slot + t / 2
            a = lo + place[j] * (slot - t - widths[j])
            edges += [a, a + widths[j]]
        edges.append(self.span)
        out = []
        for a, b in zip(edges[0::2], edges[1::2], strict=True):
            if b - a > t:  # a piece shorter than its caps is left out (the gaps merge)
                out.append(Wall(tuple(centre + (a + t / 2) * n), tuple(centre + (b - t / 2) * n),
                                t))
        return out

    def expand(self, rng: np.random.Generator, scenario: Task) -> list[Any]:
        """Draw the walls with ``rng`` (``walls`` stations, then each wall's gaps)."""
        s, g = np.array(scenario.start[:2]), np.array(scenario.goal, float)
        length = float(np.hypot(*(g - s)))
        free = length - 2 * self.keep_out - self.thickness
        if free <= 0:
            return []
        e = (g - s) / length
        n = np.array([-e[1], e[0]])
        spacing = free / self.walls
        jitter = rng.uniform(-0.25, 0.25, self.walls) * spacing
        out: list[Any] = []
        for i in range(self.walls):
            along = self.keep_out + self.thickness / 2 + (i + 0.5) * spacing + jitter[i]
            out += self._wall(rng, s + along * e, n)
        return out

