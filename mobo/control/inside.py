"""Readings inside the body: moved out to a chosen distance from the robot's reference point.

A reading nearer than the robot's radius (plus a small margin) cannot be an obstacle the robot
could avoid: it is sensor noise (an infrared's centimetres at short range, a lidar return off
the robot's own mast) or an obstacle the robot already touches. Left in place, the exact
clearance of every candidate command is 0 and the controller stops for good. The one home of
that projection: the controller's ``inside_margin`` option and the closed loop's
``InsideProjection`` stage (:mod:`mobo.sim.stages`) both call :func:`project_inside`.
"""

from __future__ import annotations

import numpy as np

__all__ = ["project_inside"]


def project_inside(points: np.ndarray, distance: float,
                   within: float | None = None) -> np.ndarray:
    """Move points (M, 2) closer than ``within`` [m] to the origin out to ``distance`` [m].

    Points along their own bearing; a point at the origin goes to (distance, 0). ``within``
    defaults to ``distance`` and must not exceed it. Points at or beyond ``within`` are
    returned unchanged (the same array when none is nearer).
    """
    p = np.asarray(points, float).reshape(-1, 2)
    if p.size == 0:
        return p
    d = np.hypot(p[:, 0], p[:, 1])
    near = d < (distance if within is None else min(within, distance))
    if not near.any():
        return p
    p = p.copy()
    dn = np.maximum(d[near], 1e-12)
    p[near] *= (distance / dn)[:, None]
    p[near & (d < 1e-12)] = (distance, 0.0)
    return p
