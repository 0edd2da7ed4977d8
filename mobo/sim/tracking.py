"""Moving-obstacle tracking: clusters of returns, associated over cycles, a Kalman filter each.

Every control period :meth:`Tracker.update` takes the fresh returns (robot frame), registers
them in the world frame by odometry (the robot pose, as :class:`~mobo.sim.memory.ObstacleMemory`
does) and

1. **clusters** them: single linkage, two returns closer than ``link`` are one object;
   a cluster wider than ``max_extent`` (its farthest return from its centroid) is
   *structure* (a wall): it is never tracked and never moves;
2. **associates** each object cluster with the track whose predicted centroid is nearest in
   the Mahalanobis metric of the innovation, within the chi-square gate ``gate`` (2 degrees
   of freedom) and ``max_jump`` metres; greedy, nearest pair first;
3. **filters** each track with a constant-velocity Kalman filter on the cluster centroid:
   state (x, y, vx, vy), white-acceleration process noise of spectral density ``accel^2``
   [m^2/s^3]. Each return has the range noise of the infrared model (docs/plants.md) along
   its ray, ``sigma (1 + growth e(d))`` with ``e(d)`` the distance of its range d outside
   ``band``, and ``shape`` across it; the measurement is the information-weighted mean of
   the cluster's returns, with covariance the inverse of their summed information plus
   ``shape^2 I`` (the centroid's shift with the viewpoint);
4. **births** a track for every unassociated object cluster farther than ``max_jump`` from
   every updated track (velocity 0 with standard deviation ``birth_speed``; a nearer
   cluster is a fragment of that track's object and shares its velocity), and **deaths**:
   a track not updated for ``max_age`` seconds is dropped (a moving one after ``coast``
   seconds: meanwhile it is predicted, :meth:`Tracker.ghosts`, and the returns it left in
   the obstacle memory are stale, :meth:`Tracker.stale`); at most ``max_tracks`` tracks
   are kept (the least recently updated go first).

A track is **moving** while it is within ``trusted_range + object_radius`` of the robot and
seen with at least ``min_returns`` returns (fewer do not tell which way the surface runs),
has ``confirm`` updates, its speed estimate u is at least ``min_speed`` and significantly
outside the hull of 0 and the *viewpoint velocities* u_s (squared Mahalanobis distance under
P_v, the velocity covariance, at least ``significance``: :func:`hull_distance`). u_s is how
the visible patch of a *static* surface would slide as the robot moves (the aperture effect:
a wall seen from a moving robot shows a cluster that travels with the robot):
:func:`viewpoint_velocity`, of each of the last ``viewpoint_window`` updates (the filter's
estimate of a static patch is an average of its past apparent velocities, inside their
hull); the robot's own velocity comes from the odometry poses of successive updates. Only
returns of a moving track's cluster get a velocity (the track's, rotated into the robot
frame); every other return, structure included, gets exactly 0, so a static world gives
zeros (the controller's static path, ``Observation(point_velocities=None)``). Everything is
deterministic (no random numbers). An object moving the way a static surface's patch would
slide (e.g. alongside the robot, at its speed) is not told from one: it stays static, as
without tracking.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from mobo.exceptions import ConfigError
from mobo.sim.sensors import IR_BAND, IR_GROWTH, IR_SIGMA
from mobo.types import Pose

__all__ = ["Track", "Tracker", "clusters"]

#: A 2 x 2 covariance [m^2].
Cov = NDArray[np.float64]


def viewpoint_velocity(points: NDArray[np.float64], origin: NDArray[np.float64],
                       v_robot: NDArray[np.float64], omega: float) -> NDArray[np.float64]:
    """World velocities (3, 2) [m/s] at which a static surface's visible patch may travel.

    The aperture effect: the patch is the cluster ``points`` (K, 2) [m, world] seen from
    ``origin`` (2,) [m] moving at ``v_robot`` (2,) [m/s] and turning at ``omega`` [rad/s];
    its ends are set by the rays (the fan's edges) or by the range limit, so it travels
    although the surface does not. With h = o + r d the centroid:

    * row 0, *rigid*: the patch moves with the rays, ``v + r omega d_perp``;
    * row 1, *slide*: with K >= 2 the surface is the line through h along the points'
      principal direction a (normal n); the ray to h stays on it, so
      ``n . (v + r' d + r omega d_perp) = 0`` gives r' and the patch moves at
      ``v + r' d + r omega d_perp`` (the rigid value with one point or within 60 deg of
      grazing, |n . d| < 0.5, where the noise of n would be amplified);
    * row 2, *window*: the range limit cuts the line around the robot's foot on it, which
      moves at ``(v . a) a`` (the rigid value with one point).
    """
    h = points.mean(axis=0)
    rel = h - origin
    r = float(np.hypot(*rel))
    rigid = np.asarray(v_robot, float).copy()
    if r <= 1e-9:
        return np.vstack((rigid, rigid, rigid))
    d = rel / r
    rigid = rigid + r * omega * np.array([-d[1], d[0]])
    if points.shape[0] < 2:
        return np.vstack((rigid, rigid, rigid))
    dev = points - h
    _, vecs = np.linalg.eigh(dev.T @ dev)
    n, a = vecs[:, 0], vecs[:, 1]  # the smallest spread: the line's normal
    nd = float(n @ d)
    slide = rigid if abs(nd) < 0.5 else rigid - float(n @ rigid) / nd * d
    return np.vstack((rigid, slide, float(a @ v_robot) * a))


def hull_distance(u: NDArray[np.float64], cov: NDArray[np.float64],
                  hyp: NDArray[np.float64]) -> float:
    """Squared Mahalanobis distance (metric ``cov^-1``) from ``u`` (2,) to the hull of ``hyp``.

    ``hyp`` (H, 2) are points (H >= 1); 0 inside their convex hull. In coordinates whitened
    by the Cholesky factor of ``cov`` it is the squared Euclidean distance to the hull
    (monotone-chain hull, then the nearest edge or vertex).
    """
    L = np.linalg.cholesky(cov)
    p = np.linalg.solve(L, u)
    pts = sorted({(float(a), float(b)) for a, b in np.linalg.solve(L, hyp.T).T})
    if len(pts) == 1:
        d = p - np.array(pts[0])
        return float(d @ d)

    def half(seq: list[tuple[float, float]]) -> list[tuple[float, float]]:
        out: list[tuple[float, float]] = []
        for q in seq:
            while len(out) >= 2 and ((out[-1][0] - out[-2][0]) * (q[1] - out[-2][1])
                                     - (out[-1][1] - out[-2][1]) * (q[0] - out[-2][0])) <= 0:
                out.pop()
            out.append(q)
        return out

    ring = np.array(half(pts)[:-1] + half(pts[::-1])[:-1])  # counter-clockwise
    edges = np.roll(ring, -1, axis=0) - ring
    rel = p - ring
    if ring.shape[0] >= 3 and (edges[:, 0] * rel[:, 1] - edges[:, 1] * rel[:, 0] >= 0).all():
        return 0.0
    ee = np.maximum(np.einsum("ij,ij->i", edges, edges), 1e-300)
    t = np.clip(np.einsum("ij,ij->i", rel, edges) / ee, 0.0, 1.0)
    f = rel - t[:, None] * edges
    return float(np.einsum("ij,ij->i", f, f).min())


def clusters(points: NDArray[np.float64], link: float) -> NDArray[np.intp]:
    """Single-linkage cluster label (0, 1, ...) of each point (N, 2) [m], by first appearance.

    Two points closer than ``link`` [m] are in the same cluster (transitively).
    """
    n = int(points.shape[0])
    labels = np.full(n, -1, dtype=np.intp)
    if n == 0:
        return labels
    d = points[:, None, :] - points[None, :, :]
    near = np.einsum("ijk,ijk->ij", d, d) <= link * link
    k = 0
    for i in range(n):
        if labels[i] >= 0:
            continue
        stack = [i]
        labels[i] = k
        while stack:
            j = stack.pop()
            for m in np.flatnonzero(near[j] & (labels < 0)):
                labels[m] = k
                stack.append(int(m))
        k += 1
    return labels


@dataclass
class Track:
    """One tracked object: Kalman state and covariance, world frame.

    Attributes:
        x: state (x [m], y [m], vx [m/s], vy [m/s]).
        P: state covariance (4, 4).
        hits: number of updates.
        last: time of the last update [s].
        ident: the track's number (birth order).
        views: the viewpoint velocities (3, 2) [m/s] of its recent updates, newest last
            (:func:`viewpoint_velocity`).
        moving: it was moving at its last update (:meth:`Tracker.is_moving`).
        path: its estimated centres (2,) [m] at its recent updates, newest last.

    """

    x: NDArray[np.float64]
    P: NDArray[np.float64]
    hits: int
    last: float
    ident: int
    views: list[NDArray[np.float64]] = field(default_factory=list)
    moving: bool = False
    path: list[NDArray[np.float64]] = field(default_factory=list)

    def predict(self, dt: float, q: float) -> None:
        """Constant-velocity prediction over ``dt`` [s], white acceleration density ``q``."""
        if dt <= 0:
            return
        F = np.eye(4)
        F[0, 2] = F[1, 3] = dt
        g = np.array([[dt ** 3 / 3, dt ** 2 / 2], [dt ** 2 / 2, dt]]) * q
        Q = np.zeros((4, 4))
        Q[np.ix_([0, 2], [0, 2])] = g
        Q[np.ix_([1, 3], [1, 3])] = g
        self.x = F @ self.x
        self.P = F @ self.P @ F.T + Q

    def innovation(self, z: NDArray[np.float64], r: Cov
                   ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Innovation of centroid ``z`` (2,) [m] and its covariance (noise ``r`` (2, 2) [m^2])."""
        return z - self.x[:2], self.P[:2, :2] + r

    def correct(self, z: NDArray[np.float64], r: Cov, t: float) -> None:
        """Kalman update with centroid ``z`` measured at ``t`` [s]."""
        y, S = self.innovation(z, r)
        K = self.P[:, :2] @ np.linalg.inv(S)
        self.x = self.x + K @ y
        self.P = (np.eye(4) - K[:, :2] @ np.eye(2, 4)) @ self.P
        self.P = 0.5 * (self.P + self.P.T)
        self.hits += 1
        self.last = t


@dataclass
class Tracker:
    """Tracks of moving objects from range returns (the module docstring gives the rules).

    Args:
        link: cluster link distance [m] (> 0).
        max_extent: clusters with a return farther than this from their centroid are
            structure, never tracked [m] (> 0).
        sigma: range noise of one return inside ``band`` [m] (>= 0; the suite's infrared
            sensor: 0.0562).
        band: (lo, hi) ranges [m] inside which the noise is ``sigma``.
        growth: relative noise growth per metre outside ``band`` [1/m] (>= 0).
        shape: centroid shift with the viewpoint, and a return's lateral noise [m] (> 0).
        accel: white-acceleration noise, spectral density ``accel^2`` [m^2/s^3] (> 0).
        birth_speed: velocity standard deviation of a new track [m/s] (> 0).
        gate: chi-square gate of the association (2 dof; 9.21 is 99 %) (> 0).
        max_jump: farthest a centroid may be from its prediction [m] (> 0).
        confirm: updates before a track may move (>= 1).
        min_returns: fewest returns of a cluster that may move (>= 1).
        min_speed: slowest speed that moves a point [m/s] (>= 0).
        significance: chi-square level of the speed (2 dof; 13.8 is 99.9 %) (>= 0).
        max_age: how long a track survives without an update [s] (> 0).
        max_tracks: most tracks kept (>= 1).
        object_radius: a tracked object's assumed radius [m] (>= 0; its centre is that far
            behind the seen face).
        trusted_range: a track is measured with its plain noise only while its predicted
            centre is nearer than this plus ``object_radius`` [m] (> 0; :meth:`_associate`).
        far_noise: the extra noise [m] of a farther track's measurement (>= 0).
        edge_range: a cluster end at least this far [m] next to a ray without a return may be
            the range limit cutting a surface (> 0; :meth:`truncated`).
        occlusion: a neighbouring return nearer than a cluster end by more than this [m] may
            hide its continuation (>= 0).
        coast: how long a moving track survives without an update [s] (> 0; it is predicted
            meanwhile: :meth:`ghosts`).
        ghost_points: points of a coasting moving track's circle (>= 1).
        trail_margin: remembered returns within ``object_radius`` plus this of a moving
            track's recent centres are dropped [m] (>= 0; :meth:`stale`).
        viewpoint_window: how many recent updates' viewpoint velocities a track keeps (>= 1;
            about the filter's memory: its velocity is an average of that many cycles).

    Raises:
        ConfigError: a parameter out of range (the error names it).

    """

    link: float = 0.2
    max_extent: float = 0.3
    sigma: float = IR_SIGMA
    band: tuple[float, float] = IR_BAND
    growth: float = IR_GROWTH
    shape: float = 0.03
    accel: float = 0.015
    birth_speed: float = 0.4
    gate: float = 9.21
    max_jump: float = 0.25
    confirm: int = 10
    min_returns: int = 3
    min_speed: float = 0.04
    significance: float = 13.8
    max_age: float = 0.3
    max_tracks: int = 32
    object_radius: float = 0.15
    trusted_range: float = 0.55
    far_noise: float = 0.15
    edge_range: float = 0.5
    occlusion: float = 0.1
    viewpoint_window: int = 60
    coast: float = 2.0
    ghost_points: int = 8
    trail_margin: float = 0.1
    _tracks: list[Track] = field(init=False, repr=False)
    _now: float = field(init=False, repr=False, default=-math.inf)
    _born: int = field(init=False, repr=False, default=0)
    _pose: tuple[float, float, float] | None = field(init=False, repr=False, default=None)

    def __post_init__(self) -> None:
        for name in ("link", "max_extent", "shape", "accel", "birth_speed", "gate",
                     "max_jump", "sigma", "min_speed", "significance", "max_age", "growth",
                     "edge_range", "occlusion", "trusted_range", "object_radius", "coast",
                     "trail_margin", "far_noise"):
            x = getattr(self, name)
            strict = name not in ("sigma", "min_speed", "significance", "growth", "occlusion",
                                  "object_radius", "trail_margin", "far_noise")
            if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x) \
                    or x < 0 or (strict and x == 0):
                raise ConfigError(f"tracking.{name}", f"must be a finite number "
                                  f"{'>' if strict else '>='} 0, got {x!r}")
            setattr(self, name, float(x))
        for name in ("confirm", "max_tracks", "viewpoint_window", "ghost_points", "min_returns"):
            x = getattr(self, name)
            if isinstance(x, bool) or not isinstance(x, int | np.integer) or x < 1:
                raise ConfigError(f"tracking.{name}", f"must be an integer >= 1, got {x!r}")
            setattr(self, name, int(x))
        band = self.band
        if not isinstance(band, list | tuple) or len(band) != 2 or not all(
                isinstance(b, int | float) and math.isfinite(b) for b in band) \
                or not 0 <= band[0] <= band[1]:
            raise ConfigError("tracking.band", f"must be (lo, hi) [m] with 0 <= lo <= hi, "
                                               f"got {band!r}")
        self.band = (float(band[0]), float(band[1]))
        self.reset()

    def reset(self) -> None:
        """Forget every track (start of an episode)."""
        self._tracks = []
        self._now = -math.inf
        self._born = 0
        self._pose = None

    @property
    def tracks(self) -> list[Track]:
        """The current tracks (read them, do not change them)."""
        return list(self._tracks)

    def params(self) -> dict[str, float | int]:
        """The parameters (for an episode's record)."""
        return {k: getattr(self, k) for k in (
            "link", "max_extent", "sigma", "band", "growth", "shape", "accel", "birth_speed",
            "gate", "max_jump", "confirm", "min_speed", "significance", "max_age", "max_tracks",
            "object_radius", "trusted_range", "edge_range", "occlusion", "viewpoint_window",
            "coast", "ghost_points", "trail_margin", "far_noise", "min_returns")}

    def is_moving(self, tr: Track) -> bool:
        """Whether a track moves: confirmed, fast enough and significantly so."""
        if tr.hits < self.confirm:
            return False
        u = tr.x[2:]
        if float(u @ u) < self.min_speed ** 2:
            return False
        hyp = np.vstack((np.zeros((1, 2)), self.static_velocities(tr)))
        return hull_distance(u, tr.P[2:, 2:], hyp) >= self.significance

    def static_velocities(self, tr: Track) -> NDArray[np.float64]:
        """The velocities (H, 2) [m/s] a static surface would show in ``tr``'s estimate.

        Each kind of viewpoint velocity (rigid, slide, window) averaged over the track's
        recent views where it applies: the filter's estimate of a static patch is an average
        of its past apparent velocities.
        """
        if not tr.views:
            return np.zeros((1, 2))
        views = np.array(tr.views)  # (V, 3, 2)
        seen = ~np.isnan(views[:, :, 0])
        rows = [np.nanmean(views[:, k], axis=0) for k in range(3) if seen[:, k].any()]
        return np.array(rows) if rows else np.zeros((1, 2))

    def update(self, t: float, pose: Pose, points: NDArray[np.float64],
               ranges: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
        """Add one cycle's returns; the velocity of each (N, 2) [m/s] in the robot frame.

        Args:
            t: time [s]; must not decrease between calls.
            pose: robot pose (x [m], y [m], heading [rad]) in the world frame (the points'
                frame).
            points: (N, 2) returns in the robot frame [m].
            ranges: the scan the points come from, one range per ray of a fan in angle order
                [m] (``inf``: no return), the points being its finite entries in order; it
                tells a whole object from a truncated view (:meth:`truncated`). ``None``:
                every cluster may be truncated.

        Raises:
            ConfigError: time going backwards, or ``ranges`` not matching the points.

        """
        t = float(t)
        if not math.isfinite(t) or t < self._now:
            raise ConfigError("t", f"must be finite and not decrease (last {self._now}), got {t}")
        dt = t - self._now if math.isfinite(self._now) else 0.0
        self._now = t
        pts = np.asarray(points, float).reshape(-1, 2)
        x, y, th = pose
        c, s = math.cos(th), math.sin(th)
        world = np.column_stack((x + c * pts[:, 0] - s * pts[:, 1],
                                 y + s * pts[:, 0] + c * pts[:, 1]))
        q = self.accel ** 2
        for tr in self._tracks:
            tr.predict(dt, q)
        labels = clusters(world, self.link)
        origin = np.array([x, y], float)
        objects = self._objects(world, pts, labels, origin)
        owner, fragments = self._associate(objects, t, origin)
        self._views(world, labels, origin, self._ego(pose, dt),
                    {k: v for k, v in owner.items() if k not in fragments},
                    self._rays(ranges, pts.shape[0]))
        size = np.bincount(labels, minlength=1) if labels.size else np.zeros(1, int)
        for label, tr in owner.items():
            if label in fragments:
                continue
            near = float(np.hypot(*(tr.x[:2] - origin))) <= self.trusted_range + self.object_radius
            tr.moving = near and size[label] >= self.min_returns and self.is_moving(tr)
            tr.path.append(tr.x[:2].copy())
            del tr.path[:-self.viewpoint_window]
        self._tracks = [tr for tr in self._tracks if tr.last >= t - (
            self.coast if tr.moving else self.max_age) - 1e-9]
        if len(self._tracks) > self.max_tracks:
            self._tracks.sort(key=lambda tr: -tr.last)
            del self._tracks[self.max_tracks:]
        vel = np.zeros_like(pts)
        for label, tr in owner.items():
            if tr.moving:
                ux, uy = float(tr.x[2]), float(tr.x[3])
                vel[labels == label] = (c * ux + s * uy, -s * ux + c * uy)
        return vel

    def ghosts(self, pose: Pose) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Points and velocities (M, 2) of the moving tracks not seen at the last update.

        A moving object that left the fan (or is hidden) is still somewhere: each coasting
        moving track gives ``ghost_points`` points on a circle of ``object_radius`` around
        its predicted centre, with its velocity, in the frame of ``pose`` [m, m/s].
        """
        x, y, th = pose
        c, s = math.cos(th), math.sin(th)
        ang = np.linspace(0.0, 2.0 * math.pi, self.ghost_points, endpoint=False)
        ring = self.object_radius * np.column_stack((np.cos(ang), np.sin(ang)))
        pts, vel = [], []
        for tr in self._tracks:
            if not tr.moving or tr.last >= self._now:
                continue
            w = tr.x[:2] + ring - (x, y)
            pts.append(np.column_stack((c * w[:, 0] + s * w[:, 1], -s * w[:, 0] + c * w[:, 1])))
            u = (c * tr.x[2] + s * tr.x[3], -s * tr.x[2] + c * tr.x[3])
            vel.append(np.tile(u, (self.ghost_points, 1)))
        if not pts:
            return np.zeros((0, 2)), np.zeros((0, 2))
        return np.vstack(pts), np.vstack(vel)

    def stale(self, pose: Pose) -> NDArray[np.float64]:
        """Discs (K, 3) (x [m], y [m], radius [m]) in the frame of ``pose`` a moving track left.

        Its recent centres and its current one, radius ``object_radius + trail_margin``:
        remembered returns there are the object's own, at places it has left
        (:class:`~mobo.sim.stages.ObstacleMemoryStage` drops them).
        """
        x, y, th = pose
        c, s = math.cos(th), math.sin(th)
        cen = [p for tr in self._tracks if tr.moving for p in (*tr.path, tr.x[:2])]
        if not cen:
            return np.zeros((0, 3))
        w = np.array(cen) - (x, y)
        return np.column_stack((c * w[:, 0] + s * w[:, 1], -s * w[:, 0] + c * w[:, 1],
                                np.full(w.shape[0], self.object_radius + self.trail_margin)))

    def _rays(self, ranges: NDArray[np.float64] | None, n: int
              ) -> tuple[NDArray[np.float64], NDArray[np.intp]] | None:
        """(ranges, ray index of each point) of a scan, checked against the point count."""
        if ranges is None:
            return None
        r = np.asarray(ranges, float).reshape(-1)
        idx = np.flatnonzero(np.isfinite(r))
        if idx.shape[0] != n:
            raise ConfigError("ranges", f"must have one finite range per point: {idx.shape[0]} "
                                        f"finite ranges for {n} points")
        return r, idx

    def cuts(self, ray: NDArray[np.intp], ranges: NDArray[np.float64]) -> set[str]:
        """What may cut the view of a cluster on rays ``ray`` short of the object's ends.

        ``"fan"``: an end ray is the fan's first or last; ``"range"``: an end's outer
        neighbour has no return while the end is at least ``edge_range`` away (the range
        limit may cut a surface); ``"occluded"``: an end's neighbour returns more than
        ``occlusion`` in front of it (something may hide the continuation). Empty: the
        cluster is a whole object.
        """
        out: set[str] = set()
        i0, i1 = int(ray.min()), int(ray.max())
        if i0 == 0 or i1 == ranges.shape[0] - 1:
            out.add("fan")
        for end, nb in ((i0, i0 - 1), (i1, i1 + 1)):
            if nb < 0 or nb >= ranges.shape[0]:
                continue
            if not np.isfinite(ranges[nb]):
                if ranges[end] >= self.edge_range:
                    out.add("range")
            elif ranges[nb] < ranges[end] - self.occlusion:
                out.add("occluded")
        return out

    def _views(self, world: NDArray[np.float64], labels: NDArray[np.intp],
               origin: NDArray[np.float64], ego: tuple[NDArray[np.float64], float],
               updated: dict[int, Track],
               rays: tuple[NDArray[np.float64], NDArray[np.intp]] | None) -> None:
        """Append each updated track's viewpoint velocities (:func:`viewpoint_velocity`).

        Rows (rigid, slide, window), NaN where that cause cannot apply (:meth:`cuts`): the
        rigid one only when the fan's edge or an occluder may cut the view, the window one
        only when the range limit may; a view the rays do not cut (a whole object's face
        depends on where the robot is, not where it looks) slides without the turn.
        """
        v_robot, omega = ego
        for label, tr in updated.items():
            sel = labels == label
            cut = {"fan", "range", "occluded"} if rays is None else self.cuts(rays[1][sel],
                                                                              rays[0])
            rays_cut = bool(cut & {"fan", "occluded"})
            view = viewpoint_velocity(world[sel], origin, v_robot, omega if rays_cut else 0.0)
            if not rays_cut:
                view[0] = np.nan
            if "range" not in cut:
                view[2] = np.nan
            tr.views.append(view)
            del tr.views[:-self.viewpoint_window]

    def _ego(self, pose: Pose, dt: float) -> tuple[NDArray[np.float64], float]:
        """The robot's world velocity (2,) [m/s] and turn rate [rad/s] from the last pose."""
        last, self._pose = self._pose, (float(pose[0]), float(pose[1]), float(pose[2]))
        if last is None or dt <= 0:
            return np.zeros(2), 0.0
        dth = math.remainder(self._pose[2] - last[2], math.tau)
        return (np.array([self._pose[0] - last[0], self._pose[1] - last[1]]) / dt,
                dth / dt)

    def _objects(self, world: NDArray[np.float64], rel: NDArray[np.float64],
                 labels: NDArray[np.intp], origin: NDArray[np.float64]
                 ) -> dict[int, tuple[NDArray[np.float64], Cov]]:
        """Cluster label -> (centroid (2,) [m], its covariance (2, 2) [m^2]), objects only.

        ``rel`` are the returns in the robot frame (their ranges), ``origin`` the robot's
        position (the rays' origin, world frame). The measured
        point is the returns' mean moved ``object_radius`` farther along its ray: the centre
        of a disc of that radius whose face was seen (the face's mean shifts around an
        object as the robot passes it; its centre does not).
        """
        out: dict[int, tuple[NDArray[np.float64], Cov]] = {}
        d = np.hypot(rel[:, 0], rel[:, 1])
        lo, hi = self.band
        sig = self.sigma * (1.0 + self.growth * np.maximum(0.0, np.maximum(lo - d, d - hi)))
        for label in range(int(labels.max()) + 1 if labels.size else 0):
            sel = labels == label
            mem = world[sel]
            if float(np.hypot(*(mem - mem.mean(axis=0)).T).max()) > self.max_extent:
                continue
            info = np.zeros((2, 2))
            acc = np.zeros(2)
            for p, s, dist in zip(mem, sig[sel], d[sel], strict=True):
                n = (p - origin) / max(float(dist), 1e-9)  # the ray, world frame
                C = (s * s) * np.outer(n, n) + self.shape ** 2 * np.eye(2)
                W = np.linalg.inv(C)
                info += W
                acc += W @ p
            cov = np.linalg.inv(info)
            face = cov @ acc
            ray = face - origin
            centre = face + self.object_radius * ray / max(float(np.hypot(*ray)), 1e-9)
            out[label] = (centre, cov + self.shape ** 2 * np.eye(2))
        return out

    def _associate(self, objects: dict[int, tuple[NDArray[np.float64], Cov]],
                   t: float, origin: NDArray[np.float64]) -> tuple[dict[int, Track], set[int]]:
        """Gate, pair (nearest first), correct; birth the rest.

        A paired track is measured with its plain noise only while its *predicted* centre is
        within ``trusted_range + object_radius`` of the robot (``origin``), else with
        ``far_noise`` more: farther returns are kept by the sensor only when their noise is
        negative (its range limit), so their mean is biased toward the robot and a static
        object would seem to move away as the robot approaches; deciding by the prediction
        keeps the decision independent of the noise.

        Returns:
            Cluster label -> its track, and the labels of the fragments (clusters given to
            a track updated with another cluster).
        """
        pairs = []
        for label, (z, r) in objects.items():
            for i, tr in enumerate(self._tracks):
                y, S = tr.innovation(z, r)
                if float(y @ y) > self.max_jump ** 2:
                    continue
                m = float(y @ np.linalg.solve(S, y))
                if m <= self.gate:
                    pairs.append((m, label, i))
        pairs.sort()
        owner: dict[int, Track] = {}
        used: set[int] = set()
        for _m, label, i in pairs:
            if label in owner or i in used:
                continue
            z, r = objects[label]
            tr = self._tracks[i]
            far = float(np.hypot(*(tr.x[:2] - origin))) > self.trusted_range + self.object_radius
            # too far to be measured without bias: followed loosely (never significant)
            tr.correct(z, r + (self.far_noise ** 2 if far else 0.0) * np.eye(2), t)
            owner[label] = tr
            used.add(i)
        fragments: set[int] = set()
        for label, (z, r) in objects.items():
            if label in owner:
                continue
            near = [tr for tr in owner.values()
                    if float(np.hypot(*(tr.x[:2] - z))) <= self.max_jump]
            if near:  # a fragment of an updated track's object
                owner[label] = min(near, key=lambda tr: float(np.hypot(*(tr.x[:2] - z))))
                fragments.add(label)
                continue
            P = np.zeros((4, 4))
            P[:2, :2] = r
            P[2, 2] = P[3, 3] = self.birth_speed ** 2
            tr = Track(np.array([z[0], z[1], 0.0, 0.0]), P, 1, t, self._born)
            self._born += 1
            self._tracks.append(tr)
            owner[label] = tr
        return owner, fragments
