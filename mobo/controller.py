"""The controller API: RobotSpec, Observation, Command and Controller.

Everything here is in SI units: metres, seconds, radians, robot frame (x forward, y left).
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import math
import time
import types
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mobo.exceptions import ConfigError
from mobo.geometry import arc_distance, arc_pose


def _positive(name: str, value: float, allow_zero: bool = False) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError) as e:
        raise ConfigError(name, f"must be a number, got {value!r}") from e
    if not math.isfinite(x):
        raise ConfigError(name, f"must be finite, got {value!r}")
    if x < 0 or (x == 0 and not allow_zero):
        raise ConfigError(name, f"must be {'>= 0' if allow_zero else '> 0'}, got {value!r}")
    return x


@dataclass(frozen=True)
class RobotSpec:
    """Kinematic limits of a differential-drive-like robot seen as a disc.

    Args:
        radius: disc radius [m].
        v_max: largest forward speed [m/s] (speeds are in [0, v_max]).
        omega_max: largest turn rate magnitude [rad/s].
        accel_max: linear acceleration limit [m/s^2] (dynamic window).
        alpha_max: angular acceleration limit [rad/s^2] (dynamic window).
        period: control period T [s].
        brake_max: braking deceleration used for admissibility [m/s^2];
            ``None`` means ``accel_max``.
        min_turn_radius: tightest turn radius v / |omega| the robot can follow [m];
            ``None`` or 0 (default): it can turn on the spot. A snake cannot: its gait
            turns only while it travels, so a command tighter than this is not admissible
            (``|omega| <= v / min_turn_radius``) and the controller never issues one.
        dead_time: time between a command and its effect on the motion [s] (>= 0; a
            gait's turn-rate lag). The controller plans from the pose predicted that far
            ahead along the previous command (points and goal are re-expressed in that
            frame, a Smith-predictor-style compensation, docs/formulation.md section 6);
            0 (default) plans from the current pose.

    """

    radius: float
    v_max: float
    omega_max: float
    accel_max: float
    alpha_max: float
    period: float = 0.05
    brake_max: float | None = None
    min_turn_radius: float | None = None
    dead_time: float = 0.0

    def __post_init__(self) -> None:
        for name in ("radius", "v_max", "omega_max", "accel_max", "alpha_max", "period"):
            object.__setattr__(self, name, _positive(name, getattr(self, name)))
        if self.brake_max is not None:
            object.__setattr__(self, "brake_max", _positive("brake_max", self.brake_max))
        if self.min_turn_radius is not None:
            r = _positive("min_turn_radius", self.min_turn_radius, allow_zero=True)
            object.__setattr__(self, "min_turn_radius", r if r > 0 else None)
        object.__setattr__(self, "dead_time", _positive("dead_time", self.dead_time,
                                                        allow_zero=True))

    def turn_limit(self, v: float) -> float:
        """Largest |omega| [rad/s] at speed ``v`` [m/s]: ``v / min_turn_radius`` if smaller."""
        if self.min_turn_radius is None:
            return self.omega_max
        return min(self.omega_max, max(0.0, v) / self.min_turn_radius)

    @property
    def a_brake(self) -> float:
        """Braking deceleration for the admissibility test [m/s^2]."""
        return self.brake_max if self.brake_max is not None else self.accel_max


@dataclass(frozen=True)
class Observation:
    """What the controller sees in one cycle, in the robot frame.

    Args:
        points: obstacle points, shape (M, 2) [m]; M = 0 is free space. Non-finite
            rows are dropped by the controller (and counted in the diagnostics).
        goal: goal position (2,) [m] in the robot frame.
        v: current forward speed [m/s].
        omega: current turn rate [rad/s].

    """

    points: Any
    goal: Any
    v: float = 0.0
    omega: float = 0.0


@dataclass(frozen=True)
class Command:
    """The controller's decision for one cycle.

    Attributes:
        v: commanded forward speed [m/s], always finite and in [0, v_max].
        omega: commanded turn rate [rad/s], always finite and in [-omega_max, omega_max].
        weights: realised weight of each behaviour (name -> weight).
        scores: exact behaviour values of the chosen command (name -> [0, 1]).
        status: ``"ok"``, ``"satisficed"``, ``"arrived"``, ``"blocked"``, ``"fallback"``,
            ``"late"``, ``"failed"`` (see docs/formulation.md).
        solve_time: wall time spent in ``step`` [s].
        diagnostics: extra information (dropped points, iterations, back end, ...).

    """

    v: float
    omega: float
    weights: dict[str, float] = field(default_factory=dict)
    scores: dict[str, float] = field(default_factory=dict)
    status: str = "ok"
    solve_time: float = 0.0
    diagnostics: dict[str, Any] = field(default_factory=dict)


def as_points(points: Any) -> tuple[np.ndarray, int]:
    """Validate obstacle points: return the finite (M, 2) float array and the dropped count."""
    arr = np.asarray(points, dtype=float) if points is not None else np.zeros((0, 2))
    if arr.size == 0:
        return np.zeros((0, 2)), 0
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ConfigError("points", f"must have shape (M, 2), got {arr.shape}")
    ok = np.isfinite(arr).all(axis=1)
    return np.ascontiguousarray(arr[ok]), int((~ok).sum())


#: Default safety margin added to the robot radius in the clearance geometry [m].
DEFAULT_SAFETY_MARGIN = 0.0

#: Default wall-time budget of ``Controller.step``: ``"auto"`` (half the control period),
#: a number [s], or ``None`` (no deadline; the test suite sets this for reproducibility).
DEFAULT_BUDGET: float | str | None = "auto"

#: Exact polish of the NLP command: step scales per round and rounds.
POLISH_LEVELS = 7
POLISH_ROUNDS = 8

@dataclass
class FaultModel:
    """Behaviour-output faults for reliability studies (paper section 4, docs/reliability.md).

    Each cycle, behaviour i's output survives with probability ``p[i]``
    (independently, from a seeded generator); the system output succeeds when at
    least ``k`` survive.

    Args:
        p: survival probability per behaviour (sequence in the controller's behaviour
            order) or one number for all.
        k: fewest surviving behaviours for a successful system output.
        seed: seed of the fault generator (re-seeded by ``Controller.reset``).
    """

    p: Any
    k: int = 2
    seed: int = 0

    def __post_init__(self) -> None:
        arr = np.atleast_1d(np.asarray(self.p, dtype=float))
        if arr.ndim != 1 or not np.all((arr >= 0) & (arr <= 1)):
            raise ConfigError("faults.p", f"must be probabilities in [0, 1], got {self.p!r}")
        if isinstance(self.k, bool) or int(self.k) != self.k or self.k < 0:
            raise ConfigError("faults.k", f"must be an integer >= 0, got {self.k!r}")
        self._p = arr
        self.reset()

    def reset(self) -> None:
        """Restart the fault sequence from the seed."""
        self._rng = np.random.default_rng(self.seed)

    def draw(self, n: int) -> tuple[int, ...]:
        """Indices of the behaviours whose output survives this cycle."""
        p = np.broadcast_to(self._p, (n,)) if self._p.size == 1 else self._p
        if p.size != n:
            raise ConfigError("faults.p", f"has {p.size} entries for {n} behaviours")
        return tuple(int(i) for i in np.flatnonzero(self._rng.random(n) < p))


@functools.cache
def _late() -> Any:
    """Names from modules that import this one, bound once, on first use.

    mobo.situation, mobo.window and mobo.backends.base import :class:`RobotSpec` from here,
    so they cannot be imported at the top; an ``import`` statement in :meth:`Controller.step`
    would cost about a microsecond each, every cycle.
    """
    from mobo.backends.base import BackendResult, Problem, exact_select, score
    from mobo.situation import Candidates, Situation
    from mobo.window import Window, admissible

    return types.SimpleNamespace(
        BackendResult=BackendResult, Problem=Problem, exact_select=exact_select, score=score,
        Candidates=Candidates, Situation=Situation, Window=Window, admissible=admissible)


#: Statuses a command can carry (see docs/formulation.md, section 7).
STATUSES = ("ok", "satisficed", "arrived", "blocked", "fallback", "late", "faulted", "failed")


class _Pool:
    """Exactly scored candidate commands of one cycle, for the safeguard and the polish."""

    def __init__(self, method: Any, situation: Any, cands: Any, scores: np.ndarray,
                 ok: np.ndarray) -> None:
        self.method, self.situation = method, situation
        self.v, self.w = cands.v, cands.omega
        self.scores, self.ok, self.dist = scores, ok, cands.distance

    def add(self, v: Any, w: Any) -> np.ndarray:
        """Score more candidates exactly; returns their pool indices."""
        from mobo.backends.base import score
        from mobo.situation import Candidates
        from mobo.window import admissible

        c = Candidates(v, w, self.situation)
        n0 = self.v.size
        self.v, self.w = np.concatenate([self.v, c.v]), np.concatenate([self.w, c.omega])
        self.scores = np.concatenate([self.scores, score(self.method.behaviours, c)])
        self.ok = np.concatenate([self.ok, admissible(c)])
        self.dist = np.concatenate([self.dist, c.distance])
        return np.arange(n0, self.v.size)

    def select(self) -> int:
        """The method's choice over the whole pool (-1 if nothing is admissible)."""
        from mobo.situation import Candidates

        return self.method.select(self.scores, self.ok, Candidates(self.v, self.w,
                                                                   self.situation))

    def row(self, j: int) -> tuple[np.ndarray, float]:
        """(scores, free distance) of pool entry ``j``."""
        return self.scores[j], float(self.dist[j])


def predict_frame(points: np.ndarray, goal: np.ndarray, v: float, omega: float,
                  dead_time: float) -> tuple[np.ndarray, np.ndarray]:
    """Points (M, 2) and goal (2,) in the robot frame ``dead_time`` [s] ahead.

    The robot is assumed to keep the command (v [m/s], omega [rad/s]) it is executing
    (:func:`mobo.geometry.arc_pose`); what it will see from there is what a command
    issued now acts on when the plant lags by ``dead_time``.
    """
    x, y, th = (float(a) for a in arc_pose(max(float(v), 0.0), float(omega), dead_time))
    c, s = math.cos(th), math.sin(th)
    p = np.asarray(points, float).reshape(-1, 2)
    dx, dy = p[:, 0] - x, p[:, 1] - y
    moved = np.column_stack((c * dx + s * dy, -s * dx + c * dy))
    gx, gy = float(goal[0]) - x, float(goal[1]) - y
    return moved, np.array([c * gx + s * gy, -s * gx + c * gy])


class Controller:
    """Multi-objective behaviour-fusion controller: one :meth:`step` per control period.

    Args:
        robot: the robot's limits.
        method: decision method name: ``"weighted"``, ``"hierarchical"``, ``"goal"``,
            ``"iwgp"`` (or any name registered in :data:`mobo.methods.METHODS`).
        solver: back end name: ``"ipopt"`` (default), ``"grid"``, or any registered in
            :data:`mobo.backends.BACKENDS`.
        behaviours: behaviour instances (default: the paper's forward, heading, clearance).
        sensing_range: clearance range L [m] (default 0.8, the paper's infrared range).
        max_points: obstacle points the NLP is built for; the nearest are kept (default 64).
        warm_grid: (nv, nw) of the coarse exact grid that warm-starts the NLP (default
            (7, 15)); the NLP searches one cell of it around the best candidate (a trust
            region), see docs/formulation.md, section 6.
        grid_shape: (nv, nw) of the dense grid back end (default (21, 31)).
        arrive_radius: goal distance [m] below which the controller stops with status
            ``"arrived"`` (default 0.05).
        polish: refine the NLP command by an exact compass search (default True).
        safety_margin: added to ``robot.radius`` in the clearance and admissibility
            geometry [m] (default :data:`DEFAULT_SAFETY_MARGIN`); the paper uses the bare
            radius, which lets arcs graze obstacles within sensor noise.
        window_center: ``"measured"`` (default: the dynamic window is centred on the
            observed v, omega, as in the dynamic window approach) or ``"command"``
            (centred on the previous command; for plants whose measured velocity lags,
            e.g. the snake's gait-cycle average).
        budget: wall-time budget of one ``step`` [s]; ``"auto"`` is half the control
            period; the default is :data:`DEFAULT_BUDGET` (``"auto"``); ``None`` disables
            it (reproducible runs: the closed loop uses ``None``). With a budget the back
            end runs in a worker thread and ``step`` returns the best exact candidate
            found so far, status ``"late"``, when the back end has not answered in time;
            the polish stops early.
        faults: a :class:`FaultModel`: each cycle each behaviour's output is lost with
            probability 1 - p_i; the method fuses the survivors (weight intervals
            renormalised); fewer than k survivors is a failed output and the safe
            action (status ``"faulted"``). ``None`` (default): no faults.
        horizon: prediction horizon N in control periods (default 1, the paper's method).
            With N > 1 the controller plans N piecewise-constant commands with unicycle
            dynamics and applies the first (receding horizon; :mod:`mobo.horizon`).
        method_options: keyword arguments of the method (e.g. ``tolerance`` for
            ``hierarchical``, ``satisfice`` for ``iwgp``).
        solver_options: options passed through to the back end (e.g. IPOPT options).

    Raises:
        UnknownNameError: an unknown method or solver name (with "did you mean").
        MissingDependency: a known back end whose optional package is missing.

    """

    def __init__(
        self,
        robot: RobotSpec,
        method: str = "iwgp",
        solver: str = "ipopt",
        *,
        behaviours: list[Any] | None = None,
        sensing_range: float = 0.8,
        max_points: int = 64,
        warm_grid: tuple[int, int] = (7, 15),
        grid_shape: tuple[int, int] = (21, 31),
        arrive_radius: float = 0.05,
        polish: bool = True,
        window_center: str = "measured",
        safety_margin: float = DEFAULT_SAFETY_MARGIN,
        budget: float | str | None = "default",
        faults: FaultModel | None = None,
        horizon: int = 1,
        method_options: dict[str, Any] | None = None,
        solver_options: dict[str, Any] | None = None,
    ) -> None:
        from mobo.backends import BACKENDS, BackendConfig
        from mobo.behaviours import default_behaviours
        from mobo.methods import METHODS

        if not isinstance(robot, RobotSpec):
            raise ConfigError("robot", f"must be a RobotSpec, got {type(robot).__name__}")
        self.robot = robot
        self.safety_margin = _positive("safety_margin", safety_margin, allow_zero=True)
        # the disc the clearance geometry uses: the robot inflated by the safety margin
        self.geometry_spec = dataclasses.replace(robot, radius=robot.radius + self.safety_margin)
        self.sensing_range = _positive("sensing_range", sensing_range)
        self.arrive_radius = _positive("arrive_radius", arrive_radius, allow_zero=True)
        self.polish = bool(polish)
        if window_center not in ("measured", "command"):
            raise ConfigError("window_center", f"must be 'measured' or 'command', got "
                              f"{window_center!r}")
        self.window_center = window_center
        if int(max_points) < 1:
            raise ConfigError("max_points", f"must be >= 1, got {max_points}")
        for name, shape in (("warm_grid", warm_grid), ("grid_shape", grid_shape)):
            if len(shape) != 2 or min(int(shape[0]), int(shape[1])) < 2:
                raise ConfigError(name, f"must be two integers >= 2, got {shape}")
        self.behaviours = list(behaviours) if behaviours is not None else default_behaviours()
        names = [b.name for b in self.behaviours]
        if len(set(names)) != len(names):
            raise ConfigError("behaviours", f"names must be unique, got {names}")
        self.all_behaviours = list(self.behaviours)
        # the list object of the full engine: while ``self.behaviours is`` it, every behaviour
        # is active in ``all_behaviours`` order, so a score row of the method applies as is
        self._full_behaviours = self.behaviours
        self.method_name = method
        self._method_options = dict(method_options or {})
        self.method = METHODS.get(method)(self.behaviours, **self._method_options)
        self.solver_name = solver
        self._factory = BACKENDS.get(solver)
        self.warm_grid = (int(warm_grid[0]), int(warm_grid[1]))
        self._max_points = int(max_points)
        self._grid_shape = (int(grid_shape[0]), int(grid_shape[1]))
        self._solver_options = dict(solver_options or {})
        self.config = BackendConfig(
            self.geometry_spec, self.method, self.sensing_range, self._max_points,
            self._grid_shape, self._solver_options,
        )
        self.backend = self._factory(self.config)
        self._fallback = BACKENDS.get("grid")(self.config) if solver != "grid" else self.backend
        full = tuple(range(len(self.behaviours)))
        self._engines = {full: (self.behaviours, self.method, self.backend, self._fallback)}
        if faults is not None and not isinstance(faults, FaultModel):
            raise ConfigError("faults", f"must be a FaultModel, got {type(faults).__name__}")
        self.faults = faults
        if isinstance(horizon, bool) or int(horizon) != horizon or int(horizon) < 1:
            raise ConfigError("horizon", f"must be an integer >= 1, got {horizon!r}")
        self.horizon = int(horizon)
        self._planner: Any = None
        if budget == "default":
            budget = DEFAULT_BUDGET
        if budget == "auto":
            budget = 0.5 * robot.period
        self.budget = None if budget is None else _positive("budget", budget)
        self._executor: Any = None
        self._pending: Any = None
        self._grid_time = 0.002  # running estimates used to respect the budget [s]
        self._round_time = 0.0002
        self.reset()

    def reset(self) -> None:
        """Start a new episode: forget the previous command and warm starts."""
        self._prev = (0.0, 0.0)
        self._pending = None
        if getattr(self, "_planner", None) is not None:
            self._planner.reset()
        if getattr(self, "faults", None) is not None:
            self.faults.reset()
        self.backend.reset()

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
    def _situation(self, obs: Observation) -> tuple[Any, int]:
        Situation = _late().Situation  # noqa: N806 - the class

        pts, dropped = as_points(obs.points)
        goal = np.asarray(obs.goal, dtype=float).reshape(-1)
        if goal.shape != (2,) or not np.isfinite(goal).all():
            raise ConfigError("goal", f"must be 2 finite numbers [m], got {obs.goal!r}")
        for name in ("v", "omega"):
            val = getattr(obs, name)
            if not isinstance(val, (int, float, np.floating, np.integer)) or not math.isfinite(val):
                raise ConfigError(name, f"must be a finite number, got {val!r}")
        if self.robot.dead_time > 0:
            pts, goal = predict_frame(pts, goal, self._prev[0], self._prev[1],
                                      self.robot.dead_time)
        s = Situation(pts, goal, float(obs.v), float(obs.omega), self._prev[0], self._prev[1],
                      self.geometry_spec, self.sensing_range)
        return s, dropped

    def _blocked(self, s: Any, window: Any) -> tuple[float, float]:
        """Decelerate as hard as allowed and turn toward the freest direction.

        The freest direction is the heading (of 36 around the robot) along which
        the disc could travel furthest in a straight line; ties go to the smallest
        turn. The turn rate is the window's extreme toward it.
        """
        headings = np.linspace(-np.pi, np.pi, 37)[:-1]
        c, sn = np.cos(headings), np.sin(headings)
        px, py = s.points[:, 0], s.points[:, 1]
        free = np.array([
            arc_distance(1.0, 0.0, np.column_stack((ci * px + si * py, -si * px + ci * py)),
                         self.geometry_spec.radius, self.sensing_range)
            for ci, si in zip(c, sn, strict=True)
        ])
        best = headings[np.lexsort((np.abs(headings), -np.round(free, 6)))[0]]
        w = window.w_hi if best > 0 else window.w_lo if best < 0 else 0.0
        # (_finish then applies the turn limit of a robot that cannot turn on the spot)
        return window.v_lo, float(np.clip(w, window.w_lo, window.w_hi))

    def step(self, obs: Observation) -> Command:
        """Decide the command for one control period.

        Args:
            obs: obstacle points, goal and measured velocity in the robot frame [m, m/s, rad/s].

        Returns:
            The command; always finite and inside the limits. Solver failures never
            raise: the chain is back end -> dense grid -> best coarse candidate (status
            ``"fallback"``); past the budget the best candidate so far (``"late"``);
            nothing admissible: braking toward the freest direction (``"blocked"``).

        Raises:
            ConfigError: the observation is malformed (non-finite goal or velocity, wrong shape).

        """
        lz = _late()
        Problem, exact_select, score = lz.Problem, lz.exact_select, lz.score  # noqa: N806
        Candidates, Window, admissible = lz.Candidates, lz.Window, lz.admissible  # noqa: N806

        t0 = time.perf_counter()
        s, dropped = self._situation(obs)
        spec = self.robot
        if self.faults is not None:
            alive = self.faults.draw(len(self.all_behaviours))
            if len(alive) < max(self.faults.k, 1):
                centre = (s.v, s.omega) if self.window_center == "measured" else self._prev
                win = Window.around(spec, *centre)
                v, w = self._blocked(s, win)
                return self._finish(s, v, w, "faulted", t0,
                                    {"dropped_points": dropped, "alive": list(alive),
                                     "output_ok": False})
            self.behaviours, self.method, self.backend, self._fallback = self._engine(alive)
        centre = (s.v, s.omega) if self.window_center == "measured" else self._prev
        window = Window.around(spec, *centre)
        diag: dict[str, Any] = {"dropped_points": dropped, "points": int(s.points.shape[0]),
                                "solver": self.solver_name}
        if s.goal_distance <= self.arrive_radius:
            v, w = window.clip(0.0, 0.0)
            return self._finish(s, v, w, "arrived", t0, diag)
        pv, pw = window.clip(*self._prev)
        if self.method.may_keep_previous:
            # satisficing rule: score the previous command alone first. If the method keeps
            # it, the coarse grid could not change the answer (the previous command is
            # admissible, so the grid is not "blocked"), and 106 exact candidates are saved.
            # (Every method that can keep it says so in may_keep_previous.)
            prev = Candidates([pv], [pw], s)
            sc_prev = score(self.method.behaviours, prev)
            if self.method.keeps_previous(sc_prev[0], bool(admissible(prev)[0])):
                return self._finish(s, pv, pw, "satisficed", t0, diag,
                                    (sc_prev[0], float(prev.distance[0])))
        # exact coarse grid: warm start, admissibility check and the NLP's safeguard
        vg, wg = window.grid(*self.warm_grid, (pv,), (pw,))
        i0, cands, scores, ok = exact_select(self.method, s, vg, wg)
        if i0 < 0:
            v, w = self._blocked(s, window)
            return self._finish(s, v, w, "blocked", t0, diag)
        pool = _Pool(self.method, s, cands, scores, ok)
        warm = (float(vg[i0]), float(wg[i0]))
        deadline = None if self.budget is None else t0 + self.budget
        if self.horizon > 1:
            if self._planner is None:
                from mobo.horizon import HorizonPlanner

                self._planner = HorizonPlanner(self, self.horizon)
            planned = self._planner.plan(s, window, warm, deadline, diag)
            if planned is not None:
                return self._finish(s, planned[0], planned[1], "ok", t0, diag)
            # no plan: fall through to the one-step decision
        trust = ((window.v_hi - window.v_lo) / (self.warm_grid[0] - 1),
                 (window.w_hi - window.w_lo) / (self.warm_grid[1] - 1))
        res, late = self._solve(Problem(s, window, warm, trust), deadline)
        diag.update(res.info)
        diag.update(iterations=res.iterations, backend_status=res.status,
                    backend_time=res.time, converged=bool(res.info.get("converged", res.found)))
        if late:
            # the back end did not answer in time: the best exact candidate found so far
            return self._finish(s, warm[0], warm[1], "late", t0, diag, pool.row(i0))
        if not (res.found and math.isfinite(res.v) and math.isfinite(res.omega)):
            # fallback chain: back end -> dense grid (if time allows) -> best coarse candidate
            if self._fallback is not self.backend and (deadline is None or time.perf_counter()
                                                         < deadline - self._grid_time):
                fb = self._fallback.solve(Problem(s, window, warm))
                self._grid_time = max(0.5 * self._grid_time, fb.time)
                if fb.found:
                    return self._finish(s, fb.v, fb.omega, "fallback", t0, diag)
            return self._finish(s, warm[0], warm[1], "fallback", t0, diag, pool.row(i0))
        cand = window.clip(res.v, res.omega)
        if self.solver_name == "grid":
            # the grid scored its answer exactly: reuse the scores unless the window clipped it
            known = res.exact if res.exact is not None and cand == (res.v, res.omega) else None
            return self._finish(s, cand[0], cand[1], "ok", t0, diag, known)
        # exact safeguard: the method's choice among the back end's command and the coarse
        # grid (so never worse than the best coarse candidate), then the exact polish
        j_nlp = pool.add([cand[0]], [cand[1]])[0]
        j = pool.select()
        diag["nlp_accepted"] = j == j_nlp
        if self.polish:
            j = self._polish(pool, window, j, diag, deadline)
        return self._finish(s, float(pool.v[j]), float(pool.w[j]), "ok", t0, diag, pool.row(j))

    def _polish(self, pool: _Pool, window: Any, j: int, diag: dict[str, Any],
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

    def _engine(self, alive: tuple[int, ...]) -> tuple[Any, Any, Any, Any]:
        """(behaviours, method, back end, fallback) for a subset of surviving behaviours.

        Built on first use and cached. The survivors' weight intervals and fixed
        weights are renormalised (docs/reliability.md): if the upper bounds sum below 1
        they are scaled up to sum to 1, if the lower bounds sum above 1 they are scaled
        down; fixed weights are divided by their sum and projected onto the new
        polytope {lo <= w <= hi, sum w = 1}.
        """
        if alive in self._engines:
            return self._engines[alive]
        from mobo.backends import BACKENDS, BackendConfig

        sub = [copy.copy(self.all_behaviours[i]) for i in alive]
        lo = np.array([b.interval[0] for b in sub])
        hi = np.array([b.interval[1] for b in sub])
        w = np.array([b.weight for b in sub])
        if hi.sum() < 1.0:
            hi = hi / hi.sum()
        if lo.sum() > 1.0:
            lo = lo / lo.sum()
        w = w / w.sum() if w.sum() > 0 else np.full(len(sub), 1.0 / len(sub))
        # Euclidean projection onto {lo <= w <= hi, sum w = 1}: clip(w + tau), tau by bisection
        a, b_ = -2.0, 2.0
        for _ in range(100):
            tau = 0.5 * (a + b_)
            a, b_ = (tau, b_) if np.clip(w + tau, lo, hi).sum() < 1.0 else (a, tau)
        w = np.clip(w + 0.5 * (a + b_), lo, hi)
        for b, lo_i, hi_i, w_i in zip(sub, lo, hi, w, strict=True):
            b.interval = (float(lo_i), float(max(hi_i, lo_i)))
            b.weight = float(w_i)
        from mobo.methods import METHODS

        method = METHODS.get(self.method_name)(sub, **self._method_options)
        config = BackendConfig(self.geometry_spec, method, self.sensing_range, self._max_points,
                               self._grid_shape, self._solver_options)
        backend = self._factory(config)
        fallback = BACKENDS.get("grid")(config) if self.solver_name != "grid" else backend
        self._engines[alive] = (sub, method, backend, fallback)
        return self._engines[alive]

    def _solve(self, problem: Any, deadline: float | None) -> tuple[Any, bool]:
        """Run the back end, in a worker thread when there is a deadline.

        Returns:
            (result, late). ``late`` is True when the deadline passed first (the
            solve goes on in the background and its result is discarded; until it
            ends, later steps answer without the back end, also ``late``).

        """
        BackendResult = _late().BackendResult  # noqa: N806 - the class

        def call() -> Any:
            try:
                return self.backend.solve(problem)
            except Exception as e:  # noqa: BLE001 - a back end must never break step()
                return BackendResult(False, status=f"error: {type(e).__name__}: {e}")

        if deadline is None or getattr(self.backend, "bounded", False):
            return call(), False
        if self._pending is not None and not self._pending.done():
            return BackendResult(False, status="busy with a late solve"), True
        if self._executor is None:
            from concurrent.futures import ThreadPoolExecutor

            self._executor = ThreadPoolExecutor(max_workers=1, thread_name_prefix="mobo-solve")
        fut = self._executor.submit(call)
        self._pending = fut
        try:
            return fut.result(timeout=max(0.0, deadline - time.perf_counter())), False
        except TimeoutError:
            return BackendResult(False, status="late"), True

    def _finish(self, s: Any, v: float, w: float, status: str, t0: float,
                diag: dict[str, Any],
                known: tuple[np.ndarray, float] | None = None) -> Command:
        lz = _late()

        spec = self.robot
        if not (math.isfinite(v) and math.isfinite(w)):
            v, w, status = 0.0, 0.0, "failed"
        vc = float(min(max(v, 0.0), spec.v_max))
        lim = spec.turn_limit(vc)  # v / min_turn_radius for a robot that must move to turn
        wc = float(min(max(w, -lim), lim))
        if known is not None and (vc, wc) == (v, w) and self.behaviours is self._full_behaviours:
            sc_all, free = known  # already scored exactly (the pool's row)
        else:
            c = lz.Candidates([vc], [wc], s)
            sc_all, free = lz.score(self.all_behaviours, c)[0], float(c.distance[0])
        v, w = vc, wc
        active = [b.name for b in self.behaviours]
        names = [b.name for b in self.all_behaviours]
        if self.behaviours is self._full_behaviours:
            sc = np.array(sc_all, dtype=float)  # every behaviour is active, in this order
        else:
            sc = np.array([sc_all[names.index(n)] for n in active])
        if status == "ok" and self.method_name == "iwgp" and getattr(self.method, "satisfice",
                                                                     False):
            if bool((sc >= self.method.g - 1e-9).all()):
                status = "satisficed"
        wmap = dict(zip(active, map(float, self.method.weights(sc, s)), strict=True))
        if status == "faulted":
            wmap = {}
        self._prev = (v, w)
        diag["free_distance"] = float(free)
        if self.faults is not None:
            diag.setdefault("alive", [names.index(n) for n in active])
            diag.setdefault("output_ok", True)
        return Command(v, w, {n: wmap.get(n, 0.0) for n in names},
                       dict(zip(names, map(float, sc_all), strict=True)), status,
                       time.perf_counter() - t0, diag)
