"""The ``snake`` plant: a chain of rigid links on anisotropic ground friction.

Links (capsule :class:`pymunk.Segment` shapes, collision type
:data:`~mobo.sim.plants.base.COLLISION_ROBOT`, one no-collide group) are joined by
:class:`pymunk.PivotJoint` yaw joints (neighbours do not collide). Every joint has a
:class:`pymunk.SimpleMotor` used as a position servo with a torque limit: each substep
its rate is ``k_p (phi_des - phi) + dphi_des/dt`` and its ``max_force`` is the torque
limit. Ground friction acts on every link every substep at its centre: viscous
(default) ``F = -c_t v_t t - ratio c_t v_n n`` with a matching rotational drag, or
Coulomb (smoothed sign) with the same anisotropy.

Joint 0 (the neck, between the head link 0 and link 1) holds the head along the
chassis heading (head compensation); joints 1..n-2 run the serpenoid
``phi_j = alpha sin(psi - j delta) + gamma`` with ``dpsi/dt = 2 pi f``. The gait layer
(:mod:`mobo.sim.plants.gait`) turns (v, omega) into (f, gamma); f and gamma ramp at
``f_rate`` and ``gamma_rate``.

The controller's reference frame is the *virtual chassis*: the centre of mass and
the mean heading of the body links 1..n-1 (``frame="com"``), or the head tip with
the same heading (``frame="head"``). Its velocity is a running mean over one gait
period. Friction and servo updates read and write the links through
:mod:`pymunk.batch` (one call each) and numpy, which keeps the plant fast.
"""

from __future__ import annotations

import math
from array import array
from collections import deque
from collections.abc import Sequence
from typing import Any

import pymunk
import pymunk.batch as pb

from mobo.exceptions import ConfigError
from mobo.sim.plants.base import (
    COLLISION_ROBOT,
    PLANTS,
    approach,
    check_params,
    nearest_obstacle,
    robot_filter,
)
from mobo.sim.plants.gait import SHIPPED, GaitModel
from mobo.types import RobotSpec, integer

_GET = (pb.BodyFields.BODY_ID | pb.BodyFields.POSITION | pb.BodyFields.ANGLE
        | pb.BodyFields.VELOCITY | pb.BodyFields.ANGULAR_VELOCITY
        | pb.BodyFields.FORCE | pb.BodyFields.TORQUE)
_SET = pb.BodyFields.FORCE | pb.BodyFields.TORQUE
_LAY = pb.get_body_layout(_GET)
_C_POS = _LAY[pb.BodyFields.POSITION][0]
_C_ANG = _LAY[pb.BodyFields.ANGLE][0]
_C_VEL = _LAY[pb.BodyFields.VELOCITY][0]
_C_W = _LAY[pb.BodyFields.ANGULAR_VELOCITY][0]
_C_F = _LAY[pb.BodyFields.FORCE][0]
_C_T = _LAY[pb.BodyFields.TORQUE][0]
_STRIDE = _LAY.float_stride
_SLAY = pb.get_body_layout(_SET)
_SSTRIDE = _SLAY.float_stride
_S_F = _SLAY[pb.BodyFields.FORCE][0]
_S_T = _SLAY[pb.BodyFields.TORQUE][0]

_group_counter = [0x5A4E0000]


#: Turn-rate lag of the gait published in the snake's RobotSpec [s]. A step of the commanded
#: turn rate shows in the chassis heading after about 0.5 s and settles after about 1.5 s
#: (docs/results.md, "Acceptance", mechanism 1); 0.7 s is the first-order time constant of
#: that response. Closed-loop sensitivity (docs/results.md): 0.3-0.7 s all help, >= 0.8 s
#: over-predicts and hurts.
DEAD_TIME = 0.7


#: Envelope of the default snake's body about its head's past path (``RobotSpec.body``,
#: :class:`mobo.types.TrailingBody`, one width per 0.10 m link, head first) [m]: the largest
#: distance of each link's end joints from the path the head tip travelled (frame "head"),
#: plus the link's 0.025 m half-width. Measured open loop, 3 s after the start, on 40 s of
#: each of: straight at v_max; steady turns 0.3, 0.6 and 0.69 rad/s; S-curves switching
#: +-0.6 rad/s every 4 s and +-0.69 every 2 s; 40 random (v, omega) held 1 s each
#: (``python solvers/snake_body.py``). The head link strays 10 cm (its rear joint), the tail
#: 29 cm (in hard alternating turns the rear links cut inside the head's path).
BODY_WIDTHS = (0.127, 0.148, 0.148, 0.155, 0.184, 0.198, 0.223, 0.235, 0.288, 0.316)


#: The turn-rate lag of the default snake at several speeds, ((v [m/s], lag [s]), ...), for
#: ``RobotSpec.turn_lag``: the first-order time constants ``identify_turn_lag`` fits
#: (docs/plants.md, "Turn-rate lag"; the two forward steps at a speed averaged): 0.69 s at
#: 0.08 m/s, 0.55 s at 0.15 m/s, 0.415 s at 0.22 m/s, the reverse gait 0.10 s at -0.15 m/s;
#: from a standstill the slow end (the gait starts at low frequency).
TURN_LAG = ((-0.15, 0.10), (-0.01, 0.10), (0.0, 0.69), (0.08, 0.69), (0.15, 0.55),
            (0.22, 0.415))


#: Most links of a snake. Each link is a pymunk body, a segment shape, a pivot and a motor:
#: about 10 kB (1000 links: 9 MB resident, 3.8 MB of Python heap, measured), so memory stays
#: far below 1 GiB; the bound is time: a 5 ms physics substep takes about 1.8 ms at 1000
#: links (100 times the shipped 10-link snake), so a longer snake would take hours an episode.
MAX_LINKS = 1000


def _check_choices(*, n_links: int, friction: str, frame: str, velocity: str,
                   tight_turn: str) -> None:
    """Raise :class:`ConfigError` for a link count outside 3..MAX_LINKS or an unknown option."""
    integer("n_links", n_links, 3, MAX_LINKS)
    for name, value, allowed in (("friction", friction, ("viscous", "coulomb")),
                                 ("frame", frame, ("com", "head")),
                                 ("velocity", velocity, ("measured", "model")),
                                 ("tight_turn", tight_turn, ("turn", "speed"))):
        if value not in allowed:
            raise ConfigError(name, f"must be {allowed[0]!r} or {allowed[1]!r}, got {value!r}")


def _check_positive(**values: float) -> None:
    """Raise :class:`ConfigError` naming the first value that is not finite and > 0."""
    for name, val in values.items():
        if not (math.isfinite(val) and val > 0):
            raise ConfigError(name, f"must be > 0, got {val!r}")


def _snake_spec(gait: GaitModel, *, radius: float, accel_max: float, alpha_max: float,
                period: float, dead_time: float) -> RobotSpec:
    """The limits the snake publishes: speed and turn rate from the gait model."""
    # a snake turns only while it travels: its tightest turn is the gait's (about 0.12 m)
    return RobotSpec(radius=radius, v_max=gait.v_max, omega_max=gait.omega_max,
                     accel_max=accel_max, alpha_max=alpha_max, period=period,
                     min_turn_radius=gait.min_turn_radius, dead_time=dead_time)


class SnakePlant:
    """A serpenoid snake robot seen by the controller through its virtual chassis.

    Args:
        space: the pymunk world (top-down, no gravity).
        pose: initial (x [m], y [m], heading [rad]) of the reference point (``frame``):
            the body starts straight along the heading, centred on the pose
            (``frame="com"``) or behind it with the head tip on it (``frame="head"``).
        n_links: number of links (>= 3).
        link_length: link length [m].
        link_mass: link mass [kg].
        width: link (capsule) width [m].
        friction: ``"viscous"`` or ``"coulomb"``.
        c_t: viscous tangential coefficient per link [N s/m].
        ratio: normal / tangential friction ratio.
        mu_t: Coulomb tangential coefficient (normal force m g).
        eps: Coulomb smoothing speed [m/s] (``tanh(v/eps)`` for the sign).
        torque_max: servo torque limit [N m].
        k_p: servo gain [1/s].
        gait: the :class:`~mobo.sim.plants.gait.GaitModel` (default :data:`SHIPPED`).
        f_rate: gait frequency slew rate [Hz/s].
        gamma_rate: gait offset slew rate [rad/s].
        radius: disc radius the controller treats the snake as [m], published in
            :attr:`spec`. The default 0.12 m is the *body envelope*: the lateral half-width
            of the undulating body about the chassis axis (0.083 m for the joints plus the
            0.025 m capsule half-width = 0.108 m, measured on the straight full-speed gait),
            rounded up; ``mobo.sim.scenario.PLANT_RADIUS`` uses the same 0.12 m for the
            start clearance check. The closed loop (``mobo.sim.loop.PLANT_PARAM_DEFAULTS``)
            overrides it with 0.18 m together with ``frame="head"``: that is its *planning
            disc* around the head sensor, larger than the envelope to absorb the head's
            lateral swing and the lag between commanded and realised turn rate.
        accel_max: published linear acceleration limit [m/s^2].
        alpha_max: published angular acceleration limit [rad/s^2].
        period: control period [s].
        frame: ``"com"`` (centre of mass) or ``"head"`` (head tip) reference point.
        neck: hold the head along the chassis heading (else joint 0 undulates too).
        fade_cycles: gait cycles over which the serpenoid amplitude fades in from the
            straight start (0: full amplitude at once); removes the start-up yaw.
        smooth_heading: report the gait-averaged heading (see :meth:`pose`).
        velocity: ``"measured"`` (gait-averaged chassis motion) or ``"model"`` (the
            gait model's prediction for the current f, gamma: no lag, blind to walls).
        tight_turn: a command tighter than the gait's smallest turn radius (turning
            on the spot included): ``"turn"`` realises the turn rate (the snake then
            moves faster than commanded), ``"speed"`` the speed (the turn is slower
            than commanded; a command to stop stops). See
            :meth:`~mobo.sim.plants.gait.GaitModel.invert`.
        dead_time: the turn-rate lag the published :class:`~mobo.control.controller.RobotSpec`
            declares [s] (the controller plans from the pose predicted that far ahead;
            0 switches the compensation off). See :data:`DEAD_TIME`.
        hold_on_stop: a stop command (one the gait inverts to ``f = 0``) keeps the gait's
            offset ``gamma`` where it is: the wave runs down and the body keeps its shape, so
            a snake stopped in a turn brakes along that turn. ``False`` (default) lets gamma
            slew to 0 as well, which straightens the bent body in place and flicks the head
            tip 20-23 cm sideways after a stop from a turn. Opt-in: on 24 training worlds x 4
            methods it did not lower the contacts, and a body held at the tightest offset
            lets the neck oscillate (docs/plants.md, "Stopping").

    """

    def __init__(
        self,
        space: pymunk.Space,
        pose: tuple[float, float, float] = (0.0, 0.0, 0.0),
        *,
        n_links: int = 10,
        link_length: float = 0.10,
        link_mass: float = 0.30,
        width: float = 0.05,
        friction: str = "viscous",
        c_t: float = 1.0,
        ratio: float = 10.0,
        mu_t: float = 0.1,
        eps: float = 0.01,
        torque_max: float = 1.5,
        k_p: float = 30.0,
        gait: GaitModel | None = None,
        f_rate: float = 1.0,
        gamma_rate: float = 0.5,
        radius: float = 0.12,
        accel_max: float = 0.2,
        alpha_max: float = 0.5,
        period: float = 0.05,
        frame: str = "com",
        neck: bool = True,
        fade_cycles: float = 1.0,
        smooth_heading: bool = True,
        velocity: str = "measured",
        tight_turn: str = "turn",
        dead_time: float = DEAD_TIME,
        hold_on_stop: bool = False,
    ) -> None:
        _check_choices(n_links=n_links, friction=friction, frame=frame, velocity=velocity,
                       tight_turn=tight_turn)
        _check_positive(link_length=link_length, link_mass=link_mass, width=width, c_t=c_t,
                        ratio=ratio, mu_t=mu_t, eps=eps, torque_max=torque_max, k_p=k_p,
                        f_rate=f_rate, gamma_rate=gamma_rate)
        self.gait = SHIPPED if gait is None else gait
        self.spec = _snake_spec(self.gait, radius=radius, accel_max=accel_max,
                                alpha_max=alpha_max, period=period, dead_time=dead_time)
        self.space = space
        self.n = int(n_links)
        self.L = float(link_length)
        self.m = float(link_mass)
        self.width = float(width)
        self.friction = friction
        self.c_t, self.ratio = float(c_t), float(ratio)
        self.mu_t, self.eps = float(mu_t), float(eps)
        self.k_p = float(k_p)
        self.f_rate, self.gamma_rate = float(f_rate), float(gamma_rate)
        self.frame = frame
        self.neck, self.fade_cycles = bool(neck), float(fade_cycles)
        self.smooth_heading = bool(smooth_heading)
        self.velocity_source, self.tight_turn = velocity, tight_turn
        self.hold_on_stop = bool(hold_on_stop)
        self._window_count = 0
        self.links, self.shapes = self._build_links(pose)
        self.motors = self._build_joints(float(torque_max))
        self._init_batch()
        self._reset_gait()

    def _init_batch(self) -> None:
        """The :mod:`pymunk.batch` buffers :meth:`substep` reads and writes the links through."""
        self._id_list = [b.id for b in self.links]
        self._rows: list[int] = []
        self._row_ids: list[int] | None = None
        self._buf = pb.Buffer()
        self._out = pb.Buffer()
        self._force_rec = array("d")

    def _build_links(self, pose: tuple[float, float, float]
                     ) -> tuple[list[pymunk.Body], list[pymunk.Segment]]:
        """Add the n links (bodies + capsules, one no-collide group) in a straight line."""
        n, L, width = self.n, self.L, self.width
        x, y, th = (float(p) for p in pose)
        ux, uy = math.cos(th), math.sin(th)
        _group_counter[0] += 1
        flt = robot_filter(group=_group_counter[0])
        moment = self.m * (L * L + width ** 2) / 12.0
        links: list[pymunk.Body] = []
        shapes: list[pymunk.Segment] = []
        for i in range(n):
            b = pymunk.Body(self.m, moment)
            s_i = self._start_offset(i)
            b.position = (x + s_i * ux, y + s_i * uy)
            b.angle = th
            sh = pymunk.Segment(b, (-L / 2 + width / 2, 0), (L / 2 - width / 2, 0), width / 2)
            sh.collision_type = COLLISION_ROBOT
            sh.filter = flt
            sh.friction = 0.3
            sh.elasticity = 0.0
            self.space.add(b, sh)
            links.append(b)
            shapes.append(sh)
        return links, shapes

    def _start_offset(self, i: int) -> float:
        """Signed distance [m] of link ``i``'s centre ahead of the start pose, straight body.

        The start pose is the reference point's: with ``frame="com"`` the body is centred
        on it, with ``frame="head"`` the head tip is on it and the body lies behind it
        along the start heading.
        """
        L = self.L
        if self.frame == "head":
            return -(i + 0.5) * L
        return ((self.n - 1) / 2 - i) * L

    def _build_joints(self, torque_max: float) -> list[pymunk.SimpleMotor]:
        """Join neighbouring links by a pivot and a servo motor (torque cap ``torque_max``)."""
        L = self.L
        motors: list[pymunk.SimpleMotor] = []
        for j in range(self.n - 1):
            a, b = self.links[j], self.links[j + 1]
            pj = pymunk.PivotJoint(a, b, (-L / 2, 0), (L / 2, 0))
            pj.collide_bodies = False
            mo = pymunk.SimpleMotor(a, b, 0.0)  # holds w_a - w_b = rate
            mo.max_force = torque_max
            self.space.add(pj, mo)
            motors.append(mo)
        return motors

    def _reset_gait(self) -> None:
        """Gait at rest (f = gamma = 0, amplitude faded out) and an empty chassis history."""
        self.t = 0.0
        self.psi = 0.0
        self.f = 0.0
        self.gamma = 0.0
        self._env = 0.0 if self.fade_cycles > 0 else 1.0
        self._f_cmd = 0.0
        self._g_cmd = 0.0
        self._cmd = (0.0, 0.0)
        # chassis history for gait-averaged velocity: (t, x, y, heading)
        self._sample_dt = 0.025
        self._next_sample = 0.0
        self._hist: deque[tuple[float, float, float, float]] = deque(maxlen=int(2.5 / 0.025) + 4)

    # -- commands ---------------------------------------------------------------------
    def apply(self, v: float, omega: float) -> None:
        """Set the commanded (v [m/s], omega [rad/s]); the gait layer turns it into (f, gamma)."""
        self._cmd = (float(v), float(omega))
        self._f_cmd, self._g_cmd = self.gait.invert(v, omega, self.tight_turn)
        if self.hold_on_stop and self._f_cmd == 0.0:  # the wave stops, the shape holds
            self._g_cmd = self.gamma

    def set_gait(self, f: float, gamma: float, ramp: bool = False) -> None:
        """Command the gait directly (open loop): frequency [Hz], offset [rad].

        Args:
            f: gait frequency [Hz]; negative runs the wave head-ward (the reverse gait).
            gamma: joint offset [rad].
            ramp: slew toward the values (default: jump to them).

        """
        self._f_cmd, self._g_cmd = float(f), float(gamma)
        if not ramp:
            self.f, self.gamma = self._f_cmd, self._g_cmd

    # -- physics ----------------------------------------------------------------------
    def _link_rows(self, ids: list[int]) -> list[int]:
        if ids != self._row_ids:
            where = {i: k for k, i in enumerate(ids)}
            self._rows = [where[i] for i in self._id_list]
            self._row_ids = ids
        return self._rows

    def substep(self, dt: float) -> None:
        """Advance the gait, set the servo rates and apply ground friction (before space.step)."""
        self.f = approach(self.f, self._f_cmd, self.f_rate * dt)
        self.gamma = approach(self.gamma, self._g_cmd, self.gamma_rate * dt)

        buf = self._buf
        buf.clear()
        pb.get_space_bodies(self.space, _GET, buf)
        ids = memoryview(buf.int_buf()).cast("P").tolist()
        data: Sequence[float] = memoryview(buf.float_buf()).cast("d").tolist()
        rows = self._link_rows(ids)
        base = [r * _STRIDE for r in rows]
        ang = [data[k + _C_ANG] for k in base]
        w = [data[k + _C_W] for k in base]

        if self.t >= self._next_sample:
            self._record(data, base)
            self._next_sample += self._sample_dt
        wf = 2.0 * math.pi * self.f
        self._servo(ang, w, wf, dt)
        self.psi += wf * dt
        self.t += dt
        self._friction(len(ids), data, rows, base, ang, w)

    def _servo(self, ang: list[float], w: list[float], wf: float, dt: float) -> None:
        """Set every joint motor's rate: the neck holds the head, the rest run the serpenoid.

        ``phi_j = ang_j - ang_{j+1}``; the rate is ``k_p (phi_des - phi) + dphi_des/dt``;
        ``wf = 2 pi f`` is the gait's phase rate [rad/s], ``dt`` the substep [s].
        """
        n = self.n
        g = self.gait
        if self._env < 1.0 and self.f != 0:  # amplitude fades in over ~fade_cycles cycles
            self._env = min(1.0, self._env + max(abs(self.f), 0.5) * dt / self.fade_cycles)
        alpha, delta, gamma, kp = g.alpha * self._env, g.delta, self.gamma, self.k_p
        psi = self.psi
        sin, cos = math.sin, math.cos
        for j, mo in enumerate(self.motors):
            if j == 0 and self.neck:
                head = sum(ang[1:]) / (n - 1)
                mo.rate = kp * (head - ang[0]) + (sum(w[1:]) / (n - 1) - w[0])
                continue
            ph = psi - j * delta
            mo.rate = kp * (alpha * sin(ph) + gamma - ang[j] + ang[j + 1]) + alpha * wf * cos(ph)

    def _friction(self, n_bodies: int, data: Sequence[float], rows: list[int], base: list[int],
                  ang: list[float], w: list[float]) -> None:
        """Add anisotropic ground friction at the link centres to the forces already set."""
        out = self._force_rec
        if len(out) != n_bodies * _SSTRIDE:
            out = self._force_rec = array("d", bytes(8 * n_bodies * _SSTRIDE))
        for r in range(n_bodies):
            k = r * _STRIDE
            q = r * _SSTRIDE
            out[q + _S_F] = data[k + _C_F]
            out[q + _S_F + 1] = data[k + _C_F + 1]
            out[q + _S_T] = data[k + _C_T]
        viscous = self.friction == "viscous"
        ct, cn = self.c_t, self.c_t * self.ratio
        rot = cn * self.L * self.L / 12.0
        nf = self.m * 9.81 * self.mu_t
        eps = self.eps
        tanh, sin, cos = math.tanh, math.sin, math.cos
        for i, r in enumerate(rows):
            k = base[i]
            c, s = cos(ang[i]), sin(ang[i])
            vx, vy = data[k + _C_VEL], data[k + _C_VEL + 1]
            vt = vx * c + vy * s
            vn = vy * c - vx * s
            if viscous:
                ft, fn, tq = -ct * vt, -cn * vn, -rot * w[i]
            else:
                ft = -nf * tanh(vt / eps)
                fn = -nf * self.ratio * tanh(vn / eps)
                tq = -nf * self.ratio * self.L / 4.0 * tanh(w[i] * self.L / 4.0 / eps)
            q = r * _SSTRIDE
            out[q + _S_F] += ft * c - fn * s
            out[q + _S_F + 1] += ft * s + fn * c
            out[q + _S_T] += tq
        self._out.set_float_buf(out)
        pb.set_space_bodies(self.space, _SET, self._out)

    def _record(self, data: Sequence[float], base: list[int]) -> None:
        x, y, th = self._chassis([data[k + _C_POS] for k in base],
                                 [data[k + _C_POS + 1] for k in base],
                                 [data[k + _C_ANG] for k in base])
        self._hist.append((self.t, x, y, th))

    def _chassis(self, px: list[float], py: list[float],
                 ang: list[float]) -> tuple[float, float, float]:
        th = sum(ang[1:]) / (self.n - 1)
        if self.frame == "com":
            return (sum(px) / self.n, sum(py) / self.n, th)
        a0 = ang[0]
        return (px[0] + self.L / 2 * math.cos(a0), py[0] + self.L / 2 * math.sin(a0), th)

    def _state(self) -> tuple[list[float], list[float], list[float]]:
        pos = [b.position for b in self.links]
        return [p.x for p in pos], [p.y for p in pos], [b.angle for b in self.links]

    # -- state ------------------------------------------------------------------------
    def pose(self) -> tuple[float, float, float]:
        """Virtual chassis pose (x [m], y [m], heading [rad]); the heading is continuous.

        With ``smooth_heading`` the heading is the mean link heading averaged over one
        gait period plus ``omega * window / 2`` (lag compensation), which removes most
        of the gait's heading wobble; otherwise it is the instantaneous mean.
        """
        x, y, th = self._chassis(*self._state())
        if self.smooth_heading:
            old, span = self._window_start()
            if span > 1e-9:
                n0 = len(self._hist) - self._window_count
                ths = [h[3] for h in list(self._hist)[n0:]] + [th]
                w = (th - old[3]) / span
                th = sum(ths) / len(ths) + 0.5 * w * span
        return (x, y, th)

    def window(self) -> float:
        """Averaging window [s]: one gait period at the current frequency, in [0.5, 2.0]."""
        return min(2.0, max(0.5, 1.0 / abs(self.f))) if self.f != 0 else 2.0

    def _window_start(self) -> tuple[tuple[float, float, float, float], float]:
        """Oldest history sample inside the window, and the time span to now [s]."""
        if not self._hist:
            return ((self.t, 0.0, 0.0, 0.0), 0.0)
        t_back = self.t - self.window()
        count = 0
        old = self._hist[-1]
        for h in reversed(self._hist):
            if h[0] < t_back - 1e-9:
                break
            old = h
            count += 1
        self._window_count = count
        return old, self.t - old[0]

    def velocity(self) -> tuple[float, float]:
        """Gait-averaged (v [m/s], omega [rad/s]): chassis motion over one gait period."""
        if self.velocity_source == "model":
            v, w = self.gait.predict(self.f, self.gamma)
            return (v * self._env, w * self._env)
        x, y, th = self._chassis(*self._state())
        old, span = self._window_start()
        if span <= 1e-9:
            return (0.0, 0.0)
        thm = 0.5 * (th + old[3])
        v = ((x - old[1]) * math.cos(thm) + (y - old[2]) * math.sin(thm)) / span
        return (v, (th - old[3]) / span)

    def head_pose(self) -> tuple[float, float, float]:
        """Head tip position and head link heading (world frame)."""
        b = self.links[0]
        c, s = b.rotation_vector
        p = b.position
        return (p.x + self.L / 2 * c, p.y + self.L / 2 * s, b.angle)

    def sensor_pose(self) -> tuple[float, float, float]:
        """The head sensor: head tip, looking along the head link."""
        return self.head_pose()

    def joint_points(self) -> list[tuple[float, float]]:
        """Head tip, the joints, and the tail end, world frame [m]."""
        pts = [self.head_pose()[:2]]
        for b in self.links:
            c, s = b.rotation_vector
            p = b.position
            pts.append((p.x - self.L / 2 * c, p.y - self.L / 2 * s))
        return pts

    def outline(self) -> list[list[tuple[float, float]]]:
        """Return the centre line of the body (head tip to tail) as one polyline [m]."""
        return [self.joint_points()]

    def clearance(self) -> float:
        """Smallest distance [m] from the link capsules to an obstacle (<= 0 in contact).

        Point queries at five points on each capsule's axis (ends, quarters, centre)
        minus the capsule radius, refining only links whose centre distance allows a
        nearer point; exact against walls, within a few mm against small circles.
        """
        r = self.width / 2
        half = self.L / 2 - r  # the capsule's axis runs over [-half, half]
        space = self.space
        centre = []
        for b in self.links:
            p = b.position
            centre.append((nearest_obstacle(space, (p.x, p.y), 5.0), b, p))
        best = min(d for d, _, _ in centre)
        for d, b, p in sorted(centre, key=lambda e: e[0]):
            if d - half >= best:  # no axis point of this link can be nearer
                break
            c, s = b.rotation_vector
            for k in (-1.0, -0.5, 0.5, 1.0):
                q = (p.x + k * half * c, p.y + k * half * s)
                best = min(best, nearest_obstacle(space, q, 5.0))
        return best - r


@PLANTS.register("snake")
def make_snake(space: pymunk.Space, pose: tuple[float, float, float] = (0.0, 0.0, 0.0),
               **params: Any) -> SnakePlant:
    """Build a snake: ``PLANTS.get("snake")(space, pose=(x, y, theta), **params)``."""
    check_params("snake", SnakePlant, params)
    return SnakePlant(space, pose, **params)
