"""The standoff zone: known points the robot must not close on (docs/formulation.md, 3.6).

The safety filter (:mod:`mobo.control.safety`) keeps one period plus braking short of every
known point inflated by the safety margin. A point *inside* that margin switches the filter to
its recovery disc, the current clearance: the robot may move along or away from the point,
never closer. A reading moved out of the body by the inside projection
(:func:`mobo.control.inside.project_inside`, or the closed loop's stage) sits on the
projection's ring, ``radius + inside_margin``, whatever its true distance; when that ring lies
beyond the safety margin the point is not "inside the margin", the filter admits the speeds
that close on it by the gap between ring and margin, and since the ring moves with the robot
the same reading is projected out again next period: the robot creeps into the wall a few
millimetres a period (issue 12, the remaining static contacts).

The **standoff** is how far beyond the bare radius that rule reaches: points within
``radius + max(safety_margin, standoff)`` are the filter's intruders, and while there is one
no command may bring any known point nearer than the nearest intruder is now. A projected
reading carries only its bearing; not closing on it along that bearing also does not close on
the true point behind it (same direction, first order over one stopping path), while moving
along a wall (tangentially) or away stays admissible. The derived standoff is the inside
projection's margin (:func:`derived_standoff`): every projected point is inside the zone.
"""

from __future__ import annotations

from mobo.exceptions import ConfigError
from mobo.types import positive

__all__ = ["derived_standoff", "zone_extent"]


def derived_standoff(safety_margin: float, inside_margin: float | None) -> float:
    """The standoff [m] beyond the bare radius: the projection's margin, at least the safety margin.

    Args:
        safety_margin: the controller's safety margin [m].
        inside_margin: the inside projection's margin [m] (``None``: no projection).

    Returns:
        ``max(safety_margin, inside_margin)`` (``safety_margin`` without a projection).
    """
    return max(float(safety_margin), 0.0 if inside_margin is None else float(inside_margin))


def zone_extent(safety_margin: float, standoff: float | str | None,
                inside_margin: float | None) -> float:
    """The checked standoff [m]: ``"derived"`` / ``None`` give :func:`derived_standoff`.

    A number is at least the safety margin (the margin's recovery always applies).

    Raises:
        ConfigError: ``standoff`` is not a number >= 0, ``"derived"`` or ``None``.
    """
    if standoff is None or standoff == "derived":
        return derived_standoff(safety_margin, inside_margin)
    if isinstance(standoff, str):
        raise ConfigError("standoff", f"must be a number [m], 'derived' or None, got "
                                      f"{standoff!r}")
    return max(float(safety_margin), positive("standoff", standoff, allow_zero=True))
