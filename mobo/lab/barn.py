"""The BARN benchmark (Perille et al., SSRR 2020): 300 static worlds, its protocol and its score.

``mobo barn --data PATH`` runs the benchmark's protocol (docs/barn.md) with the paper's
controller on a Jackal-scale disc robot:

* each world is built from its cylinders (radius 0.075 m, containment walls included) as a
  :class:`~mobo.sim.scenario.Scenario` (:func:`barn_scenario`);
* start (-2.25, 3.0) heading +y, goal (-2.25, 13.0); success = within 1 m of the goal within
  100 s with no collision (the episode ends at the first contact);
* score per run = success * OT / clip(T, 2 OT, 8 OT) with OT = path_length / 2 s
  (:func:`score`); test split ``i % 6 == 0`` (50 worlds), train split the other 250.

The data file is never copied into the project: it is read from ``--data``, from the
environment variable :data:`DATA_ENV` (``MOBO_BARN``) or from :data:`DEFAULT_DATA` relative
to the repository root (``../shared/benchmarks/barn/barn.npz``).

The closed loop is :func:`mobo.sim.loop.simulate` with the ``barn-jackal`` preset
(:mod:`mobo.sim.presets`): its observation stages project readings out of the body,
decimate the scan (:class:`~mobo.sim.stages.Decimation`) and, with ``guide="astar"``, replace
the goal by a look-ahead waypoint on the shortest path of the known map
(:class:`~mobo.sim.stages.GuideWaypoint` with a :class:`~mobo.sim.stages.KnownMapGuide`:
*privileged*, the robot is given the world), with ``guide="map"`` by a look-ahead waypoint on
the shortest path of the robot's own scan map (a :class:`~mobo.sim.mapping.MapGuide` fed by
the :class:`~mobo.sim.stages.MapUpdate` stage; nothing of the world is given but the map's
extent :data:`GUIDE_BOUNDS`); ``guide="none"`` is the paper's reactive mode. A
:class:`RecoveryController` steers with the bare radius while a reading is inside the safety
margin. The ``barn-jackal-rect`` preset runs the Jackal's rectangle (``jackal-rect`` plant) at
its 2 m/s with the challenge's laser; its controller plans with the circumscribed disc.

Every table gives both scores (:func:`score` with k = 2, the challenge since 2024, and k = 4,
before), the rates with Wilson 95% intervals and success by world difficulty
(:func:`world_difficulty`).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import os
import re
import zipfile
import zlib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mobo.control.methods import PAPER_METHODS
from mobo.exceptions import ConfigError, MoboError
from mobo.sim.episode import Episode
from mobo.sim.loop import FROM_PRESET, _FromPreset, simulate
from mobo.sim.plants.jackal import JACKAL, planning_radius
from mobo.sim.presets import BEHAVIOUR_NAMES, Preset, get_preset
from mobo.sim.stages import KnownMapGuide, decimate
from mobo.types import Command, Observation, RobotSpec

__all__ = [
    "DATA_ENV", "DEFAULT_DATA", "GUIDES", "JACKAL", "METHODS", "N_WORLDS", "PRESET",
    "TIME_LIMIT", "BarnData", "BarnDataError", "RecoveryController", "barn_controller",
    "barn_record", "barn_scenario", "behaviours", "data_path", "decimate", "jackal_spec",
    "load_barn", "run_episode", "score", "split", "summarise", "table_markdown", "world_guide",
    "world_difficulty", "GUIDE_LABELS", "SCORE_K", "barn_plant", "map_guide",
    "tercile_markdown", "recovery_margin",
]

#: Environment variable naming the BARN data file.
DATA_ENV = "MOBO_BARN"
#: Default data file, relative to the repository root.
DEFAULT_DATA = Path("..") / "shared" / "benchmarks" / "barn" / "barn.npz"
#: Number of worlds.
N_WORLDS = 300

#: Protocol constants (the benchmark's README), SI units.
CYLINDER_RADIUS = 0.075
START = (-2.25, 3.0, math.pi / 2)
GOAL = (-2.25, 13.0)
GOAL_TOLERANCE = 1.0
TIME_LIMIT = 100.0
#: Mapping of the reference path cells (row, col) to metres for the path length.
PATH_X0, PATH_Y0, PATH_CELL = -4.575, 5.075, 0.15

#: The published DWA baseline (50 test worlds x 10 runs, Gazebo, Jackal). "README" is the
#: challenge README's line (its k = 4 score); "dwa_out.txt" is recomputed with both k
#: from the challenge's own result file (github.com/Daffan/the-barn-challenge,
#: ``res/dwa_out.txt``: 500 runs, world success collided timeout time; OT as :func:`score`).
PUBLISHED: dict[str, dict[str, float]] = {
    "README": {"success": 0.88, "collision": 0.048, "timeout": 0.072,
                     "score_k2": math.nan, "score_k4": 0.169, "time_s": 33.5},
    "dwa_out.txt": {"success": 0.85, "collision": 0.056, "timeout": 0.094,
                          "score_k2": 0.1586, "score_k4": 0.1575, "time_s": 33.1},
}
#: The score's lower clip factors k: 2 (the challenge's ``run.py`` since 2024-02-04, commit
#: d17f00d; best score 0.5) and 4 (2022-04-05 to 2024, commit aa448aa; best 0.25).
SCORE_K = (2.0, 4.0)

#: The preset of the BARN runs: every tuned number of the benchmark (controller, behaviours,
#: guide look-ahead and sight, decimation, braking, recovery, the laser; ``mobo presets show
#: barn-jackal``).
PRESET = "barn-jackal"
#: Guide names.
GUIDES = ("none", "map", "astar")
#: How each guide is named in the tables: the known map is privileged information.
GUIDE_LABELS = {"none": "none (reactive)", "map": "scan map",
                "astar": "astar (privileged: known map)"}
#: The four decision methods, in Table 1 order.
METHODS = PAPER_METHODS


# ----------------------------------------------------------------------------- the data
class BarnDataError(MoboError, FileNotFoundError):
    """The BARN data file is missing or malformed."""


def data_path(path: str | os.PathLike[str] | None = None) -> Path:
    """Where the BARN data is: ``path``, else ``$MOBO_BARN``, else :data:`DEFAULT_DATA`.

    The default is relative to the repository root (the parent of the ``mobo`` package).

    Raises:
        BarnDataError: the file does not exist (the message says how to point at it).

    """
    if path is None:
        env = os.environ.get(DATA_ENV)
        root = Path(__file__).resolve().parents[2]  # mobo/lab/barn.py -> the repository root
        p = Path(env) if env else (root / DEFAULT_DATA).resolve()
    else:
        p = Path(path)
    if not p.is_file():
        raise BarnDataError(f"BARN data not found at {p}: pass --data PATH or set {DATA_ENV}"
                            " (the file is shared/benchmarks/barn/barn.npz)")
    return p


@dataclass(frozen=True)
class BarnData:
    """The 300 worlds of ``barn.npz`` (see the benchmark's README for the arrays)."""

    cylinders_xy: np.ndarray
    cylinders_offsets: np.ndarray
    grids: np.ndarray
    paths_rc: np.ndarray
    paths_offsets: np.ndarray
    path: str = ""

    @property
    def n_worlds(self) -> int:
        """Number of worlds."""
        return int(self.cylinders_offsets.shape[0] - 1)

    def _check(self, i: int) -> int:
        if not 0 <= int(i) < self.n_worlds:
            raise ConfigError("world", f"must be in 0..{self.n_worlds - 1}, got {i}")
        return int(i)

    def cylinders(self, i: int) -> np.ndarray:
        """Cylinder centres (K, 2) [m] of world ``i`` (containment walls included)."""
        i = self._check(i)
        o = self.cylinders_offsets
        return self.cylinders_xy[o[i]:o[i + 1]]

    def reference_path(self, i: int) -> np.ndarray:
        """Reference polyline (N, 2) [m]: start, the path cells, goal."""
        i = self._check(i)
        o = self.paths_offsets
        rc = self.paths_rc[o[i]:o[i + 1]].astype(float)
        cells = np.column_stack((PATH_CELL * rc[:, 0] + PATH_X0, PATH_CELL * rc[:, 1] + PATH_Y0))
        return np.vstack((START[:2], cells, GOAL))

    def path_length(self, i: int) -> float:
        """Length [m] of the reference polyline of world ``i``."""
        p = self.reference_path(i)
        return float(np.hypot(*np.diff(p, axis=0).T).sum())

    def optimal_time(self, i: int) -> float:
        """OT = path_length / 2 [s] of the score formula."""
        return self.path_length(i) / 2.0


#: The arrays of ``barn.npz`` and the dimension each must have (the benchmark's README).
ARRAYS = {"cylinders_xy": 2, "cylinders_offsets": 1, "grids": 3, "paths_rc": 2,
          "paths_offsets": 1}


@functools.lru_cache(maxsize=4)
def _load(path: str) -> BarnData:
    """Read and check ``barn.npz`` (cached per process); :class:`BarnDataError` if malformed."""
    try:
        archive = np.load(path, allow_pickle=False)
        if not isinstance(archive, np.lib.npyio.NpzFile):
            raise BarnDataError(f"BARN data {path}: not an .npz archive of arrays")
        with archive as f:
            missing = [k for k in ARRAYS if k not in f.files]
            if missing:
                raise BarnDataError(f"BARN data {path}: missing arrays {', '.join(missing)}")
            arrays = {k: np.asarray(f[k]) for k in ARRAYS}
    except BarnDataError:
        raise
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile, zlib.error,
            RuntimeError) as e:
        raise BarnDataError(f"cannot read the BARN data {path}: {type(e).__name__}: {e}"
                            " (is the file complete and unmodified?)") from e
    _check_arrays(path, arrays)
    return BarnData(**arrays, path=path)


def _check_arrays(path: str, a: dict[str, np.ndarray]) -> None:
    """Refuse arrays of the wrong shape or kind, and offsets that do not partition the rows."""
    for key, ndim in ARRAYS.items():
        v = a[key]
        numeric = key == "cylinders_xy"
        if v.ndim != ndim or v.dtype.kind not in ("fiu" if numeric else "iu"):
            raise BarnDataError(f"BARN data {path}: {key} must be a {ndim}-D "
                                f"{'numeric' if numeric else 'integer'} array, got shape "
                                f"{v.shape} dtype {v.dtype}")
    for key in ("cylinders_xy", "paths_rc"):
        if a[key].shape[1] != 2:
            raise BarnDataError(f"BARN data {path}: {key} must have shape (N, 2), got "
                                f"{a[key].shape}")
    if not np.isfinite(a["cylinders_xy"]).all():
        raise BarnDataError(f"BARN data {path}: cylinders_xy has non-finite values")
    n = a["grids"].shape[0]
    for key, rows in (("cylinders_offsets", "cylinders_xy"), ("paths_offsets", "paths_rc")):
        o = a[key]
        if o.shape != (n + 1,):
            raise BarnDataError(f"BARN data {path}: {key} must have {n + 1} entries (one more "
                                f"than the {n} grids), got {o.shape[0]}")
        if o[0] != 0 or o[-1] != a[rows].shape[0] or (np.diff(o) <= 0).any():
            raise BarnDataError(f"BARN data {path}: {key} must rise strictly from 0 to "
                                f"{a[rows].shape[0]} (the rows of {rows}; every world owns "
                                f"some), got {o[:3].tolist()} ... {o[-2:].tolist()}")


def load_barn(path: str | os.PathLike[str] | None = None) -> BarnData:
    """Load (and cache per process) the BARN worlds from :func:`data_path`."""
    return _load(str(data_path(path)))


#: One item of a ``--worlds`` list: an index or a low-high range, ASCII digits (at most 9).
_WORLDS_PART = re.compile(r"([0-9]{1,9})(?:-([0-9]{1,9}))?")


def split(worlds: str | Sequence[int], n_worlds: int = N_WORLDS) -> list[int]:
    """World indices of a split name or list.

    Args:
        worlds: ``"test"`` (i % 6 == 0), ``"train"`` (the others), ``"all"``, a
            comma-separated list of indices and ranges (``"0,6,12"``, ``"1-5"``; ASCII digits
            only), or indices.
        n_worlds: number of worlds.

    Raises:
        ConfigError: an unknown name, a malformed list, or an index out of range (checked
            before a range is expanded).

    """
    if not isinstance(worlds, str):
        out = [_world_index(w, worlds) for w in worlds]
    elif worlds in ("test", "train", "all"):
        keep = {"test": lambda i: i % 6 == 0, "train": lambda i: i % 6 != 0,
                "all": lambda i: True}[worlds]
        return [i for i in range(n_worlds) if keep(i)]
    else:
        out = []
        for part in (p.strip() for p in worlds.split(",")):
            m = _WORLDS_PART.fullmatch(part)
            if part and m is None:
                raise ConfigError("worlds", f"must be test, train, all or indices like 0,6,12 "
                                            f"or 1-5, got {worlds!r}")
            if m is None:
                continue
            lo = int(m.group(1))
            hi = lo if m.group(2) is None else int(m.group(2))
            if not lo <= hi < n_worlds:
                raise ConfigError("worlds", f"{part!r}: indices must be in 0..{n_worlds - 1} "
                                            f"(a range as low-high), got {worlds!r}")
            out += range(lo, hi + 1)
    bad = [w for w in out if not 0 <= w < n_worlds]
    if bad or not out:
        raise ConfigError("worlds", f"indices must be in 0..{n_worlds - 1}, got {worlds!r}")
    return out


def _world_index(w: object, worlds: object) -> int:
    """One world index given as an integer (not a bool, a string or a float)."""
    if isinstance(w, bool) or not isinstance(w, int | np.integer):
        raise ConfigError("worlds", f"indices must be integers, got {w!r} in {worlds!r}")
    return int(w)


def score(success: bool, time_s: float, optimal_time: float, k: float = 2.0) -> float:
    """The BARN score: success * OT / clip(T, k OT, 8 OT) (best 1 / k).

    As the challenge's ``run.py`` (github.com/Daffan/the-barn-challenge): ``nav_metric =
    int(success) * optimal_time / np.clip(actual_time, 2 * optimal_time, 8 * optimal_time)``
    with ``optimal_time = path_length / 2`` (k = 2 since 2024; k = 4 before, :data:`SCORE_K`).

    Args:
        success: the run succeeded.
        time_s: time taken T [s].
        optimal_time: OT = path_length / 2 [s].
        k: the lower clip factor (2 or 4).

    """
    if not success:
        return 0.0
    ot = float(optimal_time)
    return ot / min(max(float(time_s), float(k) * ot), 8.0 * ot)


# ----------------------------------------------------------------------------- the world
def barn_scenario(world: int, data: BarnData | None = None,
                  plant_params: dict[str, Any] | None = None,
                  laser: dict[str, Any] | None = None,
                  time_limit: float = TIME_LIMIT, preset: str | Preset = PRESET) -> Any:
    """The :class:`~mobo.sim.scenario.Scenario` of BARN world ``world`` (name ``"barn:<i>"``).

    Args:
        world: world index 0..299.
        data: the worlds (default :func:`load_barn`).
        plant_params: overrides of the preset's ``plant_params``.
        laser: overrides of the preset's ``sensor`` (the benchmark's laser).
        time_limit: episode time limit [s] (the protocol's 100 s).
        preset: the preset whose ``sensor`` is the laser and whose ``plant_params`` are the
            robot's (:func:`barn_plant` names the plant).

    """
    from mobo.sim.scenario import Circle, Scenario, SensorSpec

    data = load_barn() if data is None else data
    pre = get_preset(preset)
    xy = data.cylinders(world)
    return Scenario(
        name=f"barn:{int(world)}", start=START, goal=GOAL, goal_tolerance=GOAL_TOLERANCE,
        description=f"BARN world {int(world)} ({len(xy)} cylinders)", plant=barn_plant(pre),
        plant_params={**pre.plant_params, **(plant_params or {})},
        obstacles=tuple(Circle(float(x), float(y), CYLINDER_RADIUS) for x, y in xy),
        sensor=SensorSpec("laser", {**pre.sensor, **(laser or {})}),
        time_limit=float(time_limit),
        tags=("barn",),
    )


def barn_plant(preset: str | Preset = PRESET) -> str:
    """The plant of a BARN preset: ``jackal-rect`` or ``jackal``.

    ``jackal-rect`` for a box footprint (``length`` and ``width`` in its ``plant_params``),
    else the ``jackal`` disc.
    """
    pp = get_preset(preset).plant_params
    return "jackal-rect" if "length" in pp and "width" in pp else "jackal"


#: Grid bounds of the guide (the start box, the field and the open space up to the goal) [m]:
#: the known map's and the scan map's extent (all the scan map is given of the world).
GUIDE_BOUNDS = (-4.9, -0.2, 0.4, 13.6)


@functools.lru_cache(maxsize=8)
def _guide(path: str, world: int, radius: float, resolution: float) -> Any:
    from mobo.sim.guide import CostToGo

    data = _load(path)
    xy = data.cylinders(world)
    circles = np.column_stack((xy, np.full(len(xy), CYLINDER_RADIUS)))
    return CostToGo(circles, GOAL, GUIDE_BOUNDS, radius=radius, resolution=resolution)


def world_guide(world: int, data: BarnData | None = None, radius: float | None = None,
                resolution: float = 0.05) -> Any:
    """The :class:`~mobo.sim.guide.CostToGo` field of a world's known map (cached per process)."""
    data = load_barn() if data is None else data
    r = planning_radius(JACKAL) if radius is None else float(radius)
    return _guide(data.path, int(world), r, float(resolution))


def map_guide(pre: Preset, radius: float, lookahead: float, sight: float | None) -> Any:
    """The scan-map guide of a run, empty at the start: only the world's extent is given.

    A :class:`~mobo.sim.mapping.MapGuide` over :data:`GUIDE_BOUNDS` with the distance
    transform of :class:`~mobo.sim.mapping_edt.EdtMapGuide` (the same field, faster).

    Its parameters are the preset's ``guide`` entries that :class:`MapGuide` takes (with
    ``lookahead`` and ``sight`` as given); ``hit_range`` defaults to the laser's
    ``max_range`` (every return of the 1 cm-noise laser is trusted).

    Args:
        pre: the preset.
        radius: the controller's disc radius [m] (the map's inflation).
        lookahead: look-ahead along the path [m].
        sight: waypoint line-of-sight clearance [m] (``None``: the look-ahead point).

    """
    from mobo.sim.mapping_edt import EdtMapGuide

    known = {f.name for f in dataclasses.fields(EdtMapGuide) if f.init}
    params = {k: v for k, v in pre.guide.items() if k in known}
    params.setdefault("hit_range", float(pre.sensor.get("max_range", 3.0)))
    params.update(lookahead=lookahead, sight=sight)
    return EdtMapGuide(GUIDE_BOUNDS, GOAL, float(radius), **params)


# ----------------------------------------------------------------------------- the robot
def jackal_spec(params: dict[str, Any] | None = None,
                brake: float | None | _FromPreset = FROM_PRESET,
                preset: str | Preset = PRESET) -> RobotSpec:
    """The :class:`~mobo.types.RobotSpec` the BARN controller plans with.

    A rectangle plans as its circumscribed disc (:func:`~mobo.sim.plants.jackal.planning_radius`).

    Args:
        params: overrides of the preset's ``plant_params``.
        brake: braking deceleration the controller's admissibility test assumes [m/s^2]
            (default: the preset's ``spec.brake_max``; ``None``: the plant's ``accel_max``).
            The dynamic window's ``accel_max`` is the preset's ``spec.accel_max`` if it has
            one (what the plant achieves), else the plant's; ``v_min`` [m/s] is the preset's
            ``spec.v_min`` (0: forward only; < 0: the controller backs out along its trail,
            :mod:`mobo.control.recovery`).
        preset: the preset.

    """
    pre = get_preset(preset)
    p = {**pre.plant_params, **(params or {})}
    brake_max = pre.spec.get("brake_max") if brake is FROM_PRESET else brake
    return RobotSpec(radius=planning_radius(p), v_max=p["v_max"], omega_max=p["omega_max"],
                     accel_max=pre.spec.get("accel_max", p["accel_max"]),
                     alpha_max=p["alpha_max"], period=p["period"], brake_max=brake_max,
                     v_min=pre.spec.get("v_min", 0.0))


def planning_footprint(params: dict[str, Any] | None = None,
                       preset: str | Preset = PRESET) -> Any:
    """The outline the BARN controller plans with: the rectangle's, or ``None`` (the disc).

    A ``length`` x ``width`` plant (padded by ``padding`` on every side, as its pymunk box) is
    planned as that :class:`~mobo.control.footprint.Polygon`; a disc plant as its disc.
    """
    from mobo.control.footprint import Polygon

    p = {**get_preset(preset).plant_params, **(params or {})}
    if "length" in p and "width" in p:
        return Polygon.rectangle(float(p["length"]), float(p["width"]),
                                 padding=float(p.get("padding", 0.0)))
    return None


def recovery_margin(recovery: bool | float) -> float:
    """The safety margin [m] of a :class:`RecoveryController`'s bare controller.

    A preset's ``recovery`` is ``True`` (margin 0: the bare outline) or a number: that margin
    (``barn-jackal-rect``: 1 cm, tuned on the train split; with none the bare controller drove
    at 1.6 m/s past a cylinder seen 2.6 cm away on the 5 cm-decimated scan and touched it).

    Raises:
        ConfigError: a negative or non-finite margin.

    """
    if recovery is True or recovery is False:
        return 0.0
    m = float(recovery)
    if not (math.isfinite(m) and m >= 0.0):
        raise ConfigError("recovery", f"must be true, false or a margin >= 0 [m], got {recovery!r}")
    return m


class RecoveryController:
    """Steer with a bare-radius controller while a reading is inside the main one's safety margin.

    Inside its own safety margin every arc of the main controller has zero free length; the
    recovery controller (same settings, ``safety_margin=0``) steers out. The main controller's
    ``behaviours``, ``method_name`` and ``solver_name`` are passed through, so episodes record
    them.

    A main controller that backs out (``Controller.recovery``, a spec with ``v_min < 0``)
    keeps its trail through the periods the bare one steers (:meth:`_follow`): its
    :class:`~mobo.control.recovery.Recovery` observes every period and its ``previous`` is
    the command really sent, so the trail holds only the path really driven forward (a
    period missed would join two poses by a chord the robot never drove), and the bare one's
    statuses count toward its back-out trigger (``Controller.follow``): wedged with a reading
    inside the margin, the bare controller (forward-only, :func:`barn_controller`) can only
    stand, so the main one backs out, and steers while it does (its filter, its trail).

    Args:
        controller: the main controller (its ``geometry_spec`` or ``robot`` gives the inflated
            radius).
        recovery: the bare-radius controller.

    Attributes:
        recoveries: periods the recovery controller steered this episode.

    """

    def __init__(self, controller: Any, recovery: Any) -> None:
        self.controller = controller
        self.recovery = recovery
        self._inflated = float(getattr(controller, "geometry_spec", controller.robot).radius)
        #: the main controller's inflated outline (``None``: its disc)
        self.footprint = getattr(controller, "footprint", None)
        self.recoveries = 0
        self.behaviours = controller.behaviours
        self.method_name = controller.method_name
        self.solver_name = controller.solver_name

    def reset(self) -> None:
        """Start a new episode."""
        self.controller.reset()
        self.recovery.reset()
        self.recoveries = 0

    def step(self, obs: Observation) -> Command:
        """Step the recovery controller if a point is inside the inflated outline, else the main.

        The main controller steers while it backs out, whatever is inside its outline.
        """
        pts = np.asarray(obs.points, float).reshape(-1, 2)
        if self.footprint is not None:
            inside = len(pts) > 0 and bool(self.footprint.contains(pts).any())
        else:
            inside = len(pts) > 0 and float(np.min(np.einsum("ij,ij->i", pts, pts))) < \
                self._inflated ** 2
        rec = getattr(self.controller, "recovery", None)
        if inside and not (rec is not None and rec.backing):
            self.recoveries += 1
            cmd = self.recovery.step(obs)
            self._follow(obs, cmd)
            return cmd
        return self.controller.step(obs)

    def _follow(self, obs: Observation, cmd: Command) -> None:
        """Keep the main controller's back-out trail through a period the bare one steered."""
        follow = getattr(self.controller, "follow", None)
        if follow is not None:
            follow(obs, cmd)


# ----------------------------------------------------------------------------- an episode
#: Keyword arguments of :func:`run_episode` a sweep task's options may set.
EPISODE_OPTIONS = ("controller_options", "behaviour_options", "plant_params", "lookahead",
                   "sight", "voxel", "recovery", "brake", "stuck_time", "preset")


def behaviours(options: dict[str, dict[str, Any]] | None = None,
               preset: str | Preset = PRESET) -> list[Any]:
    """The paper's three behaviours of the preset (``options`` override per name)."""
    pre = get_preset(preset)
    o = options or {}
    kw = {k: {**pre.behaviours.get(k, {}), **o.get(k, {})} for k in BEHAVIOUR_NAMES}
    return dataclasses.replace(pre, behaviours=kw).make_behaviours()


def barn_controller(method: str, solver: str, pre: Preset,
                    controller_options: dict[str, Any] | None = None,
                    behaviour_options: dict[str, dict[str, Any]] | None = None,
                    plant_params: dict[str, Any] | None = None,
                    brake: float | None | _FromPreset = FROM_PRESET,
                    recovery: bool | float | None = None) -> tuple[Any, dict[str, Any]]:
    """The controller of a BARN run and its options (the preset's, with overrides).

    Args:
        method: decision method.
        solver: controller back end.
        pre: the preset.
        controller_options: overrides of the preset's ``controller``.
        behaviour_options: per-behaviour overrides of the preset's ``behaviours``.
        plant_params: overrides of the preset's ``plant_params``.
        brake: braking deceleration [m/s^2] (:func:`jackal_spec`).
        recovery: wrap in a :class:`RecoveryController` (``None``: the preset's ``recovery``);
            only with a positive safety margin; a number: the recovery controller's own
            safety margin [m] (:func:`recovery_margin`).

    """
    from mobo.control.catalogue import is_peer, make_controller
    from mobo.control.controller import Controller

    opts = {**pre.controller, **(controller_options or {})}
    if pre.inside_margin is not None:  # the loop's stage projects: the controller's is off
        opts.setdefault("inside_margin", None)
    opts["method_options"] = {**(pre.method_options_for(method) or {}),
                              **opts.get("method_options", {})}
    spec = jackal_spec(plant_params, brake, pre)
    if is_peer(method):  # a classical peer recovers on its own: no RecoveryController
        return make_controller(method, spec, solver, pre.method_options_for(method),
                               **{k: v for k, v in opts.items() if k != "method_options"}), opts
    fp = planning_footprint(plant_params, pre)
    ctrl = Controller(spec, method, solver, behaviours=behaviours(behaviour_options, pre),
                      footprint=fp, **opts)
    if (pre.recovery if recovery is None else recovery) and \
            float(opts.get("safety_margin", 0.0)) > 0:
        margin = recovery_margin(pre.recovery if recovery is None else recovery)
        if margin >= float(opts["safety_margin"]):
            raise ConfigError("recovery", f"the recovery margin {margin:g} m must be below the "
                                          f"safety margin {opts['safety_margin']:g} m")
        # forward-only: backing out is the main controller's (its trail, RecoveryController)
        bare = Controller(dataclasses.replace(spec, v_min=0.0), method, solver,
                          behaviours=behaviours(behaviour_options, pre), footprint=fp,
                          **{**opts, "safety_margin": margin})
        return RecoveryController(ctrl, bare), opts
    return ctrl, opts


def run_episode(world: int, method: str = "iwgp", guide: str = "astar", seed: int = 0,
                solver: str = "grid", *, data: BarnData | str | None = None,
                controller_options: dict[str, Any] | None = None,
                behaviour_options: dict[str, dict[str, Any]] | None = None,
                plant_params: dict[str, Any] | None = None,
                lookahead: float | None = None, sight: float | None | _FromPreset = FROM_PRESET,
                voxel: float | None = None, recovery: bool | float | None = None,
                brake: float | None | _FromPreset = FROM_PRESET,
                time_limit: float = TIME_LIMIT, stuck_time: float | None = None,
                record: bool = False, preset: str | Preset = PRESET) -> Episode:
    """Run one BARN episode and return the :class:`~mobo.sim.episode.Episode`.

    Every setting left at its default is the preset's (``mobo presets show barn-jackal``).

    Args:
        world: world index.
        method: decision method.
        guide: ``"none"`` (reactive), ``"map"`` (the robot's scan map, :func:`map_guide`) or
            ``"astar"`` (privileged: a :class:`~mobo.sim.stages.KnownMapGuide` on the world).
        seed: episode seed (sensor noise).
        solver: controller back end.
        data: the worlds or their file (default :func:`load_barn`).
        controller_options: overrides of the preset's ``controller``.
        behaviour_options: per-behaviour overrides of the preset's ``behaviours``.
        plant_params: overrides of the preset's ``plant_params``.
        lookahead: guide look-ahead [m].
        sight: waypoint line-of-sight clearance [m] (``None``: the look-ahead point).
        voxel: scan decimation cell [m].
        recovery: a :class:`RecoveryController` inside the safety margin.
        brake: braking deceleration of the admissibility test [m/s^2].
        stuck_time: stuck test window [s] (a stuck run counts as a timeout).
        time_limit: [s].
        record: keep outlines for figures.
        preset: the preset of the run.

    """
    if guide not in GUIDES:
        raise ConfigError("guide", f"must be one of {', '.join(GUIDES)}, got {guide!r}")
    pre = get_preset(preset)
    d = data if isinstance(data, BarnData) else load_barn(data)
    pp = {**pre.plant_params, **(plant_params or {})}
    scn = barn_scenario(world, d, pp, time_limit=time_limit, preset=pre)
    ctrl, opts = barn_controller(method, solver, pre, controller_options, behaviour_options,
                                 plant_params, brake, recovery)
    look = float(pre.guide["lookahead"] if lookahead is None else lookahead)
    sgt = pre.guide.get("sight") if sight is FROM_PRESET else sight
    g = _episode_guide(guide, world, d, pre, planning_radius(pp), look, sgt)
    vox = pre.voxel if voxel is None else float(voxel)
    # a footprint-planned controller sees every reading where it is (the projection would
    # move readings out to the plant's circumscribed disc, which is not its outline)
    inside = None if getattr(ctrl, "footprint", None) is not None else FROM_PRESET
    ep = simulate(scn, method=method, seed=seed, solver=solver, controller=ctrl,
                  controller_options=opts, record=record, time_limit=time_limit,
                  stuck_time=pre.stuck_time if stuck_time is None else stuck_time,
                  voxel=vox, guide=g, preset=pre, inside_margin=inside)
    ep.options["barn"] = {"world": int(world), "guide": guide, "lookahead": look, "sight": sgt,
                          "voxel": vox, "brake": jackal_spec(plant_params, brake).brake_max,
                          **_controller_record(ctrl, opts)}
    return ep


def _controller_record(ctrl: Any, opts: dict[str, Any]) -> dict[str, Any]:
    """What an episode records of its BARN controller (options, recoveries, outline, ...)."""
    outline = getattr(ctrl, "footprint", None)
    return {"controller": dict(opts), "recoveries": getattr(ctrl, "recoveries", 0),
            "footprint": None if outline is None else [list(v) for v in outline.vertices],
            "behaviours": [str(b.key()) for b in ctrl.behaviours]}


def _episode_guide(guide: str, world: int, data: BarnData, pre: Preset, radius: float,
                   lookahead: float, sight: float | None) -> Any:
    """The guide object of a run (``None`` for the reactive mode)."""
    if guide == "astar":
        return KnownMapGuide(world_guide(world, data, radius), lookahead, sight)
    if guide == "map":
        return map_guide(pre, radius, lookahead, sight)
    return None


def barn_record(ep: Episode, data: BarnData, guide: str, run: int,
                trajectory: int = 0) -> dict[str, Any]:
    """The per-episode BARN record: the metric record plus world, guide, run, timeout, scores.

    ``timeout`` is :attr:`~mobo.sim.episode.Episode.timed_out` (the one rule of the tables);
    ``score_k2`` and ``score_k4`` are :func:`score` with k = 2 and 4 (``score`` is
    ``score_k2``); the world's difficulty metrics (:func:`world_difficulty`) are copied in.

    Args:
        ep: the episode.
        data: the worlds (for the reference path length).
        guide: guide name.
        run: run index (the seed's position in the run list).
        trajectory: keep every ``trajectory``-th pose as ``trajectory`` [[x, y], ...]
            (0: none).

    """
    from mobo.lab.metrics import episode_record

    rec = episode_record(ep)
    world = int(ep.scenario.split(":")[1])
    ot = data.optimal_time(world)
    k2, k4 = (score(ep.success, ep.end_time, ot, k) for k in SCORE_K)
    rec.update(world=world, guide=guide, run=int(run), success=ep.success,
               collided=ep.collided, timeout=ep.timed_out, optimal_time_s=ot,
               score=k2, score_k2=k2, score_k4=k4, **world_difficulty(world, data))
    if trajectory > 0:
        pose = ep.pose[::trajectory, :2]
        if len(ep.pose) and (len(ep.pose) - 1) % trajectory:
            pose = np.vstack((pose, ep.pose[-1:, :2]))
        rec["trajectory"] = np.round(pose, 3).tolist()
    return rec


# ----------------------------------------------------------------------------- tables
@functools.lru_cache(maxsize=512)
def _difficulty(path: str, world: int) -> dict[str, float]:
    from mobo.lab.difficulty import difficulty

    d = _load(path)
    o = d.paths_offsets
    return difficulty(d.cylinders(world), CYLINDER_RADIUS, d.grids[world],
                      d.paths_rc[o[world]:o[world + 1]], d.reference_path(world))


def world_difficulty(world: int, data: BarnData | None = None) -> dict[str, float]:
    """The difficulty metrics of a world (:mod:`mobo.lab.difficulty`; cached per process)."""
    data = load_barn() if data is None else data
    if data.path:
        return dict(_difficulty(data.path, int(world)))
    from mobo.lab.difficulty import difficulty

    o = data.paths_offsets
    return difficulty(data.cylinders(world), CYLINDER_RADIUS, data.grids[world],
                      data.paths_rc[o[world]:o[world + 1]], data.reference_path(world))


def _rate(rs: Sequence[dict[str, Any]], key: str) -> tuple[float, float, float]:
    """A rate of ``key`` over the records with its Wilson 95% interval (rate, lo, hi)."""
    from mobo.lab.intervals import wilson

    k = sum(bool(r[key]) for r in rs)
    lo, hi = wilson(k, len(rs))
    return k / len(rs), lo, hi


def _groups(records: Sequence[dict[str, Any]]) -> list[tuple[str, str, list[dict[str, Any]]]]:
    """(method, guide, records) in table order: methods as recorded, guides as :data:`GUIDES`."""
    from mobo.lab.metrics import _order

    out = []
    for m in _order(r["method"] for r in records):
        for g in GUIDES:
            rs = [r for r in records if r["method"] == m and r.get("guide") == g]
            if rs:
                out.append((m, g, rs))
    return out


def summarise(records: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Rows per (method, guide): episodes, worlds, rates with intervals, both scores, time.

    Rates are fractions of the episodes, each with its Wilson 95% interval (``*_ci``);
    ``score_k2``/``score_k4`` are the mean scores (``score`` is ``score_k2``; records without
    ``score_k4`` are rescored from ``optimal_time_s``); ``time_s`` is the mean time of the
    successful runs. ``tercile_success`` is the success rate per difficulty tercile of the
    worlds (1 = hardest third by ``closest_m``; empty without difficulty metrics).
    """
    from mobo.lab.difficulty import terciles

    third = terciles(records)
    rows = []
    for m, g, rs in _groups(records):
        ok = [r for r in rs if r["success"]]
        row: dict[str, Any] = {"method": m, "guide": g, "episodes": len(rs),
                               "worlds": len({r.get("world") for r in rs})}
        for key, field in (("success", "success"), ("collision", "collided"),
                           ("timeout", "timeout")):
            row[key], *ci = _rate(rs, field)
            row[f"{key}_ci"] = tuple(ci)
        for k in SCORE_K:
            row[f"score_k{k:g}"] = float(np.mean([_score_of(r, k) for r in rs]))
        row["score"] = row["score_k2"]
        row["time_s"] = float(np.mean([r["time_s"] for r in ok])) if ok else math.nan
        tier = [(third.get(int(r["world"])) if "world" in r else None, bool(r["success"]))
                for r in rs]
        row["tercile_success"] = {t: float(np.mean([ok_ for k, ok_ in tier if k == t]))
                                  for t in (1, 2, 3) if any(k == t for k, _ in tier)}
        rows.append(row)
    return rows


def _score_of(r: dict[str, Any], k: float) -> float:
    """A record's score with factor ``k`` (recomputed from its time when not stored)."""
    key = f"score_k{k:g}"
    if key in r:
        return float(r[key])
    if k == 2.0 and "score" in r:
        return float(r["score"])
    if "optimal_time_s" not in r:
        return math.nan  # an older record without its OT: that score is unknown
    return score(bool(r["success"]), float(r["time_s"]), float(r["optimal_time_s"]), k)


def _num(x: float) -> str:
    return f"{x:.3f}" if math.isfinite(x) else "-"


def _ci(x: float, ci: tuple[float, float]) -> str:
    return f"{x:.3f} [{ci[0]:.2f}, {ci[1]:.2f}]"


def table_markdown(records: Sequence[dict[str, Any]], published: bool = True) -> str:
    """The BARN table (one row per method and guide) beside the published baselines.

    Both scores (k = 2 and k = 4), success / collision / timeout with Wilson 95% intervals and
    the mean time of the successes; the known-map guide's rows say they are privileged. Below
    it, success by world difficulty tercile (:func:`tercile_markdown`).
    """
    from mobo.lab.metrics import METHOD_NAMES

    lines = ["| planner | guide | episodes (worlds) | success [95% CI] | collision [95% CI] "
             "| timeout [95% CI] | score k=2 | score k=4 | mean time [s] |",
             "|---|---|---:|---:|---:|---:|---:|---:|---:|"]
    for r in summarise(records):
        t = f"{r['time_s']:.1f}" if math.isfinite(r["time_s"]) else "-"
        lines.append(f"| {METHOD_NAMES.get(r['method'], r['method'])} ({r['method']}) | "
                     f"{GUIDE_LABELS.get(r['guide'], r['guide'])} | {r['episodes']} "
                     f"({r['worlds']}) | {_ci(r['success'], r['success_ci'])} | "
                     f"{_ci(r['collision'], r['collision_ci'])} | "
                     f"{_ci(r['timeout'], r['timeout_ci'])} | {_num(r['score_k2'])} | "
                     f"{_num(r['score_k4'])} | {t} |")
    if published:
        for name, p in PUBLISHED.items():
            k2 = _num(p["score_k2"])
            lines.append(f"| DWA (published, Gazebo; {name}) | move_base global planner | 500 (50) "
                         f"| {p['success']:.3f} | {p['collision']:.3f} | {p['timeout']:.3f} | "
                         f"{k2} | {p['score_k4']:.3f} | {p['time_s']:.1f} |")
    tercile = tercile_markdown(records)
    return "\n".join(lines) + (f"\n\n{tercile}" if tercile else "")


def tercile_markdown(records: Sequence[dict[str, Any]]) -> str:
    """Success per difficulty tercile of the worlds (by ``closest_m``; '' without metrics)."""
    from mobo.lab.difficulty import terciles

    third = terciles(records)
    if not third:
        return ""
    bounds = []
    value = {int(r["world"]): float(r["closest_m"]) for r in records if "closest_m" in r}
    for t in (1, 2, 3):
        v = [value[w] for w, k in third.items() if k == t]
        bounds.append(f"{min(v):.2f}-{max(v):.2f} m ({len(v)} worlds)" if v else "-")
    lines = ["| planner | guide | success, hardest third (closest obstacle "
             f"{bounds[0]}) | middle ({bounds[1]}) | easiest ({bounds[2]}) |",
             "|---|---|---:|---:|---:|"]
    for r in summarise(records):
        ts = r["tercile_success"]
        cells = " | ".join(f"{ts[t]:.3f}" if t in ts else "-" for t in (1, 2, 3))
        lines.append(f"| {r['method']} | {GUIDE_LABELS.get(r['guide'], r['guide'])} | {cells} |")
    return "\n".join(lines)


# ----------------------------------------------------------------------------- the command
