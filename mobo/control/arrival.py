"""Arrival: the speed from which the robot can still reach the goal (docs/formulation.md, s.3.1).

No behaviour of the paper slows down near the goal. A robot that keeps its speed there
circles it: at speed v its tightest circle has radius ``v / omega_max``, and when that is
wider than the circle that runs through the goal, every turn toward the goal overshoots
(IWGP's satisficing holds v_max / 2; hierarchical circles at full speed). The arrival cap
is one rule, applied to the dynamic window (:meth:`mobo.control.window.Window.capped`), so
every decision method, the satisficing check, the braking command and the safety filter
see the same reachable set.

The rule, for the goal at distance d and bearing theta in the robot frame:

* **turning circle**: the circle tangent to the robot's heading through the goal has radius
  ``rho = d / (2 |sin theta|)`` (infinite when the goal is dead ahead). Following it needs
  ``v <= omega_max rho``. A robot with a minimum turn radius ``r_min`` (a snake) cannot
  follow a circle tighter than ``r_min`` at any speed; when ``rho < r_min`` the cap is the
  speed of its tightest circle, ``omega_max r_min`` (it loops round at the slowest speed
  that still turns that tight);
* **stopping**: ``v <= sqrt(2 a_brake d)``, so the robot can stop at the goal.

The cap never goes below :data:`CREEP_FRACTION` of ``v_max`` (a robot must keep moving to
turn when it has a minimum turn radius, and the goal tolerance of any task is larger than
the distance covered at that speed in a period). It is a cap, not a target: far from the
goal and with the goal ahead it is above ``v_max`` and changes nothing.
"""

from __future__ import annotations

import math

from mobo.types import RobotSpec

__all__ = ["CREEP_FRACTION", "arrival_speed"]

#: The arrival cap never goes below this fraction of ``v_max`` (the creep speed).
CREEP_FRACTION = 0.05


def arrival_speed(spec: RobotSpec, distance: float, bearing: float) -> float:
    """The largest speed [m/s] from which the robot can still reach the goal.

    Args:
        spec: the robot's limits (``omega_max``, ``min_turn_radius``, ``a_brake``).
        distance: goal distance d [m] (>= 0).
        bearing: goal bearing theta [rad] in the robot frame.

    Returns:
        ``max(CREEP_FRACTION v_max, min(omega_max rho, sqrt(2 a_brake d)))`` with ``rho``
        the radius of the circle through the goal (see the module docstring); ``inf`` when
        nothing caps it.
    """
    s = abs(math.sin(bearing))
    rho = math.inf if s == 0.0 else distance / (2.0 * s)
    r_min = spec.min_turn_radius or 0.0
    turning = spec.omega_max * max(rho, r_min)
    stopping = math.sqrt(2.0 * spec.a_brake * max(distance, 0.0))
    return max(CREEP_FRACTION * spec.v_max, min(turning, stopping))
