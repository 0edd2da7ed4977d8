"""The shared types at the bottom of mobo: what a robot, an observation and a command are.

``RobotSpec``, ``Observation``, ``Command``, the ``Status`` of a command, the world-to-robot
frame transform and the shared number validators. This module imports nothing of mobo but
:mod:`mobo.exceptions`; every layer above (``mobo.control``, ``mobo.sim``, ``mobo.lab``,
``mobo.cli``) may import it.

Everything here is in SI units: metres, seconds, radians, robot frame (x forward, y left).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mobo.exceptions import ConfigError

#: A planar pose (x [m], y [m], heading [rad]).
Pose = tuple[float, float, float]


class Status(StrEnum):
    """What a :class:`Command` is (docs/formulation.md, section 7).

    A ``StrEnum``: each member equals its string (``Status.OK == "ok"``), so records and
    JSON files carry the plain names.
    """

    OK = "ok"
    SATISFICED = "satisficed"
    ARRIVED = "arrived"
    BLOCKED = "blocked"
    FALLBACK = "fallback"
    LATE = "late"
    FAULTED = "faulted"
    FAILED = "failed"
    RECOVERING = "recovering"


#: Statuses a command can carry, in documentation order.
STATUSES = tuple(Status)


def to_frame(points_world: np.ndarray, frame_pose: Pose) -> np.ndarray:
    """Express world points (M, 2) [m] in the frame of ``frame_pose`` (x forward, y left).

    The one home of the world-to-robot transform; :func:`point_to_frame` is its scalar form
    (the same arithmetic, so both give the same bits).
    """
    x, y, th = frame_pose
    c, s = math.cos(th), math.sin(th)
    dx = points_world[:, 0] - x
    dy = points_world[:, 1] - y
    return np.column_stack((c * dx + s * dy, -s * dx + c * dy))


def point_to_frame(px: float, py: float, frame_pose: Pose) -> tuple[float, float]:
    """One world point (px, py) [m] in the frame of ``frame_pose`` (see :func:`to_frame`)."""
    x, y, th = frame_pose
    c, s = math.cos(th), math.sin(th)
    dx, dy = px - x, py - y
    return (c * dx + s * dy, -s * dx + c * dy)


def number(name: str, value: Any) -> float:
    """``value`` as a finite float: the one scalar validator of mobo's inputs.

    Accepted: Python ``int`` and ``float``, numpy integer and floating scalars, 0-d arrays
    and 1-element arrays of those (a simulator's speed as ``array([0.3])``). Refused, with
    a :class:`~mobo.exceptions.ConfigError` naming ``name``: ``bool`` (``True`` is not a
    length), strings (``"0.1"`` is not parsed), complex numbers, other objects, arrays of
    more than one element, values that overflow a float (``10**400``), NaN and infinities.

    Raises:
        ConfigError: naming ``name``, when ``value`` is not one finite real number.

    """
    x = value
    if isinstance(x, np.ndarray):
        if x.size != 1:
            raise ConfigError(name, f"must be one number, got an array of shape {x.shape}")
        x = x.reshape(-1)[0]
    if isinstance(x, (bool, np.bool_)) or not isinstance(x, (int, float, np.integer,
                                                             np.floating)):
        raise ConfigError(name, f"must be a real number, got {type(value).__name__} "
                          f"{_short(value)}")
    try:
        f = float(x)
    except OverflowError as e:
        raise ConfigError(name, f"is too large for a float: {_short(value)}") from e
    if not math.isfinite(f):
        raise ConfigError(name, f"must be finite, got {_short(value)}")
    return f


def _short(value: Any, limit: int = 60) -> str:
    """``repr(value)`` cut to ``limit`` characters (a 400-digit int stays readable)."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def positive(name: str, value: float, allow_zero: bool = False) -> float:
    """``value`` as a finite float > 0 (>= 0 with ``allow_zero``); see :func:`number`.

    Raises:
        ConfigError: naming ``name``, when it is not a number, not finite or out of range.

    """
    x = number(name, value)
    if x < 0 or (x == 0 and not allow_zero):
        raise ConfigError(name, f"must be {'>= 0' if allow_zero else '> 0'}, got {value!r}")
    return x


def integer(name: str, value: Any, lo: int, hi: int | None = None) -> int:
    """``value`` as an int in [lo, hi]: a Python or numpy integer (or an integral float).

    Refused, with a ConfigError naming ``name``: ``bool``, strings, non-integral or
    non-finite numbers and values outside [lo, hi] (``hi`` bounds sizes that would
    otherwise build an arbitrarily large problem).
    """
    ok = not isinstance(value, (bool, np.bool_)) and isinstance(
        value, (int, np.integer, float, np.floating)) and (
        not isinstance(value, (float, np.floating)) or (math.isfinite(value)
                                                         and float(value).is_integer()))
    if not ok:
        raise ConfigError(name, f"must be an integer, got {type(value).__name__} "
                          f"{_short(value)}")
    n = int(value)
    if n < lo or (hi is not None and n > hi):
        bound = f">= {lo}" if hi is None else f"in [{lo}, {hi}]"
        raise ConfigError(name, f"must be an integer {bound}, got {_short(value)}")
    return n


def real_array(name: str, value: Any) -> NDArray[np.float64]:
    """``value`` as a float array, or a ConfigError naming ``name`` (never a raw error).

    Numbers of any real dtype are accepted (lists, tuples, arrays); strings, booleans,
    complex numbers, dicts, ragged nestings and numbers that overflow a float are refused.
    Non-finite entries are kept (the caller decides what they mean).
    """
    if isinstance(value, (str, bytes, dict)):
        raise ConfigError(name, f"must be an array of numbers, got {type(value).__name__} "
                          f"{_short(value)}")
    try:
        raw = np.asarray(value)
        if raw.dtype.kind == "O":
            raw = raw.astype(float)
    except (TypeError, ValueError, OverflowError) as e:
        raise ConfigError(name, f"must be an array of numbers, got {_short(value)} "
                          f"({type(e).__name__}: {e})") from e
    if raw.dtype.kind not in "iuf":
        raise ConfigError(name, f"must be an array of real numbers, got dtype {raw.dtype} "
                          f"({_short(value)})")
    return np.asarray(raw, dtype=float)


@dataclass(frozen=True)
class TrailingBody:
    """A body that trails the reference point: ``len(widths)`` stretches of ``step`` [m].

    The snake's body behind its head (docs/formulation.md, "Body"): the stretch ``b`` metres of
    path behind the reference point lies within ``widths[floor(b / step)]`` of the path the
    reference point travelled (:mod:`mobo.control.body` builds the envelope and its sweep).

    Args:
        widths: half-width [m] of each stretch's envelope, head first: how far the body's
            outline strays from the head's past path there (its deviation plus its own
            half-width). Made non-decreasing toward the tail.
        step: length [m] of a stretch (e.g. a link).

    """

    widths: tuple[float, ...]
    step: float

    def __post_init__(self) -> None:
        try:
            w = [positive("body.widths", x) for x in self.widths]
        except TypeError as e:
            raise ConfigError("body.widths", f"must be numbers > 0, got {self.widths!r}") from e
        if not w:
            raise ConfigError("body.widths", "must hold at least one width")
        object.__setattr__(self, "widths", tuple(np.maximum.accumulate(w).tolist()))
        object.__setattr__(self, "step", positive("body.step", self.step))

    @property
    def length(self) -> float:
        """Length [m] of the body behind the reference point."""
        return self.step * len(self.widths)

    def reach(self, d: ArrayLike) -> NDArray[np.float64]:
        """Least back distance [m] whose stretch is at least ``d`` [m] wide (inf: none)."""
        w = np.asarray(self.widths)
        j = np.searchsorted(w, np.asarray(d, float), side="left")
        return np.asarray(np.where(j < w.size, j * self.step, np.inf))


@dataclass(frozen=True)
class RobotSpec:
    """Kinematic limits of a differential-drive-like robot seen as a disc.

    Args:
        radius: disc radius [m].
        v_max: largest forward speed [m/s] (speeds are in [v_min, v_max]).
        omega_max: largest turn rate magnitude [rad/s].
        accel_max: linear acceleration limit [m/s^2] (dynamic window).
        alpha_max: angular acceleration limit [rad/s^2] (dynamic window).
        period: control period T [s].
        brake_max: braking deceleration used for admissibility [m/s^2];
            ``None`` means ``accel_max``.
        min_turn_radius: tightest turn radius v / |omega| the robot can follow [m];
            ``None`` or 0 (default): it can turn on the spot. A snake cannot: its gait
            turns only while it travels, so a command tighter than this is not admissible
            (``|omega| <= v / min_turn_radius``) and the controller never issues one.
        dead_time: time between a command and its effect on the motion [s] (>= 0; a
            gait's turn-rate lag). The controller plans from the pose predicted that far
            ahead along the previous command (points and goal are re-expressed in that
            frame, a Smith-predictor-style compensation, docs/formulation.md section 6);
            0 (default) plans from the current pose.
        v_min: most negative speed [m/s] (<= 0): the robot can back up at up to ``-v_min``.
            0 (default) is a forward-only robot (every command has ``v >= 0``). With
            ``v_min < 0`` the dynamic window spans [v_min, v_max] and a backward command is
            admissible only along the path the robot came (its odometry trail: what is
            behind a forward-looking sensor is known free only where the robot has been;
            docs/formulation.md, "Reversing"); the turn limit applies to ``|v|``.
        turn_lag: the turn-rate lag measured at several speeds, ``((v [m/s], lag [s]), ...)``
            (speeds increasing, lags >= 0; e.g. the first-order time constants of
            ``mobo.sim.plants.calibration.identify_turn_lag``): the controller then predicts
            the pose :meth:`lag` of the previous command's speed ahead instead of
            ``dead_time``. ``None`` (default): the single ``dead_time``.
        body: the body behind the reference point (a :class:`TrailingBody` or a mapping of
            its fields): forward commands must also keep its envelope, which trails along the
            robot's past path, clear of the known points (:mod:`mobo.control.body`; needs the
            trail a reversing robot keeps). ``None`` (default): the robot is its disc.

    """

    radius: float
    v_max: float
    omega_max: float
    accel_max: float
    alpha_max: float
    period: float = 0.05
    brake_max: float | None = None
    min_turn_radius: float | None = None
    dead_time: float = 0.0
    v_min: float = 0.0
    body: TrailingBody | None = None
    turn_lag: tuple[tuple[float, float], ...] | None = None

    def __post_init__(self) -> None:
        for name in ("radius", "v_max", "omega_max", "accel_max", "alpha_max", "period"):
            object.__setattr__(self, name, positive(name, getattr(self, name)))
        if self.brake_max is not None:
            object.__setattr__(self, "brake_max", positive("brake_max", self.brake_max))
        if self.min_turn_radius is not None:
            r = positive("min_turn_radius", self.min_turn_radius, allow_zero=True)
            object.__setattr__(self, "min_turn_radius", r if r > 0 else None)
        object.__setattr__(self, "dead_time", positive("dead_time", self.dead_time,
                                                        allow_zero=True))
        v_min = number("v_min", self.v_min)
        if v_min > 0:
            raise ConfigError("v_min", f"must be <= 0 (the fastest backward speed, as a "
                              f"negative number), got {self.v_min!r}")
        object.__setattr__(self, "v_min", v_min if v_min < 0 else 0.0)
        object.__setattr__(self, "body", _as_body(self.body))
        object.__setattr__(self, "turn_lag", _as_lag_table(self.turn_lag))

    def lag(self, v: float) -> float:
        """The turn-rate lag [s] at speed ``v`` [m/s]: ``turn_lag`` interpolated, or ``dead_time``.

        Linear in ``v`` between the table's speeds, its end values beyond them.
        """
        if self.turn_lag is None:
            return self.dead_time
        speeds, lags = zip(*self.turn_lag, strict=True)
        return float(np.interp(float(v), speeds, lags))

    def turn_limit(self, v: float) -> float:
        """Largest |omega| [rad/s] at speed ``v`` [m/s]: ``|v| / min_turn_radius`` if smaller.

        Backing up (``v < 0``) follows the same turn radius as going forward.
        """
        if self.min_turn_radius is None:
            return self.omega_max
        return min(self.omega_max, (-v if v < 0 else max(0.0, v)) / self.min_turn_radius)

    @property
    def reverses(self) -> bool:
        """Whether the robot can back up (``v_min < 0``)."""
        return self.v_min < 0

    @property
    def a_brake(self) -> float:
        """Braking deceleration for the admissibility test [m/s^2]."""
        return self.brake_max if self.brake_max is not None else self.accel_max


def _as_lag_table(table: Any) -> tuple[tuple[float, float], ...] | None:
    """``table`` as ((speed [m/s], lag [s]), ...), speeds increasing, or ``None``."""
    if table is None:
        return None
    try:
        rows = tuple((number("turn_lag", v), positive("turn_lag", lag, allow_zero=True))
                     for v, lag in table)
    except (TypeError, ValueError) as e:
        raise ConfigError("turn_lag", f"must be (speed, lag) pairs, got {table!r}") from e
    if not rows or any(b[0] <= a[0] for a, b in zip(rows, rows[1:], strict=False)):
        raise ConfigError("turn_lag", f"needs >= 1 pair with increasing speeds, got {table!r}")
    return rows


def _as_body(body: Any) -> TrailingBody | None:
    """``body`` as a :class:`TrailingBody` (a mapping of its fields accepted) or ``None``."""
    if body is None or isinstance(body, TrailingBody):
        return body
    if isinstance(body, dict):
        try:
            return TrailingBody(tuple(body["widths"]), body["step"])
        except (KeyError, TypeError) as e:
            raise ConfigError("body", f"needs 'widths' (numbers) and 'step', got {body!r}") from e
    raise ConfigError("body", f"must be a TrailingBody, a mapping or None, got "
                      f"{type(body).__name__}")


@dataclass(frozen=True)
class Observation:
    """What the controller sees in one cycle, in the robot frame.

    The controller validates it in ``step`` (:func:`as_points`, :func:`as_goal`,
    :func:`number`) and raises :class:`~mobo.exceptions.ConfigError` naming the field.

    Args:
        points: obstacle points [m], layout **(N, 2)**: one row (x, y) per point, x
            forward, y left; N = 0 (or ``None``) is free space. A (2, N) array (x row,
            y row) is refused unless N = 2, where it is read as two points (rows): pass
            ``points.T`` from a simulator that stores columns. Rows with a NaN or an
            infinity are dropped by the controller (and counted in the diagnostics).
            From a laser scan use :meth:`from_scan`.
        goal: goal position (2,) [m] in the robot frame.
        v: current forward speed [m/s]: a Python or numpy number, a 0-d or a 1-element
            array. Negative (rolling backwards, a bounce) is accepted.
        omega: current turn rate [rad/s], the same types as ``v``.
        pose: the robot's pose (x [m], y [m], heading [rad]) in any fixed frame (odometry or a
            map), or ``None``. Only a robot that can back up (``RobotSpec.v_min < 0``) reads it:
            its trail of past positions (docs/formulation.md, "Reversing") is then the poses
            themselves; without it the controller integrates ``v``, ``omega`` (dead reckoning,
            which drifts).
        point_velocities: optional velocity of each point [m/s], layout **(N, 2)** like
            ``points`` (robot-frame axes, over the ground: a tracker's estimate, e.g.
            :class:`mobo.sim.tracking.Tracker`); finite. ``None`` (default) or all zeros:
            every point is static and the controller is exactly the static one. Moving
            points are planned against their predicted positions (docs/formulation.md,
            section "Moving obstacles"). Validated by :func:`as_moving_points`.

    """

    points: ArrayLike | None
    goal: ArrayLike
    v: float = 0.0
    omega: float = 0.0
    pose: ArrayLike | None = None
    point_velocities: ArrayLike | None = None

    @classmethod
    def from_scan(cls, ranges: ArrayLike, angles: ArrayLike,
                  sensor_pose: tuple[float, float, float] = (0.0, 0.0, 0.0), *,
                  goal: ArrayLike, v: float = 0.0, omega: float = 0.0,
                  max_range: float | None = None) -> Observation:
        """The observation of one laser scan (:func:`scan_points` gives the points).

        Args:
            ranges: measured ranges (N,) [m]; NaN, inf, <= 0 and (with ``max_range``)
                returns at or beyond ``max_range`` are dropped (no obstacle).
            angles: beam angles (N,) [rad] in the sensor frame, counter-clockwise.
            sensor_pose: the sensor in the robot frame (x [m], y [m], theta [rad]).
            goal: goal (2,) [m] in the robot frame.
            v: measured forward speed [m/s].
            omega: measured turn rate [rad/s].
            max_range: the sensor's maximum range [m] (``None``: keep finite returns).

        Raises:
            ConfigError: naming the field, for a malformed input.

        """
        return cls(scan_points(ranges, angles, sensor_pose, max_range), as_goal(goal),
                   number("v", v), number("omega", omega))


@dataclass(frozen=True)
class Command:
    """The controller's decision for one cycle.

    Attributes:
        v: commanded speed [m/s], always finite and in [v_min, v_max] (``v < 0`` backs up,
            only for a robot whose spec allows it).
        omega: commanded turn rate [rad/s], always finite and in [-omega_max, omega_max].
        weights: realised weight of each behaviour (name -> weight).
        scores: exact behaviour values of the chosen command (name -> [0, 1]).
        status: ``"ok"``, ``"satisficed"``, ``"arrived"``, ``"blocked"``, ``"fallback"``,
            ``"late"``, ``"failed"`` (see docs/formulation.md).
        solve_time: wall time spent in ``step`` [s].
        diagnostics: extra information (dropped points, iterations, back end, ...).
            With a budget, ``over_budget`` says whether the step took longer than it.
            A ``"late"`` or ``"fallback"`` command says why in ``fallback_reason``
            (``"late: ..."``, ``"busy: ..."`` while an earlier late solve still runs,
            ``"back end failed: <status>"``, ``"back end returned a non-finite
            command"``); a ``"fallback"`` one says which answered in ``fallback``
            (``"dense grid"`` or ``"coarse grid"``).

    """

    v: float
    omega: float
    weights: dict[str, float] = field(default_factory=dict)
    scores: dict[str, float] = field(default_factory=dict)
    status: Status = Status.OK
    solve_time: float = 0.0
    diagnostics: dict[str, Any] = field(default_factory=dict)


def as_points(points: ArrayLike | None) -> tuple[NDArray[np.float64], int]:
    """Validate obstacle points: return the finite (N, 2) float array and the dropped count.

    The layout is (N, 2): one row (x, y) [m] per point. A (2, N) array with N != 2 is
    refused with a message saying so (transpose it); a 2 x 2 array is two points (rows).
    An empty array of any shape, or ``None``, is free space. Rows with a NaN or an
    infinity are dropped and counted.

    Raises:
        ConfigError: ``points`` is not an array of real numbers or not (N, 2).

    """
    if points is None:
        return np.zeros((0, 2)), 0
    arr = real_array("points", points)
    if arr.size == 0:
        return np.zeros((0, 2)), 0
    if arr.ndim != 2 or arr.shape[1] != 2:
        hint = (" (it looks like (2, N): points are rows, pass points.T)"
                if arr.ndim == 2 and arr.shape[0] == 2 else "")
        raise ConfigError("points", f"must have shape (N, 2), one (x, y) row per point, "
                          f"got {arr.shape}{hint}")
    ok = np.isfinite(arr).all(axis=1)
    return np.ascontiguousarray(arr[ok]), int((~ok).sum())


def as_moving_points(points: ArrayLike | None, velocities: ArrayLike | None
                     ) -> tuple[NDArray[np.float64], NDArray[np.float64] | None, int]:
    """Validate points and their optional velocities: (points, velocities or None, dropped).

    The points as :func:`as_points` (rows with a NaN or an infinity dropped and counted);
    the velocities (N, 2) [m/s] must be finite, one row per given point row, and the rows of
    dropped points are dropped with them. ``None`` comes back for ``velocities`` ``None`` or
    all zero (every point static).

    Raises:
        ConfigError: ``points`` as :func:`as_points`; ``point_velocities`` not a finite
            (N, 2) array matching the points.

    """
    pts, dropped = as_points(points)
    if velocities is None:
        return pts, None, dropped
    vel = real_array("point_velocities", velocities)
    n_raw = int(pts.shape[0]) + dropped
    if vel.size == 0 and n_raw == 0:
        return pts, None, dropped
    if vel.ndim != 2 or vel.shape != (n_raw, 2):
        raise ConfigError("point_velocities", f"must have shape (N, 2) with one row per point "
                          f"({n_raw}), got {vel.shape}")
    if not np.isfinite(vel).all():
        raise ConfigError("point_velocities", "must be finite (a NaN or an infinity is given)")
    if dropped:
        vel = vel[np.isfinite(real_array("points", points)).all(axis=1)]
    if not vel.any():
        return pts, None, dropped
    return pts, np.ascontiguousarray(vel), dropped


def as_goal(goal: ArrayLike) -> NDArray[np.float64]:
    """Validate a goal: two finite numbers (x, y) [m] in the robot frame, as a (2,) array.

    Raises:
        ConfigError: naming ``goal``, when it is not 2 finite real numbers.

    """
    arr = real_array("goal", goal).reshape(-1)
    if arr.shape != (2,) or not np.isfinite(arr).all():
        raise ConfigError("goal", f"must be 2 finite numbers (x, y) [m], got {_short(goal)}")
    return arr


def scan_points(ranges: ArrayLike, angles: ArrayLike,
                sensor_pose: tuple[float, float, float] = (0.0, 0.0, 0.0),
                max_range: float | None = None) -> NDArray[np.float64]:
    """Robot-frame points (N, 2) [m] of a range scan's returns.

    Args:
        ranges: measured ranges (N,) [m].
        angles: beam angles (N,) [rad] in the sensor frame (0 along the sensor's axis,
            counter-clockwise positive); one per range.
        sensor_pose: the sensor in the robot frame (x [m], y [m], theta [rad]).
        max_range: returns at or beyond it are no obstacle (``None``: keep every finite
            return); NaN, infinite, negative and zero ranges are always dropped.

    Raises:
        ConfigError: naming the field, for arrays of the wrong shape or type.

    """
    r = real_array("ranges", ranges).reshape(-1)
    a = real_array("angles", angles).reshape(-1)
    if r.shape != a.shape:
        raise ConfigError("angles", f"must have one angle per range: {a.size} angles for "
                          f"{r.size} ranges")
    pose = real_array("sensor_pose", sensor_pose).reshape(-1)
    if pose.shape != (3,) or not np.isfinite(pose).all():
        raise ConfigError("sensor_pose", f"must be 3 finite numbers (x [m], y [m], theta "
                          f"[rad]), got {_short(sensor_pose)}")
    keep = np.isfinite(r) & np.isfinite(a) & (r > 0)
    if max_range is not None:
        keep &= r < positive("max_range", max_range)
    r, a = r[keep], a[keep]
    sx, sy, sth = (float(x) for x in pose)
    c, s = math.cos(sth), math.sin(sth)
    px, py = r * np.cos(a), r * np.sin(a)
    return np.column_stack((sx + c * px - s * py, sy + s * px + c * py))
