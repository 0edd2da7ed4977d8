"""The observation pipeline: small stages between the sensor and the controller.

Every control period the closed loop (:func:`mobo.sim.loop.simulate`) reads the sensor into a
:class:`Perception` and passes it through its stages in order; each stage is a callable
``stage(perception) -> perception`` that returns a new value (the input is never changed).
The controller then sees ``Observation(perception.points, goal, v, omega)`` with the goal
being ``perception.target`` in the robot frame.

The stages (each usable on its own, outside ``simulate``):

* :class:`TrackingStage`: gives each fresh return a velocity estimate
  (:class:`~mobo.sim.tracking.Tracker`; 0 for static structure);
* :class:`ObstacleMemoryStage`: adds the remembered returns of the last seconds
  (:class:`~mobo.sim.memory.ObstacleMemory`);
* :class:`MapUpdate`: feeds the scan to a guide that builds its own map
  (:class:`~mobo.sim.mapping.MapGuide`);
* :class:`InsideProjection`: moves readings inside the robot's disc out to its edge;
* :class:`GuideWaypoint`: replaces the target (the goal) by a guide's look-ahead waypoint:
  any object with ``waypoint(pose) -> (x, y)``, e.g. the scan-map
  :class:`~mobo.sim.mapping.MapGuide` or the known-map :class:`KnownMapGuide`;
* :class:`Decimation`: keeps the nearest reading per square cell (a voxel filter).

A stage with ``needs_scan = True`` needs the raw scan (``angles``, ``ranges``); ``part`` names
the :attr:`~mobo.sim.episode.Episode.timing` entry its wall time is added to.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, Protocol, runtime_checkable

import numpy as np

from mobo.control.inside import project_inside
from mobo.sim.guide import CostToGo
from mobo.sim.memory import ObstacleMemory
from mobo.sim.tracking import Tracker
from mobo.types import Pose

__all__ = [
    "Decimation", "GuideWaypoint", "InsideProjection", "KnownMapGuide", "MapUpdate",
    "ObstacleMemoryStage", "Perception", "ScanMapper", "Stage", "TrackingStage",
    "WaypointGuide", "decimate", "project_inside", "ring_exit", "run_stages",
]


@dataclass(frozen=True)
class Perception:
    """What a control period knows before the controller runs (SI units).

    Attributes:
        t: simulation time [s].
        pose: robot pose in the world frame (x [m], y [m], heading [rad]).
        sensor_pose: sensor pose in the world frame (x [m], y [m], heading [rad]).
        points: (M, 2) obstacle points in the robot frame [m].
        target: the heading behaviour's target (x, y) in the world frame [m] (the goal unless
            a guide stage replaced it).
        angles: (B,) beam angles of the scan [rad] (``None`` without a raw scan).
        ranges: (B,) ranges of the scan [m] (``None`` without a raw scan).
        sensed: number of readings sensed (sensor and memory), before any filtering stage.
        guided: a guide stage set ``target``.
        velocities: (M, 2) velocity of each point [m/s] (robot-frame axes), row for row
            with ``points``, or ``None`` (every point static; no tracking stage ran).
        stale: (K, 3) discs (x [m], y [m], radius [m], robot frame) where remembered
            returns are stale (a moving object has left them), or ``None``.

    """

    t: float
    pose: Pose
    sensor_pose: Pose
    points: np.ndarray
    target: tuple[float, float]
    angles: np.ndarray | None = None
    ranges: np.ndarray | None = None
    sensed: int = 0
    guided: bool = False
    velocities: np.ndarray | None = None
    stale: np.ndarray | None = None

    def scan(self) -> tuple[np.ndarray, np.ndarray]:
        """The raw scan (angles [rad], ranges [m]).

        Raises:
            ValueError: the perception carries no raw scan (read with ``sensor.read``).

        """
        if self.angles is None or self.ranges is None:
            raise ValueError("this stage needs the raw scan: read the sensor with scan()")
        return self.angles, self.ranges


class Stage(Protocol):
    """One step of the observation pipeline: ``stage(perception) -> perception``."""

    @property
    def needs_scan(self) -> bool:
        """The stage needs the raw scan (``Perception.angles``/``ranges``)."""
        ...

    @property
    def part(self) -> str:
        """The :attr:`~mobo.sim.episode.Episode.timing` entry of its wall time."""
        ...

    def __call__(self, p: Perception, /) -> Perception:
        """Return the perception this stage makes of ``p``."""
        ...


def run_stages(stages: Sequence[Stage], p: Perception,
               timing: dict[str, float] | None = None,
               clock: Callable[[], float] | None = None) -> Perception:
    """Pass ``p`` through ``stages`` in order.

    Args:
        stages: the pipeline.
        p: the perception read from the sensor.
        timing: if given, each stage's wall time [s] is added to ``timing[stage.part]``.
        clock: the wall clock for ``timing`` (default :func:`time.perf_counter`).

    """
    if timing is None:
        for stage in stages:
            p = stage(p)
        return p
    if clock is None:
        import time

        clock = time.perf_counter
    for stage in stages:
        c0 = clock()
        p = stage(p)
        timing[stage.part] = timing.get(stage.part, 0.0) + (clock() - c0)
    return p


# ----------------------------------------------------------------------------- the stages
@dataclass(frozen=True)
class InsideProjection:
    """Readings closer than ``distance`` [m] to the reference point move out to it.

    A reading inside the body is sensor noise; the exact clearance of every candidate would
    be 0 and the controller would stop for good. ``distance`` is the robot radius plus the
    preset's ``inside_margin``.
    """

    distance: float
    needs_scan: ClassVar[bool] = False
    part: ClassVar[str] = "sensor"

    def __call__(self, p: Perception) -> Perception:
        """Project the readings of ``p`` out of the disc (:func:`project_inside`)."""
        return dataclasses.replace(p, points=project_inside(p.points, self.distance))


def ring_exit(angles: np.ndarray, sensor_pose: Pose, centre: Pose,
              distance: float) -> np.ndarray:
    """Range (B,) [m] at which each ray leaves the disc of radius ``distance`` around ``centre``.

    A ray from the sensor (``sensor_pose``, world frame; ``angles`` relative to its heading)
    with direction ``d`` leaves it at ``-b + sqrt(b^2 - (|s - c|^2 - distance^2))``,
    ``b = d . (s - c)``; 0 for a sensor outside the disc. A return shorter than this lies
    inside the inside projection's ring (:class:`InsideProjection`).
    """
    a = np.asarray(angles, float).reshape(-1)
    sx, sy, sth = (float(q) for q in sensor_pose)
    ox, oy = sx - float(centre[0]), sy - float(centre[1])
    c0 = ox * ox + oy * oy - distance * distance
    if c0 >= 0.0:
        return np.zeros(a.shape)
    b = np.cos(sth + a) * ox + np.sin(sth + a) * oy
    return np.asarray(-b + np.sqrt(b * b - c0))


def decimate(points: Any, cell: float) -> np.ndarray:
    """Keep the nearest point of each ``cell`` x ``cell`` square [m] (a voxel filter).

    A laser sees each 15 cm cylinder with many beams; the controller's exact clearance
    cost is linear in the number of points, and points closer together than a few
    centimetres change the free arc length by less than a millimetre.
    """
    p = np.asarray(points, float).reshape(-1, 2)
    if cell <= 0 or p.shape[0] < 2:
        return p
    return p[decimate_index(p, cell)]


def decimate_index(points: np.ndarray, cell: float) -> np.ndarray:
    """The rows :func:`decimate` keeps of ``points`` (M, 2) [m], in its order (cell > 0)."""
    order = np.argsort(np.einsum("ij,ij->i", points, points), kind="stable")
    key = np.floor(points[order] / cell).astype(np.int64)
    code = key[:, 0] * 1_000_003 + key[:, 1]
    _, first = np.unique(code, return_index=True)
    return order[np.sort(first)]


@dataclass(frozen=True)
class Decimation:
    """Keep the nearest reading per ``cell`` x ``cell`` square [m] (:func:`decimate`).

    Readings nearer than ``keep_within`` [m] to the reference point are kept as they are
    (:func:`near_field`): in a cell beside the body the kept reading (the one nearest the
    reference point) can lie up to a cell's diagonal from the one nearest the outline, more
    than the safety margins, and a rectangle crept into cylinders that way (docs/barn.md).
    """

    cell: float
    keep_within: float = 0.0
    needs_scan: ClassVar[bool] = False
    part: ClassVar[str] = "sensor"

    def __call__(self, p: Perception) -> Perception:
        """Decimate the readings of ``p`` (and their velocities, row for row)."""
        pts = np.asarray(p.points, float).reshape(-1, 2)
        if self.cell <= 0 or pts.shape[0] < 2:
            return p
        if self.keep_within > 0:
            near = np.einsum("ij,ij->i", pts, pts) < self.keep_within ** 2
            far = np.flatnonzero(~near)
            keep = np.sort(np.concatenate((np.flatnonzero(near),
                                           far[decimate_index(pts[far], self.cell)]
                                           if far.size > 1 else far)))
        else:
            keep = decimate_index(pts, self.cell)
        vel = None if p.velocities is None else p.velocities[keep]
        return dataclasses.replace(p, points=pts[keep], velocities=vel)


def near_field(radius: float, cell: float) -> float:
    """How near [m] to the reference point readings escape decimation: ``radius + 2 cell``.

    ``radius`` is the controller's robot radius (a polygon's circumscribed one) [m]. Within it
    a reading can touch the outline within two periods of creeping; beyond it a cell's error
    (its diagonal) is smaller than the distance still to go.
    """
    return float(radius) + 2.0 * float(cell)


@dataclass(frozen=True)
class ObstacleMemoryStage:
    """Add the remembered returns of an :class:`~mobo.sim.memory.ObstacleMemory`.

    The scan is stored (world frame) and the returns of earlier scans still remembered are
    appended in the current robot frame, except those inside ``Perception.stale`` (places a
    moving object has left). Remembered points are never projected: a point stays where it
    was seen, so the robot cannot creep toward it period after period.

    Args:
        memory: the memory.
        ring: returns within this distance [m] of the reference point are not stored (the
            inside projection's ring, radius + ``inside_margin``: there the infrared range
            noise, ~10 cm, is larger than the distance; the fresh reading is projected, its
            ray still clears). ``None``: store every return.
        radius: the robot's disc [m]: stored points deeper inside it than the memory's
            ``body_slack`` are forgotten (the robot occupies that space, so they were
            noise). ``None`` (or no ``body_slack``): keep them.
    """

    memory: ObstacleMemory
    ring: float | None = None
    radius: float | None = None
    needs_scan: ClassVar[bool] = True
    part: ClassVar[str] = "sensor"

    def __call__(self, p: Perception) -> Perception:
        """Remember the scan of ``p`` and append the older returns to its points."""
        angles, ranges = p.scan()
        store = None
        if self.ring is not None:
            store = ~(np.asarray(ranges, float) < ring_exit(angles, p.sensor_pose, p.pose,
                                                              self.ring))
        self.memory.update(p.t, p.sensor_pose, angles, ranges, store)
        slack = self.memory.body_slack
        if self.radius is not None and slack is not None:
            self.memory.forget_within(p.pose[0], p.pose[1], self.radius - slack)
        old = self.memory.points(p.pose, before=p.t)
        if old.shape[0] and p.stale is not None and p.stale.shape[0]:
            d2 = ((old[:, None, :] - p.stale[None, :, :2]) ** 2).sum(axis=2)
            old = old[~(d2 <= p.stale[None, :, 2] ** 2).any(axis=1)]
        if not old.shape[0]:
            return p
        vel = None if p.velocities is None else np.vstack((p.velocities, np.zeros_like(old)))
        return dataclasses.replace(p, points=np.vstack((p.points, old)),
                                   sensed=p.sensed + int(old.shape[0]), velocities=vel)


@dataclass(frozen=True)
class TrackingStage:
    """Give each reading a velocity from a :class:`~mobo.sim.tracking.Tracker`.

    Runs on the fresh readings, which are the scan's returns in ray order (place it before
    :class:`ObstacleMemoryStage`, whose remembered returns are static, and any filtering
    stage); sets ``Perception.velocities`` row for row, appends the predicted points of
    moving objects out of sight (:meth:`~mobo.sim.tracking.Tracker.ghosts`) and sets
    ``Perception.stale`` (:meth:`~mobo.sim.tracking.Tracker.stale`).
    """

    tracker: Tracker
    needs_scan: ClassVar[bool] = True
    part: ClassVar[str] = "sensor"

    def __call__(self, p: Perception) -> Perception:
        """Update the tracks with the readings of ``p`` and attach their velocities."""
        _, ranges = p.scan()
        pts = np.asarray(p.points, float).reshape(-1, 2)
        whole = int(np.isfinite(ranges).sum()) == pts.shape[0]  # not with no_return="max"
        vel = self.tracker.update(p.t, p.pose, pts, ranges if whole else None)
        gp, gv = self.tracker.ghosts(p.pose)
        if gp.shape[0]:
            pts, vel = np.vstack((pts, gp)), np.vstack((vel, gv))
        return dataclasses.replace(p, points=pts, velocities=vel,
                                   stale=self.tracker.stale(p.pose))


@runtime_checkable
class ScanMapper(Protocol):
    """A guide that builds its own map from scans (e.g. :class:`~mobo.sim.mapping.MapGuide`)."""

    def update(self, t: float, sensor_pose: Pose, angles: np.ndarray,
               ranges: np.ndarray) -> None:
        """Add one scan taken at time ``t`` [s] from ``sensor_pose``."""
        ...


@dataclass(frozen=True)
class MapUpdate:
    """Feed each scan to a map-building guide (its ``update(t, sensor_pose, angles, ranges)``)."""

    mapper: ScanMapper
    needs_scan: ClassVar[bool] = True
    part: ClassVar[str] = "guide"

    def __call__(self, p: Perception) -> Perception:
        """Add the scan of ``p`` to the map; ``p`` itself is unchanged."""
        angles, ranges = p.scan()
        self.mapper.update(p.t, p.sensor_pose, angles, ranges)
        return p


class WaypointGuide(Protocol):
    """Anything that gives a look-ahead waypoint for a pose (the guide-waypoint contract)."""

    def waypoint(self, pose: Pose) -> tuple[float, float]:
        """The waypoint (x, y) [m] in the world frame for a robot at ``pose``."""
        ...


@dataclass(frozen=True)
class GuideWaypoint:
    """Replace the target by a guide's waypoint (called once per period: guides may keep state)."""

    guide: WaypointGuide
    needs_scan: ClassVar[bool] = False
    part: ClassVar[str] = "guide"

    def __call__(self, p: Perception) -> Perception:
        """Set ``p.target`` to ``guide.waypoint(p.pose)``."""
        tx, ty = self.guide.waypoint(p.pose)
        return dataclasses.replace(p, target=(tx, ty), guided=True)


@dataclass(frozen=True)
class KnownMapGuide:
    """The known-map guide: waypoints on the shortest paths of a :class:`~mobo.sim.guide.CostToGo`.

    Args:
        field: the cost-to-go field of the known map.
        lookahead: distance along the path to the waypoint [m].
        sight: line-of-sight clearance of the waypoint beyond the robot radius [m]
            (:meth:`~mobo.sim.guide.CostToGo.waypoint`); ``None`` takes the look-ahead point.

    """

    field: CostToGo
    lookahead: float
    sight: float | None

    def reset(self) -> None:
        """Nothing to forget: the map is known."""

    def waypoint(self, pose: Pose) -> tuple[float, float]:
        """The waypoint (x, y) [m] for a robot at ``pose`` (world frame)."""
        x, y = pose[0], pose[1]
        return self.field.waypoint(x, y, self.lookahead, self.sight)

    def params(self) -> dict[str, Any]:
        """The parameters (for an episode's record)."""
        return {"map": "known", "lookahead": self.lookahead, "sight": self.sight}

