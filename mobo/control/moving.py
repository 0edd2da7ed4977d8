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

import numpy as np
from numpy.typing import NDArray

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
