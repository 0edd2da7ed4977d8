"""What the classical peers share: the observation check, the safety net and the braking fallback.

The peers (:mod:`mobo.control.peers.dwa`, :mod:`mobo.control.peers.vfh`) are comparison
controllers with the interface of :class:`~mobo.control.controller.Controller`
(``reset()``, ``step(Observation) -> Command``) but their own decision rule. This module holds
what both need and neither paper specifies:

- the observation as the controller reads it (finite points, goal, measured velocity; the
  dead-time prediction of :func:`~mobo.control.controller.predict_frame`);
- the **safety net** (issue 12): the controller's rule, :mod:`mobo.control.safety`, for the
  disc of radius ``robot.radius + safety_margin``: a command is *safe* when its exact free arc
  is at least ``v T + v^2 / (2 a_brake)`` (executing it for one period and then braking along
  the same arc never reaches a known point) and its turn is followable;
- the **braking fallback**: when the peer's choice is not safe, the best braking command of the
  dynamic window (:func:`brake_command`), status ``blocked``.

Every command a peer returns is finite, inside ``[0, v_max] x [-omega_max, omega_max]`` and
inside the dynamic window around the measured velocity
(:meth:`~mobo.control.window.Window.around`).
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from mobo.control.controller import DEFAULT_SAFETY_MARGIN, predict_frame
from mobo.control.moving import prediction_horizon, swept_points
from mobo.control.safety import (
    BRAKE_GRID,
    SAFETY_SLACK,
    SafetyFilter,
    free_length,
    receding,
    stopping_distance,
    turn_clip,
)
from mobo.control.window import Window
from mobo.exceptions import ConfigError
from mobo.types import Command, Observation, RobotSpec, Status, as_moving_points, positive

__all__ = ["BRAKE_GRID", "SAFETY_SLACK", "Peer", "Seen", "brake_command", "free_length",
           "is_safe", "receding", "stopping_distance", "turn_clip"]

def is_safe(v: Any, omega: Any, points: np.ndarray, radius: float,
            spec: RobotSpec) -> np.ndarray:
    """Whether (v, omega) stops short of every point: the safety rule for a disc of ``radius``.

    :meth:`mobo.control.safety.SafetyFilter.safe` (free arc >= ``stopping_distance(v)``, turn
    followable).
    """
    return SafetyFilter(dataclasses.replace(spec, radius=radius)).safe(v, omega, points)


@dataclass(frozen=True)
class Seen:
    """One cycle's observation as a peer reads it (robot frame, SI units).

    Attributes:
        points: obstacle points (M, 2) [m].
        goal: goal (2,) [m].
        v: measured speed [m/s].
        omega: measured turn rate [rad/s].
        window: the dynamic window around (v, omega).
        dropped: non-finite points dropped.
        radius: disc radius the peer plans and checks with this cycle [m]: ``robot.radius +
            safety_margin``, or the bare radius while a point lies inside the margin.
        intruders: the points inside the margin (P, 2) [m] (empty unless recovering).

    """

    points: np.ndarray
    goal: np.ndarray
    v: float
    omega: float
    window: Window
    dropped: int
    radius: float
    intruders: np.ndarray

    @property
    def goal_distance(self) -> float:
        """Distance to the goal [m]."""
        return float(math.hypot(self.goal[0], self.goal[1]))

    def safe(self, v: Any, omega: Any, spec: RobotSpec, free: Any = None) -> np.ndarray:
        """The safety net's test of candidates (K,): the one home of the rule.

        Free arc of the planning disc (``free`` [m] if already known, else
        :func:`free_length`) >= ``stopping_distance(v)``; while recovering (points inside the
        margin, whose readings carry no distance any more: the loop projects them onto
        ``radius + inside_margin``) also :func:`receding` from every intruder.
        """
        ok = SafetyFilter(dataclasses.replace(spec, radius=self.radius)).safe(
            v, omega, self.points, free)
        if self.intruders.shape[0]:
            ok = ok & receding(v, omega, self.intruders, spec)
        return np.asarray(ok, bool)


def brake_command(spec: RobotSpec, seen: Seen, prefer: float,
                  shape: tuple[int, int] = BRAKE_GRID) -> tuple[float, float, bool]:
    """The best braking command of the window.

    Among the commands of an ``shape`` grid over the window (plus ``(v_lo, prefer)``), the safe
    ones (:meth:`Seen.safe`) with the lowest speed, and among those the turn rate closest to
    ``prefer``; if none is safe, the one with the largest free arc beyond its stopping distance.

    Args:
        spec: the robot's limits.
        seen: the observation (points, window, planning radius).
        prefer: the turn rate [rad/s] the peer would like (e.g. toward its chosen direction).
        shape: (nv, nw) of the grid searched.

    Returns:
        (v [m/s], omega [rad/s], safe).

    """
    intruders = seen.intruders

    def recede(v: np.ndarray, w: np.ndarray) -> np.ndarray:
        return receding(v, w, intruders, spec)

    filt = SafetyFilter(dataclasses.replace(spec, radius=seen.radius), shape=shape)
    return filt.brake(seen.points, seen.window, prefer,
                      recede if intruders.shape[0] else None)


class Peer:
    """Base of the classical peers: options, observation, safety net and command.

    Args:
        robot: the robot's limits.
        sensing_range: range L [m] within which points are obstacles for the peer's own rule
            (default 0.8, the controller's default).
        safety_margin: added to ``robot.radius`` in the peer's geometry and the safety net [m]
            (default: the controller's :data:`~mobo.control.controller.DEFAULT_SAFETY_MARGIN`).
            While a point lies inside the margin (every arc of the inflated disc has zero free
            length) the cycle plans and checks with the bare radius instead (a recovery, as
            ``mobo barn``'s bare-radius controller; ``Command.diagnostics["recovery"]``).
        arrive_radius: goal distance [m] below which the peer brakes with status ``arrived``
            (default 0.05, as the controller).
        brake_grid: (nv, nw) of the braking fallback's window grid (default
            :data:`BRAKE_GRID`).
        window_center: ``"measured"`` (default: the dynamic window around the observed v,
            omega, as both papers) or ``"command"`` (around the previous command, the
            controller's option for plants whose measured velocity lags, e.g. the snake).

    Subclasses implement :meth:`decide` and may extend :meth:`reset`.
    """

    #: Name recorded in episodes (``Episode.method``).
    method_name = "peer"
    #: Name of the peer's own search, recorded as ``Episode.solver``.
    solver_name = "peer"
    #: A peer has no mobo behaviours (the loop records its ``Command.weights`` names).
    behaviours: tuple[Any, ...] = ()

    def __init__(self, robot: RobotSpec, *, sensing_range: float = 0.8,
                 safety_margin: float = DEFAULT_SAFETY_MARGIN, arrive_radius: float = 0.05,
                 brake_grid: tuple[int, int] = BRAKE_GRID,
                 window_center: str = "measured") -> None:
        if not isinstance(robot, RobotSpec):
            raise ConfigError("robot", f"must be a RobotSpec, got {type(robot).__name__}")
        self.robot = robot
        self.sensing_range = positive("sensing_range", sensing_range)
        self.safety_margin = positive("safety_margin", safety_margin, allow_zero=True)
        self.arrive_radius = positive("arrive_radius", arrive_radius, allow_zero=True)
        if len(brake_grid) != 2 or min(int(brake_grid[0]), int(brake_grid[1])) < 2:
            raise ConfigError("brake_grid", f"must be two integers >= 2, got {brake_grid}")
        self.brake_grid = (int(brake_grid[0]), int(brake_grid[1]))
        if window_center not in ("measured", "command"):
            raise ConfigError("window_center", f"must be 'measured' or 'command', got "
                              f"{window_center!r}")
        self.window_center = window_center
        #: Radius of the disc the peer plans for [m].
        self.radius = robot.radius + self.safety_margin
        #: The robot as the peer plans it (the controller's name: the disc with the margin).
        self.geometry_spec = dataclasses.replace(robot, radius=self.radius)
        self._prev = (0.0, 0.0)

    def reset(self) -> None:
        """Start a new episode: forget the previous command."""
        self._prev = (0.0, 0.0)

    def observe(self, obs: Observation) -> Seen:
        """Check ``obs`` and express it in the frame the command acts from.

        Raises:
            ConfigError: a non-finite goal or velocity, or points of a wrong shape.

        """
        pts, vel, dropped = as_moving_points(obs.points, obs.point_velocities)
        if vel is not None:  # moving points: their swept paths (mobo.control.moving)
            pts = swept_points(pts, vel, prediction_horizon(self.robot))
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
        centre = (float(obs.v), float(obs.omega)) if self.window_center == "measured" \
            else self._prev
        window = Window.around(self.robot, *centre)
        inside = np.einsum("ij,ij->i", pts, pts) <= self.radius ** 2
        radius = self.robot.radius if inside.any() else self.radius
        return Seen(pts, goal, float(obs.v), float(obs.omega), window, dropped, radius,
                    pts[inside] if self.safety_margin > 0 else pts[:0])

    def decide(self, seen: Seen) -> tuple[float, float, Status, dict[str, float],
                                          dict[str, float], dict[str, Any]]:
        """The peer's own rule: (v, omega, status, weights, scores, diagnostics)."""
        raise NotImplementedError

    def step(self, obs: Observation) -> Command:
        """Decide the command for one control period.

        Args:
            obs: obstacle points, goal and measured velocity in the robot frame [m, m/s, rad/s].

        Returns:
            The command: finite, inside the limits and the dynamic window, and safe (free arc
            >= ``v T + v^2 / (2 a_brake)``) whenever any command of the window is; otherwise
            the best braking command, status ``blocked``.

        Raises:
            ConfigError: the observation is malformed.

        """
        t0 = time.perf_counter()
        seen = self.observe(obs)
        win = seen.window
        if seen.goal_distance <= self.arrive_radius:
            v, w, status = win.v_lo, turn_clip(self.robot, win, win.v_lo, 0.0), Status.ARRIVED
            weights: dict[str, float] = {}
            scores: dict[str, float] = {}
            diag: dict[str, Any] = {}
        else:
            v, w, status, weights, scores, diag = self.decide(seen)
        v, w = self.net(seen, v, w, diag)
        if diag.get("safety_net") == "braked":
            status = Status.BLOCKED
        self._prev = (v, w)
        diag.update(dropped_points=seen.dropped, points=int(seen.points.shape[0]),
                    solver=self.solver_name, recovery=seen.radius < self.radius)
        return Command(v, w, weights, scores, status, time.perf_counter() - t0, diag)

    def net(self, seen: Seen, v: float, w: float, diag: dict[str, Any]) -> tuple[float, float]:
        """Apply the window and the safety net to the peer's choice (records it in ``diag``)."""
        win = seen.window
        if not (math.isfinite(v) and math.isfinite(w)):
            v, w = win.v_lo, 0.0
        v = float(min(max(v, win.v_lo), win.v_hi))
        w = turn_clip(self.robot, win, v, w)
        free = float(free_length(v, w, seen.points, seen.radius, self.robot))
        if bool(seen.safe(v, w, self.robot, free)):
            diag.update(free_distance=free, safety_net="passed")
            return v, w
        bv, bw, ok = brake_command(self.robot, seen, w, self.brake_grid)
        diag.update(free_distance=float(free_length(bv, bw, seen.points, seen.radius,
                                                    self.robot)),
                    safety_net="braked", safe=ok, rejected=(v, w))
        return bv, bw
