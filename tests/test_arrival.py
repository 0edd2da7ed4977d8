"""The arrival cap (mobo/control/arrival.py): slow down so the goal can be reached, not orbited."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mobo import Controller, Observation, RobotSpec
from mobo.control.arrival import CREEP_FRACTION, arrival_speed
from mobo.control.window import Window
from mobo.exceptions import ConfigError
from mobo.sim.presets import get_preset

FAST = RobotSpec(radius=0.2, v_max=1.0, omega_max=1.0, accel_max=1.0, alpha_max=2.0,
                 period=0.05)


def test_far_goal_ahead_is_not_capped():
    """A goal far ahead leaves the speed free (the cap exceeds v_max)."""
    assert arrival_speed(FAST, 5.0, 0.0) > FAST.v_max


def test_goal_beside_caps_at_the_circle_through_it():
    """A goal 0.6 m to the left: the circle through it has radius 0.3 m, so v <= 0.3 m/s."""
    assert arrival_speed(FAST, 0.6, math.pi / 2) == pytest.approx(0.3)


def test_stopping_term_and_creep_floor():
    """Dead ahead only the stopping distance caps; at the goal the creep floor holds."""
    assert arrival_speed(FAST, 0.125, 0.0) == pytest.approx(math.sqrt(2 * 1.0 * 0.125))
    assert arrival_speed(FAST, 0.0, 1.0) == pytest.approx(CREEP_FRACTION * FAST.v_max)


def test_min_turn_radius_uses_the_tightest_circle():
    """A robot that cannot turn tighter than r_min is capped at omega_max r_min, not below."""
    snake = RobotSpec(radius=0.18, v_max=0.277, omega_max=0.69, accel_max=0.5, alpha_max=2.0,
                      min_turn_radius=0.118)
    assert arrival_speed(snake, 0.05, math.pi / 2) == pytest.approx(0.69 * 0.118)


@settings(max_examples=300, deadline=None)
@given(d=st.floats(0.0, 10.0), theta=st.floats(-math.pi, math.pi),
       v=st.floats(0.0, 1.0), cap=st.floats(0.0, 2.0))
def test_capped_window_is_a_sub_window(d, theta, v, cap):
    """The capped window lies inside the window, keeps v_lo, and caps v_hi where it can."""
    w = Window.around(FAST, v, 0.0)
    c = w.capped(arrival_speed(FAST, d, theta) if cap > 1.0 else cap)
    assert c.v_lo == w.v_lo and w.v_lo <= c.v_hi <= w.v_hi
    assert (c.w_lo, c.w_hi) == (w.w_lo, w.w_hi)


def test_uncapped_window_is_the_same_object():
    """A cap above the window changes nothing (the same window object, bit for bit)."""
    w = Window.around(FAST, 0.5, 0.0)
    assert w.capped(10.0) is w


def test_controller_respects_the_cap():
    """With the goal close beside it the speed is at most the cap (or the window's floor)."""
    ctrl = Controller(FAST, "iwgp", "grid", budget=None)
    ctrl.previous = (0.3, 0.0)
    cmd = ctrl.step(Observation(None, (0.0, 0.4), v=0.3, omega=0.0))
    cap = arrival_speed(FAST, 0.4, math.pi / 2)
    assert cmd.v <= max(cap, 0.3 - FAST.accel_max * FAST.period) + 1e-12


def test_arrival_must_be_a_bool():
    """``arrival`` is True or False; anything else is a ConfigError naming it."""
    with pytest.raises(ConfigError, match="arrival"):
        Controller(FAST, "iwgp", "grid", arrival="yes")  # type: ignore[arg-type]


CYLINDER = RobotSpec(radius=0.08, v_max=0.3, omega_max=1.5, accel_max=0.5, alpha_max=3.0,
                     period=0.05)


def _drive(method: str, arrival: bool, goal=(0.05, 0.3), tol=0.05, t_max=30.0) -> bool:
    """Unicycle kinematics in free space at full speed: does the robot get within ``tol``?

    The suite's cylinder limits and closed-loop behaviours (the ``cylinder`` preset); the goal
    is 0.3 m to the left, inside the 0.2 m tightest circle's reach only if the robot slows.
    """
    preset = get_preset("cylinder")
    ctrl = Controller(CYLINDER, method, "grid", budget=None, arrival=arrival,
                      behaviours=preset.make_behaviours(),
                      method_options=preset.method_options_for(method))
    x = y = th = w = 0.0
    v = CYLINDER.v_max
    ctrl.previous = (v, 0.0)
    for _ in range(int(t_max / CYLINDER.period)):
        dx, dy = goal[0] - x, goal[1] - y
        if math.hypot(dx, dy) <= tol:
            return True
        c, s = math.cos(th), math.sin(th)
        cmd = ctrl.step(Observation(np.zeros((0, 2)), (c * dx + s * dy, -s * dx + c * dy),
                                    v=v, omega=w))
        v, w = cmd.v, cmd.omega
        th += w * CYLINDER.period
        x += v * math.cos(th) * CYLINDER.period
        y += v * math.sin(th) * CYLINDER.period
    return False


@pytest.mark.parametrize("method", ["weighted", "hierarchical", "goal", "iwgp"])
def test_no_method_orbits_a_goal_beside_it(method):
    """A goal 0.3 m beside a robot at full speed is reached with arrival, by every method."""
    assert _drive(method, arrival=True)


@pytest.mark.parametrize("method", ["weighted", "hierarchical", "goal", "iwgp"])
def test_without_arrival_the_robot_orbits(method):
    """The same task without the cap: every method circles the goal (the defect it fixes)."""
    assert not _drive(method, arrival=False)
