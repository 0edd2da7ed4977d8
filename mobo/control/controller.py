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

from mobo.control.backends import BACKENDS
from mobo.control.backends.base import Backend, BackendResult, Problem, exact_select, score
from mobo.control.behaviours import default_behaviours
from mobo.control.behaviours.base import Behaviour
from mobo.control.engine import Engine, EngineSettings
from mobo.control.faults import FaultModel, survivors
from mobo.control.geometry import arc_distance, arc_pose
from mobo.control.horizon import HorizonConfig, HorizonPlanner, check_horizon
from mobo.control.methods import METHODS
from mobo.control.methods.base import Method
from mobo.control.moving import prediction_horizon, swept_points
from mobo.control.safety import SafetyFilter, admissible
from mobo.control.situation import Candidates, Situation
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
)

__all__ = ["Command", "Controller", "FaultModel", "Observation", "RobotSpec", "STATUSES",
           "Status", "predict_frame"]


#: Default safety margin added to the robot radius in the clearance geometry [m].
DEFAULT_SAFETY_MARGIN = 0.0

#: Default wall-time budget of ``Controller.step``: ``"auto"`` (half the control period),
#: a number [s], or ``None`` (no deadline; the test suite sets this for reproducibility).
DEFAULT_BUDGET: float | str | None = "auto"

#: Exact polish of the NLP command: step scales per round and rounds.
POLISH_LEVELS = 7
POLISH_ROUNDS = 8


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
            ``"iwgp"`` (or any name registered in :data:`mobo.control.methods.METHODS`).
        solver: back end name: ``"ipopt"`` (default), ``"grid"``, or any registered in
            :data:`mobo.control.backends.BACKENDS`.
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
            ``hierarchical``, ``satisfice`` for ``iwgp``).
        solver_options: options passed through to the back end (e.g. IPOPT options).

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
        solver: str = "ipopt",
        *,
        behaviours: list[Behaviour] | None = None,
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
        if not isinstance(robot, RobotSpec):
            raise ConfigError("robot", f"must be a RobotSpec, got {type(robot).__name__}")
        self.robot = robot
        self.safety_margin = positive("safety_margin", safety_margin, allow_zero=True)
        # the disc the clearance geometry uses: the robot inflated by the safety margin
        self.geometry_spec = dataclasses.replace(robot, radius=robot.radius + self.safety_margin)
        #: the admissibility rule every returned command passes (mobo.control.safety)
        self.safety = SafetyFilter(self.geometry_spec, margin=self.safety_margin)
        self.sensing_range = positive("sensing_range", sensing_range)
        self.arrive_radius = positive("arrive_radius", arrive_radius, allow_zero=True)
        self.polish = bool(polish)
        self.window_center = _check_window_center(window_center)
        self._max_points, self.warm_grid, self._grid_shape = _check_sizes(max_points, warm_grid,
                                                                          grid_shape)
        self.all_behaviours = _check_behaviours(behaviours)
        self.method_name, self.solver_name = method, solver
        self._settings = EngineSettings(
            self.geometry_spec, self.sensing_range, self._max_points, self._grid_shape,
            METHODS.get(_check_name("method", method)),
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
        self._executor: ThreadPoolExecutor | None = None
        self._pending: Future[BackendResult] | None = None
        self._grid_time = 0.002  # running estimates used to respect the budget [s]
        self._round_time = 0.0002
        self.reset()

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
        """Start a new episode: forget the previous command, the plan and warm starts."""
        self._prev = (0.0, 0.0)
        self._wait_for_late_solve()
        if self._planner is not None:
            self._planner.reset()
        if self.faults is not None:
            self.faults.reset()
        for engine in self._engines.values():
            engine.backend.reset()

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
    def _situation(self, obs: Observation) -> tuple[Situation, int]:
        if not isinstance(obs, Observation):
            raise ConfigError("obs", f"must be an Observation, got {type(obs).__name__}")
        pts, vel, dropped = as_moving_points(obs.points, obs.point_velocities)
        goal = as_goal(obs.goal)
        v, omega = number("v", obs.v), number("omega", obs.omega)
        if vel is not None:  # moving points: their swept paths (mobo.control.moving)
            pts = swept_points(pts, vel, prediction_horizon(self.robot))
        if self.robot.dead_time > 0:
            pts, goal = predict_frame(pts, goal, self._prev[0], self._prev[1],
                                      self.robot.dead_time)
        s = Situation(pts, goal, v, omega, self._prev[0], self._prev[1],
                      self.geometry_spec, self.sensing_range, self.safety_margin)
        return s, dropped

    def _window(self, s: Situation) -> Window:
        """This cycle's dynamic window, around the measured or the previous command."""
        centre = (s.v, s.omega) if self.window_center == "measured" else self._prev
        return Window.around(self.robot, *centre)

    def _freest_turn(self, s: Situation, window: Window) -> float:
        """The window's turn rate [rad/s] toward the freest direction.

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
        return float(np.clip(w, window.w_lo, window.w_hi))

    def _blocked(self, s: Situation, window: Window) -> tuple[float, float]:
        """The best braking command (:meth:`SafetyFilter.brake`), turning toward the freest side.

        The safe commands of the window with the lowest speed (standing or turning in place
        where the robot can), then the turn rate closest to :meth:`_freest_turn`; if nothing is
        safe, the command with the most free arc beyond its stopping distance.
        """
        v, w, _ = self.safety.brake(s.points, window, self._freest_turn(s, window))
        return v, w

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
        vc, wc = self.safety.project(window, v, w)
        c = (Candidates.scored([vc], [wc], s, [free]) if free is not None and (vc, wc) == (v, w)
             else Candidates([vc], [wc], s))
        if bool(self.safety.admissible(c)[0]):
            diag["safety"] = "passed"
            return c, status
        bv, bw, ok = self.safety.brake(s.points, window, self._freest_turn(s, window))
        diag.update(safety="braked", rejected=(vc, wc), brake_safe=ok)
        keep = status in (Status.ARRIVED, Status.FAULTED, Status.FAILED)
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
        s, dropped = self._situation(obs)
        engine = self._full
        if self.faults is not None:
            alive = self.faults.draw(len(self.all_behaviours))
            if len(alive) < max(self.faults.k, 1):
                v, w = self._blocked(s, self._window(s))
                return self._finish(engine, s, v, w, Status.FAULTED, t0,
                                    {"dropped_points": dropped, "alive": list(alive),
                                     "output_ok": False})
            engine = self._engine(alive)
        window = self._window(s)
        diag: dict[str, Any] = {"dropped_points": dropped, "points": int(s.points.shape[0]),
                                "solver": self.solver_name}
        if s.goal_distance <= self.arrive_radius:
            v, w = window.clip(0.0, 0.0)
            return self._finish(engine, s, v, w, Status.ARRIVED, t0, diag)
        pv, pw = window.clip(*self._prev)
        kept = _kept_previous(engine.method, s, pv, pw)
        if kept is not None:
            return self._finish(engine, s, pv, pw, Status.SATISFICED, t0, diag, kept)
        # exact coarse grid: warm start, admissibility check and the NLP's safeguard
        vg, wg = window.grid(*self.warm_grid, (pv,), (pw,))
        i0, cands, scores, ok = exact_select(engine.method, s, vg, wg)
        if i0 < 0 or not (ok & (cands.v > 0.0)).any():
            # nothing admissible, or only standing and turning in place: stuck, not pushing
            v, w = self._blocked(s, window)
            return self._finish(engine, s, v, w, Status.BLOCKED, t0, diag)
        pool = _Pool(engine.method, s, cands, scores, ok, i0)
        deadline = None if self.budget is None else t0 + self.budget
        if self._planner is not None:
            planned = self._planner.plan(s, window, pool.warm, deadline, diag, engine.method)
            if planned is not None:
                return self._finish(engine, s, planned[0], planned[1], Status.OK, t0, diag)
            # no plan: fall through to the one-step decision
        return self._decide(engine, s, window, pool, deadline, t0, diag)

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
        diag["free_distance"] = float(free)
        if self.faults is not None:
            diag.setdefault("alive", [names.index(n) for n in active])
            diag.setdefault("output_ok", True)
        elapsed = time.perf_counter() - t0
        if self.budget is not None:
            diag["over_budget"] = elapsed > self.budget
        return Command(vc, wc, {n: wmap.get(n, 0.0) for n in names},
                       dict(zip(names, map(float, sc_all), strict=True)), status,
                       elapsed, diag)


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


def _check_behaviours(behaviours: list[Behaviour] | None) -> list[Behaviour]:
    """The behaviours (default: the paper's three), with unique names."""
    if behaviours is None:
        return default_behaviours()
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
