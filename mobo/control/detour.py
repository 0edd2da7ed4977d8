"""Turning away after a back-out: a detour past the dead end the robot just left.

A reactive robot steers toward the goal's bearing. When the recovery
(:mod:`mobo.control.recovery`) has backed it out of a dead end that lies toward the goal, the
goal's bearing still points into it, and the robot drives straight back in, stalls and backs
out again until its time is up (the loop behind most failed runs of reactive IWGP on BARN's
training worlds, docs/results_barn.md). The rule (docs/formulation.md, "Recovery"):

1. **Closed places**: where each back-out began (the robot was blocked or stuck there) is
   remembered in the odometry frame of the trail, the last :attr:`DetourSettings.keep` of
   them, each a disc of :attr:`DetourSettings.radius`.
2. **When**: while the straight way to the goal runs toward a closed place and passes within
   its radius, the goal is not the heading target; once it passes none, it is again.
3. **Detour heading**: :attr:`DetourSettings.headings` straight headings within
   :attr:`DetourSettings.spread` of the robot's heading are ranked. A heading's free length
   is how far a strip of the robot's half width goes along it before a point (at most
   :attr:`DetourSettings.reach`); a heading is *closed* if that path runs toward a closed
   place and comes within its radius. Among open headings with a free length of at least
   :attr:`DetourSettings.free`, the one nearest the goal's bearing; if none has that much,
   the open heading of the longest free length; if every heading is closed, no detour (the
   goal stays the target).
4. **Detour point**: halfway along the chosen heading's free length (as far from the first
   obstacle as from the robot), fixed in the trail frame, stands in for the goal as the
   heading target; a new one is chosen once the robot has driven
   :attr:`DetourSettings.distance` of path since, while step 2 still holds. Never while
   backing out, and never when the goal is nearer than the detour point.

Only the heading target changes: every command still passes the safety filter, and the
decision methods, behaviours and the goal test (``arrive_radius``, on the true goal) are as
without the rule.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mobo.exceptions import ConfigError
from mobo.types import Pose, integer, positive, to_frame

__all__ = ["Detour", "DetourSettings", "free_lengths", "half_width"]


@dataclass(frozen=True)
class DetourSettings:
    """How the robot turns away from a dead end it backed out of (module docstring).

    Args:
        radius: radius [m] of the closed disc around where a back-out began.
        reach: longest free length [m] a heading is credited with (its detour point lies
            halfway along it).
        free: free length [m] a heading needs to be preferred by its bearing.
        distance: path [m] driven toward the detour point before the goal is the target again.
        spread: largest angle [rad] of a detour heading from the robot's heading.
        headings: number of headings ranked within ``spread`` on each side (odd: straight
            ahead is one).
        keep: how many closed places are remembered (the oldest goes first).

    """

    radius: float = 0.4
    reach: float = 1.5
    free: float = 1.0
    distance: float = 1.0
    spread: float = math.radians(135.0)
    headings: int = 55
    keep: int = 4

    def __post_init__(self) -> None:
        for name in ("radius", "reach", "free", "distance", "spread"):
            object.__setattr__(self, name, positive(f"recovery.detour.{name}",
                                                    getattr(self, name)))
        for name in ("headings", "keep"):
            object.__setattr__(self, name, integer(f"recovery.detour.{name}",
                                                   getattr(self, name), 1, 10_000))
        if self.spread > math.pi:
            raise ConfigError("recovery.detour.spread", f"must be <= pi, got {self.spread!r}")

    @classmethod
    def of(cls, value: DetourSettings | dict[str, Any] | None) -> DetourSettings | None:
        """The settings of ``value``: itself, a dict of the fields, or ``None`` (no detour).

        Raises:
            ConfigError: an unknown field or a value of the wrong type.

        """
        if value is None or isinstance(value, DetourSettings):
            return value
        if isinstance(value, dict):
            try:
                return cls(**value)
            except TypeError as e:
                raise ConfigError("recovery.detour", f"{e} (fields of DetourSettings)") from e
        raise ConfigError("recovery.detour", f"must be DetourSettings, a dict or None, got "
                                             f"{type(value).__name__}")


def half_width(radius: float, footprint: Any = None) -> float:
    """The half width [m] of the strip a robot sweeps driving straight.

    Args:
        radius: the disc radius [m] (used without a footprint).
        footprint: a :class:`~mobo.control.footprint.Polygon` (its largest ``|y|``), or ``None``.

    """
    if footprint is None:
        return float(radius)
    return float(np.abs(np.asarray(footprint.vertices, float)[:, 1]).max())


def free_lengths(points: NDArray[np.float64], angles: NDArray[np.float64],
                 half: float, cap: float) -> NDArray[np.float64]:
    """How far [m] a strip of half width ``half`` goes along each heading before a point.

    Args:
        points: obstacle points (N, 2) [m] in the robot frame.
        angles: headings (H,) [rad] in the robot frame.
        half: the strip's half width [m].
        cap: the longest length [m] reported (no point in the way).

    Returns:
        (H,) free lengths in [0, cap]: the smallest ``x`` along the heading of a point ahead
        whose lateral offset is below ``half``.
    """
    out = np.full(angles.shape, float(cap))
    if points.shape[0] == 0:
        return out
    c, s = np.cos(angles)[:, None], np.sin(angles)[:, None]
    along = c * points[None, :, 0] + s * points[None, :, 1]
    across = -s * points[None, :, 0] + c * points[None, :, 1]
    hit = (np.abs(across) < half) & (along > -half)
    ahead = np.where(hit, np.maximum(along, 0.0), np.inf).min(axis=1)
    return np.minimum(out, ahead)


def _closed(angles: NDArray[np.float64], lengths: NDArray[np.float64],
            places: NDArray[np.float64], radius: float) -> NDArray[np.bool_]:
    """Which headings run toward a closed place (P, 2) [m, robot frame] within ``radius``."""
    shut = np.zeros(angles.shape, bool)
    if places.shape[0] == 0:
        return shut
    c, s = np.cos(angles)[:, None], np.sin(angles)[:, None]
    along = c * places[None, :, 0] + s * places[None, :, 1]  # (H, P)
    t = np.clip(along, 0.0, lengths[:, None])
    dx = places[None, :, 0] - t * c
    dy = places[None, :, 1] - t * s
    near = np.hypot(dx, dy) < radius
    return np.asarray(((along > 0.0) & near).any(axis=1))


@dataclass
class Detour:
    """The detour state of one recovery (module docstring).

    Args:
        settings: the rule's numbers.

    """

    settings: DetourSettings
    _places: deque[tuple[float, float]] = field(init=False, repr=False)
    _target: tuple[float, float] | None = field(init=False, default=None)
    _since: float = field(init=False, default=0.0)

    def __post_init__(self) -> None:
        self._places = deque(maxlen=self.settings.keep)

    def reset(self) -> None:
        """A new episode: no closed places, no detour."""
        self._places.clear()
        self.stop()

    def stop(self) -> None:
        """End the detour (a back-out begins, or the episode ends)."""
        self._target = None

    @property
    def active(self) -> bool:
        """Whether a detour point stands in for the goal now."""
        return self._target is not None

    def close(self, place: tuple[float, float]) -> None:
        """A back-out began at ``place`` (x, y) [m] (trail frame): remember it, end a detour."""
        self._places.append((float(place[0]), float(place[1])))
        self.stop()

    def target(self, goal: NDArray[np.float64], points: NDArray[np.float64], pose: Pose,
               travelled: float, half: float) -> NDArray[np.float64]:
        """The heading target (2,) [m, robot frame]: the detour point, or ``goal`` itself.

        Args:
            goal: the goal (2,) [m] in the robot frame.
            points: obstacle points (N, 2) [m] in the robot frame.
            pose: the robot's pose in the trail frame (x [m], y [m], heading [rad]).
            travelled: the trail's path length [m] so far (:attr:`Trail.travelled`).
            half: the half width [m] of the robot's straight sweep (:func:`half_width`).
        """
        if not self._places:
            return goal
        places = to_frame(np.asarray(self._places, float), pose)
        gd = float(np.hypot(goal[0], goal[1]))
        ga = np.asarray([math.atan2(float(goal[1]), float(goal[0]))])
        if not _closed(ga, np.asarray([gd]), places, self.settings.radius)[0]:
            self._target = None  # the way to the goal passes no closed place
            return goal
        if self._target is None or travelled - self._since >= self.settings.distance:
            self._choose(goal, points, places, pose, travelled, half)
        if self._target is None:
            return goal
        local = to_frame(np.asarray([self._target], float), pose)[0]
        if gd <= float(np.hypot(local[0], local[1])):
            return goal
        return np.asarray(local, float)

    def _choose(self, goal: NDArray[np.float64], points: NDArray[np.float64],
                places: NDArray[np.float64], pose: Pose, travelled: float, half: float) -> None:
        """Pick the detour point (module docstring, steps 3-4), or none.

        ``places``: the closed places (P, 2) [m] in the robot frame.
        """
        st = self.settings
        angles = np.linspace(-st.spread, st.spread, st.headings)
        lengths = free_lengths(points, angles, half, st.reach)
        self._target = None
        open_ = ~_closed(angles, lengths, places, st.radius) & (lengths > 0.0)
        if not open_.any():
            return
        bearing = math.atan2(float(goal[1]), float(goal[0]))
        off = np.abs(np.angle(np.exp(1j * (angles - bearing))))
        roomy = open_ & (lengths >= st.free)
        if roomy.any():
            k = int(np.argmin(np.where(roomy, off, np.inf)))
        else:
            k = int(np.argmax(np.where(open_, lengths, -np.inf)))
        x, y, th = pose
        a, d = th + float(angles[k]), 0.5 * float(lengths[k])
        self._target = (x + d * math.cos(a), y + d * math.sin(a))
        self._since = travelled
