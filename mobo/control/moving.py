"""Moving obstacle points: the swept-path replacement (docs/formulation.md, "Moving obstacles").

A point p moving at constant velocity u (robot-frame axes, over the ground) occupies
``p + u t`` at time t. Over a horizon H it can be anywhere on the segment from p to
``p + u H``. The controller replaces each moving point by that segment, sampled every
``spacing`` metres, and then runs its exact static machinery (the arc kernel
:func:`mobo.control.geometry.arc_distance`, the :class:`~mobo.control.safety.SafetyFilter`)
on the result. This is **conservative**: a command whose swept disc misses the whole segment
misses the point at every time in [0, H], whatever the speed profile along the arc, so it
blocks more than the exact time-aware test, never less (up to the sampling: a disc of radius
r can pass between two samples ``spacing`` apart only by cutting the segment by at most
``spacing^2 / (8 r)``, 0.03 mm for 5 mm and r = 0.1 m, far inside the safety margin).

The horizon is :func:`prediction_horizon`: the dead time, one period and the braking from
``v_max``, i.e. the longest time any admissible command takes to come to rest. So the safety
rule (one period then braking, docs/formulation.md section 3) is conservative for every
command; beyond H (the free arc of the clearance behaviour beyond the stopping path) the
point's later positions are not seen.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mobo.control.geometry import arc_pose
from mobo.types import RobotSpec

#: Spacing [m] of the samples along a moving point's swept segment.
SWEEP_SPACING = 0.005
#: Most samples per moving point (the spacing grows beyond |u| H / SWEEP_SAMPLES).
SWEEP_SAMPLES = 64


def prediction_horizon(spec: RobotSpec) -> float:
    """Horizon H [s] of the swept paths: dead time + one period + braking from ``v_max``.

    The longest time an admissible command takes to stop (``T + v_max / a_brake``) after the
    command takes effect (``dead_time``).
    """
    return float(spec.dead_time + spec.period + spec.v_max / spec.a_brake)


def swept_points(points: NDArray[np.float64], velocities: NDArray[np.float64] | None,
                 horizon: float, spacing: float = SWEEP_SPACING,
                 max_samples: int = SWEEP_SAMPLES) -> NDArray[np.float64]:
    """Static points, then each moving point's path over ``horizon`` as samples (K, 2) [m].

    Args:
        points: (N, 2) points in the robot frame [m].
        velocities: (N, 2) their velocities [m/s] (robot-frame axes), or ``None`` (all static:
            ``points`` is returned as it is).
        horizon: H [s] (>= 0).
        spacing: sample spacing along a path [m] (> 0).
        max_samples: most samples per moving point (>= 1).

    Returns:
        The rows of the static points (zero velocity) in their order, then for each moving
        point in its order ``p + u t_k`` for ``t_k = k H / n``, ``k = 0..n``,
        ``n = min(max_samples, ceil(|u| H / spacing))``.

    """
    if velocities is None:
        return points
    speed = np.hypot(velocities[:, 0], velocities[:, 1])
    moving = speed > 0.0
    if not moving.any():
        return points
    parts = [points[~moving]]
    for p, u, s in zip(points[moving], velocities[moving], speed[moving], strict=True):
        n = max(1, min(int(max_samples), math.ceil(float(s) * horizon / spacing)))
        t = np.linspace(0.0, horizon, n + 1)[:, None]
        parts.append(p[None, :] + u[None, :] * t)
    return np.ascontiguousarray(np.vstack(parts))


# ------------------------------------------------------------------------------ evasion rule
#: Look-ahead [s] of the evasion rule: how long a moving point's predicted path may take to
#: enter the standing robot's disc, and how long a command's predicted clearance is checked.
#: Chosen on training worlds only (``train_moving`` and generated moving worlds, seeds
#: 1000-1011; solvers/moving_worlds.py; docs/results.md, "Moving obstacles").
EVASION_HORIZON = 2.0
#: Time step [s] of the time-aware clearance (between steps the relative motion is taken as
#: straight: the arc's sag over a step is below 0.2 mm at the presets' speeds and turns).
EVASION_STEP = 0.02


@dataclass(frozen=True)
class Threat:
    """Moving points whose predicted paths enter the robot's disc while it stands.

    **The evasion rule** (docs/formulation.md, "Moving obstacles"): standing is not safe when
    a moving point's predicted path ``q + u t`` enters the disc of radius ``radius`` (the
    bare radius plus the safety margin) within ``horizon`` (:data:`EVASION_HORIZON`). In such
    a cycle the moving points count at their current positions for the static rule (their
    swept paths are not used) and a command (v, omega) is admissible only if, kept for the
    horizon, it keeps the disc clear of every moving point **at the time the robot gets
    there** (:meth:`clearance` >= 0): time-aware, ``x(t) = arc_pose(v, omega, t)`` against
    ``q + u t``. If no command is admissible, the brake is the statically safe command that
    keeps the most predicted clearance (:func:`evade`): out of the way rather than stopping
    in it. Without a threat the swept-path replacement (:func:`swept_points`) is used.

    No command is guaranteed against an object that moves toward the robot: the rule keeps
    the static guarantee (one period then braking clear of every known point) and prefers,
    among those commands, the ones whose continuation leaves the moving path.

    Args:
        points: the moving points (M, 2) [m], robot frame.
        velocities: their velocities (M, 2) [m/s], robot-frame axes.
        radius: the disc checked [m] (a polygon: its circumscribed disc, conservative).
        horizon: the look-ahead [s].

    """

    points: NDArray[np.float64]
    velocities: NDArray[np.float64]
    radius: float
    horizon: float = EVASION_HORIZON

    def times(self) -> NDArray[np.float64]:
        """The sample times [s] over ``[0, horizon]`` (at most :data:`EVASION_STEP` apart)."""
        n = max(1, math.ceil(self.horizon / EVASION_STEP))
        return np.linspace(0.0, self.horizon, n + 1)

    def clearance(self, v: ArrayLike, omega: ArrayLike) -> NDArray[np.float64]:
        """Least predicted distance [m] (K,) between the disc and any moving point, over time.

        The reference point follows the arc of (v, omega) kept for the horizon (turning in
        place stays at the origin); a point is at ``q + u t``; negative: the disc reaches a
        point. Between samples the relative motion is taken as straight (its exact minimum).
        """
        v, w = (np.asarray(a, float).reshape(-1) for a in np.broadcast_arrays(v, omega))
        t = self.times()
        x, y, _ = arc_pose(v[:, None], w[:, None], t[None, :])  # (K, S)
        qx = self.points[:, 0][:, None] + self.velocities[:, 0][:, None] * t[None, :]  # (M, S)
        qy = self.points[:, 1][:, None] + self.velocities[:, 1][:, None] * t[None, :]
        rx = x[:, None, :] - qx[None, :, :]  # (K, M, S)
        ry = y[:, None, :] - qy[None, :, :]
        ax, ay = rx[..., :-1], ry[..., :-1]
        bx, by = rx[..., 1:] - ax, ry[..., 1:] - ay
        bb = bx * bx + by * by
        lam = np.clip(-(ax * bx + ay * by) / np.where(bb > 0, bb, 1.0), 0.0, 1.0)
        d = np.hypot(ax + lam * bx, ay + lam * by).min(axis=(1, 2))
        return np.asarray(np.minimum(d, np.hypot(rx[..., -1], ry[..., -1]).min(axis=1))
                          - self.radius)

    def admits(self, v: ArrayLike, omega: ArrayLike) -> NDArray[np.bool_]:
        """The evasion rule's mask: the predicted clearance is >= 0 (shape of ``v``)."""
        shape = np.broadcast(np.asarray(v), np.asarray(omega)).shape
        return np.asarray(self.clearance(v, omega) >= 0.0).reshape(shape)


def threat(points: NDArray[np.float64], velocities: NDArray[np.float64],
           radius: float) -> Threat | None:
    """The cycle's :class:`Threat` if standing is not safe against the moving points, else None.

    Args:
        points: every point (N, 2) [m] of the cycle, robot frame.
        velocities: their velocities (N, 2) [m/s]; rows of zeros are static.
        radius: the disc checked [m] (radius plus safety margin).

    """
    moving = (velocities != 0.0).any(axis=1)
    if not moving.any():
        return None
    th = Threat(np.ascontiguousarray(points[moving]),
                np.ascontiguousarray(velocities[moving]), float(radius), EVASION_HORIZON)
    return th if float(th.clearance(0.0, 0.0)[0]) < 0.0 else None


def evade(safe: Callable[[NDArray[np.float64], NDArray[np.float64]], NDArray[np.bool_]],
          th: Threat, v: NDArray[np.float64], omega: NDArray[np.float64],
          prefer: float) -> tuple[float, float] | None:
    """The evasion brake: of the commands ``safe`` admits, the most predicted clearance.

    Ties (to 1 micrometre) go to the turn rate closest to ``prefer``.

    Args:
        safe: the static rule on (v, omega) arrays (the safety filter against the static
            points and the moving points' current positions).
        th: the cycle's threat.
        v: candidate speeds (K,) [m/s] (a grid over the window).
        omega: their turn rates (K,) [rad/s].
        prefer: the turn rate wanted on a tie [rad/s].

    Returns:
        (v, omega), or ``None`` when no candidate is statically safe.

    """
    ok = safe(v, omega)
    if not ok.any():
        return None
    c = np.where(ok, th.clearance(v, omega), -np.inf)
    j = int(np.lexsort((np.abs(omega - prefer), -np.round(c, 6)))[0])
    return float(v[j]), float(omega[j])
