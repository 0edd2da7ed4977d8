"""The safety filter: the one home of the admissibility rule (docs/formulation.md, section 3).

A command (v, omega) is **safe** (admissible) when the robot, executing it for one control
period T and then braking at ``a_brake`` along the same arc, stays clear of every known
obstacle point by the geometry's inflation (the safety margin is part of the footprint):

    v T + v^2 / (2 a_brake) <= D(v, omega)

with D the exact free arc of the footprint (:func:`mobo.control.geometry.arc_distance` for a
disc, :meth:`mobo.control.footprint.Footprint.arc_distance` for a polygon), and, for a robot
that cannot turn on the spot (``min_turn_radius``), ``|omega| r_min <= v``. Standing still is
always safe; turning in place is safe for a disc and, for a polygon, when the rotation of one
period plus its braking at ``alpha_max`` stays short of the first contact
(:meth:`~mobo.control.footprint.Footprint.turn_angle`).

Backing up (``v < 0``, a spec with ``v_min < 0``): the stopping distance is that of ``|v|``
along the backward arc (exact, :func:`mobo.control.geometry.arc_distance`), the turn limit
``|omega| r_min <= |v|``, and the reference point must stay near the robot's own past path
over the stopping path (:class:`mobo.control.trail.Corridor`: behind a forward-looking sensor
only where the robot has been is known free). With ``spec.body`` (a body that trails the
reference point, the snake's), a forward command's stopping path must also stay within the
free advance of the body's envelope (:func:`mobo.control.body.body_admits`). A polygon
outline backs up under the same rule: its exact backward sweep
(:meth:`~mobo.control.footprint.Footprint.arc_distance` with ``v < 0``, the mirrored outline)
against every known point (the closed loop's obstacle memory holds what the laser saw before
it fell into the blind sector behind) and the reference point on the trail corridor.

A robot whose own limits ask more than its grip (``v_max omega_max > accel_max``, e.g. the
BARN Jackal rectangle's 2 m/s x 4 rad/s against its 4.9 m/s^2 traction cap) follows an arc only
within that grip (:func:`follows_turn`, :func:`lateral_budget`): beyond it the body skids
sideways off the arc the rule checked. A non-disc outline's braking command (the
controller's cycle) is checked with half its margin and may brake along the measured arc
(:meth:`SafetyFilter.braking_filter`, :func:`continuation`).

:class:`SafetyFilter` applies the rule: :meth:`SafetyFilter.admissible` masks candidates (every
method and back end selects among those), :meth:`SafetyFilter.project` puts a command in the
dynamic window with the turn limit applied inside it, and :meth:`SafetyFilter.brake` is the
best braking command of the window, chosen exactly, for when the chosen command is not safe
or nothing is. The controller passes every command it returns, whatever its status, through
it; the classical peers (:mod:`mobo.control.peers.base`) use the same functions.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from mobo.control.body import body_admits
from mobo.control.footprint import Disc, Footprint
from mobo.control.geometry import arc_distance, arc_pose
from mobo.types import RobotSpec

if TYPE_CHECKING:  # the window and the candidates are only read
    from mobo.control.situation import Candidates
    from mobo.control.trail import Corridor
    from mobo.control.window import Window

#: Default (nv, nw) of the window grid the braking command is searched on.
BRAKE_GRID = (11, 31)
#: Slack [m] of the safety test (rounding of the arc kernel).
SAFETY_SLACK = 1e-12
#: Rounding allowance [m] of the recovery zone's edge: a reading the inside projection moved
#: exactly onto the ring (``radius + inside_margin``, the zone's edge) is inside the zone even
#: when the radius sum rounds a hair below its distance.
ZONE_SLACK = 1e-9
#: How much closer [m] than its current clearance the robot may come to a point inside its
#: safety margin in one step (rounding only: the clearance never shrinks).
RECOVERY_SLACK = 1e-9
#: Slack [rad/s] of the turn-limit test ``|omega| r_min <= v``.
TURN_SLACK = 1e-12
#: Speed [m/s] at or below which a turning command is a turn in place for a non-disc outline:
#: the window's edge ``v - accel_max T`` leaves float residues (1.4e-18, -2.8e-17 m/s) whose
#: arcs have no stopping path to check while the outline rotates at omega (two contacts of the
#: Jackal rectangle, BARN train worlds 106 and 181: spins 2 mm from a seen cylinder admitted).
SPIN_SPEED = 1e-9
#: Share of a non-disc outline's safety margin its braking command may use
#: (:meth:`SafetyFilter.braking_filter`).
BRAKE_MARGIN_SHARE = 0.5

Mask = NDArray[np.bool_]


def stopping_distance(v: Any, spec: RobotSpec) -> NDArray[np.float64]:
    """Path length [m] of one period at ``|v|`` [m/s] then braking at ``spec.a_brake``.

    ``|v| T + v^2 / (2 a_brake)``: what a command must have free along its arc (backward for
    ``v < 0``) to be safe.
    """
    v = np.asarray(v, float)
    v = np.where(v < 0, -v, np.maximum(v, 0.0))
    return np.asarray(v * spec.period + v * v / (2.0 * spec.a_brake))


def stopping_angle(omega: Any, spec: RobotSpec) -> NDArray[np.float64]:
    """Rotation [rad] of one period at ``omega`` [rad/s] then braking at ``alpha_max``."""
    w = np.abs(np.asarray(omega, float))
    return np.asarray(w * spec.period + w * w / (2.0 * spec.alpha_max))


def alpha_limited(v: Any, omega: Any, spec: RobotSpec) -> Mask:
    """Arcs whose stopping rotation the turn rate's braking, not the arc, sets.

    Braking along the arc keeps its curvature ``omega / v``, so the turn rate must fall at
    ``|omega / v| a_brake``; where that exceeds ``alpha_max`` (``|omega| a_brake > |v|
    alpha_max``) the robot rotates more than the arc says: the rotation of its stop is
    :func:`stopping_angle` (``|omega| T + omega^2 / (2 alpha_max)``), not ``|omega / v|``
    times :func:`stopping_distance`. For a disc rotation sweeps nothing; a rectangle's corners
    swing out. Measured on the BARN Jackal rectangle (train worlds 193 and 273): the arc
    (0.046 m/s, -3.66 rad/s) admitted at 1.7 cm from a cylinder rotated 0.45 rad where its
    arc said 0.23, and a corner hit it.
    """
    v, omega = np.broadcast_arrays(np.asarray(v, float), np.asarray(omega, float))
    return np.asarray(np.abs(omega) * spec.a_brake > np.abs(v) * spec.alpha_max)


def free_length(v: Any, omega: Any, points: np.ndarray, radius: float,
                spec: RobotSpec) -> NDArray[np.float64]:
    """Exact free arc [m] of a disc of ``radius`` [m], capped above ``v_max``'s stopping distance.

    The cap only has to exceed what the safety test asks for, so the test is exact whatever the
    sensing range.
    """
    cap = float(stopping_distance(spec.v_max, spec)) + 1.0
    return np.asarray(arc_distance(v, omega, points, radius, cap))


def follows_turn(v: Any, omega: Any, spec: RobotSpec, speed: float | None = None) -> Mask:
    """Whether the robot can follow (v, omega): its turn limit and, if grip-limited, its grip.

    ``|omega| r_min <= |v|`` (with ``spec.min_turn_radius``) and, for a robot whose limits
    ask more than its grip (:func:`lateral_budget`), ``|v omega|`` within the lateral budget
    and, from the measured ``speed`` [m/s] (if given), the period's speed change and the arc
    within ``accel_max`` together: ``((v - speed) / T)^2 + (v omega)^2 <= accel_max^2``.
    """
    v, omega = np.broadcast_arrays(np.asarray(v, float), np.asarray(omega, float))
    vabs = np.where(v < 0, -v, np.maximum(v, 0.0))
    ok = np.ones(v.shape, bool)
    if spec.min_turn_radius is not None:
        ok = np.abs(omega) * spec.min_turn_radius <= vabs + TURN_SLACK
    budget = lateral_budget(spec)
    if budget is None:
        return np.asarray(ok)
    lateral = np.abs(omega) * vabs
    ok = ok & (lateral <= budget + TURN_SLACK)
    if speed is not None:
        along = (v - float(speed)) / spec.period
        ok &= along * along + lateral * lateral <= spec.accel_max ** 2 * (1.0 + 1e-9)
    return np.asarray(ok)


def lateral_budget(spec: RobotSpec) -> float | None:
    """Largest centripetal acceleration |v omega| [m/s^2] the filter admits (None: no bound).

    A wheeled robot holds an arc only while its acceleration, along and across the path
    together, stays within what its tyres transmit; beyond it the body skids sideways off the
    arc the filter checked. The spec's ``accel_max`` is taken as that grip when the robot's
    own limits exceed it (``v_max omega_max > accel_max``: a full-speed full-rate turn asks
    more than the robot can exert; the BARN Jackal rectangle's 2 m/s x 4 rad/s = 8 m/s^2
    against its 4.9 m/s^2 traction cap, issue 17); a robot within it (the cylinder's
    0.45 <= 0.5, the snake's 0.19 <= 0.2 m/s^2) is not bounded here. The budget leaves the
    braking the filter assumes along the arc its share: ``sqrt(accel_max^2 - a_brake^2)``
    (``accel_max`` when ``a_brake`` leaves none: such a spec's braking along a turn is not
    modelled).
    """
    a, b = spec.accel_max, spec.a_brake
    if spec.v_max * spec.omega_max <= a:
        return None
    return math.sqrt(a * a - b * b) if b < a else a


def grip_limit(spec: RobotSpec, v: float) -> float:
    """Largest |omega| [rad/s] of the lateral budget at speed ``v`` [m/s] (omega_max if none).

    Measured on the BARN Jackal rectangle with ``Controller(robot, method)`` alone (train
    worlds 1, 31, ..., 271 and 16, 46, ..., 286, solvers/jackal_contacts.py): without the
    bound, every one of 36 contact episodes of 160 came after the body skidded 0.31-0.84 m/s
    sideways (turns of up to 4 rad/s at 1.1-2 m/s) into a point seen within 2 cm.
    """
    budget = lateral_budget(spec)
    speed = -v if v < 0 else max(0.0, v)
    if budget is None or speed * spec.omega_max <= budget:
        return spec.omega_max
    return budget / speed


def follow_speed(spec: RobotSpec, window: Window) -> float:
    """The least forward speed [m/s] at which some turn rate of ``window`` is followable.

    ``r_min * min |omega|`` over the window (0 without ``spec.min_turn_radius`` or when the
    window holds omega = 0). A speed cap below it would leave no followable forward command.
    """
    if spec.min_turn_radius is None or window.w_lo <= 0.0 <= window.w_hi:
        return 0.0
    return spec.min_turn_radius * min(abs(window.w_lo), abs(window.w_hi))


def turn_clip(spec: RobotSpec, window: Window, v: float, omega: float) -> float:
    """``omega`` [rad/s] inside the window and, where the window allows, the turn limit at ``v``.

    A robot that cannot turn on the spot (``spec.min_turn_radius``) can only follow
    ``|omega| <= v / r_min``; when that interval misses the window (the robot is still turning
    faster than it may at the new speed), the window wins and the value nearest to it is taken.
    """
    lim = min(spec.turn_limit(v), grip_limit(spec, v))
    w = min(max(omega, -lim), lim)
    return float(min(max(w, window.w_lo), window.w_hi))


def receding(v: Any, omega: Any, points: np.ndarray, spec: RobotSpec) -> Mask:
    """Arcs along which no point of ``points`` gets closer over the stopping path.

    On a circle (or a line) the squared distance to a fixed point is a sinusoid (a parabola) of
    the path length, so it does not decrease over ``[0, s]`` (``s = stopping_distance(v)``) iff
    its slope ``-2 (p - c) . t`` is >= 0 at both ends (``c`` the position, ``t`` the heading)
    and the turn ``|omega / v| s`` is at most pi. Standing or turning on the spot (v = 0)
    moves nothing and recedes trivially.

    Args:
        v: speeds (K,) [m/s].
        omega: turn rates (K,) [rad/s].
        points: the points (P, 2) in the robot frame [m] (those inside the safety margin).
        spec: the robot's limits (period, braking).

    Returns:
        Boolean mask (K,).

    """
    v, omega = np.broadcast_arrays(np.asarray(v, float), np.asarray(omega, float))
    moving = v > 0.0
    if points.shape[0] == 0 or not moving.any():
        return np.ones(v.shape, bool)
    s = stopping_distance(v, spec)
    t = np.where(moving, s / np.where(moving, v, 1.0), 0.0)
    x, y, th = arc_pose(v, omega, t)
    px, py = points[None, :, 0], points[None, :, 1]
    start = (px <= 1e-12).all(axis=1)
    end = ((px - x[..., None]) * np.cos(th)[..., None]
           + (py - y[..., None]) * np.sin(th)[..., None] <= 1e-12).all(axis=1)
    return np.asarray((~moving | (start & end & (np.abs(th) <= np.pi))).reshape(v.shape))


def continuation(spec: RobotSpec, window: Window, v: float, omega: float) -> tuple[float, float]:
    """The braking along the same arc the filter certified: (v - a_brake T, same curvature).

    The command of the last period was safe with one period then braking at ``a_brake``
    along its arc; from the measured (v [m/s], omega [rad/s]) one period of braking at
    ``a_brake`` keeps the curvature ``omega / v`` and stays on that certified path (its
    stopping path ends ``a_brake T^2 / 2`` short of the old one), so it is safe again up to
    the plant's error, and within the grip the filter assumed. A regular grid rarely holds it.
    In the window (turn limit inside it, :func:`turn_clip`); standing still from rest.
    """
    if v == 0.0:
        return float(min(max(0.0, window.v_lo), window.v_hi)), turn_clip(spec, window, 0.0, 0.0)
    step = spec.a_brake * spec.period
    vc = max(v - step, 0.0) if v > 0 else min(v + step, 0.0)
    vc = float(min(max(vc, window.v_lo), window.v_hi))
    return vc, turn_clip(spec, window, vc, omega * vc / v)


@dataclass(frozen=True)
class SafetyFilter:
    """The admissibility rule of one robot: mask, projection into the window, braking command.

    Args:
        spec: the robot's limits (period, ``a_brake``, ``alpha_max``, ``min_turn_radius``);
            ``spec.radius`` is the disc checked (the controller passes its geometry spec: the
            radius inflated by the safety margin).
        footprint: the outline checked instead of the disc (``None``: ``Disc(spec.radius)``),
            already inflated by any safety margin.
        shape: (nv, nw) of the window grid :meth:`brake` searches.
        margin: the safety margin [m] included in ``spec.radius``. While a known point lies
            inside it (every arc of the inflated disc has zero free length: only standing and
            turning would be admissible, for good) the rule checks the disc of the current
            clearance instead (:meth:`recovery_radius`, never below the bare radius): the robot
            may move along or away from what is inside its margin, never closer.
        standoff: how far [m] beyond the bare radius that recovery reaches (at least
            ``margin``; :mod:`mobo.control.standoff`): with the inside projection's ring
            beyond the margin, the projected readings are intruders too.

    """

    spec: RobotSpec
    footprint: Footprint | None = None
    shape: tuple[int, int] = BRAKE_GRID
    margin: float = 0.0
    standoff: float = 0.0

    @property
    def zone(self) -> float:
        """Extent [m] of the recovery zone beyond the bare outline: margin or standoff."""
        return max(self.margin, self.standoff)

    def recovery_radius(self, inside: np.ndarray) -> float:
        """The disc [m] checked while points lie inside the margin: the current clearance.

        The nearest point's distance (less :data:`RECOVERY_SLACK`), at least the bare radius:
        the robot may move along or away from what is inside its margin, never closer.
        """
        nearest = float(np.sqrt(np.einsum("ij,ij->i", inside, inside).min()))
        bare = self.spec.radius - self.margin
        return max(bare, nearest - RECOVERY_SLACK)

    def intruders(self, points: np.ndarray) -> np.ndarray:
        """The known points (P, 2) inside the zone (:attr:`zone`; empty without one) [m].

        The safety margin, or the standoff beyond it (:mod:`mobo.control.standoff`).
        """
        pts = np.asarray(points, float).reshape(-1, 2)
        zone = self.zone
        if zone <= 0 or pts.shape[0] == 0:
            return pts[:0]
        if not self.is_disc:
            assert self.footprint is not None
            outline = self.footprint
            if zone > self.margin:
                outline = outline.inflated(zone - self.margin)
            return pts[outline.contains(pts)]
        reach = self.spec.radius - self.margin + zone + ZONE_SLACK
        return pts[np.einsum("ij,ij->i", pts, pts) <= reach ** 2]

    def recovery_outline(self, inside: np.ndarray) -> Footprint:
        """The outline checked while points lie inside a non-disc footprint's margin.

        The bare outline inflated by the current clearance (the smallest
        :meth:`~mobo.control.footprint.Footprint.offset` of ``inside`` less
        :data:`RECOVERY_SLACK`, at least 0): as :meth:`recovery_radius` for the disc.
        """
        assert self.footprint is not None
        bare = self.footprint.inflated(-self.margin)
        clearance = float(np.min(bare.offset(inside))) - RECOVERY_SLACK
        return bare.inflated(max(0.0, clearance))

    def _recovery_free(self, v: np.ndarray, omega: np.ndarray, points: np.ndarray,
                       inside: np.ndarray) -> NDArray[np.float64]:
        """Free arcs [m] of the recovery outline (disc: :meth:`recovery_radius`)."""
        if self.is_disc:
            return free_length(v, omega, points, self.recovery_radius(inside), self.spec)
        cap = float(stopping_distance(self.spec.v_max, self.spec)) + 1.0
        return np.asarray(self.recovery_outline(inside).arc_distance(v, omega, points, cap))

    @property
    def is_disc(self) -> bool:
        """Whether the checked outline is the spec's disc (the arc kernel's closed form)."""
        fp = self.footprint
        return fp is None or (isinstance(fp, Disc) and fp.radius == self.spec.radius)

    def free(self, v: Any, omega: Any, points: np.ndarray) -> NDArray[np.float64]:
        """Exact free arc [m] of the outline, capped above the largest stopping distance."""
        if self.is_disc:
            return free_length(v, omega, points, self.spec.radius, self.spec)
        assert self.footprint is not None
        cap = float(stopping_distance(self.spec.v_max, self.spec)) + 1.0
        return np.asarray(self.footprint.arc_distance(v, omega, points, cap))

    def safe(self, v: Any, omega: Any, points: np.ndarray, free: Any = None,
             corridor: Corridor | None = None, inside: np.ndarray | None = None,
             speed: float | None = None) -> Mask:
        """The rule on commands (K,): stopping distance within the free arc, turn followable.

        Args:
            v: speeds [m/s].
            omega: turn rates [rad/s].
            points: known obstacle points (M, 2) in the robot frame [m].
            free: their free arcs [m] if known (exact at least up to the stopping distance),
                else computed.
            corridor: the robot's past path (backward commands must stay near it);
                ``None``: no backward command is safe.
            inside: :meth:`intruders` of ``points`` if known, else computed.
            speed: the measured speed [m/s], for the grip of the period's speed change
                (:func:`follows_turn`); ``None``: not checked.

        Returns:
            Boolean mask of the broadcast shape of ``v`` and ``omega``.
        """
        v, omega = np.broadcast_arrays(np.asarray(v, float), np.asarray(omega, float))
        if inside is None:
            inside = self.intruders(points)
        if inside.shape[0]:
            free = self._recovery_free(v, omega, points, inside)
        elif free is None:
            free = self.free(v, omega, points)
        stop = stopping_distance(v, self.spec)
        ok = np.asarray(free, float) + SAFETY_SLACK >= stop
        ok &= follows_turn(v, omega, self.spec, speed)
        if not self.is_disc:
            ok &= self._turn_in_place_ok(v, omega, points, inside)
        if (v < 0).any():
            ok &= self.behind_ok(v, omega, stop, corridor)
        if self.spec.body is not None:  # the trailing body's envelope (mobo.control.body)
            ok &= body_admits(self.spec.body, corridor, points, v, stop)
        return np.asarray(ok, bool)

    def behind_ok(self, v: np.ndarray, omega: np.ndarray, stop: np.ndarray,
                  corridor: Corridor | None) -> Mask:
        """The unseen-space rule: forward commands pass; backward ones stay in ``corridor``.

        A backward command needs a corridor (:meth:`Corridor.admits` over its stopping path
        ``stop`` [m]); otherwise it is refused. The outline's sweep against the known points
        is :meth:`safe`'s (a polygon's backward sweep is exact, as its forward one).
        """
        back = v < 0
        if corridor is None:
            return ~back
        return corridor.admits(v, omega, stop)

    def _turn_in_place_ok(self, v: np.ndarray, omega: np.ndarray, points: np.ndarray,
                          inside: np.ndarray) -> Mask:
        """Turns on the spot of a non-disc outline: the rotation and its braking stay short.

        Also near-spin arcs whose rotation the turn rate's braking limits
        (:func:`alpha_limited`): besides their arc, their whole stopping rotation is checked as
        a turn in place. While points lie inside the margin the recovery outline turns
        (:meth:`recovery_outline`).
        """
        ok = np.ones(v.shape, bool)
        spin = ((np.abs(v) <= SPIN_SPEED) | alpha_limited(v, omega, self.spec)) & (omega != 0.0)
        if spin.any():
            assert self.footprint is not None
            fp = self.recovery_outline(inside) if inside.shape[0] else self.footprint
            room = {d: fp.turn_angle(d, points) for d in (1.0, -1.0)}
            limit = np.where(omega > 0, room[1.0], room[-1.0])
            ok[spin] = stopping_angle(omega[spin], self.spec) <= limit[spin]
        return ok

    def admissible(self, cands: Candidates) -> Mask:
        """The rule on a batch of candidates, reusing their free arcs where they are exact.

        ``cands.distance`` is capped at the sensing range L; where a candidate's stopping
        distance exceeds L (or the outline is not the spec's disc) the arc is recomputed.
        With a moving threat (``situation.threat``) the predicted clearance must hold too
        (the evasion rule, :class:`mobo.control.moving.Threat`).
        """
        ok = self._admissible_static(cands)
        threat = cands.situation.threat
        return ok if threat is None else ok & threat.admits(cands.v, cands.omega)

    def _admissible_static(self, cands: Candidates) -> Mask:
        """:meth:`admissible` against the situation's points (no moving threat)."""
        v, omega = cands.v, cands.omega
        pts, corridor = cands.situation.points, cands.situation.corridor
        if not self.is_disc:
            return self._admissible_outline(cands)
        inside = self.intruders(pts)
        speed = cands.situation.v
        if inside.shape[0]:
            return self.safe(v, omega, pts, corridor=corridor, inside=inside, speed=speed)
        free = cands.distance
        far = stopping_distance(v, self.spec) >= cands.situation.sensing_range
        if far.any():
            free = free.copy()
            free[far] = self.free(v[far], omega[far], pts)
        return self.safe(v, omega, pts, free, corridor, inside, speed)

    def _admissible_outline(self, cands: Candidates) -> Mask:
        """:meth:`admissible` for a non-disc footprint.

        The candidates' free arcs are reused when they are this outline's (the situation's
        footprint) and no point intrudes.
        """
        v, omega = cands.v, cands.omega
        pts = cands.situation.points
        inside = self.intruders(pts)
        corridor, speed = cands.situation.corridor, cands.situation.v
        if cands.situation.footprint != self.footprint or inside.shape[0]:
            return self.safe(v, omega, pts, corridor=corridor, inside=inside, speed=speed)
        free = cands.distance
        far = stopping_distance(v, self.spec) >= cands.situation.sensing_range
        if far.any():
            free = free.copy()
            free[far] = self.free(v[far], omega[far], pts)
        return self.safe(v, omega, pts, free, corridor, inside, speed)

    def project(self, window: Window, v: float, omega: float) -> tuple[float, float]:
        """(v, omega) inside the window, the turn limit applied inside it (:func:`turn_clip`)."""
        vc = float(min(max(v, window.v_lo), window.v_hi))
        return vc, turn_clip(self.spec, window, vc, omega)

    def braking_filter(self) -> SafetyFilter:
        """The filter :meth:`brake` checks a non-disc outline with: half its margin.

        The command of the last period was admitted with the whole margin, so braking along
        its arc (:func:`continuation`) stays admissible against half of it after the plant
        leaves the arc by less than the other half. Checked with the whole margin, a point the
        certified sweep passed by a millimetre lies in the next period's sweep after any such
        deviation (the Jackal rectangle at 2 m/s: 1.6 mm sideways per period), nothing in the
        window is admissible and the unsafe fallback drives the bare outline into it (issue 17,
        BARN train worlds). A disc (its recovery rule keeps the current clearance) keeps its
        margin.
        """
        if self.is_disc or self.margin <= 0:
            return self
        assert self.footprint is not None
        half = BRAKE_MARGIN_SHARE * self.margin
        return dataclasses.replace(self, footprint=self.footprint.inflated(-half),
                                   margin=self.margin - half,
                                   standoff=max(0.0, self.standoff - half))

    def brake(self, points: np.ndarray, window: Window, prefer: float,
              extra: Callable[[np.ndarray, np.ndarray], Mask] | None = None,
              corridor: Corridor | None = None,
              measured: tuple[float, float] | None = None) -> tuple[float, float, bool]:
        """The best braking command of the window (:meth:`braking_filter`'s, with ``measured``).

        :meth:`brake_with` of :meth:`braking_filter` when the measured velocity is given (the
        controller's cycle), else of this filter.
        """
        filt = self if measured is None else self.braking_filter()
        return filt.brake_with(points, window, prefer, extra, corridor, measured)

    def _brake_extras(self, window: Window, prefer: float,
                      cont: tuple[float, float] | None
                      ) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """The commands (speeds, turn rates) :meth:`brake_with` adds to its regular grid.

        ``(v_lo, prefer)`` with the turn limit applied; for a non-disc outline also the
        window's command nearest (0, 0) and the :func:`continuation` ``cont`` if given.
        """
        spec = self.spec
        pw = turn_clip(spec, window, window.v_lo, prefer)
        if self.is_disc:
            return (window.v_lo,), (pw,)
        v0 = float(min(max(0.0, window.v_lo), window.v_hi))
        extra_v: tuple[float, ...] = (window.v_lo, v0)
        extra_w: tuple[float, ...] = (pw, turn_clip(spec, window, v0, 0.0))
        if cont is not None:
            extra_v, extra_w = (*extra_v, cont[0]), (*extra_w, cont[1])
        return extra_v, extra_w

    def brake_with(self, points: np.ndarray, window: Window, prefer: float,
                   extra: Callable[[np.ndarray, np.ndarray], Mask] | None = None,
                   corridor: Corridor | None = None,
                   measured: tuple[float, float] | None = None) -> tuple[float, float, bool]:
        """The best braking command of the window, chosen exactly.

        Among the commands of a :attr:`shape` grid over the window (plus ``(v_lo, prefer)``
        with the turn limit applied), the safe ones (and ``extra``'s, if given) with the lowest
        speed ``|v|``, then the turn rate closest to ``prefer``; if none is safe, a followable
        turn with the largest free arc beyond its stopping distance. A non-disc outline sweeps
        new space turning in place, so for it the grid also holds the window's speed and turn
        rate nearest (0, 0) (standing still is always safe, and a regular grid rarely holds
        omega = 0), and its unsafe fallback is the braking along the arc the last period
        certified (:func:`continuation`, with ``measured``; a straight or slower turn leaves
        that arc: BARN train world 43 guided hit a cylinder braking straight off a 1.5 m/s
        turn), else the slowest turn, not the one nearest ``prefer``.

        Args:
            points: known obstacle points (M, 2) in the robot frame [m].
            window: this cycle's dynamic window.
            prefer: the turn rate [rad/s] wanted (e.g. toward the freest direction).
            extra: a further condition on (v, omega) arrays (a peer's recovery rule).
            corridor: the robot's past path, for backward commands (:meth:`safe`).
            measured: the measured (v [m/s], omega [rad/s]): the grip of the period's speed
                change is checked from it and, for a non-disc outline, the grid also holds
                its braking along the same arc (:func:`continuation`); ``None``: neither.

        Returns:
            (v [m/s], omega [rad/s], safe).
        """
        spec = self.spec
        speed = None if measured is None else float(measured[0])
        cont = None if self.is_disc or measured is None else continuation(spec, window,
                                                                          *measured)
        v, w = window.grid(max(int(self.shape[0]), 2), max(int(self.shape[1]), 2),
                           *self._brake_extras(window, prefer, cont))
        follow = follows_turn(v, w, spec, speed)
        free = self.free(v, w, points)
        stop = stopping_distance(v, spec)
        margin = free - stop
        if (v < 0).any():  # never back into space the robot has no record of
            margin = np.where(self.behind_ok(v, w, stop, corridor), margin, -np.inf)
        safe = self.safe(v, w, points, free, corridor, speed=speed)
        if extra is not None:
            safe &= extra(v, w)
        vabs = np.where(v < 0, -v, v)
        if safe.any():
            key = np.lexsort((np.abs(w - prefer), ~follow, np.where(safe, vabs, np.inf)))
            j = int(key[0])
            return float(v[j]), float(w[j]), True
        if cont is not None:  # stay on the arc last certified
            return cont[0], cont[1], False
        turn = np.abs(w - prefer) if self.is_disc else np.abs(w)
        j = int(np.lexsort((turn, vabs, -margin, ~follow))[0])
        return float(v[j]), float(w[j]), False


def admissible(cands: Candidates) -> Mask:
    """The safety rule on candidates of the situation's spec, footprint and margin: mask (K,).

    ``v T + v^2 / (2 a_brake) <= D(v, omega)`` and, with ``spec.min_turn_radius``,
    ``|omega| r_min <= v`` (:class:`SafetyFilter`).
    """
    s = cands.situation
    return _filter(s.spec, s.safety_margin, s.footprint, s.standoff).admissible(cands)


@functools.lru_cache(maxsize=64)
def _filter(spec: RobotSpec, margin: float, footprint: Footprint | None = None,
            standoff: float = 0.0) -> SafetyFilter:
    """The filter of a situation's spec, margin, footprint and standoff, built once (frozen)."""
    return SafetyFilter(spec, footprint, margin=margin, standoff=standoff)
