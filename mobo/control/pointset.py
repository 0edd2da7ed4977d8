"""The obstacle point set a cycle scores: exact pruning, then a bounded thinning (formulation 6.1).

Every exact quantity of a cycle (the free arc D capped at L, the safety filter's verdicts and
braking choice, the freest direction, the receding-horizon plan clearance) is a minimum over
points, and a point can only enter it when the robot's disc reaches it. So, before anything
is scored, :func:`reduce_points`

1. drops the points beyond :func:`reach` of the robot (no arc the controller evaluates, nor
   the back ends' active sets, can reach them) and exact duplicates (a minimum does not see
   them); both steps keep the order of the remaining points and change no exact result;
2. only when more than ``cap`` points (:data:`POINT_CAP`) remain, thins them to at most
   ``cap`` points: the points within :func:`near_radius` are kept as they are (up to half
   the cap), the others are replaced by the centres of the occupied cells of a square grid
   (anchored at the robot, side ``c`` the finest of a nested sequence that fits the cap),
   and the disc is inflated by the half-diagonal ``e = c / sqrt(2)`` (the margin too, so the
   bare radius is unchanged). Every removed point lies within ``e`` of its cell's centre, so
   a disc of radius r that touches it puts the centre within r + e: the reduced free arc is
   never longer than the full one, and a command the reduced cycle calls safe is safe
   against every point (:class:`~mobo.control.safety.SafetyFilter`). The near points are kept
   so that the filter's recovery rule (a point inside the margin) sees the same nearest
   point and the same neighbourhood as with every point.

Back ends whose NLP takes the *nearest* ``max_points`` (``rti``, ``compiled``) may see
other far points parked in unused slots after step 1; their command is then scored by the
exact behaviours as always.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mobo.control.safety import free_length, stopping_distance
from mobo.types import RobotSpec, integer

#: Most points a cycle scores (after the exact steps). 1024: above the suite's observations
#: (15 infrared returns plus at most 300 memory points) and a BARN scan (720 beams, decimated
#: to 5 cm), so those are never thinned; below the count at which the dense grid's exact
#: scoring (653 candidates) overran the 25 ms budget (2000 points, issue 13 item 10). The
#: grid's cost is linear in it: docs/performance.md, "The point budget".
POINT_CAP = 1024

#: Distance [m] beyond the sensing range within which points are kept: it exceeds the 2 cm
#: inflation of the NLP back ends' active-set search (``relevant_points``), so their point
#: selection is unchanged by step 1 too.
REACH_SLACK = 0.05

#: Largest ``cap`` accepted (the packed cell keys of :func:`thin` assume it).
MAX_CAP = 1 << 20

#: Number of cell sides tried by the thinning: the coarsest (which always fits the cap) and
#: its halvings; the finest that fits is used.
THIN_LEVELS = 12


@dataclass(frozen=True)
class Reduction:
    """The points a cycle scores and what was done to get them.

    Attributes:
        points: the points used (M, 2) in the robot frame [m].
        inflation: e [m], the radius added to the disc (and the margin) for these points
            (0 unless thinned).
        points_in: finite points received.
        beyond_reach: points dropped beyond :func:`reach` (exact).
        duplicates: exact duplicates dropped (exact).
        thinned: points removed by the thinning (their cells' centres replace them).
        cell: side [m] of the thinning grid (0 unless thinned).
        non_finite: rows with a NaN or an infinity dropped before (set by the caller).

    """

    points: NDArray[np.float64]
    inflation: float = 0.0
    points_in: int = 0
    beyond_reach: int = 0
    duplicates: int = 0
    thinned: int = 0
    cell: float = 0.0
    non_finite: int = 0

    def report(self) -> dict[str, Any]:
        """``Command.diagnostics`` entries: ``points_in``, ``points_used``, ``point_reduction``."""
        out: dict[str, Any] = {"points_in": self.points_in,
                               "points_used": int(self.points.shape[0])}
        out["point_reduction"] = {"beyond_reach": self.beyond_reach,
                                  "duplicates": self.duplicates, "thinned": self.thinned,
                                  "cell": self.cell, "inflation": self.inflation}
        return out


def reach(spec: RobotSpec, sensing_range: float, horizon: int = 1) -> float:
    """Distance [m] from the robot beyond which a point changes no exact result.

    A pure function of its arguments, kept per (spec, range, horizon) (:func:`_reach`): a
    controller asks every cycle.

    A disc of radius r (``spec.radius``, margin included) touches a point p only after a path
    of at least |p| - r. The controller looks along paths of at most: the sensing range L
    (the clearance, capped at L; plus the path of ``horizon`` periods at ``v_max`` from which
    a receding-horizon stage starts, plus :data:`REACH_SLACK` for the active sets), and the
    safety filter's cap (its free arcs are exact up to the stopping distance at ``v_max``
    plus 1 m, the cap of :func:`~mobo.control.safety.free_length`, read from it).
    """
    try:
        return _reach(spec, float(sensing_range), int(horizon))
    except TypeError:  # an unhashable spec (e.g. a body with arrays): computed each time
        return _reach.__wrapped__(spec, float(sensing_range), int(horizon))


@functools.lru_cache(maxsize=64)
def _reach(spec: RobotSpec, sensing_range: float, horizon: int) -> float:
    """:func:`reach`, cached."""
    path = sensing_range + max(horizon - 1, 0) * spec.period * spec.v_max + REACH_SLACK
    safety_cap = float(free_length(0.0, 0.0, np.zeros((0, 2)), spec.radius, spec))
    return max(path, safety_cap) + spec.radius


def near_radius(spec: RobotSpec, inflation: float) -> float:
    """Radius [m] within which the thinning keeps points exactly.

    The stopping distance at ``v_max``, the disc and twice the largest inflation: a point
    beyond it cannot be touched before the robot has stopped, neither by the disc nor by
    the recovery disc (at most r + e), and a cell centre standing for it lies beyond r + e,
    so the points inside the margin, the nearest point and the recovery check are those of
    the full set.
    """
    return float(stopping_distance(spec.v_max, spec)) + spec.radius + 2.0 * inflation


def reduce_points(points: NDArray[np.float64], spec: RobotSpec, sensing_range: float,
                  horizon: int = 1, cap: int = POINT_CAP) -> Reduction:
    """The points a cycle scores (module docstring; docs/formulation.md, section 6.1).

    Args:
        points: finite points (N, 2) in the robot frame [m].
        spec: the geometry spec (``radius`` includes the safety margin).
        sensing_range: L [m].
        horizon: prediction horizon of the controller [periods].
        cap: most points returned (64 to :data:`MAX_CAP`).

    Returns:
        The :class:`Reduction`; ``points`` is the input array itself when nothing is dropped.

    """
    cap = integer("cap", cap, 64, MAX_CAP)
    n_in = int(points.shape[0])
    if n_in == 0:
        return Reduction(points, points_in=0)
    R = reach(spec, sensing_range, horizon)
    d2 = np.einsum("ij,ij->i", points, points)
    inside = d2 <= R * R
    pts = points if bool(inside.all()) else points[inside]
    n_reach = int(pts.shape[0])
    pts = unique_rows(pts)
    exact = Reduction(pts, points_in=n_in, beyond_reach=n_in - n_reach,
                      duplicates=n_reach - int(pts.shape[0]))
    if pts.shape[0] <= cap:
        return exact
    cell, kept = thin(pts, spec, R, cap)
    return Reduction(kept, cell / math.sqrt(2.0), n_in, exact.beyond_reach, exact.duplicates,
                     int(pts.shape[0] - kept.shape[0]), cell)


def unique_rows(pts: NDArray[np.float64]) -> NDArray[np.float64]:
    """``pts`` without repeated rows, first occurrences in their order (the input if none).

    Rows are compared as numbers (x, y): 0.0 and -0.0 are the same point.
    """
    if pts.shape[0] < 2:
        return pts
    rows = np.ascontiguousarray(pts).view(np.complex128).reshape(-1)
    _, first = np.unique(rows, return_index=True)
    if first.size == pts.shape[0]:
        return pts
    first.sort()
    return pts[first]


def thin(pts: NDArray[np.float64], spec: RobotSpec, R: float,
         cap: int) -> tuple[float, NDArray[np.float64]]:
    """(cell side c [m], points): at most ``cap`` points standing for ``pts`` (all within R).

    The near points (:func:`near_radius` with the coarsest cell's inflation) are kept when
    they are at most half the cap, else everything is thinned. The rest are replaced by the
    centres of their cells on the finest of the nested grids c_k = c_0 / 2^k (k <
    :data:`THIN_LEVELS`) with at most the remaining budget B of occupied cells; c_0 =
    2 R / (sqrt(B) - 3) fits: a disc of radius R meets at most (2 R / c + 2)^2 cells (one
    more per side absorbs rounding at cell borders).
    """
    c0 = 2.0 * R / (math.sqrt(cap // 2) - 3.0)
    near = np.einsum("ij,ij->i", pts, pts) <= near_radius(spec, c0 / math.sqrt(2.0)) ** 2
    if int(near.sum()) > cap // 2:
        near[:] = False
    far = pts[~near]
    budget = cap - int(near.sum())
    c0 = 2.0 * R / (math.sqrt(budget) - 3.0)
    # cell indices at the finest side; a coarser side's are a right shift (exact: the sides
    # are powers of two apart, so floor(x / c_k) = floor(floor(x / c_fine) / 2^(fine - k)))
    fine = np.floor(far / (c0 / 2.0 ** (THIN_LEVELS - 1))).astype(np.int64)
    lo, hi = 0, THIN_LEVELS - 1  # level lo fits; find the finest level that fits
    while lo < hi:
        mid = (lo + hi + 1) // 2
        if _cells(fine >> (THIN_LEVELS - 1 - mid)).shape[0] <= budget:
            lo = mid
        else:
            hi = mid - 1
    cell = c0 / 2.0 ** lo
    centres = (_cells(fine >> (THIN_LEVELS - 1 - lo)) + 0.5) * cell
    return cell, np.concatenate([pts[near], centres])


#: Offset and stride of the packed cell key: cell indices stay below 2^(THIN_LEVELS - 1)
#: (sqrt(cap) - 3) / 2 < 2^21 in magnitude for cap <= MAX_CAP.
_KEY = 1 << 21


def _cells(ij: NDArray[np.int64]) -> NDArray[np.float64]:
    """The distinct cells (C, 2) of integer cell indices (N, 2), sorted, as floats."""
    key = np.unique((ij[:, 0] + _KEY) * (2 * _KEY) + (ij[:, 1] + _KEY))
    return np.column_stack((key // (2 * _KEY) - _KEY, key % (2 * _KEY) - _KEY)).astype(float)
