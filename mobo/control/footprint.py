"""Robot footprints and their exact sweep along an arc (docs/formulation.md, section 1).

A footprint is the robot's outline in its own frame (x forward, y left, the reference point
at the origin). Under a constant command (v, omega) the reference point follows an arc of
signed curvature ``kappa = omega / v``; :meth:`Footprint.arc_distance` is the path length of
the reference point before the moving outline first touches an obstacle point, capped at
``max_range`` -- the quantity the clearance behaviour and the admissibility test use.

- :class:`Disc`: the paper's robot, the closed form of :func:`mobo.control.geometry.arc_distance`.
- :class:`Polygon`: a convex polygon (e.g. the Jackal's 0.42 x 0.33 m rectangle), exact:
  seen from the robot, an obstacle point turns about the arc's centre ``c = (0, 1/kappa)``
  on a circle of radius ``|p - c|`` (by ``-kappa s``), so first contact is the smallest
  rotation at which that circle meets an edge of the outline (a quadratic per edge); on a
  straight arc the point slides along -x and meets an edge where its y is crossed.

Turning in place (v = 0, omega != 0) moves a polygon (it rotates) although the reference
point travels no path: :meth:`Polygon.arc_distance` gives the limit v -> 0+ (0 when the
rotation would touch a point at any angle, else ``max_range``), and
:meth:`Footprint.turn_angle` the exact rotation [rad] before contact.

Backing up (v < 0) is the mirror image of going forward, as for the disc
(:mod:`mobo.control.geometry`): the map ``(x, y, theta) -> (-x, y, -theta)`` turns the
backward motion under (v, omega) into the forward motion under (-v, -omega), so the backward
sweep of a polygon through the points (x, y) is the forward sweep of the mirrored polygon
(vertices (-x, y), :attr:`Polygon.mirrored`) through the points (-x, y): exact too
(docs/formulation.md, "Reversing").
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mobo.control import native
from mobo.control.geometry import STRAIGHT_KAPPA, arc_distance
from mobo.exceptions import ConfigError

FloatArray = NDArray[np.float64]

#: Full turn [rad].
TWO_PI = 2.0 * math.pi


def _points(points: ArrayLike) -> FloatArray:
    pts = np.asarray(points, dtype=float)
    if pts.size == 0:
        return np.zeros((0, 2))
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ConfigError("points", f"must have shape (M, 2), got {pts.shape}")
    return pts


class Footprint:
    """The contract of a robot outline: containment, sweep along an arc, rotation in place."""

    #: Radius of the smallest origin-centred disc holding the outline [m].
    circumradius: float

    def contains(self, points: ArrayLike) -> NDArray[np.bool_]:
        """Which points (M, 2) [m] lie inside or on the outline (robot frame)."""
        raise NotImplementedError

    def arc_distance(self, v: ArrayLike, omega: ArrayLike, points: ArrayLike,
                     max_range: float) -> FloatArray:
        """Path length [m] of the reference point along each (v, omega) arc before contact.

        Args:
            v: speeds [m/s], broadcast with ``omega``; ``v < 0`` is the backward arc (the
                path length travelled backwards).
            omega: turn rates [rad/s].
            points: obstacle points (M, 2) in the robot frame [m].
            max_range: cap on the distance [m].

        Returns:
            Distances in [0, max_range], of the broadcast shape of ``v`` and ``omega``.
        """
        raise NotImplementedError

    def turn_angle(self, direction: float, points: ArrayLike) -> float:
        """Rotation [rad] in place (sign of ``direction``) before contact; ``2 pi`` if none."""
        raise NotImplementedError

    def inflated(self, margin: float) -> Footprint:
        """The outline grown by ``margin`` [m] (a safety margin)."""
        raise NotImplementedError

    def offset(self, points: ArrayLike) -> FloatArray:
        """The inflation [m] at which each point (M, 2) meets the outline (< 0: inside).

        ``self.inflated(m)`` holds exactly the points with ``offset <= m``.
        """
        raise NotImplementedError


@dataclass(frozen=True)
class Disc(Footprint):
    """A disc of ``radius`` [m] centred on the reference point."""

    radius: float

    def __post_init__(self) -> None:
        if not (isinstance(self.radius, int | float) and not isinstance(self.radius, bool)
                and math.isfinite(self.radius) and self.radius > 0):
            raise ConfigError("footprint.radius", f"must be a number > 0, got {self.radius!r}")

    @property
    def circumradius(self) -> float:  # type: ignore[override]
        """The radius itself [m]."""
        return float(self.radius)

    def contains(self, points: ArrayLike) -> NDArray[np.bool_]:
        """Points within the disc."""
        p = _points(points)
        return np.asarray(p[:, 0] ** 2 + p[:, 1] ** 2 <= self.radius ** 2)

    def arc_distance(self, v: ArrayLike, omega: ArrayLike, points: ArrayLike,
                     max_range: float) -> FloatArray:
        """The closed form of :func:`mobo.control.geometry.arc_distance`."""
        return np.asarray(arc_distance(v, omega, _points(points), self.radius, max_range),
                          dtype=float)

    def turn_angle(self, direction: float, points: ArrayLike) -> float:
        """A disc turning in place sweeps nothing new: 0 if a point is inside, else 2 pi."""
        return 0.0 if bool(self.contains(points).any()) else TWO_PI

    def inflated(self, margin: float) -> Disc:
        """A disc of ``radius + margin``."""
        return Disc(self.radius + float(margin))

    def offset(self, points: ArrayLike) -> FloatArray:
        """Distance from the centre less the radius [m]."""
        p = _points(points)
        return np.asarray(np.hypot(p[:, 0], p[:, 1]) - self.radius)


@dataclass(frozen=True)
class Polygon(Footprint):
    """A convex polygon footprint, vertices (V, 2) [m] in the robot frame, counter-clockwise.

    The vertices may be given in either orientation (they are made counter-clockwise); the
    polygon must be convex and contain the reference point (the origin).
    """

    vertices: tuple[tuple[float, float], ...]
    _v: FloatArray = field(init=False, repr=False, compare=False)
    _r: float = field(init=False, repr=False, compare=False)
    _e: FloatArray = field(init=False, repr=False, compare=False)
    _mirror: Polygon | None = field(init=False, repr=False, compare=False, default=None)
    _memo: tuple[bytes, dict[Any, Any]] = field(init=False, repr=False, compare=False,
                                                default=(b"", {}))

    def __post_init__(self) -> None:
        v = np.asarray(self.vertices, dtype=float)
        if v.ndim != 2 or v.shape[1] != 2 or v.shape[0] < 3 or not np.isfinite(v).all():
            raise ConfigError("footprint.vertices", f"must be >= 3 finite (x, y) pairs, got "
                                                    f"{self.vertices!r}")
        area2 = float(np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1]))
        if area2 < 0:
            v = v[::-1].copy()
        e = np.roll(v, -1, axis=0) - v
        turn = e[:, 0] * np.roll(e, -1, axis=0)[:, 1] - e[:, 1] * np.roll(e, -1, axis=0)[:, 0]
        if abs(area2) < 1e-12 or (turn < -1e-12).any():
            raise ConfigError("footprint.vertices", "must be a convex polygon with an area")
        object.__setattr__(self, "_v", v)
        object.__setattr__(self, "_r", float(np.max(np.hypot(v[:, 0], v[:, 1]))))
        object.__setattr__(self, "_e", np.roll(v, -1, axis=0) - v)
        object.__setattr__(self, "vertices", tuple(map(tuple, v.tolist())))
        if not bool(self.contains_numpy(np.zeros((1, 2)))[0]):
            raise ConfigError("footprint.vertices", "must contain the reference point (0, 0)")

    @classmethod
    def rectangle(cls, length: float, width: float, offset: float = 0.0,
                  padding: float = 0.0) -> Polygon:
        """A ``length`` x ``width`` [m] rectangle, centre ``offset`` [m] ahead of the reference.

        ``padding`` [m] is added on every side (e.g. the BARN configs' 0.1 m).
        """
        hx, hy = 0.5 * length + padding, 0.5 * width + padding
        return cls(((offset + hx, hy), (offset - hx, hy), (offset - hx, -hy), (offset + hx, -hy)))

    @property
    def circumradius(self) -> float:  # type: ignore[override]
        """Largest vertex distance from the reference point [m]."""
        return self._r

    @property
    def mirrored(self) -> Polygon:
        """The outline mirrored front to back (vertices (-x, y)), built once.

        Its forward sweep through mirrored points is this outline's backward sweep (the
        module docstring).
        """
        if self._mirror is None:
            flip = tuple((-x, y) for x, y in self.vertices)
            object.__setattr__(self, "_mirror", Polygon(flip))
        assert self._mirror is not None
        return self._mirror

    def contains(self, points: ArrayLike) -> NDArray[np.bool_]:
        """Points inside or on the outline (every edge's cross product >= 0).

        The native kernel (:func:`mobo.control.native.polygon_inside`) when it is available,
        else :meth:`contains_numpy`: the same cross products and tolerance.
        """
        p = _points(points)
        if p.shape[0] == 0:
            return self.contains_numpy(p)
        memo = self._kept(p)  # a kept mask is the numpy rule's too (same cross products)
        inside = memo.get("inside")
        if inside is None:
            inside = native.polygon_inside(p, self._v)
            if inside is None:
                return self.contains_numpy(p)
            memo["inside"] = inside
        return np.array(inside)

    def contains_numpy(self, points: ArrayLike) -> NDArray[np.bool_]:
        """:meth:`contains` in numpy (the reference of the C kernel)."""
        p = _points(points)
        a, e = self._v, self._e
        near = np.einsum("ij,ij->i", p, p) <= (self._r + 1e-9) ** 2
        if not near.all():  # beyond the circumscribed disc: outside (cheap first test)
            out = np.zeros(p.shape[0], bool)
            if near.any():
                out[near] = self.contains_numpy(p[near])
            return out
        cross = (e[None, :, 0] * (p[:, None, 1] - a[None, :, 1])
                 - e[None, :, 1] * (p[:, None, 0] - a[None, :, 0]))
        return np.asarray((cross >= -1e-12).all(axis=1))

    def inflated(self, margin: float) -> Polygon:
        """Each edge moved out by ``margin`` (vertices along their bisectors, exact offset)."""
        a = self._v
        e = np.roll(a, -1, axis=0) - a
        n = np.column_stack((e[:, 1], -e[:, 0])) / np.hypot(e[:, 0], e[:, 1])[:, None]
        n_prev = np.roll(n, 1, axis=0)
        bis = n + n_prev
        scale = float(margin) / np.maximum(np.einsum("ij,ij->i", bis, n), 1e-12)
        return Polygon(tuple(map(tuple, (a + bis * scale[:, None]).tolist())))

    def offset(self, points: ArrayLike) -> FloatArray:
        """Largest signed distance [m] of each point beyond an edge's line (the mitred offset)."""
        p = _points(points)
        a, e = self._edges()
        n = np.column_stack((e[:, 1], -e[:, 0])) / np.hypot(e[:, 0], e[:, 1])[:, None]
        d = ((p[:, None, 0] - a[None, :, 0]) * n[None, :, 0]
             + (p[:, None, 1] - a[None, :, 1]) * n[None, :, 1])
        return np.asarray(d.max(axis=1))

    def _edges(self) -> tuple[FloatArray, FloatArray]:
        a = self._v
        return a, self._e

    def _rotation_to_contact(self, centre: FloatArray, sign: FloatArray,
                             pts: FloatArray) -> FloatArray:
        """Rotation [rad] in [0, 2 pi] of each point about ``centre`` (K, 2) until an edge.

        Points turn clockwise for ``sign`` > 0 (a left turn of the robot); shape (K, M).
        """
        a, e = self._edges()
        q = pts[None, :, :] - centre[:, None, :]                         # (K, M, 2)
        rho2 = q[..., 0] ** 2 + q[..., 1] ** 2                            # (K, M)
        ac = a[None, :, :] - centre[:, None, :]                          # (K, E, 2)
        qa = np.einsum("ij,ij->i", e, e)[None, None, :]                   # |e|^2
        qb = 2.0 * np.einsum("kej,ej->ke", ac, e)[:, None, :]             # (K, 1, E)
        qc = (ac[..., 0] ** 2 + ac[..., 1] ** 2)[:, None, :] - rho2[..., None]  # (K, M, E)
        disc = qb * qb - 4.0 * qa * qc
        best = np.full(rho2.shape, TWO_PI)
        ok = disc >= 0.0
        root = np.sqrt(np.where(ok, disc, 0.0))
        for t in ((-qb - root) / (2.0 * qa), (-qb + root) / (2.0 * qa)):
            on = ok & (t >= 0.0) & (t <= 1.0)
            hx = ac[:, None, :, 0] + t * e[None, None, :, 0]             # (K, M, E)
            hy = ac[:, None, :, 1] + t * e[None, None, :, 1]
            qx, qy = q[..., 0][..., None], q[..., 1][..., None]
            ccw = np.arctan2(qx * hy - qy * hx, qx * hx + qy * hy)        # angle q -> h
            ang = np.mod(np.where(sign[:, None, None] > 0, -ccw, ccw), TWO_PI)
            ang = np.where(np.abs(ang - TWO_PI) < 1e-12, 0.0, ang)
            best = np.minimum(best, np.where(on, ang, TWO_PI).min(axis=2))
        return best

    def _straight_to_contact(self, pts: FloatArray) -> FloatArray:
        """Travel [m] along +x before each point (M,) meets an edge; inf if never."""
        a, e = self._edges()
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (pts[:, None, 1] - a[None, :, 1]) / e[None, :, 1]
        on = np.isfinite(t) & (t >= 0.0) & (t <= 1.0)
        xe = a[None, :, 0] + t * e[None, :, 0]
        s = pts[:, None, 0] - xe
        s = np.where(on & (s >= -1e-12), np.maximum(s, 0.0), np.inf)
        return np.asarray(s.min(axis=1) if s.size else np.full(pts.shape[0], np.inf))

    def arc_distance(self, v: ArrayLike, omega: ArrayLike, points: ArrayLike,
                     max_range: float) -> FloatArray:
        """Exact sweep of the convex outline along each arc (see the module docstring).

        Evaluated by the native C kernel (:func:`mobo.control.native.polygon_sweep`) when
        it is available, else in numpy (:meth:`arc_distance_numpy`); they agree to rounding.
        Backward rows (v < 0) are the mirrored outline's forward sweep (:attr:`mirrored`).
        """
        pts = _points(points)
        v_a, w_a = np.broadcast_arrays(np.asarray(v, float), np.asarray(omega, float))
        shape = v_a.shape
        vv, ww = v_a.reshape(-1), w_a.reshape(-1)
        if pts.shape[0] == 0:
            return np.full(shape, float(max_range))
        back = vv < 0
        if back.any():
            return self._both_ways(vv, ww, pts, max_range, back, numpy=False).reshape(shape)
        rows = self._sweep_rows(pts)
        out = None if rows is None else native.polygon_sweep(vv, ww, rows, self._v,
                                                             self.circumradius, max_range)
        if out is None:
            return self.arc_distance_numpy(v_a, w_a, pts, max_range)
        self._spins(out, vv, ww, pts, max_range)
        return out.reshape(shape)

    def _sweep_rows(self, pts: FloatArray) -> FloatArray | None:
        """The points as the C sweep takes them (:func:`mobo.control.native.polygon_prepare`).

        Kept with the point set (:meth:`_kept`); ``None`` when the kernel is unavailable.
        """
        memo = self._kept(pts)
        rows = memo.get("rows")
        if rows is None:
            rows = memo["rows"] = native.polygon_prepare(pts, self._v, self.circumradius)
        return rows

    def _kept(self, pts: FloatArray) -> dict[Any, Any]:
        """What the native kernels found for the point set ``pts`` (M, 2), kept while it lasts.

        A control cycle asks the same outline about the same points several times (the
        coarse grid, the back end's grid, the polish and the safety filter sweep them; the
        filter and the spinning candidates ask for the turn angles; the filter for the
        points inside): the C kernels' sorted rows (``"rows"``), containment (``"inside"``)
        and turn angles (``("turn", sense)``) of the last point set are kept, keyed by its
        bytes (a point set equal in every bit). A new dict replaces the old one, never
        cleared in place, so a concurrent caller keeps a consistent one.
        """
        key = pts.shape[0].to_bytes(8, "little") + pts.tobytes()
        known, memo = self._memo
        if known != key:
            memo = {}
            object.__setattr__(self, "_memo", (key, memo))
        return memo

    def _both_ways(self, vv: FloatArray, ww: FloatArray, pts: FloatArray, max_range: float,
                   back: NDArray[np.bool_], numpy: bool) -> FloatArray:
        """Flat rows with some backward (``back``): forward ones here, backward mirrored."""
        out = np.empty(vv.shape)
        ahead, flipped = ~back, pts * np.array([-1.0, 1.0])
        sweep = Polygon.arc_distance_numpy if numpy else Polygon.arc_distance
        out[ahead] = sweep(self, vv[ahead], ww[ahead], pts, max_range)
        out[back] = sweep(self.mirrored, -vv[back], -ww[back], flipped, max_range)
        return out

    def _spins(self, out: FloatArray, vv: FloatArray, ww: FloatArray, pts: FloatArray,
               max_range: float) -> None:
        """Rows turning in place (v = 0, omega != 0): 0 if the rotation meets a point."""
        spin = (vv == 0) & (ww != 0)
        if not spin.any():
            return
        room = {d: self.turn_angle(d, pts) < TWO_PI for d in (1.0, -1.0) if
                bool((np.sign(ww[spin]) == d).any())}
        for d, hit in room.items():
            out[spin & (np.sign(ww) == d)] = 0.0 if hit else float(max_range)

    def arc_distance_numpy(self, v: ArrayLike, omega: ArrayLike, points: ArrayLike,
                           max_range: float) -> FloatArray:
        """:meth:`arc_distance` in numpy (the reference of the C kernel)."""
        pts = _points(points)
        v_a, w_a = np.broadcast_arrays(np.asarray(v, float), np.asarray(omega, float))
        shape = v_a.shape
        vv, ww = v_a.reshape(-1), w_a.reshape(-1)
        out = np.full(vv.shape, float(max_range))
        if pts.shape[0] == 0:
            return out.reshape(shape)
        back = vv < 0
        if back.any():
            return self._both_ways(vv, ww, pts, max_range, back, numpy=True).reshape(shape)
        if bool(self.contains_numpy(pts).any()):
            return np.zeros(shape)
        with np.errstate(divide="ignore", invalid="ignore"):
            kappa = np.where(vv > 0, ww / np.where(vv > 0, vv, 1.0), 0.0)
        straight = (vv > 0) & (np.abs(kappa) < STRAIGHT_KAPPA)
        if straight.any():
            out[straight] = min(float(max_range), float(self._straight_to_contact(pts).min()))
        arc = (vv > 0) & ~straight
        if arc.any():
            k = kappa[arc]
            centre = np.column_stack((np.zeros(k.size), 1.0 / k))
            ang = self._rotation_to_contact(centre, np.sign(k), pts).min(axis=1)
            s = np.where(ang < TWO_PI, ang / np.abs(k), np.inf)
            out[arc] = np.minimum(s, float(max_range))
        self._spins(out, vv, ww, pts, max_range)
        return out.reshape(shape)

    def turn_angle(self, direction: float, points: ArrayLike) -> float:
        """Exact rotation [rad] about the reference point before the outline meets a point.

        The native kernel (:func:`mobo.control.native.polygon_turn`) when it is available,
        else :meth:`turn_angle_numpy`. The last point set's two answers (one per sense) are
        kept (:meth:`_kept`): a control cycle asks for them several times (its spinning
        candidates, the safety filter's turn in place) with the same points.
        """
        pts = _points(points)
        if pts.shape[0] == 0 or direction == 0:
            return TWO_PI
        sense = math.copysign(1.0, direction)
        if not native.enabled():
            return self.turn_angle_numpy(sense, pts)
        memo = self._kept(pts)
        angle = memo.get(("turn", sense))
        if angle is None:
            fast = native.polygon_turn(pts, self._v, sense)
            if fast is None:
                return self.turn_angle_numpy(sense, pts)
            angle = memo[("turn", sense)] = fast
        return float(angle)

    def turn_angle_numpy(self, direction: float, points: ArrayLike) -> float:
        """:meth:`turn_angle` in numpy (the reference of the C kernel)."""
        pts = _points(points)
        if pts.shape[0] == 0 or direction == 0:
            return TWO_PI
        if bool(self.contains_numpy(pts).any()):
            return 0.0
        ang = self._rotation_to_contact(np.zeros((1, 2)), np.array([math.copysign(1.0,
                                                                                   direction)]),
                                        pts)
        return float(ang.min())
