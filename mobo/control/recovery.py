"""Recovery by backing out: when blocked or stuck, back up along the way the robot came.

Only for a robot whose spec allows backing up (``RobotSpec.v_min < 0``). The controller owns
one :class:`Recovery` (its state lives with the controller, so a user's own loop gets it by
calling ``Controller.step``); it keeps the robot's odometry :class:`~mobo.control.trail.Trail`
(the only space behind a forward-looking sensor known to be free) and a short history of
odometry positions. The rule (docs/formulation.md, "Recovery"):

1. **Trigger**: for :attr:`RecoverySettings.after` seconds every command was ``blocked``, or
   the robot stayed within :attr:`RecoverySettings.progress` of where it was that long ago
   (stuck while the method still asks to move: pushing, dithering), and the trail is longer
   than its tolerance (there is somewhere to back up to).
2. **Back out**: each period, among the window's admissible backward commands (the safety
   filter with the trail corridor), the one whose arc passes nearest the trail point
   :attr:`RecoverySettings.lookahead` back along the trail (briskness breaks near-ties);
   status ``recovering``, ``diagnostics["recovery"]`` the distance backed so far [m]. While
   the robot still moves forward, the best braking command first; when it backs too fast for
   the trail, the best braking command too.
3. **Re-plan**: :attr:`RecoverySettings.distance` (straight line) away from where it began
   backing, when no backward command of a window reaching 0 is admissible (the trail ends, a
   remembered point blocks it), or when backing out itself makes no progress for ``after``
   seconds, the normal decision resumes; the trigger's clocks start again from zero.
4. **Turn away** (optional, :attr:`RecoverySettings.detour`): after a back-out, a detour
   point off the dead end stands in for the goal as the heading target for a while
   (:mod:`mobo.control.detour`).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mobo.control.detour import Detour, DetourSettings
from mobo.control.geometry import arc_pose
from mobo.control.trail import Corridor, Trail
from mobo.types import Pose, Status, positive

__all__ = ["Recovery", "RecoverySettings"]


@dataclass(frozen=True)
class RecoverySettings:
    """When and how far to back out (docs/formulation.md, "Recovery").

    Args:
        after: how long [s] the robot must be blocked or without progress before it backs out.
        progress: the no-progress radius [m]: the robot stayed within it for ``after``.
        distance: how far [m] (straight line) to back out before re-planning.
        lookahead: the backing target is this far [m] back along the trail.
        slow_cost: [m] added to a backing command's miss distance per unit of speed it lacks
            (relative to the fastest admissible one): prefer backing out briskly.
        spacing: trail spacing [m] (:class:`~mobo.control.trail.Trail`).
        length: trail length kept [m].
        tolerance: how far [m] the reference point may leave the trail while backing up.
        enabled: back out at all (``False``: the trail still admits backward commands the
            decision method chooses, but there is no backing-out manoeuvre).
        detour: turn away from the dead end after a back-out
            (:class:`~mobo.control.detour.DetourSettings` or a dict of its fields; ``None``:
            the goal stays the heading target).

    """

    after: float = 2.0
    progress: float = 0.05
    distance: float = 0.5
    lookahead: float = 0.25
    slow_cost: float = 0.05
    spacing: float = 0.02
    length: float = 3.0
    tolerance: float = 0.05
    enabled: bool = True
    detour: DetourSettings | dict[str, Any] | None = None

    def __post_init__(self) -> None:
        for name in ("after", "progress", "distance", "lookahead", "slow_cost", "spacing",
                     "length", "tolerance"):
            object.__setattr__(self, name, positive(f"recovery.{name}", getattr(self, name)))
        object.__setattr__(self, "enabled", bool(self.enabled))
        object.__setattr__(self, "detour", DetourSettings.of(self.detour))


@dataclass
class Recovery:
    """The back-out state machine of one controller (see the module docstring).

    Args:
        settings: the rule's numbers.
        period: the control period [s] (one :meth:`observe` per period).

    """

    settings: RecoverySettings
    period: float
    trail: Trail = field(init=False)
    _history: deque[tuple[float, float]] = field(init=False, repr=False)
    _blocked: int = field(init=False, default=0)
    _posed: bool = field(init=False, default=False)
    _backing_from: tuple[float, float] | None = field(init=False, default=None)
    detour: Detour | None = field(init=False, default=None)

    def __post_init__(self) -> None:
        st = self.settings
        self.trail = Trail(st.spacing, st.length, st.tolerance)
        if isinstance(st.detour, DetourSettings):
            self.detour = Detour(st.detour)
        self._history = deque(maxlen=max(1, int(round(st.after / self.period))) + 1)
        self.reset()

    def reset(self) -> None:
        """A new episode: no trail, no history, not backing."""
        self.trail.reset()
        self._posed = False
        self._restart()
        if self.detour is not None:
            self.detour.reset()

    def _restart(self) -> None:
        """Start the trigger's clocks again (after a back-out or at reset)."""
        self._history.clear()
        self._blocked = 0
        self._backing_from = None

    @property
    def backing(self) -> bool:
        """Whether the robot is backing out now."""
        return self._backing_from is not None

    @property
    def backed(self) -> float:
        """How far [m] the robot is from where the current back-out began (0 when not backing).

        The straight-line distance, not the path: a snake's head sways sideways while its gait
        runs, and the path of the observed poses would count the sway.
        """
        if self._backing_from is None:
            return 0.0
        x, y, _ = self.trail.pose
        return float(np.hypot(x - self._backing_from[0], y - self._backing_from[1]))

    def observe(self, v: float, omega: float, pose: Pose | None = None,
                commanded: float = 0.0) -> Corridor:
        """Record the last period's motion; the corridor to plan with.

        Args:
            v: measured speed [m/s] (integrated when there is no pose).
            omega: measured turn rate [rad/s].
            pose: the observed pose (x [m], y [m], heading [rad]) in a fixed frame, if any.
            commanded: the speed [m/s] commanded for the last period: with a pose, a move is
                a forward one only if it was commanded forward and went forward along the
                previous heading.
        """
        if pose is None:
            self.trail.advance(v, omega, self.period)
        elif not self._posed:
            self._posed = True
            self.trail.reset(pose)
        else:
            x, y, th = self.trail.pose
            along = (pose[0] - x) * np.cos(th) + (pose[1] - y) * np.sin(th)
            self.trail.move_to(pose, commanded > 0 and along > 0)
        x, y, _ = self.trail.pose
        self._history.append((x, y))
        if self.backing and (self.backed >= self.settings.distance or (
                len(self._history) == self._history.maxlen and self._stalled())):
            self._restart()  # backed far enough, or backing makes no progress: re-plan
        return self.trail.corridor()

    def record(self, status: Status) -> None:
        """Count the returned command's status; start backing out when the rule says so."""
        if self.backing or not self.settings.enabled:
            return
        self._blocked = self._blocked + 1 if status == Status.BLOCKED else 0
        full = len(self._history) == self._history.maxlen
        stalled = full and self._stalled()
        long_blocked = self._blocked * self.period >= self.settings.after
        if (stalled or long_blocked) and self._room():
            x, y, _ = self.trail.pose
            self._backing_from = (x, y)
            self._history.clear()  # the no-progress clock of the manoeuvre itself
            if self.detour is not None:
                self.detour.close(self._backing_from)

    def give_up(self) -> None:
        """No backward command is admissible: stop backing out and re-plan."""
        self._restart()

    def target(self, goal: NDArray[np.float64], points: NDArray[np.float64],
               half: float) -> NDArray[np.float64]:
        """The heading target (2,) [m, robot frame]: ``goal``, or a detour point after a back-out.

        Args:
            goal: the goal (2,) [m] in the robot frame.
            points: this cycle's obstacle points (N, 2) [m] in the robot frame.
            half: the half width [m] of the robot's straight sweep
                (:func:`mobo.control.detour.half_width`).

        Returns:
            ``goal`` itself (the same array) without a detour rule or an active detour.
        """
        if self.detour is None or self.backing:
            return goal
        return self.detour.target(goal, points, self.trail.pose, self.trail.travelled, half)

    def _stalled(self) -> bool:
        """Whether every position of the history lies within ``progress`` of the oldest."""
        h = np.asarray(self._history)
        d = np.hypot(h[:, 0] - h[0, 0], h[:, 1] - h[0, 1])
        return bool(d.max() <= self.settings.progress)

    def _room(self) -> bool:
        """Whether the forward trail reaches farther back than its tolerance."""
        pts = self.trail.corridor().path()
        return bool(pts.size and np.hypot(pts[:, 0], pts[:, 1]).max() > self.settings.tolerance)

    def choose(self, v: NDArray[np.float64], omega: NDArray[np.float64], ok: NDArray[np.bool_],
               corridor: Corridor) -> int:
        """The backing command among candidates (index), or -1 if none is admissible.

        Among admissible backward candidates, the one whose arc passes nearest the trail point
        ``lookahead`` back (its pose after ``lookahead`` of path), plus ``slow_cost`` [m] times
        how much slower it is than the fastest admissible one.
        """
        cand = ok & (v < 0)
        if not cand.any():
            return -1
        st = self.settings
        tx, ty = _behind(corridor.path(), st.lookahead)
        speed = np.where(cand, -v, 1.0)
        x, y, _ = arc_pose(v, omega, st.lookahead / speed)
        cost = np.hypot(x - tx, y - ty) + st.slow_cost * (1.0 - speed / float(speed.max()))
        return int(np.argmin(np.where(cand, cost, np.inf)))


def _behind(points: np.ndarray, path: float) -> tuple[float, float]:
    """The point [m] ``path`` [m] back along the polyline ``points`` (N, 2), oldest first.

    Measured from the vertex nearest the robot (the origin) towards the oldest one.
    """
    if points.shape[0] == 0:
        return 0.0, 0.0
    near = int(np.argmin(np.einsum("ij,ij->i", points, points)))
    pts = points[near::-1]
    if pts.shape[0] < 2:
        return float(pts[0, 0]), float(pts[0, 1])
    seg = np.hypot(*np.diff(pts, axis=0).T)
    cum = np.concatenate(([0.0], np.cumsum(seg)))
    if path >= cum[-1]:
        return float(pts[-1, 0]), float(pts[-1, 1])
    i = int(np.searchsorted(cum, path, side="right")) - 1
    t = (path - cum[i]) / max(float(seg[i]), 1e-300)
    p = pts[i] + t * (pts[i + 1] - pts[i])
    return float(p[0]), float(p[1])

