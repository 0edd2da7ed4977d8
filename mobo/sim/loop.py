"""The closed loop: scenario, plant, sensor and :class:`~mobo.control.controller.Controller`.

``simulate(scenario, method=..., plant=..., seed=..., preset=...)`` runs one episode and returns
an :class:`Episode`: the trajectory, the commands, the realised weights and behaviour scores,
the decision times, the contacts (from pymunk contact callbacks) and the outcome. The same seed
gives the same episode (except the wall-clock decision times). Every tuned number comes from a
preset (:mod:`mobo.sim.presets`); the outcome rules are :mod:`mobo.sim.termination`
(docs/metrics.md).

``simulate`` is set-up, then a loop over control periods of ``T = plant.spec.period``:

1. the sensor is read at ``plant.sensor_pose()`` into the frame ``plant.pose()`` (a
   :class:`~mobo.sim.stages.Perception`; the raw scan too when a stage needs it);
2. the observation stages run in order (:func:`build_stages`: moving-obstacle tracking on
   the fresh readings, obstacle memory, scan-map update, inside-body projection, guide
   waypoint, decimation; with a memory the projection runs before it, on the fresh readings
   only);
3. ``cmd = controller.step(Observation(points, target in the robot frame, v, omega,
   point_velocities, pose))``, then
   ``plant.apply(cmd.v, cmd.omega)``;
4. ``substeps`` physics substeps of ``T / substeps`` (<= 1/200 s): ``plant.substep(dt)``,
   ``world.step_moving(dt, t)``, ``space.step(dt)``;
5. the period is recorded (:class:`~mobo.sim.episode.EpisodeBuilder`) and the end conditions
   checked (:class:`~mobo.sim.termination.Termination`).
"""

from __future__ import annotations

import dataclasses
import enum
import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mobo.control.catalogue import make_controller
from mobo.exceptions import ConfigError
from mobo.sim.episode import Contact, Episode, EpisodeBuilder, _outline_tuple
from mobo.sim.mapping import MapGuide
from mobo.sim.memory import ObstacleMemory
from mobo.sim.plants import COLLISION_OBSTACLE, COLLISION_ROBOT
from mobo.sim.presets import Preset, default_preset_name, get_preset
from mobo.sim.scenario import (
    MAX_TIME_LIMIT,
    Scenario,
    build_world,
    load_scenario,
    place_robot,
)
from mobo.sim.sensors import SENSORS
from mobo.sim.stages import (
    Decimation,
    GuideWaypoint,
    InsideProjection,
    MapUpdate,
    ObstacleMemoryStage,
    Perception,
    ScanMapper,
    Stage,
    TrackingStage,
    WaypointGuide,
    near_field,
    project_inside,
    run_stages,
)
from mobo.sim.termination import (
    OUTCOMES,
    STUCK_DISTANCE,
    STUCK_TIME,
    Arrived,
    ContactStop,
    Outcome,
    Stuck,
    Termination,
    Timeout,
)
from mobo.sim.tracking import Tracker
from mobo.types import Observation, point_to_frame

__all__ = [
    "FROM_PRESET", "GUIDE_MODES", "MAX_SUBSTEP", "OUTCOMES", "STUCK_DISTANCE", "STUCK_TIME",
    "Contact", "Episode", "build_stages", "default_behaviours", "episode_seed", "make_guide",
    "make_memory", "make_tracker", "project_inside", "simulate",
]

#: Largest physics substep [s] (the issue: <= 1/200 s).
MAX_SUBSTEP = 1.0 / 200.0


class _FromPreset(enum.Enum):
    TOKEN = "the preset's value"

    def __repr__(self) -> str:
        return "FROM_PRESET"


#: Default of ``simulate``'s tuned keywords: take the value from the preset.
FROM_PRESET = _FromPreset.TOKEN

#: ``guide=`` values by name (``mobo run/compare --guide``): the paper's reactive controller,
#: or the scan-map guide (:mod:`mobo.sim.mapping`) from the start or once the robot stalls.
GUIDE_MODES: dict[str, bool | dict[str, str]] = {
    "none": False, "map": True, "map-stalled": {"engage": "stalled"},
}


def default_behaviours(plant: str = "cylinder", guided: bool = False) -> list[Any]:
    """The paper's three behaviours of the default preset of ``plant`` (:mod:`mobo.sim.presets`)."""
    return get_preset(default_preset_name(plant, guided)).make_behaviours()


def make_memory(memory: bool | dict[str, Any] | ObstacleMemory | None,
                preset: Preset | str = "cylinder") -> ObstacleMemory | None:
    """The obstacle memory of an episode from ``simulate``'s ``memory`` argument.

    Args:
        memory: ``True`` (the preset's ``memory`` parameters), a dict of
            :class:`~mobo.sim.memory.ObstacleMemory` parameters merged over them, an
            ``ObstacleMemory`` (reset and used as is), or ``False``/``None`` (no memory).
        preset: the preset (or its name) whose parameters are the defaults.

    Raises:
        ConfigError: any other value, or a bad memory parameter.

    """
    if memory is None or memory is False:
        return None
    defaults = dict(get_preset(preset).memory)
    if memory is True:
        return ObstacleMemory(**defaults)
    if isinstance(memory, ObstacleMemory):
        memory.reset()
        return memory
    if isinstance(memory, dict):
        try:
            return ObstacleMemory(**{**defaults, **memory})
        except TypeError as e:
            raise ConfigError("memory", f"unknown parameter in {sorted(memory)}: {e}") from e
    raise ConfigError("memory", f"must be True, False, None, a dict or an ObstacleMemory, "
                                f"got {memory!r}")


#: What ``simulate``'s ``tracking`` takes (:func:`make_tracker`).
TrackingOption = bool | dict[str, Any] | Tracker | None


def make_tracker(tracking: TrackingOption, moving: bool) -> Tracker | None:
    """The moving-obstacle tracker of an episode from ``simulate``'s ``tracking`` argument.

    Args:
        tracking: ``True`` (the :class:`~mobo.sim.tracking.Tracker` defaults), a dict of its
            parameters, a ``Tracker`` (reset and used as is), ``False`` (none) or ``None``:
            the defaults where the world has moving obstacles, else none.
        moving: the world has moving obstacles.

    Raises:
        ConfigError: any other value, or a bad tracker parameter.

    """
    if tracking is None:
        tracking = moving
    if tracking is False:
        return None
    if tracking is True:
        return Tracker()
    if isinstance(tracking, Tracker):
        tracking.reset()
        return tracking
    if isinstance(tracking, dict):
        try:
            return Tracker(**tracking)
        except TypeError as e:
            raise ConfigError("tracking", f"unknown parameter in {sorted(tracking)}: {e}") from e
    raise ConfigError("tracking", f"must be True, False, None, a dict or a Tracker, "
                                  f"got {tracking!r}")


def make_guide(guide: bool | dict[str, Any] | WaypointGuide | None, outlines: Any,
               start: tuple[float, float], goal: tuple[float, float],
               radius: float, plant: str = "cylinder",
               preset: Preset | str | None = None) -> WaypointGuide | None:
    """The guide of an episode from ``simulate``'s ``guide`` argument.

    Args:
        guide: ``True`` (a :class:`~mobo.sim.mapping.MapGuide` with the preset's ``guide``
            parameters), a dict of ``MapGuide`` parameters merged over them, any guide object
            with ``waypoint(pose)`` (``reset()`` is called if it has one: a ``MapGuide``, a
            :class:`~mobo.sim.stages.KnownMapGuide`), or ``False``/``None`` (the paper's
            reactive controller: the goal is the target).
        outlines: the world's obstacle outlines (their extent bounds the map).
        start: start (x, y) [m].
        goal: goal (x, y) [m].
        radius: the controller's robot radius [m] (the map's inflation).
        plant: plant name (selects the default preset when ``preset`` is ``None``).
        preset: the preset (or its name) whose ``guide`` parameters are the defaults.

    Raises:
        ConfigError: any other value, or a bad guide parameter.

    """
    if guide is None or guide is False:
        return None
    if guide is True:
        guide = {}
    if isinstance(guide, dict):
        pre = get_preset(default_preset_name(plant, True) if preset is None else preset)
        params = {**pre.guide, **guide}
        known = {f.name for f in dataclasses.fields(MapGuide) if f.init} - {"bounds", "goal"}
        known.add("pad")
        unknown = sorted(set(params) - known)
        if unknown:
            raise ConfigError("guide", f"unknown parameter {unknown[0]!r}; known: "
                                       f"{', '.join(sorted(known))}")
        return MapGuide.around([_outline_tuple(o) for o in outlines], start, goal,
                               params.pop("radius", radius), **params)
    if callable(getattr(guide, "waypoint", None)):
        reset = getattr(guide, "reset", None)
        if callable(reset):
            reset()
        return guide
    raise ConfigError("guide", f"must be True, False, None, a dict or a guide with "
                               f"waypoint(pose), got {guide!r}")


def build_stages(preset: Preset, radius: float,
                 memory: ObstacleMemory | None = None, guide: WaypointGuide | None = None,
                 inside_margin: float | None = None, voxel: float = 0.0,
                 tracker: Tracker | None = None) -> list[Stage]:
    """The observation stages of an episode, in the loop's order.

    Tracking (on the fresh readings, before anything moves or adds points), obstacle memory,
    the guide's map update (a guide with ``update(t, sensor_pose, angles, ranges)``),
    inside-body projection to ``radius + inside_margin``, the guide's waypoint, decimation
    with cell ``voxel``. Stages whose setting is off are left out. With a memory
    the projection comes before it and moves the fresh readings only; the memory stores no
    return inside the projection's ring and forgets what lies inside the disc (with the
    memory's ``body_slack``; :class:`~mobo.sim.stages.ObstacleMemoryStage`): remembered
    points stay where they were seen (docs/results.md, "Remaining static contacts").

    Args:
        preset: the preset (for the record; the numbers are the other arguments).
        radius: the controller's robot radius [m].
        memory: the obstacle memory or ``None``.
        guide: the guide or ``None``.
        inside_margin: the projection margin [m] (``None``: no projection).
        voxel: the decimation cell [m] (0: no decimation).
        tracker: the moving-obstacle tracker or ``None``.

    """
    del preset
    stages: list[Stage] = []
    if tracker is not None:
        stages.append(TrackingStage(tracker))
    if memory is not None:
        if isinstance(guide, ScanMapper):
            stages.append(MapUpdate(guide))
        ring = None
        if inside_margin is not None:
            ring = radius + inside_margin
            stages.append(InsideProjection(ring))
        stages.append(ObstacleMemoryStage(memory, ring, radius))
    elif isinstance(guide, ScanMapper):
        stages.append(MapUpdate(guide))
    if inside_margin is not None and memory is None:
        stages.append(InsideProjection(radius + inside_margin))
    if guide is not None:
        stages.append(GuideWaypoint(guide))
    if voxel > 0:
        stages.append(Decimation(voxel, near_field(radius, voxel)))
    return stages


def episode_seed(seed: int) -> np.random.SeedSequence:
    """The seed sequence of an episode's random streams (sensor noise)."""
    return np.random.SeedSequence([int(seed), 0x6D6F626F])


# ----------------------------------------------------------------------------- set-up
@dataclass
class _ContactLog:
    """Contacts from pymunk's begin callback, stamped with the loop's clock."""

    contacts: list[Contact] = field(default_factory=list)
    t: float = 0.0
    step: int = 0

    def begin(self, arbiter: Any, _space: Any, _data: Any) -> None:
        pts = arbiter.contact_point_set.points
        if pts:
            p = pts[0].point_a
            x, y = float(p.x), float(p.y)
        else:
            b = arbiter.shapes[0].body.position
            x, y = float(b.x), float(b.y)
        self.contacts.append(Contact(self.t, x, y, int(self.step)))


@dataclass
class _Loop:
    """Everything an episode's loop needs (built by :func:`_setup`)."""

    scn: Scenario
    preset: Preset
    seed: int
    limit: float
    world: Any
    robot: Any
    sensor: Any
    n_sub: int
    stages: list[Stage]
    ctrl: Any
    opts: dict[str, Any]
    memory: ObstacleMemory | None
    guide: WaypointGuide | None
    tracker: Tracker | None
    termination: Termination
    log: _ContactLog
    settings: dict[str, Any]


def _pick(value: Any, preset_value: Any) -> Any:
    return preset_value if value is FROM_PRESET else value


def _scenario(scenario: Scenario | str | os.PathLike[str], plant: str | None) -> Scenario:
    scn = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    if plant is not None and plant != scn.plant:
        scn = dataclasses.replace(scn, plant=plant, plant_params={})
    return scn


def _substeps(period: float, substeps: int | None) -> int:
    n_sub = int(math.ceil(period / MAX_SUBSTEP - 1e-9)) if substeps is None else int(substeps)
    if n_sub < 1 or period / n_sub > MAX_SUBSTEP + 1e-12:
        raise ConfigError("substeps", f"need period/substeps <= {MAX_SUBSTEP} s, got {substeps}")
    return n_sub


def _check_scan(sensor: Any, kind: str, option: str) -> None:
    if not (hasattr(sensor, "scan") and hasattr(sensor, "angles")):
        raise ConfigError(option, f"sensor {kind!r} has no scan(); pass {option}=False")


def _controller(pre: Preset, spec: Any, method: str, solver: str,
                controller_options: dict[str, Any] | None, controller: Any,
                sensor_range: float | None = None, projected: float | None = None,
                fov: float | None = None) -> tuple[Any, dict[str, Any]]:
    opts = {**pre.controller, **(controller_options or {})}
    if "behaviours" not in opts and controller is None and pre.behaviours:
        # a preset without behaviours leaves them to the controller (mobo.control.defaults)
        opts["behaviours"] = pre.make_behaviours()
    # what the loop knows of its sensor caps the derived range and tells the blocked recovery
    # what it cannot see (unseen is not free); its own inside projection stage (build_stages,
    # margin ``projected``) replaces the controller's, whose standoff (mobo.control.standoff)
    # reaches that stage's ring
    if sensor_range is not None:
        opts.setdefault("sensor_range", float(sensor_range))
    if fov is not None:
        opts.setdefault("fov", float(fov))
    if projected is not None:
        opts.setdefault("inside_margin", None)
        opts.setdefault("standoff", float(projected))
    mo = pre.method_options_for(method)
    if "method_options" not in opts and mo is not None:
        opts["method_options"] = mo
    # no wall-clock budget in simulation: the same seed must give the same episode
    opts.setdefault("budget", None)
    if controller is None:
        if pre.spec:
            spec = dataclasses.replace(spec, **pre.spec)
        controller = make_controller(method, spec, solver, pre.peer_options_for(method), **opts)
    controller.reset()
    return controller, opts


def _sensor_fov(sensor: Any) -> float | None:
    """The sensor's field of view [rad] for the controller (``None``: unknown or all round)."""
    fov = getattr(sensor, "fov", None)
    return None if fov is None or float(fov) >= 2.0 * math.pi else float(fov)


def _setup(scenario: Scenario | str | os.PathLike[str], method: str, plant: str | None,
           seed: int | None, solver: str, controller_options: dict[str, Any] | None,
           plant_params: dict[str, Any] | None, kw: dict[str, Any]) -> _Loop:
    """Build the world, plant, sensor, stages, controller and end conditions of an episode."""
    scn = _scenario(scenario, plant)
    guide = kw["guide"]
    guided = not (guide is None or guide is False)
    pre = get_preset(kw["preset"] if kw["preset"] is not None
                     else default_preset_name(scn.plant, guided))
    scn = dataclasses.replace(scn, plant_params={**pre.plant_params, **scn.plant_params,
                                                 **(plant_params or {})})
    seed = scn.seed if seed is None else int(seed)
    if seed < 0:
        raise ConfigError("seed", f"must be >= 0, got {seed}")
    limit = scn.time_limit if kw["time_limit"] is None else float(kw["time_limit"])
    if not (math.isfinite(limit) and 0 < limit <= MAX_TIME_LIMIT):
        raise ConfigError("time_limit", f"must be > 0 and <= {MAX_TIME_LIMIT:g} s, got "
                                        f"{kw['time_limit']!r}")
    settings = {k: _pick(kw[k], getattr(pre, k)) for k in (
        "stop_on_contact", "stuck_time", "stuck_distance", "inside_margin", "voxel")}

    world = build_world(scn, seed=kw["world_seed"])
    robot = place_robot(world, scn)
    spec = robot.spec
    n_sub = _substeps(spec.period, kw["substeps"])
    rng_sensor = np.random.default_rng(episode_seed(seed).spawn(1)[0])
    sensor = SENSORS.get(scn.sensor.kind)(**scn.sensor.params, seed=rng_sensor)
    if kw["memory"] is FROM_PRESET:
        # the preset's memory is on only where the sensor scans (a point sensor has no rays)
        can_scan = hasattr(sensor, "scan") and hasattr(sensor, "angles")
        mem = make_memory(pre.use_memory and can_scan, pre)
    else:
        mem = make_memory(kw["memory"], pre)
    if mem is not None:
        _check_scan(sensor, scn.sensor.kind, "memory")
        if mem.noise is None:  # noise-aware clearing (ObstacleMemory.clear_sigmas)
            mem.noise = getattr(sensor, "sigma_at", None)
    gd = make_guide(guide, world.obstacles_outline(0.0), scn.start[:2], scn.goal, spec.radius,
                    scn.plant, pre)
    if isinstance(gd, ScanMapper):
        _check_scan(sensor, scn.sensor.kind, "guide")
    tracker = make_tracker(kw.get("tracking"), bool(world.moving))
    stages = build_stages(pre, spec.radius, mem, gd, settings["inside_margin"],
                          settings["voxel"], tracker)
    ctrl, opts = _controller(pre, spec, method, solver, controller_options, kw["controller"],
                             getattr(sensor, "max_range", None),
                             settings["inside_margin"], _sensor_fov(sensor))
    log = _ContactLog()
    world.space.on_collision(COLLISION_ROBOT, COLLISION_OBSTACLE, begin=log.begin)
    termination = Termination(
        Arrived((scn.goal[0], scn.goal[1]), scn.goal_tolerance),
        Stuck.over(settings["stuck_time"], settings["stuck_distance"], spec.period),
        ContactStop(bool(settings["stop_on_contact"])), Timeout.over(limit, spec.period))
    return _Loop(scn, pre, seed, limit, world, robot, sensor, n_sub, stages, ctrl, opts, mem,
                 gd, tracker, termination, log, settings)


# ----------------------------------------------------------------------------- one period
def perceive(sensor: Any, space: Any, pose: Any, sensor_pose: Any, t: float,
             target: tuple[float, float], scan: bool) -> Perception:
    """Read the sensor into a :class:`~mobo.sim.stages.Perception` (the pipeline's input).

    Args:
        sensor: the sensor (``read``; ``scan``, ``to_points`` and ``angles`` with ``scan``).
        space: the pymunk world.
        pose: the robot pose (the points' frame).
        sensor_pose: the sensor pose.
        t: simulation time [s].
        target: the heading target (x, y) [m] before any guide stage (the goal).
        scan: keep the raw scan (a stage needs it).

    """
    if not scan:
        pts = sensor.read(space, sensor_pose, pose)
        return Perception(t, pose, sensor_pose, pts, target, sensed=int(np.asarray(pts).shape[0]))
    ranges = sensor.scan(space, sensor_pose)
    pts = sensor.to_points(ranges, sensor_pose, pose)
    return Perception(t, pose, sensor_pose, pts, target, sensor.angles, ranges,
                      sensed=int(np.asarray(pts).shape[0]))


def _advance(lp: _Loop, k: int, cmd: Any, dt: float) -> float:
    """Apply ``cmd`` and run the physics substeps of period ``k``; the time at its end [s]."""
    robot, world, space = lp.robot, lp.world, lp.world.space
    robot.apply(cmd.v, cmd.omega)
    for j in range(lp.n_sub):
        t = (k * lp.n_sub + j) * dt
        lp.log.t = t
        robot.substep(dt)
        world.step_moving(dt, t)
        space.step(dt)
    return (k + 1) * robot.spec.period


def _moving_outlines(world: Any) -> list[Any]:
    return [_outline_tuple(o) for o in world.obstacles_outline() if o.moving]


def _run(lp: _Loop, record: bool, timing: dict[str, float], clock: Callable[[], float],
         log: Any = None) -> tuple[EpisodeBuilder, Outcome, float]:
    """Run the periods; the recorded trace, the outcome and the end time [s].

    ``log`` (``simulate``'s) gets every period's observation and command.
    """
    robot, world = lp.robot, lp.world
    period = robot.spec.period
    dt = period / lp.n_sub
    scan = any(s.needs_scan for s in lp.stages)
    goal = (lp.scn.goal[0], lp.scn.goal[1])
    n_max = lp.termination.timeout.steps
    trace = EpisodeBuilder([b.name for b in getattr(lp.ctrl, "behaviours", [])], n_max,
                           robot.pose(), float(robot.clearance()))
    if record:
        trace.outline(0.0, robot.outline(), _moving_outlines(world) if world.moving else None)
    x0, y0 = trace.poses[0, 0], trace.poses[0, 1]
    if lp.termination.at_start(float(x0), float(y0)) is not None:
        return trace, Outcome.SUCCESS, 0.0
    outcome, t = Outcome.TIMEOUT, 0.0
    for k in range(n_max):
        c0 = clock()
        lp.log.step = k
        pose = robot.pose()
        p = perceive(lp.sensor, world.space, pose, robot.sensor_pose(), t, goal, scan)
        ca = clock()
        p = run_stages(lp.stages, p, timing, clock)
        cb = clock()
        obs_goal = point_to_frame(p.target[0], p.target[1], pose)
        v_m, w_m = robot.velocity()
        c1 = clock()
        obs = Observation(p.points, obs_goal, float(v_m), float(w_m), pose=pose,
                          point_velocities=p.velocities)
        cmd = lp.ctrl.step(obs)
        c2 = clock()
        t_k, t = t, _advance(lp, k, cmd, dt)
        c3 = clock()
        timing["sensor"] += (ca - c0) + (c1 - cb)
        timing["controller"] += c2 - c1
        timing["physics"] += c3 - c2
        trace.period(k, t, (float(v_m), float(w_m)), cmd, p.sensed,
                     p.target if p.guided else None, robot.pose(), float(robot.clearance()))
        if record:
            trace.outline(t, robot.outline(), _moving_outlines(world) if world.moving else None)
        if log is not None:
            log.cycle(obs, cmd, t=t_k, pose=pose, waypoint=p.target if p.guided else None,
                      sensed=p.sensed)
        done = lp.termination.check(trace.poses, k, lp.log.contacts)
        timing["record"] += clock() - c3
        if done is not None:
            outcome = done
            break
    return trace, outcome, t


def _jsonable(v: Any) -> bool:
    return isinstance(v, str | int | float | bool | type(None) | list | tuple)


def _options(lp: _Loop) -> dict[str, Any]:
    """The simulation options of an episode (``Episode.options``)."""
    gd, mem, s = lp.guide, lp.memory, lp.settings
    guide = None
    if gd is not None:
        params = getattr(gd, "params", None)
        guide = dict(params()) if callable(params) else {"guide": type(gd).__name__}
        if isinstance(gd, MapGuide):
            guide.update(plans=gd.plans, engaged_at=gd.engaged_at)
    return {
        "controller": {k: v for k, v in lp.opts.items() if k != "behaviours" and _jsonable(v)},
        "plant_params": {k: v for k, v in lp.scn.plant_params.items() if _jsonable(v)},
        "stop_on_contact": s["stop_on_contact"], "stuck_time": s["stuck_time"],
        "stuck_distance": s["stuck_distance"], "world_seed": lp.world.seed,
        "inside_margin": s["inside_margin"], "voxel": s["voxel"], "guide": guide,
        "memory": (None if mem is None else
                   {k: getattr(mem, k) for k in ("duration", "cell", "max_points", "max_range",
                                                 "keep_radius", "clear_width", "clear_margin",
                                                 "clear_sigmas", "clear_votes", "body_slack")}),
        "tracking": None if lp.tracker is None else lp.tracker.params(),
        "behaviours": [str(b.key()) for b in getattr(lp.ctrl, "behaviours", [])],
        "preset": lp.preset.name, "preset_hash": lp.preset.digest(),
    }


def _episode(lp: _Loop, trace: EpisodeBuilder, outcome: Outcome, t: float, method: str,
             solver: str, record: bool) -> Episode:
    """The :class:`Episode` of a finished loop."""
    scn, spec = lp.scn, lp.robot.spec
    return trace.build(
        scenario=scn.name, method=str(getattr(lp.ctrl, "method_name", method)),
        plant=scn.plant, seed=lp.seed, solver=str(getattr(lp.ctrl, "solver_name", solver)),
        period=spec.period, substeps=lp.n_sub, start=(scn.start[0], scn.start[1], scn.start[2]),
        goal=(scn.goal[0], scn.goal[1]), goal_tolerance=scn.goal_tolerance,
        time_limit=lp.limit, radius=spec.radius, v_max=spec.v_max, omega_max=spec.omega_max,
        contacts=lp.log.contacts, outcome=str(outcome), end_time=t,
        obstacles=([_outline_tuple(o) for o in lp.world.obstacles_outline(0.0)] if record
                   else []),
        markers=[(m.label, m.x, m.y) for m in scn.markers], options=_options(lp))


def _log_header(lp: _Loop, method: str, solver: str) -> dict[str, Any]:
    """The header fields of a cycle log that the loop knows (``simulate``'s ``log``)."""
    scn, spec, pre = lp.scn, lp.robot.spec, lp.preset
    return {
        "scenario": scn.name, "scenario_path": scn.path, "plant": scn.plant,
        "method": str(getattr(lp.ctrl, "method_name", method)),
        "solver": str(getattr(lp.ctrl, "solver_name", solver)), "preset": pre.name,
        "preset_hash": pre.digest(), "seed": lp.seed, "world_seed": lp.world.seed,
        "period": spec.period, "radius": spec.radius, "v_max": spec.v_max,
        "omega_max": spec.omega_max, "start": list(scn.start[:3]),
        "goal_world": [scn.goal[0], scn.goal[1]], "goal_tolerance": scn.goal_tolerance,
        "time_limit": lp.limit, "guided": lp.guide is not None,
    }


def simulate(
    scenario: Scenario | str | os.PathLike[str], method: str = "iwgp", plant: str | None = None,
    seed: int | None = None, solver: str = "ipopt",
    controller_options: dict[str, Any] | None = None,
    plant_params: dict[str, Any] | None = None, record: bool = True, *, controller: Any = None,
    substeps: int | None = None, time_limit: float | None = None,
    stop_on_contact: bool | _FromPreset = FROM_PRESET,
    stuck_time: float | _FromPreset = FROM_PRESET,
    stuck_distance: float | _FromPreset = FROM_PRESET, world_seed: int | None = None,
    inside_margin: float | None | _FromPreset = FROM_PRESET,
    voxel: float | _FromPreset = FROM_PRESET,
    memory: bool | dict[str, Any] | ObstacleMemory | None | _FromPreset = FROM_PRESET,
    guide: bool | dict[str, Any] | WaypointGuide | None = False,
    preset: str | Preset | None = None, log: Any = None, tracking: TrackingOption = None,
) -> Episode:
    """Run one closed-loop episode (the module docstring lists the steps of a period).

    Args:
        scenario: a :class:`~mobo.sim.scenario.Scenario`, or a name/path to load.
        method: decision method (``weighted``, ``hierarchical``, ``goal``, ``iwgp``).
        plant: plant name; ``None``: the scenario's (another plant starts from its defaults).
        seed: episode seed (sensor noise and dropouts); ``None``: the scenario's.
        solver: controller back end (``ipopt``, ``grid``, ...).
        controller_options: Controller keywords over the preset's (behaviours included).
        plant_params: plant parameters over the preset's and the scenario's.
        record: keep the robot and obstacle outlines (figures).
        controller: a ``step(Observation) -> Command``, ``reset()`` object to use instead.
        substeps: physics substeps per period (default: fewest with <= :data:`MAX_SUBSTEP`).
        time_limit: overrides the scenario's time limit [s].
        stop_on_contact: end at the first contact (this, the next four and ``memory``
            default to the preset's value: :class:`~mobo.sim.presets.Preset` documents each).
        stuck_time: stuck test window [s] (0 disables it).
        stuck_distance: stuck test radius [m].
        inside_margin: inside-body projection margin [m] (``None``: no projection).
        voxel: decimation cell [m] (0: no decimation).
        world_seed: seed of the obstacle generators; ``None`` keeps the file's layout.
        memory: obstacle memory (:func:`make_memory`); ``False``: the sensor alone.
        guide: the heading target's guide (:func:`make_guide`): ``True``/a dict: the scan map,
            or any ``waypoint(pose)`` object; ``False``: the goal (the paper's reactive loop).
        preset: name or :class:`~mobo.sim.presets.Preset` (``None``: the plant's default).
        log: a per-cycle recorder, e.g. :class:`mobo.lab.cyclelog.CycleLog` (any object with
            ``begin(**header)``, ``cycle(obs, cmd, t=, pose=, waypoint=, sensed=)``,
            ``close(outcome, **end)`` and ``abort()``): it gets the header after set-up,
            every period, and the end; on an error it is aborted. It changes no episode.
        tracking: moving-obstacle tracking (:func:`make_tracker`; ``None``: where it moves).

    Returns:
        The :class:`Episode`; ``options["preset"]`` and ``["preset_hash"]`` name the preset.

    Raises:
        ConfigError: a bad option.
        ScenarioError, UnknownNameError: from the scenario, plant, sensor or preset lookup.

    """
    kw = dict(controller=controller, substeps=substeps, time_limit=time_limit, guide=guide,
              stop_on_contact=stop_on_contact, stuck_time=stuck_time,
              stuck_distance=stuck_distance, world_seed=world_seed, inside_margin=inside_margin,
              voxel=voxel, memory=memory, preset=preset, tracking=tracking)
    return _simulate(lambda: _setup(scenario, method, plant, seed, solver, controller_options,
                                    plant_params, kw), method, solver, record, log)


def _simulate(setup: Callable[[], _Loop], method: str, solver: str, record: bool,
              log: Any) -> Episode:
    """``simulate`` after its keywords are gathered: set-up, the loop, the episode, the log.

    ``log`` (or ``None``) gets the header, every period and the end; any error (Ctrl-C
    included), in the set-up too, aborts it.
    """
    t_start = time.perf_counter()
    try:
        lp = setup()
        if log is not None:
            log.begin(controller=lp.ctrl, **_log_header(lp, method, solver))
        timing = dict.fromkeys(("sensor", "guide", "controller", "physics", "record"), 0.0)
        trace, outcome, t = _run(lp, record, timing, time.perf_counter, log)
        ep = _episode(lp, trace, outcome, t, method, solver, record)
    except BaseException:
        if log is not None:
            log.abort()
        raise
    ep.timing = {**timing, "total": time.perf_counter() - t_start}
    if log is not None:
        log.close(ep.outcome, t=ep.end_time, pose=ep.pose[-1], goal_distance=ep.goal_distance,
                  contacts=[dataclasses.asdict(c) for c in ep.contacts])
    return ep
