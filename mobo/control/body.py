"""A body that trails its reference point: the snake's envelope (docs/formulation.md, "Body").

A snake-like robot is planned through its head (the reference point and the sensor); the rest
of its body follows the path the head travelled, **follow-the-leader**, but not exactly: in
turns the rear links cut inside the head's path and the gait swings them sideways. The
controller knows the body only from what a user gives it: the body's length and a measured
bound on how far each stretch of it strays from the head's past path (``RobotSpec.body``, a
:class:`mobo.types.TrailingBody`), the head's past path itself (the odometry trail the
controller keeps from ``Observation.pose`` or dead reckoning,
:class:`mobo.control.trail.Corridor`) and the points it was given (:class:`SeenPoints`).

**The envelope.** The stretch of body that is ``b`` metres of path behind the reference point
lies within ``w(b)`` of the head's past path at ``b`` (``w`` the :attr:`TrailingBody.widths` of
its link, made non-decreasing toward the tail: the tail strays most). Where the trail is
shorter than the body (the start), the body continues straight behind its oldest point, along
the trail's oldest chord, or behind the robot while the trail is short (the start layout: the
body lies straight behind the start pose). A body
that cuts inside turns spans more trail than its own length: the tail's width also covers
:data:`TAIL_OVERLAP` of its length of older trail.

**Its sweep.** When the head advances by ``s`` along any arc, every stretch of body moves ``s``
further back along the trail (the new arc itself is the head disc's business: the head disc
must be at least as wide as the first stretch). A known point at distance ``d`` from the trail
segment at back distance ``b`` is reached when a stretch with ``w(b + s) >= d`` arrives there:
the smallest such ``s`` is the body's free advance for that point (:meth:`BodyEnvelope.free`).
It does not depend on the command: the body follows the trail whatever the head does now. A
forward command is admissible for the body when its stopping path (one period, then braking)
is at most the free advance over the known points outside the envelope
(:func:`body_admits`). A point already inside the envelope (the envelope is a bound, the real
body is narrower) is exempt: the body slides along the trail past it, its distance to the
trail does not change, and refusing every motion would only freeze the robot.

Backward commands are not this module's business (they stay on the trail,
:meth:`mobo.control.trail.Corridor.admits`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from mobo.control.geometry import arc_pose
from mobo.types import Pose, TrailingBody, to_frame

if TYPE_CHECKING:  # only read
    from mobo.control.trail import Corridor

FloatArray = NDArray[np.float64]
Mask = NDArray[np.bool_]

#: Longest segment [m] of the body's path: each segment counts with the width of its far end
#: (conservative), so short segments keep the envelope close to its stretch widths.
SPACING = 0.04
#: How much older trail [fraction of the body's length] the tail's stretch still covers: the
#: head's path is longer than the body's (the head tip sways with the gait) and a body that
#: cuts inside turns spans more of it than its own length (the 1 m snake, in hard alternating
#: turns, lies along up to about 1.6 m of its head's path; tests/test_body.py).
TAIL_OVERLAP = 1.0
#: Length [m] of the trail chord whose direction the body follows beyond the trail's end.
TAIL_CHORD = 0.2


def envelope(body: TrailingBody, corridor: Corridor | None) -> BodyEnvelope:
    """The body's envelope along the corridor's path (robot frame), straight behind if short."""
    path = np.zeros((0, 2)) if corridor is None else corridor.path()
    return BodyEnvelope(body, body_path(path, body.length * (1.0 + TAIL_OVERLAP)))


def body_path(path: FloatArray, length: float) -> FloatArray:
    """The trail behind the robot as a polyline (N, 2) [m], robot first, ``length`` [m] long.

    ``path`` is the trail oldest first (robot frame). The body starts at the point of the
    trail nearest the robot and runs back along it; where the trail ends, straight on along
    its oldest :data:`TAIL_CHORD` (along -x while the trail is shorter).
    """
    pts = np.asarray(path, float).reshape(-1, 2)
    if pts.shape[0] >= 2:
        a, b = pts[:-1], pts[1:]
        ab = b - a
        len2 = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300)
        t = np.clip(-np.einsum("ij,ij->i", a, ab) / len2, 0.0, 1.0)
        foot = a + t[:, None] * ab
        k = int(np.argmin(np.einsum("ij,ij->i", foot, foot)))
        back = np.concatenate((foot[k:k + 1], pts[k::-1]))
    else:
        back = np.zeros((1, 2)) if pts.shape[0] == 0 else pts[:1]
    back = _densify(back)
    seg = np.diff(back, axis=0)
    cum = np.concatenate(([0.0], np.cumsum(np.hypot(seg[:, 0], seg[:, 1]))))
    if cum[-1] >= length:
        n = int(np.searchsorted(cum, length))
        end = back[n - 1] + (back[n] - back[n - 1]) * (length - cum[n - 1]) / max(
            cum[n] - cum[n - 1], 1e-300)
        return np.concatenate((back[:n], end[None, :]))
    direction = _tail_direction(back)
    tail = np.concatenate((back[-1:], back[-1:] + (length - cum[-1]) * direction[None, :]))
    return np.concatenate((back[:-1], _densify(tail)))


def _densify(line: FloatArray) -> FloatArray:
    """The polyline with every segment split into pieces of at most :data:`SPACING` [m]."""
    if line.shape[0] < 2:
        return line
    seg = np.diff(line, axis=0)
    n = np.maximum(1, np.ceil(np.hypot(seg[:, 0], seg[:, 1]) / SPACING).astype(int))
    if int(n.max()) == 1:
        return line
    parts = [line[i] + seg[i] * (np.arange(n[i])[:, None] / n[i]) for i in range(seg.shape[0])]
    return np.concatenate((*parts, line[-1:]))


def _tail_direction(back: FloatArray) -> FloatArray:
    """Unit direction [-] in which the body goes on beyond the trail's oldest point.

    The chord of the trail's last :data:`TAIL_CHORD` [m] (the oldest segments alone are the
    head's sway); behind the robot (-x) while the trail is shorter than that (the start).
    """
    seg = np.diff(back, axis=0)
    cum = np.concatenate(([0.0], np.cumsum(np.hypot(seg[:, 0], seg[:, 1]))))
    if cum[-1] < TAIL_CHORD:
        return np.array([-1.0, 0.0])
    i = int(np.searchsorted(cum, cum[-1] - TAIL_CHORD, side="right")) - 1
    d = back[-1] - back[i]
    return np.asarray(d / max(math.hypot(float(d[0]), float(d[1])), 1e-12))


@dataclass(frozen=True)
class BodyEnvelope:
    """The body's envelope in the robot frame: its path (N, 2) [m], robot first."""

    body: TrailingBody
    path: FloatArray

    def _segments(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(start points, vectors, back distance [m] of each segment's far end)."""
        a = self.path[:-1]
        ab = np.diff(self.path, axis=0)
        cum = np.cumsum(np.hypot(ab[:, 0], ab[:, 1]))
        return a, ab, cum

    def distances(self, points: FloatArray) -> tuple[FloatArray, FloatArray]:
        """(distance [m] of each point (M,) to each segment (S,), their far back distances)."""
        a, ab, far = self._segments()
        pts = np.asarray(points, float).reshape(-1, 2)
        len2 = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300)
        ap = pts[:, None, :] - a[None, :, :]
        t = np.clip(np.einsum("msj,sj->ms", ap, ab) / len2, 0.0, 1.0)
        dx = ap[..., 0] - t * ab[None, :, 0]
        dy = ap[..., 1] - t * ab[None, :, 1]
        return np.sqrt(dx * dx + dy * dy), far

    def width_at(self, b: FloatArray) -> FloatArray:
        """Envelope half-width [m] at back distance ``b`` [m] (0 beyond the tail's overlap).

        A stretch's boundary counts with the stretch behind it (the wider: conservative).
        """
        w = np.asarray(self.body.widths)
        b = np.asarray(b, float)
        j = np.minimum(np.floor(b / self.body.step).astype(int), w.size - 1)
        end = self.body.length * (1.0 + TAIL_OVERLAP) + 1e-12
        return np.where(b <= end, w[np.clip(j, 0, w.size - 1)], 0.0)

    def inside(self, points: FloatArray) -> Mask:
        """Which points (M, 2) lie inside the envelope now."""
        pts = np.asarray(points, float).reshape(-1, 2)
        if pts.shape[0] == 0 or self.path.shape[0] < 2:
            return np.zeros(pts.shape[0], bool)
        d, far = self.distances(pts)
        return np.asarray((d <= self.width_at(far)[None, :]).any(axis=1))

    def free(self, points: FloatArray) -> FloatArray:
        """Head advance [m] before the envelope reaches each point (M,): 0 inside, inf never.

        Conservative per segment: its far end's back distance is used (the wider stretch).
        """
        pts = np.asarray(points, float).reshape(-1, 2)
        if pts.shape[0] == 0 or self.path.shape[0] < 2:
            return np.full(pts.shape[0], np.inf)
        d, far = self.distances(pts)
        s = self.body.reach(d) - far[None, :]
        return np.asarray(np.maximum(s, 0.0).min(axis=1))


def body_admits(body: TrailingBody, corridor: Corridor | None, points: FloatArray,
                v: FloatArray, stop: FloatArray) -> Mask:
    """Forward commands whose stopping path ``stop`` [m] the body's envelope allows (K,).

    A forward command (v > 0) passes when ``stop`` is at most the envelope's free advance
    over the known points outside it (:meth:`BodyEnvelope.free`); standing and backward
    commands pass (the trail rule handles backing up).

    Args:
        body: the body model.
        corridor: the robot's past path (``None``: the body lies straight behind).
        points: known obstacle points (M, 2) in the robot frame [m]; the corridor's ``seen``
            points (:class:`SeenPoints`) are checked too.
        v: speeds (K,) [m/s].
        stop: their stopping path lengths (K,) [m].

    Returns:
        Boolean mask (K,).
    """
    v = np.asarray(v, float)
    ok = np.ones(v.shape, bool)
    fwd = v > 0
    if fwd.any():
        ok[fwd] = np.asarray(stop, float)[fwd] <= free_advance(body, corridor, points)
    return ok


def free_advance(body: TrailingBody, corridor: Corridor | None, points: FloatArray) -> float:
    """The envelope's free advance [m] over the known points outside it (inf: none).

    ``points`` and the corridor's ``seen`` points count. The safety filter asks several times
    a cycle with the same corridor and points: the last answer is kept for those objects.
    """
    last = _LAST
    if last is not None and last[0] is body and last[1] is corridor and last[2] is points:
        return last[3]
    pts = np.asarray(points, float).reshape(-1, 2)
    if corridor is not None and corridor.seen is not None:  # what the controller kept
        pts = np.concatenate((pts, corridor.seen))
    near = np.einsum("ij,ij->i", pts, pts) <= (body.length * (1.0 + TAIL_OVERLAP)
                                               + max(body.widths)) ** 2
    env = envelope(body, corridor)
    lo = env.path.min(axis=0) - max(body.widths)  # the path's box grown by the widest stretch
    hi = env.path.max(axis=0) + max(body.widths)
    near &= ((pts >= lo) & (pts <= hi)).all(axis=1)
    out = math.inf
    if near.any():
        free = env.free(pts[near])
        free = free[free > 0.0]
        if free.size:
            out = float(free.min())
    _remember_last((body, corridor, points, out))
    return out


#: The last (body, corridor, points, free advance) of :func:`free_advance` (identity memo).
_LAST: tuple[TrailingBody, Corridor | None, FloatArray, float] | None = None


def _remember_last(entry: tuple[TrailingBody, Corridor | None, FloatArray, float]) -> None:
    global _LAST
    _LAST = entry


@dataclass
class SeenPoints:
    """The obstacle points the controller has been given, kept for the body's envelope.

    The closed loop's obstacle memory forgets a return after a few seconds; a 1 m snake takes
    longer than that to pull its body past it. The controller therefore keeps, in its trail's
    frame (odometry: ``Observation.pose`` or dead reckoning), every point it was given within
    ``keep`` [m] of the robot, one per ``cell`` [m] (the newest), at most ``max_points`` (the
    nearest), and gives them to the envelope check only (:func:`body_admits`), never to the
    head's disc, the behaviours or the methods.

    Args:
        cell: one point per ``cell`` x ``cell`` square [m].
        keep: points farther than this from the robot are dropped [m].
        max_points: most points kept.

    """

    cell: float = 0.03
    keep: float = 1.6
    max_points: int = 400
    _xy: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        """Forget every point."""
        self._xy = np.zeros((0, 2))

    def remember(self, corridor: Corridor, points: FloatArray, pose: Pose,
                 command: tuple[float, float], lag: float) -> Corridor:
        """Add this cycle's points; the corridor with every kept point (``seen``) in its frame.

        Args:
            corridor: the cycle's corridor (in the frame ``lag`` [s] ahead when ``lag > 0``).
            points: the cycle's points (M, 2) [m], in the same frame as ``corridor``.
            pose: the trail's odometry pose of the robot now (x [m], y [m], heading [rad]).
            command: the previous command (v [m/s], omega [rad/s]) the prediction follows.
            lag: the prediction time [s] of this cycle (0: none).
        """
        frame = _ahead(pose, command, lag)
        pts = np.asarray(points, float).reshape(-1, 2)
        c, s = math.cos(frame[2]), math.sin(frame[2])
        world = np.column_stack((frame[0] + c * pts[:, 0] - s * pts[:, 1],
                                 frame[1] + s * pts[:, 0] + c * pts[:, 1]))
        xy = np.concatenate((world, self._xy))  # newest first: unique keeps the first
        _, first = np.unique(np.floor(xy / self.cell), axis=0, return_index=True)
        xy = xy[np.sort(first)]
        d2 = (xy[:, 0] - pose[0]) ** 2 + (xy[:, 1] - pose[1]) ** 2
        xy = xy[d2 <= self.keep ** 2]
        if xy.shape[0] > self.max_points:
            d2 = (xy[:, 0] - pose[0]) ** 2 + (xy[:, 1] - pose[1]) ** 2
            xy = xy[np.sort(np.argsort(d2, kind="stable")[:self.max_points])]
        self._xy = xy
        return replace(corridor, seen=to_frame(xy, frame))


def _ahead(pose: Pose, command: tuple[float, float], lag: float) -> Pose:
    """The pose ``lag`` [s] ahead along ``command`` (the controller's predicted frame)."""
    if lag <= 0:
        return (float(pose[0]), float(pose[1]), float(pose[2]))
    v = float(command[0])
    dx, dy, dth = (float(a) for a in arc_pose(v if v < 0 else max(v, 0.0),
                                               float(command[1]), lag))
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return (pose[0] + c * dx - s * dy, pose[1] + s * dx + c * dy, pose[2] + dth)
