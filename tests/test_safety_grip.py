"""The grip rule and the braking filter of the safety filter (issue 17, the Jackal rectangle)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pymunk
import pytest

from mobo import Controller, Observation, RobotSpec
from mobo.control.footprint import Polygon
from mobo.control.safety import (
    BRAKE_MARGIN_SHARE,
    SafetyFilter,
    alpha_limited,
    continuation,
    follows_turn,
    grip_limit,
    lateral_budget,
    stopping_angle,
    stopping_distance,
)
from mobo.control.window import Window
from mobo.sim.plants import PLANTS

#: The spec the BARN Jackal rectangle plans with (``mobo.lab.barn.jackal_spec`` of the
#: ``barn-jackal-rect`` preset): 2 m/s, 4 rad/s, the 4.9 m/s^2 traction cap, 2 m/s^2 braking.
JACKAL = RobotSpec(radius=0.2673, v_max=2.0, omega_max=4.0, accel_max=4.9, alpha_max=25.0,
                   period=0.05, brake_max=2.0, v_min=-0.4)
RECT = Polygon.rectangle(0.42, 0.33)


def _skid(v: float, omega: float, seconds: float = 1.0) -> float:
    """Largest sideways body speed [m/s] of the jackal-rect plant turning at (v, omega).

    Open loop: straight up to ``v`` first (2 s), then the turn for ``seconds``.
    """
    space = pymunk.Space()
    robot = PLANTS.get("jackal-rect")(space)
    period, n = robot.spec.period, 10
    worst = 0.0
    for k in range(int(round((2.0 + seconds) / period))):
        turning = k * period >= 2.0
        robot.apply(v, omega if turning else 0.0)
        for _ in range(n):
            robot.substep(period / n)
            space.step(period / n)
            b = robot.body
            vx, vy = b.velocity
            if turning:
                worst = max(worst, abs(-vx * math.sin(b.angle) + vy * math.cos(b.angle)))
    return worst


def test_plant_skids_beyond_the_grip_and_holds_within_it() -> None:
    """The rule's premise, on mobo's own plant: 2 m/s at 4 rad/s skids, within the budget not."""
    budget = lateral_budget(JACKAL)
    assert budget is not None
    assert _skid(2.0, 4.0) > 0.3
    assert _skid(2.0, 0.95 * budget / 2.0) < 0.05


def test_budget_leaves_the_braking_its_share() -> None:
    """The lateral budget is sqrt(accel_max^2 - a_brake^2): braking along the arc stays in grip."""
    assert lateral_budget(JACKAL) == pytest.approx(math.sqrt(4.9 ** 2 - 2.0 ** 2))
    assert grip_limit(JACKAL, 2.0) == pytest.approx(math.sqrt(4.9 ** 2 - 4.0) / 2.0)
    assert grip_limit(JACKAL, 0.5) == JACKAL.omega_max


@pytest.mark.parametrize("spec", [
    RobotSpec(radius=0.08, v_max=0.3, omega_max=1.5, accel_max=0.5, alpha_max=3.0),
    RobotSpec(radius=0.18, v_max=0.27207, omega_max=0.691236, accel_max=0.2, alpha_max=1.0),
    RobotSpec(radius=0.25, v_max=0.5, omega_max=1.57, accel_max=1.0, alpha_max=3.0),
])
def test_grip_never_binds_within_the_robots_own_limits(spec: RobotSpec) -> None:
    """v_max omega_max <= accel_max (cylinder, snake, barn-jackal disc): no bound, every turn."""
    assert lateral_budget(spec) is None
    v, w = np.meshgrid(np.linspace(-spec.v_max, spec.v_max, 21),
                       np.linspace(-spec.omega_max, spec.omega_max, 21))
    assert follows_turn(v.ravel(), w.ravel(), spec, speed=0.0).all()


def test_speed_change_and_turn_share_the_grip() -> None:
    """From 2 m/s, cutting 0.245 m/s in a period leaves no grip to turn; holding speed does."""
    assert not follows_turn(np.array([1.755]), np.array([-2.75]), JACKAL, speed=2.0)[0]
    assert follows_turn(np.array([2.0]), np.array([-2.2]), JACKAL, speed=2.0)[0]
    assert follows_turn(np.array([1.755]), np.array([0.0]), JACKAL, speed=2.0)[0]


def test_filter_refuses_the_command_that_skidded_into_world_211() -> None:
    """The recorded defect: (2 m/s, -4 rad/s) with nothing in the way is refused (it skids)."""
    filt = SafetyFilter(dataclasses.replace(JACKAL, radius=RECT.inflated(0.02).circumradius),
                        RECT.inflated(0.02), margin=0.02)
    none = np.zeros((0, 2))
    assert not filt.safe(np.array([2.0]), np.array([-4.0]), none)[0]
    assert filt.safe(np.array([2.0]), np.array([-2.0]), none)[0]


def test_controller_commands_stay_within_the_grip() -> None:
    """Controller(robot, method) alone at full speed never returns a turn beyond the budget."""
    budget = lateral_budget(JACKAL)
    assert budget is not None
    rng = np.random.default_rng(3)
    for method in ("weighted", "hierarchical", "goal", "iwgp"):
        ctrl = Controller(JACKAL, method, footprint=RECT, budget=None)
        for _ in range(20):
            pts = rng.uniform([-3.0, -3.0], [3.0, 3.0], (40, 2))
            pts = pts[RECT.offset(pts) > 0.1]
            goal = rng.uniform(-5.0, 5.0, 2)
            cmd = ctrl.step(Observation(pts, goal, v=2.0, omega=float(rng.uniform(-2, 2))))
            assert abs(cmd.v * cmd.omega) <= budget + 1e-9


def test_continuation_keeps_the_curvature_and_brakes_at_a_brake() -> None:
    """Braking along the certified arc: v - a_brake T, the same omega / v, inside the window."""
    win = Window.around(JACKAL, 2.0, -2.0)
    v, w = continuation(JACKAL, win, 2.0, -2.0)
    assert v == pytest.approx(2.0 - JACKAL.a_brake * JACKAL.period)
    assert w / v == pytest.approx(-1.0)
    assert win.v_lo <= v <= win.v_hi and win.w_lo <= w <= win.w_hi
    # its stopping path ends inside the one the last command was admitted with
    assert float(stopping_distance(v, JACKAL)) + JACKAL.period * 2.0 <= \
        float(stopping_distance(2.0, JACKAL)) + 1e-12


def test_brake_survives_a_millimetre_deviation_of_the_certified_sweep() -> None:
    """A point 1 mm outside the certified sweep, then 3 mm nearer: the brake is still safe.

    Braking along the arc (:func:`continuation`) is refused with the whole margin (the point
    enters its sweep) and admitted by the braking filter (half the margin), so ``brake``
    returns a safe command.
    """
    margin = 0.02
    fp = RECT.inflated(margin)
    filt = SafetyFilter(dataclasses.replace(JACKAL, radius=fp.circumradius), fp, margin=margin)
    v0, w0 = 1.987, -2.167
    centre = np.array([0.0, v0 / w0])  # of the right turn, on the right
    outer = float(np.hypot(*(np.asarray(fp.vertices) - centre).T).max())
    bearing = math.radians(60.0)  # ahead of the robot on the outer circle
    p = centre + (outer + 0.001) * np.array([[math.sin(bearing), math.cos(bearing)]])
    assert filt.free(np.array([v0]), np.array([w0]), p)[0] >= stopping_distance(v0, JACKAL)
    shifted = centre + (outer - 0.002) * (p - centre) / (outer + 0.001)
    win = Window.around(JACKAL, v0, w0)
    cv, cw = continuation(JACKAL, win, v0, w0)
    one = (np.array([cv]), np.array([cw]))
    assert not filt.safe(*one, shifted, speed=v0)[0]
    assert filt.braking_filter().safe(*one, shifted, speed=v0)[0]
    assert filt.brake(shifted, win, 0.0, measured=(v0, w0))[2]
    assert filt.braking_filter().margin == pytest.approx(margin * (1 - BRAKE_MARGIN_SHARE))


@pytest.mark.parametrize("v", [0.0, 1.3877787807814458e-18, -2.7755575615628914e-17])
def test_float_residue_speed_turns_in_place_and_is_checked(v: float) -> None:
    """The recorded defect (world 106): (1.4e-18 m/s, -1.25 rad/s) 2 mm from the flank is refused.

    A point 2 mm beside the left flank's rear half: a clockwise spin swings that flank into it
    (14.6 mm over its stopping angle); a float residue of the window's edge is no exemption.
    """
    fp = RECT.inflated(0.02)
    filt = SafetyFilter(dataclasses.replace(JACKAL, radius=fp.circumradius), fp, margin=0.02)
    p = np.array([[-0.156, 0.165 + 0.002]])
    assert not filt.safe(np.array([v]), np.array([-1.25]), p)[0]
    if v >= 0:  # standing is safe (a backward residue needs a corridor, as any backing)
        assert filt.safe(np.array([v]), np.array([0.0]), p)[0]


@pytest.mark.parametrize(("turn", "admitted"), [(0.3, False), (0.5, True)])
def test_near_spin_arc_checks_its_whole_stopping_rotation(turn: float, admitted: bool) -> None:
    """(0.046 m/s, -3.66 rad/s) (train world 193): its arc rotates 0.23 rad, the plant 0.45.

    A point 2 % inside the front-right corner's circle, ``turn`` rad clockwise of it: the arc
    alone has room (free arc >= stopping distance) either way; refused when the stopping
    rotation reaches the point (0.3 rad), admitted when it stops short of it (0.5 rad).
    """
    fp = RECT.inflated(0.02)
    filt = SafetyFilter(dataclasses.replace(JACKAL, radius=fp.circumradius), fp, margin=0.02)
    v, w = np.array([0.046]), np.array([-3.66])
    assert alpha_limited(v, w, JACKAL)[0]
    corner = np.array([0.23, -0.185])
    r, a = 0.98 * math.hypot(*corner), math.atan2(corner[1], corner[0]) - turn
    p = np.array([[r * math.cos(a), r * math.sin(a)]])
    assert filt.free(v, w, p)[0] >= stopping_distance(v, JACKAL)[0]
    assert (fp.turn_angle(-1.0, p) >= stopping_angle(w, JACKAL)[0]) == admitted
    assert filt.safe(v, w, p)[0] == admitted


def test_alpha_limited_is_where_curvature_braking_outruns_alpha_max() -> None:
    """|omega| a_brake > |v| alpha_max: near-spins yes, fast arcs and spins-free straights no."""
    v = np.array([0.046, 1.0, 0.3, 0.3, 0.0])
    w = np.array([-3.66, 1.0, 3.0, 4.0, 0.0])
    assert alpha_limited(v, w, JACKAL).tolist() == [True, False, False, True, False]


def test_unsafe_brake_of_an_outline_stays_on_the_certified_arc() -> None:
    """Nothing admissible at 1.49 m/s turning: the brake is the continuation, not a straight.

    Train world 43 (guided): with every command of the window refused the old fallback took
    the slowest turn (straight on) off the arc the last period certified and hit a cylinder.
    """
    fp = RECT.inflated(0.02)
    filt = SafetyFilter(dataclasses.replace(JACKAL, radius=fp.circumradius), fp, margin=0.02)
    v0, w0 = 1.491, -1.833
    win = Window.around(JACKAL, v0, w0)
    wall = np.column_stack((np.full(41, 0.30), np.linspace(-1.0, 1.0, 41)))  # 30 cm ahead
    v, w, safe = filt.brake(wall, win, 0.0, measured=(v0, w0))
    assert not safe
    assert (v, w) == continuation(JACKAL, win, v0, w0)
    assert w != 0.0
