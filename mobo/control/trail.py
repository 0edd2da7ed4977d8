"""The way the robot came: its odometry trail, the only space behind it known to be free.

A robot whose sensor looks forward (the snake's infrared fan) knows nothing about the space
behind it except what its obstacle memory still holds and where it has been itself. The rule
for backing up (docs/formulation.md, "Reversing") is therefore:

    a backward command (v < 0) is admissible only if, over its whole stopping path (one period
    then braking, :func:`mobo.control.safety.stopping_distance`), the reference point stays
    within ``tolerance`` of the robot's own recorded path (its :class:`Trail`)

on top of the usual rule against every known point (the memory's points behind the robot).
The trail holds only the path the robot travelled **forward** (each forward step was checked
against what the sensor saw ahead): positions reached by backing up add nothing, so the robot
cannot creep backwards into unknown space one short stopping path at a time. The robot's disc
was at every point of the trail, so the backward sweep stays inside the corridor it swept
itself, widened by ``tolerance``; without a trail nothing backward is admissible (never
reverse into space the robot has no record of).

:class:`Trail` records the observed pose when the observation has one
(:attr:`mobo.types.Observation.pose`: odometry or localisation; the closed loop passes the
plant's pose, the frame the obstacle memory uses too), else integrates the measured velocity
(v, omega) once per control period (the same arc model as the controller,
:func:`mobo.control.geometry.arc_pose`: dead reckoning, whose error grows with the path; for
the snake's gait-averaged velocity tens of centimetres per metre), and keeps the forward path
as segments about ``spacing`` long, at most ``length`` of path; :meth:`Trail.corridor` gives
them in the current robot frame as a :class:`Corridor`, which the safety filter asks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from mobo.control.geometry import arc_pose
from mobo.types import Pose, positive, to_frame

#: Path-length step [m] at which a backward stopping path is sampled against the trail.
SAMPLE_STEP = 0.01

Mask = NDArray[np.bool_]


@dataclass(frozen=True)
class Corridor:
    """The robot's past forward path in the current robot frame, and how far it may stray.

    Args:
        segments: the trail's segments (S, 2, 2) [m] (start and end points), oldest first.
        tolerance: largest distance [m] of the reference point from the trail while backing up.
        seen: obstacle points (P, 2) [m] the controller kept for a trailing body's envelope
            (:class:`mobo.control.body.SeenPoints`), or ``None``.

    """

    segments: NDArray[np.float64]
    tolerance: float
    seen: NDArray[np.float64] | None = None

    def admits(self, v: np.ndarray, omega: np.ndarray, stop: np.ndarray) -> Mask:
        """Which commands keep the reference point near the trail over their stopping path.

        Forward commands (v >= 0) are not this rule's business (always ``True``). A backward
        one is sampled every :data:`SAMPLE_STEP` of path from its start up to ``stop``; a
        sample must lie within ``tolerance - SAMPLE_STEP / 2`` of the trail (the distance to a
        set is 1-Lipschitz along the path, so every point between samples is then within
        ``tolerance``). An empty trail admits no backward command.

        Args:
            v: speeds (K,) [m/s].
            omega: turn rates (K,) [rad/s].
            stop: their stopping path lengths (K,) [m].

        Returns:
            Boolean mask (K,).
        """
        ok = np.ones(v.shape, bool)
        back = v < 0
        if not back.any():
            return ok
        vb, wb, sb = v[back], omega[back], stop[back]
        seg = _near(self.segments, float(sb.max()) + self.tolerance)
        if seg.shape[0] == 0:
            ok[back] = False
            return ok
        n = max(2, int(math.ceil(float(sb.max()) / SAMPLE_STEP)) + 1)
        u = np.linspace(0.0, 1.0, n)[None, :] * sb[:, None]
        x, y, _ = arc_pose(vb[:, None], wb[:, None], u / -vb[:, None])
        d = segment_distance(np.column_stack((x.reshape(-1), y.reshape(-1))), seg)
        ok[back] = d.reshape(x.shape).max(axis=1) <= self.tolerance - 0.5 * SAMPLE_STEP
        return ok

    def path(self) -> NDArray[np.float64]:
        """The segments' points as one polyline (N, 2) [m], oldest first (breaks bridged)."""
        if self.segments.shape[0] == 0:
            return np.zeros((0, 2))
        return np.concatenate((self.segments[:1, 0], self.segments[:, 1]))


def _near(segments: np.ndarray, reach: float) -> np.ndarray:
    """The segments that come within ``reach`` [m] of the robot (the origin)."""
    if segments.shape[0] == 0:
        return segments
    a, b = segments[:, 0], segments[:, 1]
    ab = b - a
    t = np.clip(-np.einsum("ij,ij->i", a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab),
                                                           1e-300), 0.0, 1.0)
    px, py = a[:, 0] + t * ab[:, 0], a[:, 1] + t * ab[:, 1]
    return segments[px * px + py * py <= reach * reach]


def segment_distance(q: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """Distance [m] of each query point (Q, 2) to the nearest of the segments (S, 2, 2)."""
    a, ab = segments[:, 0], segments[:, 1] - segments[:, 0]
    len2 = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300)
    aq = q[:, None, :] - a[None, :, :]
    t = np.clip(np.einsum("qsj,sj->qs", aq, ab) / len2, 0.0, 1.0)
    dx = aq[..., 0] - t * ab[None, :, 0]
    dy = aq[..., 1] - t * ab[None, :, 1]
    return np.sqrt(dx * dx + dy * dy).min(axis=1)


@dataclass
class Trail:
    """Odometry record of the robot's own forward path (docs/formulation.md, "Reversing").

    Args:
        spacing: a forward stretch becomes a segment once it is this long [m].
        length: most path length [m] kept (the oldest segments go first).
        tolerance: the :class:`Corridor`'s tolerance [m].

    """

    spacing: float = 0.02
    length: float = 3.0
    tolerance: float = 0.05
    _pose: list[float] = field(init=False, repr=False)
    _segs: list[tuple[float, float, float, float]] = field(init=False, repr=False)
    _anchor: tuple[float, float] | None = field(init=False, repr=False, default=None)
    _travelled: float = field(init=False, repr=False, default=0.0)

    def __post_init__(self) -> None:
        for name in ("spacing", "length", "tolerance"):
            setattr(self, name, positive(f"trail.{name}", getattr(self, name)))
        self.reset()

    def reset(self, pose: Pose | None = None) -> None:
        """Forget the path: the robot is at ``pose`` (default the origin), nothing known behind."""
        self._pose = [0.0, 0.0, 0.0] if pose is None else [float(a) for a in pose]
        self._segs = []
        self._anchor = None
        self._travelled = 0.0

    @property
    def pose(self) -> Pose:
        """The odometry pose (x [m], y [m], heading [rad]) in the trail's own frame."""
        return (self._pose[0], self._pose[1], self._pose[2])

    @property
    def travelled(self) -> float:
        """Path length [m] integrated since :meth:`reset` (forward and backward)."""
        return self._travelled

    def advance(self, v: float, omega: float, dt: float) -> None:
        """Integrate one period of (v [m/s], omega [rad/s]) over ``dt`` [s] and record.

        A forward move extends the current forward stretch (from its anchor, where the
        forward motion began); a backward move ends it (what was reached backwards is not new
        knowledge); standing or turning in place keeps it.
        """
        if not (math.isfinite(v) and math.isfinite(omega)):
            return
        x, y, th = self._pose
        if v > 0 and self._anchor is None:
            self._anchor = (x, y)
        dx, dy, dth = (float(a) for a in arc_pose(v, omega, dt))
        c, s = math.cos(th), math.sin(th)
        self._pose = [x + c * dx - s * dy, y + s * dx + c * dy, th + dth]
        self._travelled += abs(v) * dt
        if v < 0:
            self._anchor = None
        elif self._anchor is not None:
            self._extend()

    def move_to(self, pose: Pose, forward: bool) -> None:
        """Record a measured pose (odometry or localisation, the trail's frame).

        ``forward``: the move from the previous pose was a forward one (extends the forward
        stretch); otherwise a move ends it (standing still keeps it).
        """
        x, y, _ = self._pose
        if forward and self._anchor is None:
            self._anchor = (x, y)
        self._travelled += math.hypot(pose[0] - x, pose[1] - y)
        self._pose = [float(pose[0]), float(pose[1]), float(pose[2])]
        if not forward and (pose[0], pose[1]) != (x, y):
            self._anchor = None
        elif self._anchor is not None:
            self._extend()

    def _extend(self) -> None:
        """Close the forward stretch into a segment once it is ``spacing`` long."""
        assert self._anchor is not None
        ax, ay = self._anchor
        if math.hypot(self._pose[0] - ax, self._pose[1] - ay) >= self.spacing:
            self._segs.append((ax, ay, self._pose[0], self._pose[1]))
            self._anchor = (self._pose[0], self._pose[1])
            self._trim()

    def _trim(self) -> None:
        """Drop the oldest segments beyond :attr:`length` of path."""
        seg = np.asarray(self._segs)
        lengths = np.hypot(seg[:, 2] - seg[:, 0], seg[:, 3] - seg[:, 1])
        excess = float(lengths.sum()) - self.length
        drop = 0
        while drop < lengths.size and excess >= lengths[drop]:
            excess -= float(lengths[drop])
            drop += 1
        if drop:
            del self._segs[:drop]

    def corridor(self) -> Corridor:
        """The recorded forward path (and the open forward stretch) in the robot frame."""
        segs = list(self._segs)
        if self._anchor is not None and (self._anchor[0], self._anchor[1]) != (
                self._pose[0], self._pose[1]):
            segs.append((*self._anchor, self._pose[0], self._pose[1]))
        if not segs:
            return Corridor(np.zeros((0, 2, 2)), self.tolerance)
        flat = to_frame(np.asarray(segs, float).reshape(-1, 2), self.pose)
        return Corridor(flat.reshape(-1, 2, 2), self.tolerance)
