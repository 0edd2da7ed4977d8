"""A simple reference implementation of the classic dynamic window approach (DWA).

Fox, Burgard and Thrun (1997), in the shape of PythonRobotics'
``PathPlanning/DynamicWindowApproach``: sample (v, omega) on a regular grid over
the dynamic window, roll every sample out for ``predict_time`` with a unicycle
model, and minimise

    cost = to_goal_gain * heading_cost + speed_gain * (v_max - v) + obstacle_gain / min_r

where ``heading_cost`` is the angle between the rollout's final heading and the
bearing of the goal from its final position, and ``min_r`` the smallest distance
from the rollout's positions to any obstacle point (``inf`` cost when it is
within the robot radius). Everything is in the robot frame (the robot at the
origin heading +x), as :class:`mobo.Observation` gives it.

Two implementations of the same rule: :func:`dwa_loop` follows PythonRobotics
(one Python rollout per sample, step by step), :func:`dwa_vectorised` rolls
every sample at once with numpy. Both choose the same command.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mobo import Observation, RobotSpec


@dataclass(frozen=True)
class DWAConfig:
    """Parameters of the reference DWA (PythonRobotics' defaults where they are unitless).

    Attributes:
        nv: speed samples over the window (PythonRobotics: 0.04 m/s window / 0.01 -> 5).
        nw: turn-rate samples (PythonRobotics: 8 deg/s window / 0.1 deg/s -> 81).
        dt: rollout step [s].
        predict_time: rollout horizon [s].
        to_goal_gain: weight of the heading term.
        speed_gain: weight of the velocity term [s/m].
        obstacle_gain: weight of the clearance term [m].
    """

    nv: int = 5
    nw: int = 81
    dt: float = 0.1
    predict_time: float = 3.0
    to_goal_gain: float = 0.15
    speed_gain: float = 1.0
    obstacle_gain: float = 1.0


def window(spec: RobotSpec, v: float, omega: float) -> tuple[float, float, float, float]:
    """Dynamic window (v_lo, v_hi, w_lo, w_hi) reachable in one control period."""
    dv, dw = spec.accel_max * spec.period, spec.alpha_max * spec.period
    return (max(0.0, v - dv), min(spec.v_max, v + dv),
            max(-spec.omega_max, omega - dw), min(spec.omega_max, omega + dw))


def _motion(x: np.ndarray, u: tuple[float, float], dt: float) -> np.ndarray:
    x[2] += u[1] * dt
    x[0] += u[0] * math.cos(x[2]) * dt
    x[1] += u[0] * math.sin(x[2]) * dt
    x[3], x[4] = u
    return x


def _trajectory(v: float, w: float, cfg: DWAConfig) -> np.ndarray:
    x = np.array([0.0, 0.0, 0.0, v, w])
    traj = [x.copy()]
    t = 0.0
    while t <= cfg.predict_time:
        x = _motion(x, (v, w), cfg.dt)
        traj.append(x.copy())
        t += cfg.dt
    return np.array(traj)


def _goal_cost(traj: np.ndarray, goal: np.ndarray) -> float:
    dx, dy = goal[0] - traj[-1, 0], goal[1] - traj[-1, 1]
    err = math.atan2(dy, dx) - traj[-1, 2]
    return abs(math.atan2(math.sin(err), math.cos(err)))


def _obstacle_cost(traj: np.ndarray, pts: np.ndarray, radius: float) -> float:
    if pts.shape[0] == 0:
        return 0.0
    r = np.hypot(traj[:, 0][:, None] - pts[None, :, 0], traj[:, 1][:, None] - pts[None, :, 1])
    m = float(r.min())
    return math.inf if m <= radius else 1.0 / m


def dwa_loop(obs: Observation, spec: RobotSpec,
             cfg: DWAConfig = DWAConfig()) -> tuple[float, float]:
    """PythonRobotics-style DWA: one rollout per sample. Returns (v [m/s], omega [rad/s])."""
    pts = np.asarray(obs.points, float).reshape(-1, 2)
    goal = np.asarray(obs.goal, float)
    v_lo, v_hi, w_lo, w_hi = window(spec, obs.v, obs.omega)
    best, best_u = math.inf, (v_lo, 0.0)
    for v in np.linspace(v_lo, v_hi, cfg.nv):
        for w in np.linspace(w_lo, w_hi, cfg.nw):
            traj = _trajectory(float(v), float(w), cfg)
            cost = (cfg.to_goal_gain * _goal_cost(traj, goal)
                    + cfg.speed_gain * (spec.v_max - traj[-1, 3])
                    + cfg.obstacle_gain * _obstacle_cost(traj, pts, spec.radius))
            if cost < best:
                best, best_u = cost, (float(v), float(w))
    return best_u


def dwa_vectorised(obs: Observation, spec: RobotSpec,
                   cfg: DWAConfig = DWAConfig()) -> tuple[float, float]:
    """The same rule as :func:`dwa_loop`, every rollout at once (numpy)."""
    pts = np.asarray(obs.points, float).reshape(-1, 2)
    goal = np.asarray(obs.goal, float)
    v_lo, v_hi, w_lo, w_hi = window(spec, obs.v, obs.omega)
    vv, ww = np.meshgrid(np.linspace(v_lo, v_hi, cfg.nv), np.linspace(w_lo, w_hi, cfg.nw),
                         indexing="ij")
    v, w = vv.reshape(-1), ww.reshape(-1)
    n = sum(1 for _ in _steps(cfg))
    th = np.cumsum(np.broadcast_to(w[:, None] * cfg.dt, (v.size, n)), axis=1)
    x = np.cumsum(v[:, None] * np.cos(th) * cfg.dt, axis=1)
    y = np.cumsum(v[:, None] * np.sin(th) * cfg.dt, axis=1)
    err = np.arctan2(goal[1] - y[:, -1], goal[0] - x[:, -1]) - th[:, -1]
    heading = np.abs(np.arctan2(np.sin(err), np.cos(err)))
    if pts.shape[0]:
        xs = np.concatenate([np.zeros((v.size, 1)), x], axis=1)
        ys = np.concatenate([np.zeros((v.size, 1)), y], axis=1)
        r2 = ((xs[:, :, None] - pts[None, None, :, 0]) ** 2
              + (ys[:, :, None] - pts[None, None, :, 1]) ** 2).min(axis=(1, 2))
        m = np.sqrt(r2)
        with np.errstate(divide="ignore"):
            obst = np.where(m <= spec.radius, np.inf, 1.0 / m)
    else:
        obst = np.zeros(v.size)
    cost = cfg.to_goal_gain * heading + cfg.speed_gain * (spec.v_max - v) \
        + cfg.obstacle_gain * obst
    i = int(np.argmin(cost))
    if not math.isfinite(cost[i]):
        return float(v_lo), 0.0
    return float(v[i]), float(w[i])


def _steps(cfg: DWAConfig):  # the loop version's time steps, to match its rollout length
    t = 0.0
    while t <= cfg.predict_time:
        yield t
        t += cfg.dt
