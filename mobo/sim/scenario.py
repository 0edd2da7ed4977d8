"""Scenario files (TOML) and the pymunk worlds built from them.

A scenario is a frozen, validated description of one navigation task: start pose, goal,
plant, sensor, static obstacles, moving obstacles and seeded generators. :func:`load_scenario`
reads and validates a TOML file (the schema is in ``docs/scenarios.md``);
:func:`build_world` turns a :class:`Scenario` into a :class:`World` (a ``pymunk.Space`` with
the obstacles in it, moving obstacles as kinematic bodies, generators expanded from the seed).

The obstacle shapes live in :mod:`mobo.sim.obstacles` and the seeded generators in
:mod:`mobo.sim.generators`; both are re-exported here, so ``from mobo.sim.scenario import
Circle, ClutterGenerator, ...`` keeps working.

Units: SI inside (metres, seconds, radians). In TOML files angles are in degrees and every
angle key ends in ``_deg``; the loader converts them to radians.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import os
import re
import reprlib
import tomllib
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pymunk

from mobo.exceptions import ConfigError, ScenarioError, UnknownNameError
from mobo.sim.generators import GENERATORS, CaveGenerator, ClutterGenerator
from mobo.sim.mapfile import load_map, within
from mobo.sim.obstacles import (
    SHAPES,
    Box,
    Circle,
    Motion,
    MovingObstacle,
    Obstacle,
    Outline,
    Polygon,
    Wall,
    as_points,
    finite_value,
    point_value,
    positive_value,
)
from mobo.sim.plants import PLANTS, Plant
from mobo.sim.plants.base import COLLISION_OBSTACLE
from mobo.sim.sensors import SENSORS, check_sensor_params

__all__ = [
    "GENERATORS",
    "Box",
    "CaveGenerator",
    "Circle",
    "ClutterGenerator",
    "Marker",
    "Motion",
    "MovingObstacle",
    "Obstacle",
    "Outline",
    "Polygon",
    "Scenario",
    "SensorSpec",
    "Wall",
    "World",
    "build_world",
    "expand_generators",
    "find_scenario",
    "list_scenarios",
    "load_scenario",
    "place_robot",
    "scenario_dirs",
]

#: Environment variable naming extra scenario directories (``os.pathsep``-separated).
ENV_VAR = "MOBO_SCENARIOS"
#: Disc radius [m] assumed for a plant whose params give no ``radius``.
DEFAULT_ROBOT_RADIUS = 0.08
#: Per-plant disc radius [m] used when the plant params give no ``radius``.
PLANT_RADIUS = {"cylinder": 0.08, "snake": 0.12}
#: Friction coefficient of every obstacle shape.
OBSTACLE_FRICTION = 0.5
SENSOR_KINDS = ("infrared", "laser")
#: Longest episode time limit a scenario may ask for [s] (about 11.6 days of simulated time;
#: a larger one overflows the step count).
MAX_TIME_LIMIT = 1e6
#: Largest scenario file read [bytes].
MAX_FILE_BYTES = 4 * 1024 * 1024
#: Largest magnitude of a number in a scenario file (coordinates [m], sizes, speeds): squared
#: distances of larger ones overflow.
MAX_MAGNITUDE = 1e9

# --------------------------------------------------------------------------- the scenario


@dataclass(frozen=True)
class SensorSpec:
    """The sensor to mount: ``kind`` and its parameters, passed through unchanged.

    Args:
        kind: ``"infrared"`` or ``"laser"``.
        params: keyword arguments for the sensor model, passed through as written except
            that ``name_deg`` keys become ``name`` in radians (``fov_deg = 120`` -> ``fov``).

    """

    kind: str = "infrared"
    params: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.kind not in SENSOR_KINDS:
            kinds = ", ".join(SENSOR_KINDS)
            raise ConfigError("kind", f"must be one of {kinds}, got {self.kind!r}")


@dataclass(frozen=True)
class Marker:
    """A labelled point for figures (e.g. the paper's A, B, C in Fig. 6).

    Args:
        label: text to draw.
        x: position x [m].
        y: position y [m].

    """

    label: str
    x: float
    y: float


@dataclass(frozen=True)
class Scenario:
    """One navigation task (SI units, world frame).

    Args:
        name: scenario name (the file stem unless the file sets ``name``).
        path: file it was loaded from (``None`` when built in code).
        description: one-line description.
        start: start pose (x [m], y [m], heading [rad]).
        goal: goal position (x [m], y [m]).
        goal_tolerance: goal reached when the robot reference point is this close [m].
        plant: plant name in ``mobo.sim.plants.PLANTS``.
        plant_params: keyword arguments for the plant factory (from ``[plant.params]``;
            ``name_deg`` keys arrive as ``name`` in radians).
        obstacles: static obstacles written in the file.
        moving: moving obstacles.
        sensor: the sensor to mount.
        time_limit: episode time limit [s].
        seed: seed of the generators and of the episode.
        generators: seeded obstacle generators, expanded by :func:`build_world`.
        markers: labelled points for figures.
        tags: free-form labels (the shipped suite is tagged ``"suite"``).

    """

    name: str
    start: tuple[float, float, float]
    goal: tuple[float, float]
    path: str | None = None
    description: str = ""
    goal_tolerance: float = 0.15
    plant: str = "cylinder"
    plant_params: dict[str, Any] = field(default_factory=dict)
    obstacles: tuple[Any, ...] = ()
    moving: tuple[MovingObstacle, ...] = ()
    sensor: SensorSpec = field(default_factory=SensorSpec)
    time_limit: float = 120.0
    seed: int = 0
    generators: tuple[Any, ...] = ()
    markers: tuple[Marker, ...] = ()
    tags: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if not isinstance(self.start, list | tuple) or len(self.start) != 3:
            raise ConfigError("start", f"must be (x, y, heading), got {self.start!r}")
        object.__setattr__(self, "start", tuple(
            finite_value(f"start[{i}]", v) for i, v in enumerate(self.start)))
        object.__setattr__(self, "goal", point_value("goal", self.goal))
        object.__setattr__(self, "goal_tolerance",
                           positive_value("goal_tolerance", self.goal_tolerance))
        object.__setattr__(self, "time_limit", positive_value("time_limit", self.time_limit))
        if self.time_limit > MAX_TIME_LIMIT:
            raise ConfigError("time_limit", f"must be <= {MAX_TIME_LIMIT:g} s, got "
                                            f"{self.time_limit!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ConfigError("seed", f"must be a non-negative integer, got {self.seed!r}")
        for name in ("obstacles", "moving", "generators", "markers", "tags"):
            object.__setattr__(self, name, tuple(getattr(self, name)))

    @property
    def robot_radius(self) -> float:
        """Disc radius [m] of the robot: ``plant_params["radius"]``, else a per-plant default."""
        r = self.plant_params.get("radius")
        if r is not None:
            return positive_value("plant.params.radius", r)
        return PLANT_RADIUS.get(self.plant, DEFAULT_ROBOT_RADIUS)

    @property
    def distance(self) -> float:
        """Straight-line start-goal distance [m]."""
        return math.hypot(self.goal[0] - self.start[0], self.goal[1] - self.start[1])


# --------------------------------------------------------------------------- finding files


def scenario_dirs() -> list[Path]:
    """Directories searched for scenario names, in order.

    ``$MOBO_SCENARIOS`` (``os.pathsep``-separated) first, then ``scenarios/`` next to the
    ``mobo`` package (a source checkout or an editable install), then ``mobo/scenarios``
    (the copy a built wheel carries: ``setup.py`` puts the top-level ``scenarios/`` there).
    """
    dirs: list[Path] = []
    env = os.environ.get(ENV_VAR, "")
    dirs += [Path(p) for p in env.split(os.pathsep) if p]
    pkg = Path(__file__).resolve().parent.parent  # the mobo package
    dirs += [pkg.parent / "scenarios", pkg / "scenarios"]
    return [d for d in dirs if d.is_dir()]


def list_scenarios(tag: str | None = None) -> list[str]:
    """Names of every scenario found in :func:`scenario_dirs` (optionally with ``tag``), sorted."""
    names: set[str] = set()
    for d in scenario_dirs():
        names |= {p.stem for p in d.glob("*.toml")}
    if tag is None:
        return sorted(names)
    return sorted(n for n in names if tag in load_scenario(n).tags)


def find_scenario(path_or_name: str | os.PathLike[str]) -> Path:
    """Resolve a file path or a scenario name (``"corridor"``) to a file.

    Raises:
        ScenarioError: a path that does not exist.
        UnknownNameError: a name found in no scenario directory (with "did you mean").

    """
    p = Path(path_or_name)
    if p.is_file():
        return p
    s = str(path_or_name)
    if s.endswith(".toml") or os.sep in s or "/" in s:
        raise ScenarioError(s, None, "no such scenario file")
    for d in scenario_dirs():
        f = d / f"{s}.toml"
        if f.is_file():
            return f
    raise UnknownNameError("scenario", s, list_scenarios())


# --------------------------------------------------------------------------- the loader

_REQUIRED: Any = object()
#: Values quoted in error messages are abbreviated (a deep or long value stays one short line).
_REPR = reprlib.Repr()
_REPR.maxlevel, _REPR.maxlist, _REPR.maxstring, _REPR.maxother = 3, 6, 60, 60


def _show(value: Any) -> str:
    """A short ``repr`` of a value read from a file, for an error message."""
    return _REPR.repr(value)

_LINE_RE = re.compile(r"line (\d+)")
_HEADER_RE = re.compile(r"^\s*(\[\[?)\s*([A-Za-z0-9_.\-\s\"]+?)\s*\]\]?")


def _find_line(lines: list[str], section: tuple[Any, ...], key: str | None) -> int | None:
    """Best-effort 1-based line of ``key`` in ``section`` (e.g. ``("obstacles", 2)``)."""
    counts: dict[tuple[Any, ...], int] = {}
    here: tuple[Any, ...] = ()
    header_line: int | None = None
    key_re = re.compile(rf"(^|[{{,\s]){re.escape(key)}\s*=") if key else None
    for n, line in enumerate(lines, 1):
        text = line.split("#", 1)[0]
        m = _HEADER_RE.match(text)
        if m:
            parts = [p.strip().strip('"') for p in m.group(2).split(".")]
            path: list[Any] = []
            for k, part in enumerate(parts):
                path.append(part)
                prefix = tuple(path)
                last = k == len(parts) - 1
                if last and m.group(1) == "[[":
                    counts[prefix] = counts.get(prefix, -1) + 1
                if prefix in counts:
                    path.append(counts[prefix])
            here = tuple(path)
            if here == section:
                header_line = n
            continue
        if here == section and key_re is not None and key_re.search(text):
            return n
    if header_line is not None:
        return header_line
    # inline table: ``start = { x = 0, ... }``
    if section and isinstance(section[-1], str):
        name_re = re.compile(rf"^\s*{re.escape(section[-1])}\s*=")
        for n, line in enumerate(lines, 1):
            if name_re.match(line):
                return n
    return None


class _Reader:
    """Reads one TOML table, checking types and remembering which keys were read."""

    def __init__(self, path: str, lines: list[str], data: Any, section: tuple[Any, ...]) -> None:
        self.path, self.lines, self.section = path, lines, section
        if not isinstance(data, dict):
            raise self._error(None, f"must be a table, got {type(data).__name__}")
        self.data = data
        self.known: list[str] = []

    def label(self, key: str | None = None) -> str:
        out = ""
        for part in self.section:
            out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else part)
        if key:
            out = f"{out}.{key}" if out else key
        return out

    def _error(self, key: str | None, message: str) -> ScenarioError:
        return ScenarioError(self.path, self.label(key) or None, message,
                             _find_line(self.lines, self.section, key))

    def _get(self, key: str, default: Any, what: str) -> Any:
        self.known.append(key)
        if key not in self.data:
            if default is _REQUIRED:
                # a misspelt required key reads better as "unknown key ... did you mean"
                close = difflib.get_close_matches(key, [str(k) for k in self.data], n=1)
                if close:
                    raise self._error(close[0], f"unknown key {close[0]!r}; did you mean {key!r}?"
                                                f" (missing required key {key!r}: {what})")
                raise self._error(key, f"missing required key {key!r} ({what})")
            return default
        return self.data[key]

    def number(self, key: str, default: Any = _REQUIRED, unit: str = "") -> float:
        v = self._get(key, default, f"a number{f' [{unit}]' if unit else ''}")
        if v is default and default is not _REQUIRED:
            return v
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise self._error(key, f"expected a number, got {_show(v)} ({type(v).__name__})")
        if not math.isfinite(v):
            raise self._error(key, f"must be finite, got {_show(v)}")
        if abs(v) > MAX_MAGNITUDE:
            raise self._error(key, f"must be within +-{MAX_MAGNITUDE:g}, got {_show(v)}")
        return float(v)

    def angle(self, key: str, default: Any = _REQUIRED) -> float:
        """``key`` in degrees in the file, radians returned."""
        return math.radians(self.number(key, default, "deg"))

    def integer(self, key: str, default: Any = _REQUIRED) -> int:
        v = self._get(key, default, "an integer")
        if v is default and default is not _REQUIRED:
            return v
        if isinstance(v, bool) or not isinstance(v, int):
            raise self._error(key, f"expected an integer, got {_show(v)} ({type(v).__name__})")
        return v

    def string(self, key: str, default: Any = _REQUIRED,
               choices: Sequence[str] | None = None) -> str:
        v = self._get(key, default, "a string")
        if v is default and default is not _REQUIRED:
            return v
        if not isinstance(v, str):
            raise self._error(key, f"expected a string, got {_show(v)} ({type(v).__name__})")
        if choices is not None and v not in choices:
            close = difflib.get_close_matches(v, choices, n=1)
            hint = f" did you mean {close[0]!r}?" if close else ""
            raise self._error(key, f"unknown value {_show(v)}; expected one of "
                                   f"{', '.join(repr(c) for c in choices)}.{hint}")
        return v

    def boolean(self, key: str, default: Any = _REQUIRED) -> bool:
        v = self._get(key, default, "true or false")
        if not isinstance(v, bool):
            raise self._error(key, f"expected true or false, got {_show(v)} ({type(v).__name__})")
        return v

    def strings(self, key: str, default: Any = _REQUIRED) -> tuple[str, ...]:
        v = self._get(key, default, "a list of strings")
        if not isinstance(v, list | tuple) or not all(isinstance(s, str) for s in v):
            raise self._error(key, f"expected a list of strings, got {_show(v)}")
        return tuple(v)

    def point(self, key: str, default: Any = _REQUIRED) -> tuple[float, float]:
        v = self._get(key, default, "a point [x, y] [m]")
        return self._as_point(key, v)

    def _as_point(self, key: str, v: Any) -> tuple[float, float]:
        if (not isinstance(v, list | tuple) or len(v) != 2
                or any(isinstance(c, bool) or not isinstance(c, int | float) for c in v)):
            raise self._error(key, f"expected a pair of numbers [a, b], got {_show(v)}")
        if not all(math.isfinite(c) and abs(c) <= MAX_MAGNITUDE for c in v):
            raise self._error(key, f"must be finite and within +-{MAX_MAGNITUDE:g}, got "
                                   f"{_show(v)}")
        return (float(v[0]), float(v[1]))

    def points(self, key: str, default: Any = _REQUIRED) -> tuple[tuple[float, float], ...]:
        v = self._get(key, default, "a list of points [[x, y], ...] [m]")
        if not isinstance(v, list):
            raise self._error(key, f"expected a list of points [[x, y], ...], got {_show(v)}")
        return tuple(self._as_point(key, p) for p in v)

    def numbers(self, key: str, n: int, default: Any = _REQUIRED) -> tuple[float, ...]:
        v = self._get(key, default, f"a list of {n} numbers")
        if (not isinstance(v, list | tuple) or len(v) != n
                or any(isinstance(c, bool) or not isinstance(c, int | float) for c in v)):
            raise self._error(key, f"expected a list of {n} numbers, got {_show(v)}")
        if not all(math.isfinite(c) and abs(c) <= MAX_MAGNITUDE for c in v):
            raise self._error(key, f"must be finite and within +-{MAX_MAGNITUDE:g}, got "
                                   f"{_show(v)}")
        return tuple(float(c) for c in v)

    def raw_table(self, key: str) -> dict[str, Any]:
        v = self._get(key, {}, "a table")
        if not isinstance(v, dict):
            raise self._error(key, f"expected a table, got {_show(v)} ({type(v).__name__})")
        return dict(v)

    def params(self, key: str) -> dict[str, Any]:
        """A pass-through table; ``name_deg = v`` becomes ``name = radians(v)`` (SI inside)."""
        out: dict[str, Any] = {}
        for k, v in self.raw_table(key).items():
            if k.endswith("_deg") and len(k) > 4:
                base = k[:-4]
                if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                    raise _Reader(self.path, self.lines, {}, (*self.section, key))._error(
                        k, f"expected a finite number of degrees, got {_show(v)}")
                if base in self.data[key]:
                    raise _Reader(self.path, self.lines, {}, (*self.section, key))._error(
                        k, f"give either {k!r} [deg] or {base!r} [rad], not both")
                out[base] = math.radians(v)
            else:
                out[k] = v
        return out

    def sub(self, key: str, required: bool = False) -> _Reader:
        v = self._get(key, _REQUIRED if required else {}, "a table")
        return _Reader(self.path, self.lines, v, (*self.section, key))

    def array(self, key: str) -> list[_Reader]:
        v = self._get(key, [], "an array of tables")
        if not isinstance(v, list):
            raise self._error(key, f"expected an array of tables ([[{key}]]), got {_show(v)}")
        return [_Reader(self.path, self.lines, item, (*self.section, key, i))
                for i, item in enumerate(v)]

    def finish(self) -> None:
        """Refuse keys that were never read, with a "did you mean" hint."""
        for key in self.data:
            if key not in self.known:
                close = difflib.get_close_matches(key, self.known, n=1)
                hint = f" did you mean {close[0]!r}?" if close else ""
                where = f" in [{self.label()}]" if self.section else ""
                known = ", ".join(sorted(self.known))
                raise self._error(key, f"unknown key {key!r}{where};{hint} known keys: {known}")

    def build(self, key: str | None, make: Callable[[], Any]) -> Any:
        """Call a dataclass constructor, turning its ConfigError into a ScenarioError."""
        try:
            return make()
        except ConfigError as e:
            raise self._error(e.field if key is None else key, str(e).split(": ", 1)[-1]) from e


def _read_shape(r: _Reader, kinds: Iterable[str] = tuple(SHAPES)) -> Any:
    kind = r.string("type", choices=list(kinds))
    if kind == "circle":
        x, y, rad = r.number("x", unit="m"), r.number("y", unit="m"), r.number("radius", unit="m")
        return r.build(None, lambda: Circle(x, y, rad))
    if kind == "box":
        x, y = r.number("x", unit="m"), r.number("y", unit="m")
        w, h = r.number("width", unit="m"), r.number("height", unit="m")
        ang = r.angle("angle_deg", 0.0)
        return r.build(None, lambda: Box(x, y, w, h, ang))
    if kind == "wall":
        a, b = r.point("a"), r.point("b")
        t = r.number("thickness", 0.05, "m")
        return r.build(None, lambda: Wall(a, b, t))
    verts = r.points("vertices")
    return r.build("vertices", lambda: Polygon(verts))


def _read_motion(r: _Reader) -> Motion:
    kind = r.string("kind", choices=["velocity", "waypoints"])
    if kind == "velocity":
        vel = r.point("velocity")
        m = r.build(None, lambda: Motion("velocity", velocity=vel))
    else:
        pts = r.points("waypoints")
        speed = r.number("speed", unit="m/s")
        loop = r.boolean("loop", False)
        m = r.build(None, lambda: Motion("waypoints", waypoints=pts, speed=speed, loop=loop))
    r.finish()
    return m


def read_generator_keys(r: _Reader, cls: Any) -> dict[str, Any]:
    """The keys of a generator table read by the class's ``toml_keys`` (key -> reader kind).

    Kinds: ``region`` (4 numbers), ``pair`` (2 numbers), ``integer_pair`` (2 integers),
    ``number``, ``integer``, ``boolean``. A key is required when its field has no default.
    """
    fields = {f.name: f for f in dataclasses.fields(cls)}
    kw: dict[str, Any] = {}
    for key, what in cls.toml_keys.items():
        f = fields[key]
        if key not in r.data and (f.default is not dataclasses.MISSING
                                  or f.default_factory is not dataclasses.MISSING):
            continue
        if what in ("region", "pair"):
            kw[key] = r.numbers(key, 4 if what == "region" else 2)
        elif what == "integer_pair":
            v = r._get(key, _REQUIRED, "a list of 2 integers")
            if not isinstance(v, list | tuple) or len(v) != 2 \
                    or any(isinstance(c, bool) or not isinstance(c, int) for c in v):
                raise r._error(key, f"expected a list of 2 integers, got {_show(v)}")
            kw[key] = tuple(v)
        elif what == "integer":
            kw[key] = r.integer(key)
        elif what == "boolean":
            kw[key] = r.boolean(key)
        else:
            kw[key] = r.number(key)
    return kw


def _read_generator(r: _Reader) -> Any:
    kind = r.string("type", choices=GENERATORS.names())
    kw: dict[str, Any]
    if hasattr(GENERATORS.get(kind), "toml_keys"):
        kw = read_generator_keys(r, GENERATORS.get(kind))
    elif kind == "clutter":
        kw = {"region": r.numbers("region", 4), "density": r.number("density")}
        if "radius" in r.data:
            kw["radius"] = r.numbers("radius", 2)
        if "shapes" in r.data:
            kw["shapes"] = r.strings("shapes")
        for key in ("keep_out", "keep_out_behind", "min_gap"):
            if key in r.data:
                kw[key] = r.number(key, unit="m")
        if "max_attempts" in r.data:
            kw["max_attempts"] = r.integer("max_attempts")
    else:
        kw = {"region": r.numbers("region", 4)}
        for key in ("cell", "fill", "keep_out", "keep_out_behind"):
            if key in r.data:
                kw[key] = r.number(key)
        for key in ("iterations", "birth", "survive", "max_tries"):
            if key in r.data:
                kw[key] = r.integer(key)
        for key in ("border", "fill_pockets"):
            if key in r.data:
                kw[key] = r.boolean(key)
    # mark the optional keys as known so that finish() can suggest them
    r.known += [f.name for f in GENERATORS.get(kind).__dataclass_fields__.values()
                if f.name not in r.known]
    gen = r.build(None, lambda: GENERATORS.get(kind)(**kw))
    r.finish()
    return gen


def _check_clear(path: str, lines: list[str], scn: Scenario, n_file: int | None = None) -> None:
    """Refuse a start closer than the robot radius to an obstacle, or a goal inside one.

    Obstacles from ``n_file`` on come from the ``[world] map`` (named as map boxes).
    """
    rad = scn.robot_radius
    n = len(scn.obstacles) if n_file is None else n_file
    items = [(f"obstacles[{i}]", ("obstacles", i), o) if i < n
             else (f"the map's occupied cells (merged box {i - n})", ("world",), o)
             for i, o in enumerate(scn.obstacles)]
    items += [(f"moving[{i}]", ("moving", i), m.shape) for i, m in enumerate(scn.moving)]
    for label, section, ob in items:
        d_start = float(ob.distance(np.array(scn.start[:2]))[0])
        if d_start < rad:
            raise ScenarioError(
                path, "start",
                f"start ({scn.start[0]:g}, {scn.start[1]:g}) is inside {label} ({ob.kind}): "
                f"clearance {d_start:.3f} m < robot radius {rad:g} m",
                _find_line(lines, ("start",), None) or _find_line(lines, section, None))
        d_goal = float(ob.distance(np.array(scn.goal))[0])
        if d_goal < 0:
            raise ScenarioError(
                path, "goal",
                f"goal ({scn.goal[0]:g}, {scn.goal[1]:g}) is inside {label} ({ob.kind})",
                _find_line(lines, ("goal",), None) or _find_line(lines, section, None))


def load_scenario(path_or_name: str | os.PathLike[str]) -> Scenario:
    """Load and validate a scenario file.

    Args:
        path_or_name: a path to a ``.toml`` file, or the name of a shipped scenario
            (``"corridor"``), searched in :func:`scenario_dirs`.

    Returns:
        The validated :class:`Scenario` (SI units; generators not yet expanded).

    Raises:
        ScenarioError: unreadable file, TOML syntax error, unknown/missing/ill-typed key,
            invalid value, or a start/goal inside an obstacle. The message names the file,
            the key and (when found) the line.
        UnknownNameError: a scenario name that is not found.

    """
    file = find_scenario(path_or_name)
    path, lines, data = _read_toml(file)
    top = _Reader(path, lines, data, ())
    fields: dict[str, Any] = {
        "name": top.string("name", file.stem),
        "path": path,
        "description": top.string("description", ""),
        "time_limit": top.number("time_limit", 120.0, "s"),
        "seed": top.integer("seed", 0),
        "tags": top.strings("tags", ()),
    }
    fields.update(_read_ends(top))
    fields.update(_read_robot(top))
    fields.update(_read_things(top))
    n_file = len(fields["obstacles"])
    fields["obstacles"] += _read_world(top, file)
    top.finish()
    scn = top.build(None, lambda: Scenario(**fields))
    try:
        scn.robot_radius  # noqa: B018 - validates plant.params.radius
    except ConfigError as e:
        raise ScenarioError(path, "plant.params.radius", str(e).split(": ", 1)[-1],
                            _find_line(lines, ("plant", "params"), "radius")) from e
    _check_clear(path, lines, scn, n_file)
    return scn


def _read_toml(file: Path) -> tuple[str, list[str], dict[str, Any]]:
    """The file's path, its lines and its parsed TOML (:class:`ScenarioError` if neither).

    The text must be UTF-8; a leading UTF-8 byte-order mark is accepted and skipped. A file
    over :data:`MAX_FILE_BYTES`, invalid UTF-8 (the error gives the line of the first bad
    byte), a TOML syntax error or values nested too deeply for the parser are refused.
    """
    path = str(file)
    try:
        size = file.stat().st_size
        if size > MAX_FILE_BYTES:
            raise ScenarioError(path, None, f"file is {size} bytes, more than the limit of "
                                            f"{MAX_FILE_BYTES} bytes for a scenario")
        raw = file.read_bytes()
    except OSError as e:
        raise ScenarioError(path, None, f"cannot read: {e}") from e
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        line = raw[:e.start].count(b"\n") + 1
        raise ScenarioError(path, None, f"not valid UTF-8 (byte {raw[e.start]:#04x} at offset "
                                        f"{e.start}): scenario files are UTF-8 text", line) from e
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        m = _LINE_RE.search(str(e))
        raise ScenarioError(path, None, f"TOML syntax error: {e}",
                            int(m.group(1)) if m else None) from e
    except RecursionError as e:
        raise ScenarioError(path, None, "values nested too deeply for the TOML parser "
                                        "(arrays or inline tables inside each other)",
                            _deep_line(text)) from e
    return path, text.splitlines(), data


def _deep_line(text: str, depth: int = 100) -> int | None:
    """First line (1-based) where brackets and braces nest deeper than ``depth`` (roughly)."""
    level, line = 0, 1
    for ch in text:
        if ch == "\n":
            line += 1
        elif ch in "[{":
            level += 1
            if level > depth:
                return line
        elif ch in "]}":
            level = max(0, level - 1)
    return None


def _read_ends(top: _Reader) -> dict[str, Any]:
    """The ``[start]`` pose and the ``[goal]`` point and tolerance (SI units)."""
    st = top.sub("start", required=True)
    start = (st.number("x", unit="m"), st.number("y", unit="m"), st.angle("heading_deg", 0.0))
    st.finish()
    gl = top.sub("goal", required=True)
    goal = (gl.number("x", unit="m"), gl.number("y", unit="m"))
    tol = gl.number("tolerance", 0.15, "m")
    gl.finish()
    return {"start": start, "goal": goal, "goal_tolerance": tol}


def _read_robot(top: _Reader) -> dict[str, Any]:
    """The ``[plant]`` name and params and the ``[sensor]`` spec, both checked by building them."""
    pl = top.sub("plant")
    plant = pl.string("name", "cylinder", choices=PLANTS.names())
    plant_params = pl.params("params")
    pl.finish()
    _check_built(pl, "params",
                 lambda: PLANTS.get(plant)(pymunk.Space(), pose=(0.0, 0.0, 0.0), **plant_params))
    se = top.sub("sensor")
    kind = se.string("kind", "infrared", choices=SENSOR_KINDS)
    sensor_params = se.params("params")
    se.finish()
    _check_built(se, "params",
                 lambda: check_sensor_params(SENSORS.get(kind), sensor_params))
    sensor = se.build(None, lambda: SensorSpec(kind, sensor_params))
    return {"plant": plant, "plant_params": plant_params, "sensor": sensor}


def _check_built(r: _Reader, key: str, make: Callable[[], Any]) -> None:
    """Build a plant or sensor from ``[<section>.<key>]`` once, as :class:`ScenarioError`.

    The error names the parameter and its line (``name`` or ``name_deg``) in the file.
    """
    try:
        make()
    except ConfigError as e:
        name = e.field.rsplit(".", 1)[-1]
        raw = r.data.get(key, {})
        written = f"{name}_deg" if f"{name}_deg" in raw else name
        sub = _Reader(r.path, r.lines, {}, (*r.section, key))
        known = written in raw
        message = str(e).split(": ", 1)[-1] if known else str(e)
        raise ScenarioError(r.path, sub.label(written if known else None), message,
                            _find_line(r.lines, sub.section, written if known else None)) from e
    except (TypeError, ValueError) as e:
        raise ScenarioError(r.path, r.label(key), f"invalid parameters: {e}",
                            _find_line(r.lines, (*r.section, key), None)) from e


def _read_world(top: _Reader, file: Path) -> tuple[Box, ...]:
    """The obstacles of ``[world] map`` (a ROS map_server YAML + PGM, :mod:`mobo.sim.mapfile`).

    The path is relative to the scenario file and must stay inside its folder tree.
    """
    w = top.sub("world")
    name = w.string("map", None)
    w.finish()
    if name is None:
        return ()
    line = _find_line(top.lines, ("world",), "map")
    root = file.parent
    yaml = within(root / name, root, top.path, "world.map", line)
    if not yaml.is_file():
        raise ScenarioError(top.path, "world.map", f"no such map file {yaml}", line)
    return load_map(yaml, root).boxes()


def _read_things(top: _Reader) -> dict[str, Any]:
    """The ``[[obstacles]]``, ``[[moving]]``, ``[[generators]]`` and ``[[markers]]`` tables."""
    obstacles = []
    for r in top.array("obstacles"):
        obstacles.append(_read_shape(r))
        r.finish()
    moving = []
    for r in top.array("moving"):
        shape = _read_shape(r)
        motion = _read_motion(r.sub("motion", required=True))
        r.finish()
        moving.append(MovingObstacle(shape, motion))
    generators = [_read_generator(r) for r in top.array("generators")]
    markers = []
    for r in top.array("markers"):
        markers.append(Marker(r.string("label"), r.number("x", unit="m"), r.number("y", unit="m")))
        r.finish()
    return {"obstacles": tuple(obstacles), "moving": tuple(moving),
            "generators": tuple(generators), "markers": tuple(markers)}


# --------------------------------------------------------------------------- the world


def expand_generators(scenario: Scenario, seed: int | None = None) -> list[Any]:
    """Obstacles drawn by the scenario's generators (deterministic in the seed).

    Generator ``i`` draws from ``numpy.random.default_rng([seed, i])``, so adding a generator
    does not change the ones before it.

    Args:
        scenario: the scenario.
        seed: overrides ``scenario.seed``.

    """
    s = scenario.seed if seed is None else int(seed)
    out: list[Any] = []
    for i, gen in enumerate(scenario.generators):
        out += gen.expand(np.random.default_rng([s, i]), scenario)
    return out


class World:
    """A scenario realised as a ``pymunk.Space``.

    Attributes:
        scenario: the scenario.
        seed: the seed the generators were expanded with.
        space: the pymunk space (gravity 0, damping 1); obstacle shapes have
            ``collision_type == COLLISION_OBSTACLE``; plants add their own bodies.
        obstacles: every static obstacle (the file's, then the generated ones).
        generated: the generated obstacles only.
        moving: the moving obstacles (as in the scenario).
        moving_bodies: one KINEMATIC ``pymunk.Body`` per moving obstacle.
        circles: static circles as an (K, 3) array of (cx, cy, radius) [m].
        polygons: static boxes and polygons as a list of (N, 2) CCW vertex arrays [m].
        walls: static walls as an (W, 5) array of (ax, ay, bx, by, thickness) [m].
        t: time [s] of the moving obstacles' last update.

    """

    def __init__(self, scenario: Scenario, seed: int | None = None) -> None:
        self.scenario = scenario
        self.seed = scenario.seed if seed is None else int(seed)
        self.generated = tuple(expand_generators(scenario, self.seed))
        self.obstacles = tuple(scenario.obstacles) + self.generated
        self.moving = tuple(scenario.moving)
        space = pymunk.Space()
        space.gravity = (0.0, 0.0)
        space.damping = 1.0
        self.space = space
        self.static_shapes: list[pymunk.Shape] = []
        for ob in self.obstacles:
            for sh in ob.shapes(space.static_body):
                self._configure(sh)
                self.static_shapes.append(sh)
        self.moving_bodies: list[pymunk.Body] = []
        for mo in self.moving:
            body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
            body.position = mo.shape.reference()
            shapes = mo.shape.shapes(body)
            for sh in shapes:
                self._configure(sh)
            space.add(body, *shapes)
            self.moving_bodies.append(body)
        self.circles = np.array([[o.x, o.y, o.radius] for o in self.obstacles
                                 if isinstance(o, Circle)], dtype=float).reshape(-1, 3)
        self.polygons = [o.vertices() if isinstance(o, Box) else np.array(o.vertices)
                         for o in self.obstacles if isinstance(o, Box | Polygon)]
        self.walls = np.array([[*o.a, *o.b, o.thickness] for o in self.obstacles
                               if isinstance(o, Wall)], dtype=float).reshape(-1, 5)
        self.t = 0.0
        self.update(0.0)

    def _configure(self, shape: pymunk.Shape) -> None:
        shape.collision_type = COLLISION_OBSTACLE
        shape.friction = OBSTACLE_FRICTION
        if shape.body is self.space.static_body:
            self.space.add(shape)

    def update(self, t: float) -> None:
        """Place the moving obstacles where their motion puts them at time ``t`` [s] (teleport).

        Their velocities are set to the motion's velocity at ``t``.
        """
        for mo, body in zip(self.moving, self.moving_bodies, strict=True):
            p = mo.motion.position(mo.shape.reference(), t)
            body.position = (float(p[0]), float(p[1]))
            v = mo.motion.velocity_at(mo.shape.reference(), t)
            body.velocity = (float(v[0]), float(v[1]))
            self.space.reindex_shapes_for_body(body)
        self.t = float(t)

    def step_moving(self, dt: float, t: float) -> None:
        """Set the kinematic velocities for one physics step of ``dt`` [s] from time ``t`` [s].

        Each body's velocity is chosen so that ``space.step(dt)`` brings it exactly to its
        motion's position at ``t + dt`` (no drift). Call once before each ``space.step``.
        """
        if dt <= 0:
            raise ConfigError("dt", f"must be > 0, got {dt!r}")
        for mo, body in zip(self.moving, self.moving_bodies, strict=True):
            p = mo.motion.position(mo.shape.reference(), t + dt)
            body.velocity = ((float(p[0]) - body.position.x) / dt,
                             (float(p[1]) - body.position.y) / dt)
        self.t = float(t + dt)

    def moving_at(self, t: float | None = None) -> list[Any]:
        """Return the moving obstacles' shapes at time ``t`` (default: where the bodies are now)."""
        out = []
        for mo, body in zip(self.moving, self.moving_bodies, strict=True):
            if t is None:
                ox, oy = mo.shape.reference()
                out.append(mo.shape.translated(body.position.x - ox, body.position.y - oy))
            else:
                out.append(mo.at(t))
        return out

    def distance(self, points: Any, t: float | None = None) -> np.ndarray:
        """Return the signed distance [m] from points (N, 2) to the nearest obstacle surface.

        Static and moving obstacles count (moving ones as in :meth:`moving_at`); ``inf`` when
        there is no obstacle.
        """
        p = as_points(points)
        d = np.full(len(p), np.inf)
        for ob in list(self.obstacles) + self.moving_at(t):
            d = np.minimum(d, ob.distance(p))
        return d

    def obstacles_outline(self, t: float | None = None) -> list[Outline]:
        """Outlines of every obstacle for figures; moving ones at time ``t`` (default: now)."""
        out = [o.outline() for o in self.obstacles]
        for ob in self.moving_at(t):
            o = ob.outline()
            out.append(Outline(o.kind, o.xy, o.radius, moving=True))
        return out

    def bounds(self, margin: float = 0.5) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax) [m] covering start, goal and the static obstacles."""
        pts = [np.array([self.scenario.start[:2], self.scenario.goal])]
        for o in self.obstacles_outline(0.0):
            if o.kind == "circle":
                pts.append(np.array([o.xy - o.radius, o.xy + o.radius]))
            else:
                pts.append(o.xy)
        allp = np.vstack(pts)
        lo, hi = allp.min(axis=0) - margin, allp.max(axis=0) + margin
        return (float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1]))


def _nearest_label(world: World, outline: list[list[tuple[float, float]]]) -> str:
    """Label of the obstacle nearest to an outline (its points sampled every 2 cm).

    The label is ``obstacles[i]`` (the file's), ``generated[i]`` or ``moving[i]``, and the kind.
    """
    pts = []
    for line in outline:
        xy = np.asarray(line, dtype=float).reshape(-1, 2)
        pts.append(xy[:1])
        for a, b in zip(xy[:-1], xy[1:], strict=True):
            k = max(1, math.ceil(float(np.hypot(*(b - a))) / 0.02))
            pts.append(a + np.linspace(0.0, 1.0, k + 1)[1:, None] * (b - a))
    p = np.vstack(pts)
    n_file = len(world.scenario.obstacles)
    labels = [f"obstacles[{i}]" if i < n_file else f"generated[{i - n_file}]"
              for i in range(len(world.obstacles))]
    labels += [f"moving[{i}]" for i in range(len(world.moving))]
    shapes = list(world.obstacles) + world.moving_at()
    d = [float(np.min(ob.distance(p))) for ob in shapes]
    i = int(np.argmin(d))
    return f"{labels[i]} ({shapes[i].kind})"


def place_robot(world: World, scenario: Scenario | None = None) -> Plant:
    """Build the scenario's plant in the world at the start and check that its body is clear.

    The start is the pose of the plant's reference point; the plant lays its body out from
    it (the snake with ``frame="head"``: straight *behind* the head along the start
    heading). :func:`load_scenario` checks only the disc of the robot radius at the start;
    this check sees the whole placed body (``plant.clearance()``, the distance from the
    body to the nearest obstacle, static, generated or moving at t = 0).

    Args:
        world: the world of :func:`build_world`.
        scenario: the scenario whose ``plant``, ``plant_params`` and ``start`` are used
            (default ``world.scenario``; pass the one with the final plant params).

    Returns:
        The plant, added to ``world.space``.

    Raises:
        ScenarioError: the placed body overlaps an obstacle (clearance < 0); names the
            file, the start and the obstacle.

    """
    scn = world.scenario if scenario is None else scenario
    robot = PLANTS.get(scn.plant)(world.space, pose=scn.start, **scn.plant_params)
    d = float(robot.clearance())
    if d < 0:
        path = scn.path or scn.name
        line = None
        if scn.path is not None and os.path.isfile(scn.path):
            with open(scn.path, encoding="utf-8", errors="replace") as fh:
                line = _find_line(fh.read().splitlines(), ("start",), None)
        x, y, th = scn.start
        raise ScenarioError(
            path, "start",
            f"start ({x:g}, {y:g}, {math.degrees(th):g} deg): the {scn.plant}'s body laid out "
            f"from it is inside {_nearest_label(world, robot.outline())} (body clearance "
            f"{d:.3f} m < 0; the start is the pose of the reference point: move or turn it)",
            line)
    return robot


def build_world(scenario: Scenario | str | os.PathLike[str], seed: int | None = None) -> World:
    """Build the pymunk world of a scenario.

    Args:
        scenario: a :class:`Scenario`, or a path/name passed to :func:`load_scenario`.
        seed: overrides ``scenario.seed`` for the generators.

    Returns:
        The :class:`World` with moving obstacles placed at t = 0.

    Raises:
        ScenarioError: a generated obstacle leaves the start closer than the robot radius.

    """
    scn = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    world = World(scn, seed)
    if world.generated:
        d = float(np.min([o.distance(np.array(scn.start[:2]))[0] for o in world.generated]))
        if d < scn.robot_radius:
            raise ScenarioError(scn.path or scn.name, "generators",
                                f"a generated obstacle is {d:.3f} m from the start "
                                f"(< robot radius {scn.robot_radius:g} m); raise keep_out")
    return world
