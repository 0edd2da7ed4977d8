"""The controller: one decision per control period (docs/formulation.md).

Everything here is in SI units: metres, seconds, radians, robot frame (x forward, y left).
The shared types (:class:`~mobo.types.RobotSpec`, :class:`~mobo.types.Observation`,
:class:`~mobo.types.Command`) live in :mod:`mobo.types`.
"""

from __future__ import annotations

import dataclasses
import math
import time
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mobo.control import defaults
from mobo.control.arrival import arrival_speed
from mobo.control.backends import BACKENDS
from mobo.control.backends.base import Backend, BackendResult, Problem, exact_select, score
from mobo.control.behaviours.base import Behaviour
from mobo.control.body import SeenPoints
from mobo.control.detour import half_width
from mobo.control.engine import Engine, EngineSettings
from mobo.control.faults import FaultModel, survivors
from mobo.control.footprint import Footprint
from mobo.control.geometry import arc_distance, arc_pose
from mobo.control.horizon import HorizonConfig, HorizonPlanner, check_horizon
from mobo.control.inside import project_inside
from mobo.control.methods import METHODS
from mobo.control.methods.base import Method
from mobo.control.moving import evade, prediction_horizon, swept_points, threat
from mobo.control.pointset import Reduction, reduce_points
from mobo.control.recovery import Recovery, RecoverySettings
from mobo.control.safety import SafetyFilter, admissible, follow_speed
from mobo.control.situation import Candidates, Situation
from mobo.control.standoff import zone_extent
from mobo.control.window import Window
from mobo.exceptions import ConfigError
from mobo.types import (
    STATUSES,
    Command,
    Observation,
    RobotSpec,
    Status,
    as_goal,
    as_moving_points,
    integer,
    number,
    positive,
    real_array,
)

__all__ = ["Command", "Controller", "FaultModel", "Observation", "RobotSpec", "STATUSES",
           "Status", "predict_frame"]


#: The paper's safety margin [m] (the bare radius): the classical peers' default. The
#: Controller derives its own from the robot (:func:`mobo.control.defaults.safety_margin`).
DEFAULT_SAFETY_MARGIN = 0.0

#: Credit [m] of an unseen heading in the ``blocked`` recovery (:meth:`Controller._freest_turn`)
#: as a fraction of the radius: more than a heading seen blocked (turning there lets the sensor
#: look), less than any heading seen open; unseen is not free.
UNSEEN_CREDIT = 0.5

#: Default wall-time budget of ``Controller.step``: ``"auto"`` (half the control period),
#: a number [s], or ``None`` (no deadline; the test suite sets this for reproducibility).
DEFAULT_BUDGET: float | str | None = "auto"

#: Exact polish of the NLP command: step scales per round and rounds.
POLISH_LEVELS = 7
POLISH_ROUNDS = 8

#: The budget's reserve (``Controller.step`` with a budget): the solve and the polish stop this
#: long before the budget ends, to leave time for what follows them (the exact safeguard, the
#: safety filter, the final scores) and for waking the waiting thread on a loaded machine. It
#: grows by each overrun and shrinks by RESERVE_DECAY each step within the budget, at most
#: RESERVE_MAX of the budget.
RESERVE_DECAY = 0.9
RESERVE_MAX = 0.5


class _Pool:
    """Exactly scored candidate commands of one cycle, for the safeguard and the polish.

    Args:
        method: the step's decision method.
        situation: this cycle's situation.
        cands: the coarse grid's candidates.
        scores: their exact scores (K, n).
        ok: their admissibility (K,).
        i0: the method's choice among them (the warm start, :attr:`warm`).

    """

    def __init__(self, method: Method, situation: Situation, cands: Candidates,
                 scores: NDArray[np.float64], ok: NDArray[np.bool_], i0: int) -> None:
        self.method, self.situation = method, situation
        self.v, self.w = cands.v, cands.omega
        self.scores, self.ok, self.dist = scores, ok, cands.distance
        self.i0 = i0
        #: the best coarse candidate (v [m/s], omega [rad/s])
        self.warm = (float(self.v[i0]), float(self.w[i0]))

    def add(self, v: ArrayLike, w: ArrayLike) -> NDArray[np.intp]:
        """Score more candidates exactly; returns their pool indices."""
        c = Candidates(v, w, self.situation)
        n0 = self.v.size
        self.v, self.w = np.concatenate([self.v, c.v]), np.concatenate([self.w, c.omega])
        self.scores = np.concatenate([self.scores, score(self.method.behaviours, c)])
        self.ok = np.concatenate([self.ok, admissible(c)])
        self.dist = np.concatenate([self.dist, c.distance])
        return np.arange(n0, self.v.size)

    def select(self) -> int:
        """The method's choice over the whole pool (-1 if nothing is admissible)."""
        return self.method.select(self.scores, self.ok, Candidates(self.v, self.w,
                                                                   self.situation))

    def row(self, j: int) -> tuple[NDArray[np.float64], float]:
        """(scores, free distance) of pool entry ``j``."""
        return self.scores[j], float(self.dist[j])


def predict_frame(points: np.ndarray, goal: np.ndarray, v: float, omega: float,
                  dead_time: float) -> tuple[np.ndarray, np.ndarray]:
    """Points (M, 2) and goal (2,) in the robot frame ``dead_time`` [s] ahead.

    The robot is assumed to keep the command (v [m/s], omega [rad/s]) it is executing
    (:func:`mobo.control.geometry.arc_pose`); what it will see from there is what a command
    issued now acts on when the plant lags by ``dead_time``.
    """
    v = float(v)
    x, y, th = (float(a) for a in arc_pose(v if v < 0 else max(v, 0.0), float(omega),
                                           dead_time))
    c, s = math.cos(th), math.sin(th)
    p = np.asarray(points, float).reshape(-1, 2)
    dx, dy = p[:, 0] - x, p[:, 1] - y
    moved = np.column_stack((c * dx + s * dy, -s * dx + c * dy))
    gx, gy = float(goal[0]) - x, float(goal[1]) - y
    return moved, np.array([c * gx + s * gy, -s * gx + c * gy])


def _predict_moving(points: np.ndarray, goal: np.ndarray, vel: np.ndarray | None,
                    prev: tuple[float, float], dead_time: float
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """:func:`predict_frame` for points that may move: (points, goal, velocities).

    Moving points first advance ``u dead_time``; velocities turn with the frame.
    """
    if vel is None:
        pts, g = predict_frame(points, goal, prev[0], prev[1], dead_time)
        return pts, g, None
    pts, g = predict_frame(points + vel * dead_time, goal, prev[0], prev[1], dead_time)
    th = float(prev[1]) * dead_time
    c, sn = math.cos(th), math.sin(th)
    turned = np.column_stack((c * vel[:, 0] + sn * vel[:, 1], -sn * vel[:, 0] + c * vel[:, 1]))
    return pts, g, turned


class Controller:
    """Multi-objective behaviour-fusion controller: one :meth:`step` per control period.

    Each cycle scores a bounded point set (:mod:`mobo.control.pointset`, docs/formulation.md,
    section 6.1): points beyond reach (``max(L, the safety filter's cap) + radius``) and exact
    duplicates are dropped, which changes no exact result; above
    :data:`~mobo.control.pointset.POINT_CAP` points the rest are thinned to the centres of
    square cells (side c, the finest that fits the cap; the points near enough to be touched
    before the robot stops are kept), and that cycle's disc and safety margin are inflated by
    the half-diagonal c / sqrt(2), so every command it calls safe is safe against every
    point. ``Command.diagnostics`` reports ``points_in``, ``points_used`` and
    ``point_reduction``.

    Args:
        robot: the robot's limits.
        method: decision method name: ``"weighted"``, ``"hierarchical"``, ``"goal"``,
            ``"iwgp"`` (or any name registered in :data:`mobo.control.methods.METHODS`).
        solver: back end name: ``"grid"`` (default, :data:`mobo.control.defaults.DEFAULT_SOLVER`),
            ``"ipopt"``, or any registered in :data:`mobo.control.backends.BACKENDS`.
        behaviours: behaviour instances (default: the paper's forward, heading, clearance
            with the heading shaped for ``robot``, :func:`mobo.control.defaults.behaviours`).
        sensing_range: clearance range L [m] (default: derived from the robot's speed,
            braking and radius, capped by ``sensor_range``:
            :func:`mobo.control.defaults.sensing_range`; the paper used 0.8).
        sensor_range: the sensor's largest range [m] (``None``: unknown); caps the derived
            ``sensing_range``.
        fov: the sensor's field of view [rad], centred on the robot's x axis (``None``: it
            sees all around). The ``blocked`` recovery does not count a heading it cannot
            see as free (:meth:`_freest_turn`).
        inside_margin: readings nearer than ``robot.radius`` + this [m] move out to that
            distance (:func:`mobo.control.inside.project_inside`: noise inside the body would
            zero every candidate's clearance); ``"derived"`` (default):
            :func:`mobo.control.defaults.inside_margin`, readings inside the body move to
            the safety margin's edge, ``None`` turns it off (the closed
            loop, which projects in its own stage). With a ``footprint`` other than the disc
            the derived default is off: ``robot.radius`` is then the outline's circumscribed
            disc, and a reading between the outline and that disc is a real obstacle beside
            the robot, not noise (the filter's recovery outline handles points inside the
            margin).
        standoff: how far [m] beyond ``robot.radius`` a known point makes the safety filter
            keep the current clearance (no command brings any point nearer than the nearest
            such point; :mod:`mobo.control.standoff`); ``"derived"`` (default): the inside
            projection's margin, at least ``safety_margin``. The closed loop passes its
            projection stage's margin: a reading projected onto that ring never lets the
            robot close on it.
        max_points: obstacle points the NLP is built for; the nearest are kept (default 64).
        warm_grid: (nv, nw) of the coarse exact grid that warm-starts the NLP (default
            (7, 15)); the NLP searches one cell of it around the best candidate (a trust
            region), see docs/formulation.md, section 6.
        grid_shape: (nv, nw) of the dense grid back end (default (21, 31)).
        arrive_radius: goal distance [m] below which the controller stops with status
            ``"arrived"`` (default 0.05).
        arrival: cap the dynamic window's speeds near the goal so the robot can reach it
            instead of circling it (:mod:`mobo.control.arrival`; default True; False gives
            the paper's controller, which has no such rule).
        polish: refine the NLP command by an exact compass search (default True).
        safety_margin: added to ``robot.radius`` in the clearance and admissibility
            geometry [m] (default: derived from the speed ramp over one period and range
            noise, :func:`mobo.control.defaults.safety_margin`); the paper uses the bare
            radius (0), which lets arcs graze obstacles within sensor noise.
        footprint: the robot's outline (:class:`~mobo.control.footprint.Footprint`, e.g.
            ``Polygon.rectangle(0.42, 0.33)``) the free arcs, the clearance behaviour, the
            safety filter and the braking command use, inflated by ``safety_margin``;
            ``None`` (default): the disc of ``robot.radius``. The NLP back ends and the
            receding horizon plan with its circumscribed disc (a conservative smooth
            surrogate); the exact stages (grid, pool, polish, filter) decide with the outline.
        window_center: ``"measured"`` (default: the dynamic window is centred on the
            observed v, omega, as in the dynamic window approach) or ``"command"``
            (centred on the previous command; for plants whose measured velocity lags,
            e.g. the snake's gait-cycle average).
        budget: wall-time budget of one ``step`` [s]; ``"auto"`` is half the control
            period; the default is :data:`DEFAULT_BUDGET` (``"auto"``); ``None`` disables
            it (reproducible runs: the closed loop uses ``None``). With a budget the back
            end runs in a worker thread and ``step`` returns the best exact candidate
            found so far, status ``"late"``, when the back end has not answered in time;
            the polish stops early. At most one solve runs on the controller's back end
            at a time (a late solve makes later steps skip it until it ends), and a
            controller owns its solver objects, so controllers may be stepped from
            different threads (one thread per controller). ``Command.diagnostics`` says
            ``over_budget`` (the step took longer than the budget) and, for a
            ``"late"`` or ``"fallback"`` command, ``fallback_reason``.
        faults: a :class:`FaultModel`: each cycle each behaviour's output is lost with
            probability 1 - p_i; the method fuses the survivors (weight intervals
            renormalised); fewer than k survivors is a failed output and the safe
            action (status ``"faulted"``). ``None`` (default): no faults.
        horizon: prediction horizon N in control periods (default 1, the paper's method).
            With N > 1 the controller plans N piecewise-constant commands with unicycle
            dynamics and applies the first (receding horizon; :mod:`mobo.control.horizon`);
            every behaviour must then score plans (``Behaviour.evaluate_plan``).
        method_options: keyword arguments of the method (e.g. ``tolerance`` for
            ``hierarchical``, ``satisfice`` for ``iwgp``); default: those that go with the
            default behaviours (:func:`mobo.control.defaults.method_options`).
        solver_options: options passed through to the back end (e.g. IPOPT options).
        recovery: for a robot that can back up (``robot.v_min < 0``): the
            :class:`~mobo.control.recovery.RecoverySettings` of backing out when blocked or
            stuck (default ``RecoverySettings()``; a dict of its fields is accepted). The
            controller then keeps the robot's trail (the observations' ``pose``, else the
            integrated v, omega): backward commands are admissible only along the forward
            part of it, and only the recovery issues them (docs/formulation.md, 3.2-3.3).
            Ignored for a forward-only robot.

    Raises:
        UnknownNameError: an unknown method or solver name (with "did you mean").
        MissingDependency: a known back end whose optional package is missing.
        ConfigError: an invalid setting (naming it), or with ``horizon > 1`` a behaviour
            that cannot score plans.

    """

    def __init__(
        self,
        robot: RobotSpec,
        method: str = "iwgp",
        solver: str = defaults.DEFAULT_SOLVER,
        *,
        behaviours: list[Behaviour] | None = None,
        sensing_range: float | None = None,
        sensor_range: float | None = None,
        fov: float | None = None,
        inside_margin: float | str | None = "derived",
        standoff: float | str | None = "derived",
        max_points: int = 64,
        warm_grid: tuple[int, int] = (7, 15),
        grid_shape: tuple[int, int] = (21, 31),
        arrive_radius: float = 0.05,
        arrival: bool = True,
        polish: bool = True,
        window_center: str = "measured",
        safety_margin: float | None = None,
        footprint: Footprint | None = None,
        budget: float | str | None = "default",
        faults: FaultModel | None = None,
        horizon: int = 1,
        method_options: dict[str, Any] | None = None,
        solver_options: dict[str, Any] | None = None,
        recovery: RecoverySettings | dict[str, Any] | None = None,
    ) -> None:
        if not isinstance(robot, RobotSpec):
            raise ConfigError("robot", f"must be a RobotSpec, got {type(robot).__name__}")
        self.robot = robot
        self._set_geometry(safety_margin, sensing_range, sensor_range, inside_margin, fov,
                           footprint, standoff)
        self.arrive_radius = positive("arrive_radius", arrive_radius, allow_zero=True)
        self.arrival = _check_arrival(arrival)
        self.polish = bool(polish)
        self.window_center = _check_window_center(window_center)
        self._max_points, self.warm_grid, self._grid_shape = _check_sizes(max_points, warm_grid,
                                                                          grid_shape)
        self.all_behaviours = _check_behaviours(behaviours, robot)
        self.method_name, self.solver_name = method, solver
        self._settings = EngineSettings(
            self.geometry_spec, self.sensing_range, self._max_points, self._grid_shape,
            METHODS.get(_check_name("method", method)),
            defaults.method_options(method) if method_options is None else
            _check_options("method_options", method_options),
            BACKENDS.get(_check_name("solver", solver)),
            _check_options("solver_options", solver_options))
        # the engine of every behaviour; under faults one more per set of survivors
        self._full = _build_engine(self._settings, list(self.all_behaviours))
        self.config = self._full.config
        self._engines = {tuple(range(len(self.all_behaviours))): self._full}
        self.faults = _check_faults(faults)
        self.horizon = check_horizon(horizon)
        self._planner = None if self.horizon == 1 else HorizonPlanner(
            HorizonConfig.for_backend(robot, self.horizon, self.backend, self.warm_grid,
                                      self._max_points), self.method)
        self.budget = _resolve_budget(budget, robot.period)
        self.recovery = _make_recovery(recovery, robot)  # back-out state (None: forward only)
        self.reset()

    #: the worker thread of late solves and its pending solve (created on first use)
    _executor: ThreadPoolExecutor | None = None
    _pending: Future[BackendResult] | None = None
    #: running estimates used to respect the budget [s]: a dense-grid solve, a polish round
    _grid_time = 0.002
    _round_time = 0.0002
    #: the budget's current reserve [s] (:func:`_next_reserve`)
    _reserve = 0.0
    #: the last cycle's braking command: (situation, window, (v, omega, safe))
    _brake_memo: tuple[Situation, Window, tuple[float, float, bool]] | None = None

    def _set_geometry(self, safety_margin: float | None, sensing_range: float | None,
                      sensor_range: float | None, inside_margin: float | str | None,
                      fov: float | None, footprint: Footprint | None,
                      standoff: float | str | None = "derived") -> None:
        """The margin, the outline and its filter, L, the projection and the field of view.

        Unset (``None``) margin and range are derived from :attr:`robot`
        (:mod:`mobo.control.defaults`).
        """
        robot = self.robot
        self.safety_margin = (defaults.safety_margin(robot) if safety_margin is None else
                              positive("safety_margin", safety_margin, allow_zero=True))
        #: readings nearer than this [m] move out to it (None: no projection)
        self.fov = _check_fov(fov)
        #: the outline (inflated; None: the disc), the geometry spec (the disc inflated by the
        #: margin, or the outline's circumscribed disc) and the safety filter every returned
        #: command passes (mobo.control.safety)
        self.footprint, self.geometry_spec, self.safety = _geometry(robot, footprint,
                                                                    self.safety_margin)
        #: readings nearer than this [m] move out to it (None: no projection; the derived
        #: default is off for an outline other than the disc: see ``inside_margin``)
        self.inside_distance = (None if inside_margin == "derived" and not self.safety.is_disc
                                else _inside_distance(robot.radius, inside_margin,
                                                      self.safety_margin))
        #: readings nearer than this [m] are moved out to ``inside_distance`` (the derived
        #: rule: those inside the body, mobo.control.defaults.inside_margin)
        self.inside_within = (robot.radius if inside_margin == "derived" else
                              self.inside_distance)
        #: the filter's recovery zone beyond the bare radius [m] (mobo.control.standoff)
        self.standoff = zone_extent(self.safety_margin, standoff, None if self.inside_distance
                                    is None else self.inside_distance - robot.radius)
        self.safety = dataclasses.replace(self.safety, standoff=self.standoff)
        self.sensing_range = (defaults.sensing_range(robot, sensor_range)
                              if sensing_range is None else
                              positive("sensing_range", sensing_range))

    @property
    def behaviours(self) -> list[Behaviour]:
        """The behaviours (every one; under faults a step fuses only the survivors)."""
        return self._full.behaviours

    @property
    def method(self) -> Method:
        """The decision method over every behaviour."""
        return self._full.method

    @property
    def backend(self) -> Backend:
        """The back end built for :attr:`method`."""
        return self._full.backend

    def reset(self) -> None:
        """Start a new episode: forget the previous command, the plan, warm starts, method state."""
        self._prev = (0.0, 0.0)
        self._wait_for_late_solve()
        if self._planner is not None:
            self._planner.reset()
        if self.faults is not None:
            self.faults.reset()
        if self.recovery is not None:
            self.recovery.reset()
        self._seen = SeenPoints()  # what a trailing body's envelope checks (mobo.control.body)
        for engine in self._engines.values():
            engine.reset()

    def follow(self, obs: Observation, cmd: Command) -> None:
        """Keep the back-out trail through a period another controller steered.

        With a recovery (``v_min < 0``) the trail observes ``obs`` as :meth:`step` does and
        ``cmd``, the command really sent, becomes :attr:`previous`, so the trail holds only
        the path really driven (a missed period would join two poses by a chord never
        driven). The command's status counts toward the back-out trigger as one of
        :meth:`step`'s would (blocked or stuck under the other controller too). Without a
        recovery nothing is kept.
        """
        if self.recovery is None:
            return
        self.recovery.observe(number("v", obs.v), number("omega", obs.omega),
                              _as_pose(obs.pose), self._prev[0])
        self.previous = (cmd.v, cmd.omega)
        self.recovery.record(cmd.status)

    @property
    def previous(self) -> tuple[float, float]:
        """The previous command (v [m/s], omega [rad/s]) the next :meth:`step` starts from.

        Set it to resume from a known state, e.g. to replay a recorded cycle or to hand
        over from another controller; it must be finite (the next step clips it to the
        dynamic window). :meth:`reset` sets it to (0, 0).
        """
        return self._prev

    @previous.setter
    def previous(self, value: tuple[float, float]) -> None:
        try:
            v, w = (float(x) for x in value)
        except (TypeError, ValueError) as e:
            raise ConfigError("previous", f"must be two numbers (v, omega), got {value!r}") from e
        if not (math.isfinite(v) and math.isfinite(w)):
            raise ConfigError("previous", f"must be finite, got {value!r}")
        self._prev = (v, w)

    # ------------------------------------------------------------------------------------------
    def _situation(self, obs: Observation) -> tuple[Situation, Reduction]:
        """(situation, what was done to the points) of an observation.

        The points are reduced before anything is scored (:mod:`mobo.control.pointset`,
        docs/formulation.md, section 6.1): exactly (beyond reach, duplicates) and, above
        :data:`~mobo.control.pointset.POINT_CAP` points, by a thinning whose cells' half
        diagonal inflates this cycle's disc and margin (conservative).
        """
        if not isinstance(obs, Observation):
            raise ConfigError("obs", f"must be an Observation, got {type(obs).__name__}")
        pts, vel, dropped = as_moving_points(obs.points, obs.point_velocities)
        if self.inside_distance is not None:
            pts = project_inside(pts, self.inside_distance, self.inside_within)
        goal = as_goal(obs.goal)
        v, omega = number("v", obs.v), number("omega", obs.omega)
        corridor = None if self.recovery is None else self.recovery.observe(
            v, omega, _as_pose(obs.pose), self._prev[0])
        if self.recovery is not None:  # a detour after a back-out (mobo.control.detour)
            goal = self.recovery.target(goal, pts, half_width(self.geometry_spec.radius,
                                                              self.footprint))
        lag = self.robot.lag(self._prev[0])  # dead_time, or turn_lag at the command's speed
        if lag > 0:
            pts, goal, vel = _predict_moving(pts, goal, vel, self._prev, lag)
            if corridor is not None and corridor.segments.shape[0]:
                trail, _ = predict_frame(corridor.segments.reshape(-1, 2), goal,
                                         self._prev[0], self._prev[1], lag)
                corridor = dataclasses.replace(corridor, segments=trail.reshape(-1, 2, 2))
        if corridor is not None and self.robot.body is not None:  # points for the body
            assert self.recovery is not None
            corridor = self._seen.remember(corridor, pts, self.recovery.trail.pose, self._prev,
                                           lag)
        danger = None
        if vel is not None:  # moving points: the evasion rule, else their swept paths
            danger = threat(pts, vel, self.geometry_spec.radius)
            if danger is None:
                pts = swept_points(pts, vel, prediction_horizon(self.robot))
        red = reduce_points(pts, self.geometry_spec, self.sensing_range, self.horizon)
        spec, margin, outline = self.geometry_spec, self.safety_margin, self.footprint
        if red.inflation > 0:
            spec = dataclasses.replace(spec, radius=spec.radius + red.inflation)
            margin += red.inflation
            outline = None if outline is None else outline.inflated(red.inflation)
        s = Situation(red.points, goal, v, omega, self._prev[0], self._prev[1], spec,
                      self.sensing_range, margin, corridor, outline, self.standoff, danger)
        return s, dataclasses.replace(red, non_finite=dropped)

    def _filter(self, s: Situation) -> SafetyFilter:
        """The safety filter of the cycle's disc: :attr:`safety`, or inflated by a thinning."""
        if s.spec is self.geometry_spec:
            return self.safety
        return SafetyFilter(s.spec, s.footprint, margin=s.safety_margin, standoff=s.standoff)

    def _window(self, s: Situation) -> Window:
        """This cycle's dynamic window, around the measured or the previous command.

        With ``arrival`` on, its speeds are capped by :func:`~mobo.control.arrival.arrival_speed`
        (the robot can still reach the goal rather than circle it), never below the speed at
        which a robot with ``min_turn_radius`` can still follow a turn of the window
        (:func:`~mobo.control.safety.follow_speed`).
        """
        centre = (s.v, s.omega) if self.window_center == "measured" else self._prev
        window = Window.around(self.robot, *centre)
        if not self.arrival:
            return window
        cap = arrival_speed(self.robot, s.goal_distance, s.theta_target)
        return window.capped(max(cap, follow_speed(self.robot, window)))

    def _freest_turn(self, s: Situation, window: Window) -> float:
        """The window's turn rate [rad/s] toward the freest direction.

        The freest direction is the heading (of 36 around the robot) along which
        the disc (the footprint, turned to that heading) could travel furthest in a straight
        line; ties go to the smallest turn. The turn rate is the window's extreme toward it.
        With a field of view (``fov``), a heading outside it counts as free for at most
        :data:`UNSEEN_CREDIT` radii: unseen is not free. With the inside projection on and
        a point inside the filter's zone (margin or standoff) of a disc, the headings are
        ranked with the filter's recovery disc (the current clearance), the rule the
        filter applies: a heading the inflated disc finds free but the recovery refuses
        would stop the turn there for good (mobo.control.standoff).
        """
        headings = np.linspace(-np.pi, np.pi, 37)[:-1]
        inside = self.safety.intruders(s.points) if self.safety.is_disc else s.points[:0]
        if inside.shape[0]:
            free = self._straight_free(s, headings, self.safety.recovery_radius(inside))
        else:
            free = self._straight_free(s, headings, self.geometry_spec.radius, self.footprint)
        if self.fov is not None:
            unseen = np.abs(headings) > 0.5 * self.fov
            free[unseen] = np.minimum(free[unseen], UNSEEN_CREDIT * self.robot.radius)
        best = headings[np.lexsort((np.abs(headings), -np.round(free, 6)))[0]]
        w = window.w_hi if best > 0 else window.w_lo if best < 0 else 0.0
        return float(np.clip(w, window.w_lo, window.w_hi))

    def _straight_free(self, s: Situation, headings: NDArray[np.float64], radius: float,
                       outline: Footprint | None = None) -> NDArray[np.float64]:
        """Straight-line free length [m] along each heading [rad].

        Of a disc of ``radius`` [m], or of ``outline`` turned to the heading.
        """
        c, sn = np.cos(headings), np.sin(headings)
        px, py = s.points[:, 0], s.points[:, 1]
        turned = (np.column_stack((ci * px + si * py, -si * px + ci * py))
                  for ci, si in zip(c, sn, strict=True))
        if outline is None:
            return np.array([arc_distance(1.0, 0.0, p, radius, self.sensing_range)
                             for p in turned])
        return np.array([np.asarray(outline.arc_distance(1.0, 0.0, p, self.sensing_range),
                                    float).reshape(-1)[0] for p in turned])

    def _blocked(self, s: Situation, window: Window) -> tuple[float, float]:
        """The best braking command (:meth:`SafetyFilter.brake`), turning toward the freest side.

        The safe commands of the window with the lowest speed (standing or turning in place
        where the robot can), then the turn rate closest to :meth:`_freest_turn`; if nothing is
        safe, the command with the most free arc beyond its stopping distance.
        """
        v, w, _ = self._brake(s, window)
        return v, w

    def _brake(self, s: Situation, window: Window) -> tuple[float, float, bool]:
        """(v, omega, safe) of the cycle's filter's braking command toward the freest turn.

        Computed once a cycle: the safety filter brakes again on the command
        :meth:`_blocked` returned when it is not safe either, with the same inputs.
        """
        memo = self._brake_memo
        if memo is not None and memo[0] is s and memo[1] == window:
            return memo[2]
        safety, prefer, th = self._filter(s), self._freest_turn(s, window), s.threat
        out = safety.brake(s.points, window, prefer, corridor=s.corridor,
                           extra=None if th is None else th.admits, measured=(s.v, s.omega))
        if th is not None and not out[2]:  # the evasion brake: out of the moving path
            vg, wg = window.grid(*safety.shape, (window.v_lo,), (prefer,))
            best = evade(lambda a, b: safety.safe(a, b, s.points, corridor=s.corridor),
                         th, vg, wg, prefer)
            out = out if best is None else (best[0], best[1], False)
        self._brake_memo = (s, window, out)
        return out

    def _guard(self, s: Situation, v: float, w: float, status: Status, diag: dict[str, Any],
               free: float | None = None) -> tuple[Candidates, Status]:
        """The safety filter on the command of any status (docs/formulation.md, section 3).

        The command is put in the dynamic window with the turn limit applied inside it; if it
        is not safe (:class:`~mobo.control.safety.SafetyFilter`) it is replaced by the best
        braking command, status ``blocked`` (``arrived``, ``faulted`` and ``failed`` keep
        theirs). ``diag["safety"]`` says ``"passed"`` or ``"braked"`` (then ``diag["rejected"]``
        is the refused command and ``diag["brake_safe"]`` whether the brake is safe).

        Returns:
            The command as a one-candidate batch (its free arc computed once, or ``free`` [m]
            when the caller scored (v, omega) already) and its status.
        """
        window = self._window(s)
        safety = self._filter(s)
        vc, wc = safety.project(window, v, w)
        c = (Candidates.scored([vc], [wc], s, [free]) if free is not None and (vc, wc) == (v, w)
             else Candidates([vc], [wc], s))
        if bool(safety.admissible(c)[0]):
            diag["safety"] = "passed"
            return c, status
        bv, bw, ok = self._brake(s, window)
        diag.update(safety="braked", rejected=(vc, wc), brake_safe=ok)
        keep = status in (Status.ARRIVED, Status.FAULTED, Status.FAILED, Status.RECOVERING)
        return Candidates([bv], [bw], s), (status if keep else Status.BLOCKED)

    def step(self, obs: Observation) -> Command:
        """Decide the command for one control period.

        Args:
            obs: obstacle points, goal and measured velocity in the robot frame [m, m/s, rad/s].

        Returns:
            The command; always finite, inside the dynamic window with the turn limit, and
            safe (:mod:`mobo.control.safety`: one period then braking stays short of every
            known point) whenever any command of the window is, in every status. Solver
            failures never raise: the chain is back end -> dense grid -> best coarse
            candidate (status ``"fallback"``); past the budget the best candidate so far
            (``"late"``); nothing admissible, only turning or standing admissible, or the
            chosen command unsafe: the best braking command, turning toward the freest
            direction (``"blocked"``).

        Raises:
            ConfigError: the observation is malformed (non-finite goal or velocity, wrong shape).

        """
        t0 = time.perf_counter()
        s, red = self._situation(obs)
        engine = self._full
        if self.faults is not None:
            alive = self.faults.draw(len(self.all_behaviours))
            if len(alive) < max(self.faults.k, 1):
                v, w = self._blocked(s, self._window(s))
                return self._finish(engine, s, v, w, Status.FAULTED, t0,
                                    {"dropped_points": red.non_finite, **red.report(),
                                     "alive": list(alive), "output_ok": False})
            engine = self._engine(alive)
        window = self._window(s)
        diag: dict[str, Any] = {"dropped_points": red.non_finite, "points": len(s.points),
                                **red.report(), "solver": self.solver_name}
        if s.goal_distance <= self.arrive_radius:
            v, w = window.clip(0.0, 0.0)
            return self._finish(engine, s, v, w, Status.ARRIVED, t0, diag)
        if self.recovery is not None:
            backed, window = self._recover(engine, s, window, t0, diag)
            if backed is not None:
                return backed
        pv, pw = window.clip(*self._prev)
        kept = _kept_previous(engine.method, s, pv, pw)
        if kept is not None:
            return self._finish(engine, s, pv, pw, Status.SATISFICED, t0, diag, kept)
        # exact coarse grid: warm start, admissibility check and the NLP's safeguard
        vg, wg = window.grid(*self.warm_grid, (pv,), (pw,))
        i0, cands, scores, ok = exact_select(engine.method, s, vg, wg)
        if i0 < 0 or not (ok & (cands.v != 0.0)).any():
            # nothing admissible, or only standing and turning in place: stuck, not pushing
            v, w = self._blocked(s, window)
            return self._finish(engine, s, v, w, Status.BLOCKED, t0, diag)
        pool = _Pool(engine.method, s, cands, scores, ok, i0)
        deadline = None if self.budget is None else t0 + self.budget - self._reserve
        if self._planner is not None:
            planned = self._planner.plan(s, window, pool.warm, deadline, diag, engine.method)
            if planned is not None:
                return self._finish(engine, s, planned[0], planned[1], Status.OK, t0, diag)
            # no plan: fall through to the one-step decision
        return self._decide(engine, s, window, pool, deadline, t0, diag)

    def _recover(self, engine: Engine, s: Situation, window: Window, t0: float,
                 diag: dict[str, Any]) -> tuple[Command | None, Window]:
        """The recovery's command if it has one; else the window of the decision methods.

        The decision methods choose among forward commands (the window from ``max(v_lo, 0)``):
        backing up is the recovery's (docs/formulation.md, 3.2).
        """
        if self.recovery is not None and (self.recovery.backing or window.v_hi < 0.0):
            backed = self._back_out(engine, s, window, t0, diag)
            if backed is not None:
                return backed, window
        return None, dataclasses.replace(window, v_lo=max(window.v_lo, 0.0))

    def _back_out(self, engine: Engine, s: Situation, window: Window, t0: float,
                  diag: dict[str, Any]) -> Command | None:
        """One period of backing out (:mod:`mobo.control.recovery`), or ``None`` to re-plan.

        While the window still holds only forward speeds, the best braking command; then the
        admissible backward command of a :attr:`SafetyFilter.shape` grid that follows the
        trail best (if none is admissible and the window holds only backward speeds, the best
        braking command: slower, the stopping path is shorter; with the window reaching 0 it
        gives up); once the back-out is over and the window still holds only backward speeds,
        the best braking command again. Status ``recovering``; ``diag["recovery"]`` is the
        distance backed [m] (``"stopping"`` after the back-out).
        """
        rec = self.recovery
        assert rec is not None and s.corridor is not None
        diag["recovery"] = rec.backed if rec.backing else "stopping"
        if window.v_lo >= 0.0 or not rec.backing:
            # still moving forward (brake first), or the back-out is over (slow down to 0)
            v, w = self._blocked(s, window)
            return self._finish(engine, s, v, w, Status.RECOVERING, t0, diag)
        vg, wg = window.grid(*self.safety.shape)
        c = Candidates(vg, wg, s)
        j = rec.choose(c.v, c.omega, admissible(c), s.corridor)
        if j < 0 and window.v_hi < 0.0:
            # too fast to keep the stopping path on the trail: slow down, keep backing
            v, w = self._blocked(s, window)
            return self._finish(engine, s, v, w, Status.RECOVERING, t0, diag)
        if j < 0:
            rec.give_up()
            diag["recovery"] = "gave up: no admissible backward command"
            return None
        return self._finish(engine, s, float(c.v[j]), float(c.omega[j]), Status.RECOVERING,
                            t0, diag)

    def _decide(self, engine: Engine, s: Situation, window: Window, pool: _Pool,
                deadline: float | None, t0: float, diag: dict[str, Any]) -> Command:
        """The one-step decision after the coarse grid: back end, exact safeguard, polish."""
        warm = pool.warm
        trust = ((window.v_hi - window.v_lo) / (self.warm_grid[0] - 1),
                 (window.w_hi - window.w_lo) / (self.warm_grid[1] - 1))
        res, late = self._solve(engine.backend, Problem(s, window, warm, trust), deadline)
        diag.update(res.info)
        diag.update(iterations=res.iterations, backend_status=res.status,
                    backend_time=res.time, converged=bool(res.info.get("converged", res.found)))
        if late:
            # the back end did not answer in time: the best exact candidate found so far
            diag["fallback_reason"] = (
                "busy: a late solve of an earlier step is still running" if res.status.startswith(
                    "busy") else f"late: the back end did not answer within the budget "
                f"({1e3 * (self.budget or 0.0):.3g} ms)")
            return self._finish(engine, s, warm[0], warm[1], Status.LATE, t0, diag,
                                pool.row(pool.i0))
        if not (res.found and math.isfinite(res.v) and math.isfinite(res.omega)):
            diag["fallback_reason"] = (f"back end failed: {res.status}" if not res.found else
                                       "back end returned a non-finite command")
            return self._fall_back(engine, s, window, pool, deadline, t0, diag)
        cand = window.clip(res.v, res.omega)
        if engine.backend.exact:
            # the back end scored its answer exactly: reuse the scores unless the window
            # clipped it
            known = res.exact if res.exact is not None and cand == (res.v, res.omega) else None
            return self._finish(engine, s, cand[0], cand[1], Status.OK, t0, diag, known)
        # exact safeguard: the method's choice among the back end's command and the coarse
        # grid (so never worse than the best coarse candidate), then the exact polish
        j_nlp = pool.add([cand[0]], [cand[1]])[0]
        j = pool.select()
        diag["nlp_accepted"] = j == j_nlp
        if self.polish:
            j = self._polish(pool, window, j, diag, deadline)
        return self._finish(engine, s, float(pool.v[j]), float(pool.w[j]), Status.OK, t0, diag,
                            pool.row(j))

    def _fall_back(self, engine: Engine, s: Situation, window: Window, pool: _Pool,
                   deadline: float | None, t0: float, diag: dict[str, Any]) -> Command:
        """The back end failed: the dense grid (if time allows), else the best coarse one.

        ``diag["fallback"]`` says which answered (``"dense grid"`` or ``"coarse grid"``),
        ``diag["fallback_reason"]`` (set by the caller) why.
        """
        warm = pool.warm
        if engine.fallback is not engine.backend and (
                deadline is None or time.perf_counter() < deadline - self._grid_time):
            fb = engine.fallback.solve(Problem(s, window, warm))
            self._grid_time = max(0.5 * self._grid_time, fb.time)
            if fb.found:
                diag["fallback"] = "dense grid"
                return self._finish(engine, s, fb.v, fb.omega, Status.FALLBACK, t0, diag)
        diag["fallback"] = "coarse grid"
        return self._finish(engine, s, warm[0], warm[1], Status.FALLBACK, t0, diag,
                            pool.row(pool.i0))

    def _polish(self, pool: _Pool, window: Window, j: int, diag: dict[str, Any],
                deadline: float | None = None) -> int:
        """Exact compass search around the chosen command (docs/formulation.md, section 6).

        The smooth surrogate keeps the NLP a little away from the discontinuities
        of the exact clearance (grazing an obstacle point); optima often sit just
        there. Starting at the current choice, score exactly a star of steps
        h 2^-k (k = 0 .. POLISH_LEVELS - 1, h half a warm-grid cell) along the axes,
        the diagonals and the constant-curvature ray, and select over everything
        scored so far (the pool starts with the coarse grid and the back end's
        command: consistent even for the hierarchical stage tolerance, which is not
        transitive pairwise); repeat up to POLISH_ROUNDS times. Never worse than the
        starting choice.

        Returns:
            The pool index of the polished command.
        """
        hv = (window.v_hi - window.v_lo) / (2 * (self.warm_grid[0] - 1))
        hw = (window.w_hi - window.w_lo) / (2 * (self.warm_grid[1] - 1))
        scales = 0.5 ** np.arange(POLISH_LEVELS)
        moves = 0
        for _ in range(POLISH_ROUNDS):
            if deadline is not None and time.perf_counter() > deadline - self._round_time:
                diag["polish_cut"] = True
                break
            r0 = time.perf_counter()
            v0, w0 = float(pool.v[j]), float(pool.w[j])
            # axes, diagonals and the constant-curvature ray (same arc, other speed: the
            # clearance is unchanged along it, so ridges of the exact objective follow it)
            ray = w0 / max(v0, 1e-3) * hv / max(hw, 1e-12)
            dirs = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0], [1.0, 1.0],
                             [1.0, -1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, ray], [-1.0, -ray]])
            star = (scales[:, None, None] * dirs[None]).reshape(-1, 2) * np.array([hv, hw])
            pool.add(np.clip(v0 + star[:, 0], window.v_lo, window.v_hi),
                     np.clip(w0 + star[:, 1], window.w_lo, window.w_hi))
            k = pool.select()
            self._round_time = max(0.5 * self._round_time, time.perf_counter() - r0)
            if k < 0 or (pool.v[k] == v0 and pool.w[k] == w0):
                break
            j = k
            moves += 1
        diag["polish_moves"] = moves
        return j

    def _engine(self, alive: tuple[int, ...]) -> Engine:
        """The engine of a subset of surviving behaviours, built on first use and cached.

        The survivors' weight intervals and fixed weights are renormalised
        (:func:`mobo.control.faults.survivors`, docs/reliability.md).
        """
        engine = self._engines.get(alive)
        if engine is None:
            engine = self._engines[alive] = _build_engine(
                self._settings, survivors(self.all_behaviours, alive))
        return engine

    def _solve(self, backend: Backend, problem: Problem,
               deadline: float | None) -> tuple[BackendResult, bool]:
        """Run the back end, in a worker thread when there is a deadline.

        Returns:
            (result, late). ``late`` is True when the deadline passed first (the
            solve goes on in the background and its result is discarded; until it
            ends, later steps answer without the back end, also ``late``, with
            ``diagnostics["fallback_reason"]`` starting ``"busy"``). So at most one solve
            runs on a back end at any time: the next step skips the back end rather than
            start a second solve on the same solver objects, and :meth:`reset` waits for a
            late solve to end before it resets the back end.

        """
        def call() -> BackendResult:
            try:
                return backend.solve(problem)
            except Exception as e:  # noqa: BLE001 - a back end must never break step()
                return BackendResult(False, status=f"error: {type(e).__name__}: {e}")

        if deadline is None or backend.bounded:
            return call(), False
        if self._pending is not None and not self._pending.done():
            return BackendResult(False, status="busy with a late solve"), True
        if self._executor is None:
            self._executor = ThreadPoolExecutor(max_workers=1, thread_name_prefix="mobo-solve")
        fut = self._executor.submit(call)
        self._pending = fut
        try:
            return fut.result(timeout=max(0.0, deadline - time.perf_counter())), False
        except TimeoutError:
            return BackendResult(False, status="late"), True

    def _wait_for_late_solve(self) -> None:
        """Block until a late solve still running in the worker thread has ended."""
        pending, self._pending = self._pending, None
        if pending is not None:
            pending.result()  # call() never raises: a back end error is a result

    def _finish(self, engine: Engine, s: Situation, v: float, w: float, status: Status,
                t0: float, diag: dict[str, Any],
                known: tuple[np.ndarray, float] | None = None) -> Command:
        """The command: window and safety filter applied, exact scores, realised weights.

        ``known`` is the (scores, free distance [m]) of (v, omega) when it was scored
        exactly already (under the full engine: every behaviour, in order).
        """
        if not (math.isfinite(v) and math.isfinite(w)):
            v, w, status = 0.0, 0.0, Status.FAILED
        c, status = self._guard(s, v, w, status, diag, None if known is None else known[1])
        vc, wc = float(c.v[0]), float(c.omega[0])
        full = engine is self._full
        if known is not None and (vc, wc) == (v, w) and full:
            sc_all, free = known  # already scored exactly (the pool's row)
        else:
            sc_all, free = score(self.all_behaviours, c)[0], float(c.distance[0])
        active = [b.name for b in engine.behaviours]
        names = [b.name for b in self.all_behaviours]
        if full:
            sc = np.array(sc_all, dtype=float)  # every behaviour is active, in this order
        else:
            sc = np.array([sc_all[names.index(n)] for n in active])
        if status == Status.OK:
            status = engine.method.status(sc)
        wmap = ({} if status == Status.FAULTED else
                dict(zip(active, map(float, engine.method.weights(sc, s)), strict=True)))
        self._prev = (vc, wc)
        if self.recovery is not None:
            self.recovery.record(status)
        diag["free_distance"] = float(free)
        if self.faults is not None:
            diag.setdefault("alive", [names.index(n) for n in active])
            diag.setdefault("output_ok", True)
        elapsed = time.perf_counter() - t0
        if self.budget is not None:
            diag["over_budget"] = elapsed > self.budget
            self._reserve = _next_reserve(self._reserve, elapsed, self.budget)
        return Command(vc, wc, {n: wmap.get(n, 0.0) for n in names},
                       dict(zip(names, map(float, sc_all), strict=True)), status,
                       elapsed, diag)


def _as_pose(pose: ArrayLike | None) -> tuple[float, float, float] | None:
    """``Observation.pose`` as three finite floats, or ``None``; a ConfigError naming it."""
    if pose is None:
        return None
    arr = real_array("pose", pose).reshape(-1)
    if arr.shape != (3,) or not np.isfinite(arr).all():
        raise ConfigError("pose", f"must be 3 finite numbers (x [m], y [m], heading [rad]), "
                          f"got {pose!r}")
    return (float(arr[0]), float(arr[1]), float(arr[2]))


def _make_recovery(recovery: RecoverySettings | dict[str, Any] | None,
                   robot: RobotSpec) -> Recovery | None:
    """The controller's :class:`Recovery` for a robot that can back up, else ``None``."""
    if not robot.reverses:
        return None
    if recovery is None:
        recovery = RecoverySettings()
    elif isinstance(recovery, dict):
        try:
            recovery = RecoverySettings(**recovery)
        except TypeError as e:
            raise ConfigError("recovery", f"{e} (fields of RecoverySettings)") from e
    elif not isinstance(recovery, RecoverySettings):
        raise ConfigError("recovery", f"must be RecoverySettings, a dict or None, got "
                          f"{type(recovery).__name__}")
    return Recovery(recovery, robot.period)


def _check_window_center(window_center: str) -> str:
    """``window_center`` if it is ``"measured"`` or ``"command"``, else ConfigError."""
    if not isinstance(window_center, str) or window_center not in ("measured", "command"):
        raise ConfigError("window_center", f"must be 'measured' or 'command', got "
                          f"{window_center!r}")
    return window_center


#: Largest ``max_points`` accepted (the NLPs are built for that many point slots).
MAX_POINTS_LIMIT = 4096
#: Largest side of ``warm_grid`` and ``grid_shape`` (the candidates of one cycle grow with
#: its square).
MAX_GRID_SIDE = 1001


def _check_sizes(max_points: int, warm_grid: tuple[int, int],
                 grid_shape: tuple[int, int]) -> tuple[int, tuple[int, int], tuple[int, int]]:
    """(max_points, warm_grid, grid_shape) as ints, or a ConfigError naming the field.

    1 to MAX_POINTS_LIMIT points; grids of 2 to MAX_GRID_SIDE candidates per side.
    """
    points = integer("max_points", max_points, 1, MAX_POINTS_LIMIT)
    shapes = []
    for name, shape in (("warm_grid", warm_grid), ("grid_shape", grid_shape)):
        if not isinstance(shape, (tuple, list, np.ndarray)) or len(shape) != 2:
            raise ConfigError(name, f"must be two integers >= 2, got {shape!r}")
        shapes.append((integer(name, shape[0], 2, MAX_GRID_SIDE),
                       integer(name, shape[1], 2, MAX_GRID_SIDE)))
    return points, shapes[0], shapes[1]


def _check_name(field: str, name: Any) -> str:
    """A registry name (``method``, ``solver``) must be a string."""
    if not isinstance(name, str):
        raise ConfigError(field, f"must be a name (str), got {type(name).__name__} {name!r}")
    return name


def _check_options(field: str, options: Any) -> dict[str, Any]:
    """``method_options``/``solver_options`` as a dict with string keys (``None``: empty)."""
    if options is None:
        return {}
    if not isinstance(options, dict) or not all(isinstance(k, str) for k in options):
        raise ConfigError(field, f"must be a dict of name -> value, got {options!r}")
    return dict(options)


def _build_engine(settings: EngineSettings, behaviours: list[Behaviour]) -> Engine:
    """``settings.build(behaviours)``, method keyword errors as ConfigError.

    A method that refuses its keyword arguments raises a ConfigError naming
    ``method_options`` (not a raw TypeError).
    """
    try:
        return settings.build(behaviours)
    except TypeError as e:
        if settings.method_options and "argument" in str(e):
            raise ConfigError("method_options", f"{e} (options {sorted(settings.method_options)})"
                              ) from e
        raise


def _check_behaviours(behaviours: list[Behaviour] | None, robot: RobotSpec) -> list[Behaviour]:
    """The behaviours (default: the paper's three shaped for ``robot``), with unique names."""
    if behaviours is None:
        return defaults.behaviours(robot)
    if isinstance(behaviours, (str, bytes)) or not hasattr(behaviours, "__iter__"):
        raise ConfigError("behaviours", f"must be a list of Behaviour, got {behaviours!r}")
    out = list(behaviours)
    wrong = [type(b).__name__ for b in out if not isinstance(b, Behaviour)]
    if wrong or not out:
        raise ConfigError("behaviours", f"must be a non-empty list of Behaviour, got "
                          f"{wrong or 'an empty list'}")
    names = [b.name for b in out]
    if len(set(names)) != len(names):
        raise ConfigError("behaviours", f"names must be unique, got {names}")
    return out


def _inside_distance(radius: float, inside_margin: float | str | None,
                     safety_margin: float) -> float | None:
    """``radius + inside_margin`` [m] (``"derived"``: the derived margin; ``None``: off)."""
    if inside_margin is None:
        return None
    if isinstance(inside_margin, str):
        if inside_margin != "derived":
            raise ConfigError("inside_margin", f"must be a number [m], 'derived' or None, got "
                              f"{inside_margin!r}")
        return radius + defaults.inside_margin(safety_margin)
    return radius + positive("inside_margin", inside_margin, allow_zero=True)


def _check_arrival(arrival: bool) -> bool:
    """``arrival`` if it is True or False, else ConfigError."""
    if not isinstance(arrival, bool):
        raise ConfigError("arrival", f"must be True or False, got {arrival!r}")
    return arrival


def _check_fov(fov: float | None) -> float | None:
    """The field of view [rad] in (0, 2 pi], or ``None`` (all around)."""
    if fov is None:
        return None
    f = positive("fov", fov)
    if f > 2.0 * math.pi + 1e-9:
        raise ConfigError("fov", f"must be at most 2 pi rad (360 deg), got {fov!r}")
    return None if f >= 2.0 * math.pi - 1e-9 else f


def _geometry(robot: RobotSpec, footprint: Footprint | None,
              margin: float) -> tuple[Footprint | None, RobotSpec, SafetyFilter]:
    """The clearance geometry: (outline, geometry spec, safety filter).

    The outline is ``footprint`` inflated by the safety ``margin`` [m] (``None``: the disc);
    the geometry spec's radius is the robot's plus the margin, or the outline's circumscribed
    disc (the NLP back ends' conservative surrogate); the filter checks the outline (every
    returned command passes it, :mod:`mobo.control.safety`).

    Raises:
        ConfigError: ``footprint`` is not a Footprint.
    """
    if footprint is not None and not isinstance(footprint, Footprint):
        raise ConfigError("footprint", f"must be a Footprint (Disc, Polygon) or None, got "
                          f"{type(footprint).__name__}")
    outline = footprint.inflated(margin) if footprint is not None and margin > 0 else footprint
    spec = dataclasses.replace(robot, radius=robot.radius + margin if outline is None else
                               outline.circumradius)
    return outline, spec, SafetyFilter(spec, outline, margin=margin)


def _check_faults(faults: FaultModel | None) -> FaultModel | None:
    """``faults`` if it is a FaultModel or None, else ConfigError."""
    if faults is not None and not isinstance(faults, FaultModel):
        raise ConfigError("faults", f"must be a FaultModel, got {type(faults).__name__}")
    return faults


def _resolve_budget(budget: float | str | None, period: float) -> float | None:
    """The wall-time budget [s] of one step, or None (no deadline).

    ``"default"`` is :data:`DEFAULT_BUDGET` (read at the call: tests patch it), ``"auto"``
    half the control ``period`` [s].
    """
    if isinstance(budget, str) and budget == "default":
        budget = DEFAULT_BUDGET
    if isinstance(budget, str) and budget == "auto":
        return 0.5 * period
    if budget is None:
        return None
    if isinstance(budget, str):
        raise ConfigError("budget", f"must be a number [s], 'auto' or None, got {budget!r}")
    return positive("budget", budget)


def _next_reserve(reserve: float, elapsed: float, budget: float) -> float:
    """The budget's reserve [s] after a step of ``elapsed`` [s] (see :data:`RESERVE_DECAY`).

    An overrun adds itself to the reserve (at most :data:`RESERVE_MAX` of ``budget``); a step
    within the budget shrinks it by :data:`RESERVE_DECAY`. Only steps with a budget use it,
    so reproducible runs (``budget=None``) never see it.
    """
    if elapsed > budget:
        return min(reserve + (elapsed - budget), RESERVE_MAX * budget)
    return reserve * RESERVE_DECAY


def _kept_previous(method: Method, s: Situation, pv: float,
                   pw: float) -> tuple[np.ndarray, float] | None:
    """(scores, free distance [m]) of the previous command (pv, pw) if the method keeps it.

    The satisficing rule: score the previous command alone first. If the method keeps it,
    the coarse grid could not change the answer (the previous command is admissible, so
    the grid is not "blocked"), and 106 exact candidates are saved. (Every method that can
    keep it says so in ``may_keep_previous``.)
    """
    if not method.may_keep_previous:
        return None
    prev = Candidates([pv], [pw], s)
    sc_prev = score(method.behaviours, prev)
    if method.keeps_previous(sc_prev[0], bool(admissible(prev)[0])):
        return sc_prev[0], float(prev.distance[0])
    return None
