"""Range sensors: the paper's infrared head fan and a 2D laser, registered in :data:`SENSORS`.

Both share one interface::

    points = sensor.read(space, sensor_pose, frame_pose)   # (M, 2) [m]

Rays start at ``sensor_pose`` (world frame), hit obstacle shapes (robot shapes are
skipped through :data:`~mobo.sim.plants.base.OBSTACLE_QUERY`), and each return becomes an
obstacle point expressed in the frame of ``frame_pose`` (the controller's robot frame,
``plant.pose()``: x forward, y left). Rays without a return (nothing within range,
or a dropout) give no point unless ``no_return="max"`` asks for a point at maximum
range. Noise comes from the sensor's own :class:`numpy.random.Generator`, so the
same seed and the same call sequence give the same readings.

Noise model of :class:`InfraredSensor` (docs/plants.md): the true range ``d`` is
perturbed by Gaussian noise of standard deviation
``sigma(d) = sigma * (1 + growth * e(d))`` where ``e(d)`` is the distance [m] by
which ``d`` lies outside the effective band ``[lo, hi]`` (0 inside it); each ray
drops out with probability ``dropout``. Readings beyond ``max_range`` are lost.
"""

from __future__ import annotations

import difflib
import inspect
import math
import numbers
from typing import Any

import numpy as np
import pymunk

from mobo.exceptions import ConfigError
from mobo.registry import Registry
from mobo.sim import scan_kernels
from mobo.sim.chipmunk import SegmentCaster
from mobo.sim.plants.base import OBSTACLE_QUERY
from mobo.types import to_frame

#: Registry of sensor classes: ``SENSORS.get("infrared")(**params)``.
SENSORS: Registry = Registry("sensor")

Pose = tuple[float, float, float]

#: The suite's infrared noise model (the paper's sensor): sigma [m] inside the effective band
#: [m], growing by this factor per metre outside it (InfraredSensor, and the tracker's default).
IR_SIGMA = 0.0562
IR_BAND = (0.25, 0.45)
IR_GROWTH = 5.0
#: Most rays (beams) one sensor may cast per scan: each scan costs time and memory in
#: proportion (a 360-beam laser is the largest shipped).
MAX_RAYS = 10_000
#: Longest ``max_range`` accepted [m]: beyond mobile-robot lasers (the shipped BARN laser has
#: 30 m, long-range units 100-300 m). The scan map samples each ray every half cell up to its
#: range (``MapGuide.hit_range`` is the laser's range in the BARN runs), so memory grows with
#: rays x range: see :data:`MAX_SCAN_LENGTH`.
MAX_RANGE = 1000.0
#: Most ray length one scan may sum, rays x ``max_range`` [m]: 1e5 m is 4e6 samples at the
#: scan map's 2.5 cm (half its 5 cm cell), about 130 MB of temporaries (32 bytes a sample), well
#: under 1 GiB; the shipped sensors sum at most 21 600 m (720 beams x 30 m).
MAX_SCAN_LENGTH = 1e5
#: Constructor arguments a scenario file may not set (the loop supplies them).
RESERVED = ("seed", "shape_filter")


def _rng(seed: int | np.random.Generator | None) -> np.random.Generator:
    return seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)


def _check(name: str, value: float, lo: float = 0.0, strict: bool = True) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ConfigError(name, f"must be a number, got {value!r} ({type(value).__name__})")
    x = float(value)
    if not math.isfinite(x) or x < lo or (strict and x == lo):
        raise ConfigError(name, f"must be {'>' if strict else '>='} {lo}, got {value!r}")
    return x


def _count(name: str, value: Any) -> int:
    """A ray count: an integer in [1, :data:`MAX_RAYS`] (``ConfigError`` naming ``name``)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ConfigError(name, f"must be an integer, got {value!r} ({type(value).__name__})")
    if not 1 <= int(value) <= MAX_RAYS:
        raise ConfigError(name, f"must be in 1..{MAX_RAYS} (the limit of rays per scan), "
                                f"got {value!r}")
    return int(value)


def check_sensor_params(cls: type, params: dict[str, Any]) -> Any:
    """Build a sensor from file parameters to check them; return it.

    Args:
        cls: the sensor class (``SENSORS.get(kind)``).
        params: keyword arguments as a scenario's ``[sensor.params]`` gives them.

    Raises:
        ConfigError: an unknown or reserved parameter (with "did you mean"), or a value the
            sensor refuses; the error names the parameter.

    """
    names = [n for n in inspect.signature(cls).parameters if n not in ("self", *RESERVED)]
    for key in params:
        if key in RESERVED:
            raise ConfigError(key, "is set by the simulation, not by the scenario file")
        if key not in names:
            close = difflib.get_close_matches(key, names, n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise ConfigError(key, f"unknown sensor parameter (known: {', '.join(names)}){hint}")
    return cls(**params)


class _RaySensor:
    """Common machinery: ray directions, exact ranges, noise, dropouts, frame change."""

    max_range: float
    no_return: str

    def __init__(self, n_rays: int, fov: float, max_range: float, dropout: float,
                 seed: int | np.random.Generator | None, no_return: str,
                 shape_filter: pymunk.ShapeFilter | None, ray_name: str = "n_rays") -> None:
        self.n_rays = _count(ray_name, n_rays)
        self.fov = _check("fov", fov)
        self.max_range = _check("max_range", max_range)
        if self.max_range > MAX_RANGE or self.n_rays * self.max_range > MAX_SCAN_LENGTH:
            raise ConfigError("max_range", f"must be at most {MAX_RANGE:g} m and at most "
                              f"{MAX_SCAN_LENGTH:g} m / {ray_name} (the limit of ray length "
                              f"per scan) = {MAX_SCAN_LENGTH / self.n_rays:g} m for "
                              f"{self.n_rays} {ray_name}, got {max_range!r}")
        self.dropout = _check("dropout", dropout, strict=False)
        if self.dropout > 1:
            raise ConfigError("dropout", f"must be in [0, 1], got {dropout!r}")
        if not isinstance(no_return, str) or no_return not in ("drop", "max"):
            raise ConfigError("no_return", f"must be 'drop' or 'max', got {no_return!r}")
        self.no_return = no_return
        self.filter = OBSTACLE_QUERY if shape_filter is None else shape_filter
        self.rng = _rng(seed)
        if self.n_rays == 1:
            self.angles = np.zeros(1)
        else:
            self.angles = np.linspace(-self.fov / 2, self.fov / 2, self.n_rays)
        self._cos = np.cos(self.angles)
        self._sin = np.sin(self.angles)
        self._caster = SegmentCaster()

    def directions(self, heading: float) -> np.ndarray:
        """Return unit ray directions (n_rays, 2), world frame, for a sensor heading [rad]."""
        c, s = math.cos(heading), math.sin(heading)
        return np.column_stack((c * self._cos - s * self._sin, s * self._cos + c * self._sin))

    def true_ranges(self, space: pymunk.Space, sensor_pose: Pose) -> np.ndarray:
        """Exact range [m] of every ray to the first obstacle (``inf`` for no hit)."""
        x, y, th = sensor_pose
        d = (self.directions(th) * self.max_range).tolist()
        out = np.full(self.n_rays, np.inf)
        first = self._caster.bind(space, (x, y), 0.0, self.filter)  # segment_query_first
        for i, (dx, dy) in enumerate(d):
            alpha = first((x + dx, y + dy))
            if alpha is not None:
                out[i] = alpha * self.max_range
        return out

    def _noisy(self, r: np.ndarray) -> np.ndarray:
        return r

    def scan(self, space: pymunk.Space, sensor_pose: Pose) -> np.ndarray:
        """Measured range [m] of every ray, noise and dropouts applied (``inf``: no return).

        Args:
            space: the pymunk world.
            sensor_pose: sensor (x [m], y [m], heading [rad]) in the world frame.

        Returns:
            (n_rays,) ranges along :attr:`angles`; a ray with nothing within
            ``max_range`` or a dropout gives ``inf``.

        """
        r = self._noisy(self.true_ranges(space, sensor_pose))
        if self.dropout > 0:
            r[self.rng.random(self.n_rays) < self.dropout] = np.inf
        r[~(r <= self.max_range)] = np.inf
        return r

    def to_points(self, ranges: np.ndarray, sensor_pose: Pose, frame_pose: Pose) -> np.ndarray:
        """Turn :meth:`scan` ranges into obstacle points (M, 2) [m] in the frame of ``frame_pose``.

        Rays without a return give no point, or a point at ``max_range`` with
        ``no_return="max"``.
        """
        r = np.asarray(ranges, dtype=float)
        lost = ~(r <= self.max_range)
        x, y, th = sensor_pose
        dirs = self.directions(th)
        if self.no_return == "max":
            r = np.where(lost, self.max_range, r)
        else:
            keep = ~lost
            r, dirs = r[keep], dirs[keep]
        world = np.column_stack((x + r * dirs[:, 0], y + r * dirs[:, 1]))
        return to_frame(world, frame_pose)

    def read(self, space: pymunk.Space, sensor_pose: Pose, frame_pose: Pose) -> np.ndarray:
        """Obstacle points (M, 2) [m] in the frame of ``frame_pose``.

        The same as ``to_points(scan(space, sensor_pose), sensor_pose, frame_pose)``.

        Args:
            space: the pymunk world.
            sensor_pose: sensor (x [m], y [m], heading [rad]) in the world frame.
            frame_pose: pose of the frame the points are returned in (the controller's).

        Returns:
            One row per ray with a return (all rays with ``no_return="max"``).

        """
        return self.to_points(self.scan(space, sensor_pose), sensor_pose, frame_pose)


@SENSORS.register("infrared")
class InfraredSensor(_RaySensor):
    """The paper's infrared head sensor as a fan of rays.

    Args:
        n_rays: number of rays.
        fov: field of view [rad], rays spread evenly over it.
        max_range: largest range [m] (the paper: 0.80 m).
        effective: effective band (lo, hi) [m] (the paper: 0.25-0.45 m).
        sigma: range noise standard deviation inside the band [m] (the paper's 5.62 cm).
        growth: relative noise growth per metre outside the band [1/m].
        dropout: probability that a ray gives no return.
        seed: seed or generator for noise and dropouts.
        no_return: ``"drop"`` (no point) or ``"max"`` (a point at ``max_range``).
        shape_filter: query filter; default skips robot shapes.

    """

    def __init__(self, n_rays: int = 9, fov: float = math.radians(60.0), max_range: float = 0.8,
                 effective: tuple[float, float] = IR_BAND, sigma: float = IR_SIGMA,
                 growth: float = IR_GROWTH, dropout: float = 0.02,
                 seed: int | np.random.Generator | None = None, no_return: str = "drop",
                 shape_filter: pymunk.ShapeFilter | None = None) -> None:
        super().__init__(n_rays, fov, max_range, dropout, seed, no_return, shape_filter)
        if not isinstance(effective, list | tuple) or len(effective) != 2:
            raise ConfigError("effective", f"must be a pair (lo, hi) [m], got {effective!r}")
        lo, hi = (_check("effective", e, strict=False) for e in effective)
        if not 0 <= lo <= hi:
            raise ConfigError("effective", f"must be 0 <= lo <= hi, got {effective!r}")
        self.effective = (lo, hi)
        self.sigma = _check("sigma", sigma, strict=False)
        self.growth = _check("growth", growth, strict=False)

    def sigma_at(self, d: np.ndarray | float) -> np.ndarray:
        """Noise standard deviation [m] at true range ``d`` [m]."""
        lo, hi = self.effective
        d = np.asarray(d, dtype=float)
        excess = np.maximum(0.0, np.maximum(lo - d, d - hi))
        return self.sigma * (1.0 + self.growth * excess)

    def _noisy(self, r: np.ndarray) -> np.ndarray:
        # Always draw n_rays normals so the random stream does not depend on the scene.
        z = self.rng.standard_normal(self.n_rays)
        hit = np.isfinite(r)
        out = r.copy()
        out[hit] = np.maximum(0.0, r[hit] + z[hit] * self.sigma_at(r[hit]))
        return out


@SENSORS.register("laser")
class Laser2D(_RaySensor):
    """A planar laser scanner (for the BARN-like benchmarks).

    Circles, zero-radius segments and zero-radius polygons that the query filter
    sees are intersected analytically in numpy (exact, same result as
    ``space.segment_query_first``); any other obstacle shape makes the read fall back
    to one ``segment_query_first`` per beam. ``method="query"`` forces the fallback.

    Args:
        fov: field of view [rad].
        beams: number of beams.
        max_range: largest range [m].
        sigma: Gaussian range noise [m].
        dropout: probability that a beam gives no return.
        seed: seed or generator.
        no_return: ``"drop"`` or ``"max"``.
        method: ``"auto"`` (analytic where exact) or ``"query"``.
        shape_filter: query filter; default skips robot shapes.

    """

    def __init__(self, fov: float = math.radians(270.0), beams: int = 360, max_range: float = 4.0,
                 sigma: float = 0.01, dropout: float = 0.0,
                 seed: int | np.random.Generator | None = None, no_return: str = "drop",
                 method: str = "auto", shape_filter: pymunk.ShapeFilter | None = None) -> None:
        super().__init__(beams, fov, max_range, dropout, seed, no_return, shape_filter, "beams")
        if not isinstance(method, str) or method not in ("auto", "query"):
            raise ConfigError("method", f"must be 'auto' or 'query', got {method!r}")
        self.method = method
        self.sigma = _check("sigma", sigma, strict=False)
        self._static_key: tuple[int, int] | None = None
        self._static: tuple[np.ndarray, np.ndarray, bool] | None = None
        self._movers: list[Any] = []

    def _noisy(self, r: np.ndarray) -> np.ndarray:
        z = self.rng.standard_normal(self.n_rays)
        hit = np.isfinite(r)
        out = r.copy()
        out[hit] = np.maximum(0.0, r[hit] + self.sigma * z[hit])
        return out

    def _geometry(self, shapes: list[Any]) -> tuple[np.ndarray, np.ndarray, bool]:
        """Circles (K, 3) [cx, cy, r], segments (S, 4) [ax, ay, bx, by]; ok=False if not exact."""
        circles: list[tuple[float, float, float]] = []
        segs: list[tuple[float, float, float, float]] = []
        ok = True
        flt = self.filter
        for sh in shapes:
            if flt.rejects_collision(sh.filter):
                continue  # invisible to segment_query_first too (robot shapes)
            body = sh.body
            if isinstance(sh, pymunk.Circle):
                c = body.local_to_world(sh.offset)
                circles.append((c.x, c.y, sh.radius))
            elif isinstance(sh, pymunk.Segment) and sh.radius == 0:
                a, b = body.local_to_world(sh.a), body.local_to_world(sh.b)
                segs.append((a.x, a.y, b.x, b.y))
            elif isinstance(sh, pymunk.Poly) and sh.radius == 0:
                vs = [body.local_to_world(v) for v in sh.get_vertices()]
                for i in range(len(vs)):
                    a, b = vs[i], vs[(i + 1) % len(vs)]
                    segs.append((a.x, a.y, b.x, b.y))
            else:
                ok = False
        return (np.array(circles, dtype=float).reshape(-1, 3),
                np.array(segs, dtype=float).reshape(-1, 4), ok)

    def true_ranges(self, space: pymunk.Space, sensor_pose: Pose) -> np.ndarray:
        """Exact range [m] of every beam to the first obstacle (``inf`` for no hit)."""
        if self.method == "query":
            return super().true_ranges(space, sensor_pose)
        shapes = space.shapes
        key = (id(space), len(shapes))
        if key != self._static_key or self._static is None:
            # classify once per world (a shape added or removed changes the key); the
            # static geometry is fixed, moving shapes are re-read every scan
            statics = [sh for sh in shapes if _is_static(sh)]
            self._movers = [sh for sh in shapes if not _is_static(sh)]
            self._static = self._geometry(statics)
            self._static_key = key
        c_s, s_s, ok_s = self._static
        c_m, s_m, ok_m = self._geometry(self._movers)
        if not (ok_s and ok_m):
            return super().true_ranges(space, sensor_pose)
        circles = np.vstack((c_s, c_m)) if len(c_m) else c_s
        segs = np.vstack((s_s, s_m)) if len(s_m) else s_s
        x, y, th = sensor_pose
        d = self.directions(th)
        r = np.full(self.n_rays, np.inf)
        rmax = self.max_range
        if len(circles):
            r = _cast_circles(r, x, y, d, circles, rmax)
        if len(segs):
            r = _cast_segments(r, x, y, d, segs, rmax)
        r[r > rmax] = np.inf
        return r


def _is_static(shape: pymunk.Shape) -> bool:
    """Whether ``shape`` sits on a static body (its geometry never moves)."""
    return shape.body is not None and shape.body.body_type == pymunk.Body.STATIC


def _cast_circles(r: np.ndarray, x: float, y: float, d: np.ndarray, circles: np.ndarray,
                  rmax: float) -> np.ndarray:
    """Ranges ``r`` (N,) [m] shortened to the first hit of the rays on the circles.

    Args:
        r: range of every ray so far [m] (``inf``: no hit yet).
        x: ray origin x [m].
        y: ray origin y [m].
        d: unit ray directions (N, 2).
        circles: (K, 3) rows [cx, cy, radius] [m].
        rmax: largest range [m]; circles farther away are skipped.

    """
    mx, my = x - circles[:, 0], y - circles[:, 1]
    rad = circles[:, 2]
    near = np.hypot(mx, my) - rad <= rmax
    if not near.any():
        return r
    mx, my, rad = mx[near], my[near], rad[near]
    cc = mx * mx + my * my - rad * rad  # (K,)
    fast = scan_kernels.cast_circles(r, d, mx, my, cc)  # the same expressions in C
    if fast is not None:
        return fast
    b = d[:, :1] * mx + d[:, 1:] * my  # (N, K)
    disc = b * b - cc
    with np.errstate(invalid="ignore"):
        t = -b - np.sqrt(disc)
    t = np.where(cc <= 0, 0.0, t)  # start inside a circle: hit at 0
    valid = (disc >= 0) & (t >= 0)
    t = np.where(valid, t, np.inf)
    return np.minimum(r, t.min(axis=1))


def _cast_segments(r: np.ndarray, x: float, y: float, d: np.ndarray, segs: np.ndarray,
                   rmax: float) -> np.ndarray:
    """Ranges ``r`` (N,) [m] shortened to the first hit of the rays on the segments.

    Args:
        r: range of every ray so far [m] (``inf``: no hit yet).
        x: ray origin x [m].
        y: ray origin y [m].
        d: unit ray directions (N, 2).
        segs: (S, 4) rows [ax, ay, bx, by] [m].
        rmax: largest range [m]; segments farther away are skipped.

    """
    ax, ay = segs[:, 0] - x, segs[:, 1] - y
    ex, ey = segs[:, 2] - segs[:, 0], segs[:, 3] - segs[:, 1]
    near = np.minimum(np.hypot(ax, ay), np.hypot(ax + ex, ay + ey)) <= rmax + np.hypot(ex, ey)
    if not near.any():
        return r
    ax, ay, ex, ey = ax[near], ay[near], ex[near], ey[near]
    dx, dy = d[:, :1], d[:, 1:]
    den = dx * ey - dy * ex  # (N, S)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (ax * ey - ay * ex) / den
        u = (ax * dy - ay * dx) / den
    valid = (np.abs(den) > 1e-12) & (t >= 0) & (u >= 0) & (u <= 1)
    t = np.where(valid, t, np.inf)
    return np.minimum(r, t.min(axis=1))
