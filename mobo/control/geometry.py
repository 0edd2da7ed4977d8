"""Arc motion and the exact arc-collision distance (docs/formulation.md, section 1).

The robot is a disc of radius ``r`` at the origin of its own frame (x forward,
y left, heading +x). Under a constant command (v, omega) its centre follows an
arc of signed curvature ``kappa = omega / v`` (a straight line when omega = 0).
:func:`arc_distance` gives the path length the disc travels along that arc
before it first touches an obstacle point, capped at ``max_range``.

The closed form is written in the curvature, so it is regular at kappa = 0 and
numerically stable for nearly straight arcs (no 1/kappa cancellation):

- ``q = sqrt((kappa x)^2 + (1 - kappa y)^2)`` is |kappa| times the distance from
  the arc's centre (0, 1/kappa) to the point P = (x, y);
- ``delta = (kappa (x^2 + y^2) - 2 y) / (1 + q)`` is the signed distance of P from
  the path circle (for kappa = 0 it is -y); the disc can touch P only if
  ``|delta| <= r``;
- ``psi = atan2(kappa x, 1 - kappa y) / kappa`` (taken modulo the circumference)
  is the arc length to the closest approach of P;
- ``h = 2 asin(|kappa| sqrt(r^2 - delta^2) / (2 sqrt(q))) / |kappa|`` is the arc
  length between first contact and closest approach (law of cosines on the
  arc's circle, in half-angle form); for kappa = 0 it is ``sqrt(r^2 - y^2)``.

First contact is at ``psi - h``. A point already inside the disc gives 0.

Turning in place (v = 0, omega != 0) and standing still: the disc does not move,
so it sweeps no new area; the value is the limit v -> 0+, which is ``max_range``
(no contact) unless a point is already inside the disc (0).

Backing up (v < 0) is the mirror image of going forward: the backward arc of (v, omega)
through the points (x, y) is the forward arc of (-v, -omega) through (-x, y) (the same
curvature omega / v), so the distance is exact too (docs/formulation.md, "Reversing").
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from mobo.control import native

#: Below this |curvature| [1/m] an arc is treated as straight (lateral error
#: at 1 m of travel below 1e-9 m).
STRAIGHT_KAPPA = 1e-9


def _as_points(points: ArrayLike) -> np.ndarray:
    pts = np.asarray(points, dtype=float)
    if pts.size == 0:
        return np.zeros((0, 2))
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError(f"points must have shape (M, 2), got {pts.shape}")
    return pts


def curvature(v: ArrayLike, omega: ArrayLike) -> np.ndarray:
    """Signed curvature omega / v [1/m]; +inf/-inf for turning in place, 0 at rest."""
    v = np.asarray(v, dtype=float)
    omega = np.asarray(omega, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        k = np.where(v > 0, omega / np.where(v > 0, v, 1.0), np.sign(omega) * np.inf)
    return np.where((v <= 0) & (omega == 0), 0.0, k)


def point_arc_distance(
    kappa: ArrayLike, x: ArrayLike, y: ArrayLike, radius: float, max_range: float
) -> np.ndarray:
    """Arc length before a disc moving along curvature ``kappa`` touches the point (x, y).

    Broadcasts over ``kappa``, ``x`` and ``y``; no cap other than ``max_range``
    (points never touched give ``max_range``). ``kappa`` must be finite. The
    trigonometric part is evaluated only where the point lies within ``radius``
    of the path circle (the rest cannot be hit), which keeps dense grids cheap.

    Args:
        kappa: signed path curvature [1/m].
        x: point x in the robot frame [m].
        y: point y in the robot frame [m].
        radius: disc radius [m].
        max_range: cap on the returned length [m].

    Returns:
        Path length [m] in [0, max_range].
    """
    k, x, y = np.broadcast_arrays(np.asarray(kappa, float), np.asarray(x, float),
                                  np.asarray(y, float))
    r2 = radius * radius
    q = np.sqrt((k * x) ** 2 + (1.0 - k * y) ** 2)
    delta = (k * (x * x + y * y) - 2.0 * y) / (1.0 + q)
    slack = r2 - delta * delta
    out = np.full(k.shape, float(max_range))
    hit = slack >= 0.0
    if hit.any():
        kh, xh, yh, qh, sh = k[hit], x[hit], y[hit], q[hit], slack[hit]
        root = np.sqrt(sh)
        straight = np.abs(kh) < STRAIGHT_KAPPA
        ks = np.where(straight, 1.0, kh)
        aks = np.abs(ks)
        ang = np.arctan2(ks * xh, 1.0 - ks * yh) * np.sign(ks)
        psi = np.where(straight, xh, np.where(ang < 0, ang + 2.0 * np.pi, ang) / aks)
        half = np.where(
            straight, root,
            2.0 * np.arcsin(np.minimum(1.0, aks * root / (2.0 * np.sqrt(np.maximum(qh, 1e-300)))))
            / aks,
        )
        start = psi - half
        # on a circle, a contact interval that reaches back past 0 contains the start: the
        # point touches (or is inside) the disc now, so D = 0 (a start a rounding error below
        # 0 with the point on the boundary ahead once gave L: CI's hypothesis draw, session 5)
        start = np.where(~straight & (start < 0), 0.0, start)
        start = np.where(straight & (start < -1e-15), np.inf, start)
        out[hit] = np.clip(start, 0.0, max_range)
    out[x * x + y * y <= r2] = 0.0
    return out


def arc_distance(
    v: ArrayLike,
    omega: ArrayLike,
    points: ArrayLike,
    radius: float,
    max_range: float,
) -> np.ndarray:
    """Exact path length a disc travels along the (v, omega) arc before touching an obstacle.

    Implements the paper's piecewise D (docs/formulation.md, eq. D): arc hit,
    straight hit (|y| <= r), no hit (capped at ``max_range``) and a gap narrower
    than 2r (the nearer wall point blocks the arc).

    Args:
        v: speed(s) [m/s]; broadcasts with ``omega``. ``v < 0`` is the backward arc (the
            path length travelled backwards, by mirroring: see the module docstring).
        omega: turn rate(s) [rad/s].
        points: obstacle points (M, 2) in the robot frame [m]; M may be 0.
        radius: disc radius r [m].
        max_range: cap L on the distance [m].

    Returns:
        Array of the broadcast shape of ``v`` and ``omega``: the distance [m] in
        [0, max_range]; 0 if a point is inside the disc; ``max_range`` when turning
        in place or standing still with no point inside the disc.

    Evaluated by the native C kernel (:mod:`mobo.control.native`) when it is available, else by
    :func:`numpy_arc_distance`; the two agree to rounding of ``atan2``/``asin``.

    """
    pts = _as_points(points)
    v_arr, w_arr = np.asarray(v, float), np.asarray(omega, float)
    if v_arr.shape != w_arr.shape:
        v_arr, w_arr = np.broadcast_arrays(v_arr, w_arr)
    if pts.shape[0] == 0:
        return np.full(v_arr.shape, float(max_range))
    fast = native.arc_distance(v_arr.reshape(-1), w_arr.reshape(-1), pts, radius, max_range)
    if fast is not None:
        return fast.reshape(v_arr.shape)
    return numpy_arc_distance(v_arr, w_arr, pts, radius, max_range)


def numpy_arc_distance(v: ArrayLike, omega: ArrayLike, points: ArrayLike, radius: float,
                       max_range: float) -> np.ndarray:
    """The numpy implementation of :func:`arc_distance` (the reference of the C kernel).

    Backward commands (v < 0) are the forward arcs of (-v, -omega) through the mirrored
    points (-x, y).
    """
    pts = _as_points(points)
    v_arr, w_arr = np.broadcast_arrays(np.asarray(v, float), np.asarray(omega, float))
    back = v_arr < 0
    if back.any():
        out = np.empty(v_arr.shape)
        out[~back] = _forward_arc_distance(v_arr[~back], w_arr[~back], pts, radius, max_range)
        out[back] = _forward_arc_distance(-v_arr[back], -w_arr[back], pts * [-1.0, 1.0],
                                          radius, max_range)
        return out
    return _forward_arc_distance(v_arr, w_arr, pts, radius, max_range)


def _forward_arc_distance(v_arr: np.ndarray, w_arr: np.ndarray, pts: np.ndarray,
                          radius: float, max_range: float) -> np.ndarray:
    """:func:`numpy_arc_distance` for v >= 0 (same-shape ``v_arr``, ``w_arr``; pts (M, 2))."""
    shape = v_arr.shape
    if pts.shape[0]:
        # the arc is at least as long as the chord: farther points cannot be reached
        reach = max_range + radius
        pts = pts[np.einsum("ij,ij->i", pts, pts) <= reach * reach]
    if pts.shape[0] == 0:
        return np.full(shape, float(max_range))
    k = curvature(v_arr, w_arr).reshape(-1)
    finite = np.isfinite(k) & (v_arr.reshape(-1) > 0)
    kk = np.where(finite, k, 0.0)[:, None]
    d = point_arc_distance(kk, pts[None, :, 0], pts[None, :, 1], radius, max_range).min(axis=1)
    if not finite.all():
        inside = bool((np.einsum("ij,ij->i", pts, pts) <= radius * radius).any())
        d = np.where(finite, d, 0.0 if inside else float(max_range))
    return d.reshape(shape)


def arc_pose(v: ArrayLike, omega: ArrayLike, t: ArrayLike) -> tuple[np.ndarray, ...]:
    """Pose (x, y, theta) reached after time ``t`` [s] under constant (v, omega) from the origin."""
    v = np.asarray(v, float)
    omega = np.asarray(omega, float)
    t = np.asarray(t, float)
    th = omega * t
    small = np.abs(th) < 1e-9
    ws = np.where(small, 1.0, omega)
    x = np.where(small, v * t * (1 - th * th / 6), v * np.sin(th) / ws)
    y = np.where(small, v * t * th / 2, v * (1 - np.cos(th)) / ws)
    return x, y, th


def wrap_angle(a: ArrayLike) -> np.ndarray:
    """Wrap angles to (-pi, pi] [rad] (returns a new array)."""
    a = np.asarray(a, float)
    t = a + np.pi
    if t.ndim == 0 or t.size == 0:
        w = np.mod(t, _TWO_PI) - np.pi
        return np.where(w == -np.pi, np.pi, w)
    lo, hi = t.min(), t.max()
    if lo >= 0.0 and hi < _TWO_PI:
        # every t in [0, 2 pi): np.mod(t, 2 pi) is t itself, exactly; t - pi is monotone, so
        # only the smallest t can round to -pi
        t -= np.pi
        if lo - np.pi == -np.pi:
            t[t == -np.pi] = np.pi
        return t
    np.mod(t, _TWO_PI, out=t)
    t -= np.pi
    t[t == -np.pi] = np.pi
    return t


_TWO_PI = 2.0 * np.pi


#: Width [m] of the smooth step that replaces the hit / no-hit switch in the surrogate.
SURROGATE_WIDTH = 0.003
#: Speed floor [m/s] of the surrogate's curvature omega / sqrt(v^2 + eps^2).
SURROGATE_V_EPS = 1e-3


#: A CasADi SX expression or a plain float (the surrogate is written for both).
Symbolic = Any


def surrogate_point_distance(
    v: Symbolic,
    omega: Symbolic,
    x: Symbolic,
    y: Symbolic,
    radius: float,
    max_range: float,
    width: float = SURROGATE_WIDTH,
    v_eps: float = SURROGATE_V_EPS,
    margin: float = 1.0,
) -> Symbolic:
    """Smooth surrogate of the per-point arc distance, as a CasADi expression.

    Same closed form as :func:`point_arc_distance` with three smoothings
    (docs/formulation.md, section 5):

    - curvature kappa = omega / sqrt(v^2 + v_eps^2) (finite when turning in place);
    - the switch between "hit" (|delta| <= r) and "no hit" (max_range) is a
      tanh step of width ``width`` in ``(r^2 - delta^2) / (2 r)`` (which is
      r - |delta| to first order);
    - sqrt and asin are evaluated through atan(t)/t and asin(z)/z forms with
      series near 0, so kappa = 0 (a straight arc) is regular.

    Outside a band of +-4 ``width`` around grazing (|delta| = r) the surrogate
    equals the exact distance to within 3.4e-4 * max_range + 1e-4 m.

    Args:
        v: speed [m/s] (SX or float).
        omega: turn rate [rad/s] (SX or float).
        x: point x [m] (SX or float).
        y: point y [m] (SX or float).
        radius: disc radius [m].
        max_range: distance cap L [m].
        width: smooth-step width [m].
        v_eps: speed floor [m/s].
        margin: conservative shift of the step, in widths (the step is centred at
            r + margin * width).

    Returns:
        A CasADi expression of the distance [m]; not clipped above (values above
        ``max_range`` mean "free").

    """
    import casadi as ca

    k = omega / ca.sqrt(v * v + v_eps * v_eps)
    r2 = radius * radius
    q, delta, psi = _surrogate_approach(k, x, y)
    slack = r2 - delta * delta
    ak = ca.sqrt(k * k + 1e-18)
    start = psi - _surrogate_half_chord(ak, q, slack)
    # contact behind the start on a circle: one full turn later
    start = ca.if_else(start < 0, start + 2.0 * ca.pi / ak, start)
    rs = radius + margin * width
    step = 0.5 * (1.0 + ca.tanh((rs * rs - delta * delta) / (2.0 * rs * width)))
    return max_range + (ca.fmin(start, max_range) - max_range) * step


def _surrogate_approach(k: Symbolic, x: Symbolic,
                        y: Symbolic) -> tuple[Symbolic, Symbolic, Symbolic]:
    """Where the arc passes a point: (q, delta, psi), smooth at curvature k = 0.

    q is |k| times the point's distance from the arc's centre, delta the point's signed
    distance from the path circle [m] and psi the arc length to the closest approach [m]:
    2 atan(t)/k with t = k x / (q + 1 - k y), through atan(t)/t.
    """
    import casadi as ca

    q = ca.sqrt((k * x) ** 2 + (1.0 - k * y) ** 2)
    delta = (k * (x * x + y * y) - 2.0 * y) / (1.0 + q)
    den = q + 1.0 - k * y
    t = k * x / ca.fmax(den, 1e-12)
    atanc = ca.if_else(t * t < 1e-10, 1.0 - t * t / 3.0, ca.atan(t) / t)
    psi = 2.0 * x * atanc / ca.fmax(den, 1e-12)
    return q, delta, psi


def _surrogate_half_chord(ak: Symbolic, q: Symbolic, slack: Symbolic) -> Symbolic:
    """Arc length between first contact and closest approach [m], smooth at k = 0.

    2 asin(z)/|k| with z = |k| sqrt(slack) / (2 sqrt(q)) and slack = r^2 - delta^2 (smoothed
    at 0), through asin(z)/z; ``ak`` is the smoothed |k|.
    """
    import casadi as ca

    slack_pos = 0.5 * (slack + ca.sqrt(slack * slack + 1e-12))
    root = ca.sqrt(slack_pos + 1e-10)
    sq = ca.sqrt(ca.fmax(q, 1e-12))
    z = ca.fmin(ak * root / (2.0 * sq), 1.0 - 1e-9)
    asinc = ca.if_else(z * z < 1e-10, 1.0 + z * z / 6.0, ca.asin(z) / z)
    return root / sq * asinc
