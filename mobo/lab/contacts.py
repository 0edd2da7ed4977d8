"""Contact classification (issue 12): had a ray returned the touched obstacle before the contact?

A contact is a run of negative clearance in an episode. It is **seen** when an observed
point (a sensor return, or a memory point, itself an earlier return) of some period before the
contact lay within :data:`TOL` of the surface of the obstacle the robot touched: the controller
knew it (a controller defect). Otherwise it is **never seen**: no ray had returned that obstacle
(a sensing limit). The touched obstacle is the static obstacle nearest the reference point at
the contact's first period (exact for a disc robot). Each contact also records the bearing of
the touch relative to the heading and the touched obstacle's size, which tell whether a wider
fan or denser rays would have returned it.

:class:`ObservationLog` is the ``log=`` of :func:`mobo.sim.loop.simulate` that keeps the
observed points; :func:`classify_contacts` classifies an episode; :func:`classified_record` is a
picklable worker that runs a :class:`~mobo.lab.compare.Job` with both and returns its record.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

__all__ = ["TOL", "Contact", "ObservationLog", "classified_record", "classify_contacts",
           "contact_runs"]

#: Distance [m] from an obstacle's surface within which an observed point counts as a return
#: of that obstacle (sensor noise and the 2.5 cm scan-map cells are below it).
TOL = 0.02
#: Directions sampled around the robot to find the bearing of the touch (5 deg apart).
_BEARINGS = np.linspace(-math.pi, math.pi, 72, endpoint=False)


def _to_world(points: Any, pose: Any) -> np.ndarray:
    """Robot-frame points (N, 2) [m] in the world frame of ``pose`` (x, y, heading)."""
    p = np.asarray(points, float).reshape(-1, 2)
    x, y, th = float(pose[0]), float(pose[1]), float(pose[2])
    c, s = math.cos(th), math.sin(th)
    return np.column_stack((x + c * p[:, 0] - s * p[:, 1], y + s * p[:, 0] + c * p[:, 1]))


class ObservationLog:
    """A ``simulate(log=...)`` recorder keeping every period's observed points (world frame).

    Attributes:
        points: one (N_k, 2) array [m] per period, in period order.

    """

    def __init__(self) -> None:
        self.points: list[np.ndarray] = []

    def begin(self, **header: Any) -> None:
        """Start an episode (the header is not needed)."""
        self.points = []

    def cycle(self, obs: Any, cmd: Any, *, t: float, pose: Any = None, waypoint: Any = None,
              sensed: int | None = None) -> None:
        """Keep the observation's points, mapped to the world with ``pose``."""
        if pose is None:
            raise ValueError("ObservationLog needs the pose of every cycle")
        self.points.append(_to_world(obs.points, pose))

    def close(self, outcome: Any, **end: Any) -> None:
        """End of the episode (nothing to do)."""

    def abort(self) -> None:
        """The episode failed (nothing to do)."""


@dataclass(frozen=True)
class Contact:
    """One contact (a run of negative clearance) and its classification.

    Args:
        period: index of the first pose in contact (``Episode.pose[period]``).
        t: time of that pose [s].
        seen: some observed point before it lay within :data:`TOL` of the touched obstacle.
        seen_near: some observed point before it lay within radius + :data:`TOL` of the
            reference point (the first criterion of solvers/classify_contacts.py).
        obstacle: the touched obstacle's kind (``circle``, ``box``, ``wall``, ``polygon``).
        size: its radius [m] (circles) or ``None``.
        bearing: direction of the touch relative to the heading [rad], in [-pi, pi).
        clearance: most negative clearance of the run [m].

    """

    period: int
    t: float
    seen: bool
    seen_near: bool
    obstacle: str
    size: float | None
    bearing: float
    clearance: float


def contact_runs(clearance: Any) -> list[tuple[int, int]]:
    """(first, end) indices of every run of negative clearance (end exclusive)."""
    neg = np.asarray(clearance, float) < 0
    runs, k = [], 0
    while k < len(neg):
        if neg[k]:
            j = k
            while j < len(neg) and neg[j]:
                j += 1
            runs.append((k, j))
            k = j
        else:
            k += 1
    return runs


def _touch(obstacles: Any, pose: Any, radius: float) -> tuple[Any, float]:
    """The obstacle nearest the reference point and the bearing of the touch [rad]."""
    c = np.array([[float(pose[0]), float(pose[1])]])
    ob = min(obstacles, key=lambda o: float(o.distance(c)[0]))
    ring = c + radius * np.column_stack((np.cos(_BEARINGS + pose[2]),
                                         np.sin(_BEARINGS + pose[2])))
    return ob, float(_BEARINGS[int(np.argmin(ob.distance(ring)))])


def classify_contacts(ep: Any, obstacles: Any, observed: list[np.ndarray]) -> list[Contact]:
    """Classify every contact of an episode.

    Args:
        ep: the :class:`~mobo.sim.episode.Episode` (``pose``, ``t``, ``clearance``, ``radius``).
        obstacles: the world's static obstacles (``World.obstacles``).
        observed: the world-frame points of each period (:attr:`ObservationLog.points`);
            period ``j`` was observed at ``ep.pose[j]``, before the pose ``j + 1``.

    Returns:
        One :class:`Contact` per run of negative clearance, in time order.

    """
    out = []
    clr = np.asarray(ep.clearance, float)
    for first, end in contact_runs(clr):
        pose = ep.pose[first]
        ob, bearing = _touch(obstacles, pose, float(ep.radius))
        before = [p for p in observed[:first] if p.shape[0]]
        pts = np.vstack(before) if before else np.zeros((0, 2))
        seen = bool(pts.shape[0] and ob.distance(pts).min() <= TOL)
        near = bool(pts.shape[0] and np.hypot(pts[:, 0] - pose[0], pts[:, 1] - pose[1]).min()
                    <= ep.radius + TOL)
        out.append(Contact(first, float(ep.t[first]), seen, near, str(ob.kind),
                           float(ob.radius) if ob.kind == "circle" else None, bearing,
                           float(clr[first:end].min())))
    return out


def classified_record(job: Any) -> dict[str, Any]:
    """Run a :class:`~mobo.lab.compare.Job` and return its record with ``"contacts"`` added.

    ``"contacts"`` lists each contact as a dict of :class:`Contact`'s fields. A picklable worker
    for :func:`mobo.lab.pool.imap_unordered`; the episode is the one :func:`run_job` runs
    (the log changes no episode).
    """
    from mobo.lab.metrics import episode_record
    from mobo.sim.loop import simulate
    from mobo.sim.scenario import build_world

    log = ObservationLog()
    ep = simulate(job.scenario, method=job.method, plant=job.plant, seed=job.seed,
                  solver=job.solver, record=False, time_limit=job.time_limit, log=log,
                  **job.options)
    rec = episode_record(ep)
    contacts: list[dict[str, Any]] = []
    if np.any(np.asarray(ep.clearance, float) < 0):
        world = build_world(job.scenario, seed=job.options.get("world_seed"))
        contacts = [asdict(c) for c in classify_contacts(ep, world.obstacles, log.points)]
    rec["contacts"] = contacts
    return rec
