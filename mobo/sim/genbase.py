"""What every scenario generator shares: the task it fills, its region and keep-out, validators.

A generator (:mod:`mobo.sim.generators`, :mod:`mobo.sim.structures`) reads a :class:`Task`
(the scenario's start, goal and static obstacles) and keeps the start, the metres behind it
and the goal clear with :func:`keepout_distance`. The validators raise
:class:`~mobo.exceptions.ConfigError` naming the field; the scenario reader turns that into a
:class:`~mobo.exceptions.ScenarioError` with the file and the line.
"""

from __future__ import annotations

import math
from typing import Any, Protocol

import numpy as np

from mobo.exceptions import ConfigError
from mobo.sim.obstacles import Obstacle, finite_value, point_value, segment_distance

__all__ = ["Task", "bounded_range", "bounded_integer", "keepout_distance", "region_value"]


class Task(Protocol):
    """What a generator reads of the scenario it fills (a :class:`~mobo.sim.scenario.Scenario`)."""

    @property
    def start(self) -> tuple[float, float, float]:
        """Start pose (x [m], y [m], heading [rad])."""

    @property
    def goal(self) -> tuple[float, float]:
        """Goal (x [m], y [m])."""

    @property
    def obstacles(self) -> tuple[Obstacle, ...]:
        """The file's static obstacles."""


def keepout_distance(pts: np.ndarray, start: tuple[float, float, float],
                     goal: tuple[float, float], behind: float) -> np.ndarray:
    """Distance [m] from points to the start (and the ``behind`` metres behind it) or the goal."""
    s = np.array(start[:2])
    tail = s - behind * np.array([math.cos(start[2]), math.sin(start[2])])
    d_start = segment_distance(pts, s, tail)
    d_goal = np.hypot(pts[:, 0] - goal[0], pts[:, 1] - goal[1])
    return np.minimum(d_start, d_goal)


def region_value(name: str, value: Any) -> tuple[float, float, float, float]:
    """``value`` as a region (xmin, ymin, xmax, ymax) [m], else :class:`ConfigError`."""
    if not isinstance(value, list | tuple) or len(value) != 4:
        raise ConfigError(name, f"must be [xmin, ymin, xmax, ymax], got {value!r}")
    r = tuple(finite_value(f"{name}[{i}]", v) for i, v in enumerate(value))
    if not (r[2] > r[0] and r[3] > r[1]):
        raise ConfigError(name, "needs xmax > xmin and ymax > ymin")
    return (r[0], r[1], r[2], r[3])


def bounded_range(name: str, value: Any, lo: float, hi: float,
                  open_low: bool = True) -> tuple[float, float]:
    """``value`` as a (min, max) pair with ``lo < min <= max <= hi`` (``lo <= min`` if closed).

    Raises:
        ConfigError: naming ``name``, the bounds and the value.

    """
    a, b = point_value(name, value)
    low_ok = a > lo if open_low else a >= lo
    if not (low_ok and a <= b <= hi):
        rel = "<" if open_low else "<="
        raise ConfigError(name, f"needs {lo:g} {rel} min <= max <= {hi:g}, got {value!r}")
    return (a, b)


def bounded_integer(name: str, value: Any, lo: int, hi: int) -> int:
    """``value`` as an integer in [lo, hi] (bools refused), else :class:`ConfigError`."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer) \
            or not lo <= int(value) <= hi:
        raise ConfigError(name, f"must be an integer in [{lo}, {hi}], got {value!r}")
    return int(value)
