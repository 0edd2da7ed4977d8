"""RobotSpec.min_turn_radius: a robot that turns only while it travels (the snake)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mobo import Controller, Observation
from mobo.control.safety import admissible
from mobo.control.situation import Candidates, Situation
from mobo.exceptions import ConfigError
from tests.conftest import METHOD_NAMES, ROBOT

R_MIN = 0.12
SNAKY = dataclasses.replace(ROBOT, min_turn_radius=R_MIN)


def test_spec_validates_and_normalises_the_radius():
    assert ROBOT.min_turn_radius is None and ROBOT.turn_limit(0.0) == ROBOT.omega_max
    assert dataclasses.replace(ROBOT, min_turn_radius=0.0).min_turn_radius is None
    for bad in (-0.1, float("nan"), "x"):
        with pytest.raises(ConfigError, match="min_turn_radius"):
            dataclasses.replace(ROBOT, min_turn_radius=bad)
    assert SNAKY.turn_limit(0.0) == 0.0
    assert SNAKY.turn_limit(0.06) == pytest.approx(0.5)
    assert SNAKY.turn_limit(1.0) == ROBOT.omega_max


def test_admissible_excludes_turns_tighter_than_the_radius():
    s = Situation(np.zeros((0, 2)), np.array([1.0, 0.0]), 0.0, 0.0, 0.0, 0.0, SNAKY, 0.8)
    v = np.array([0.0, 0.0, 0.06, 0.06, 0.06, 0.3])
    w = np.array([0.0, 0.5, 0.5, 0.51, -0.49, 1.5])
    assert admissible(Candidates(v, w, s)).tolist() == [True, False, True, False, True, True]
    s_free = dataclasses.replace(s, spec=ROBOT)  # without a radius: turning on the spot is fine
    assert admissible(Candidates(v, w, s_free)).all()


pts_st = st.lists(st.tuples(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0)), max_size=30)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(pts=pts_st, gx=st.floats(-3, 3), gy=st.floats(-3, 3), v=st.floats(0, 0.3),
       frac=st.floats(-1.0, 1.0), method=st.sampled_from(METHOD_NAMES),
       solver=st.sampled_from(["grid", "ipopt"]))
def test_commands_never_turn_tighter_than_the_radius(pts, gx, gy, v, frac, method, solver):
    """From a followable state, in every status (ok, satisficed, blocked, ...) |omega| <= v / r_min.

    (The window and the turn limit are applied together: from a followable state the window
    always holds a followable command, the previous one.)
    """
    w = frac * SNAKY.turn_limit(v)
    ctrl = Controller(SNAKY, method, solver)
    ctrl.previous = (v, w)
    obs = Observation(np.array(pts, float).reshape(-1, 2), (gx, gy), v, w)
    for _ in range(3):
        cmd = ctrl.step(obs)
        assert abs(cmd.omega) * R_MIN <= cmd.v + 1e-9, (cmd.v, cmd.omega, cmd.status)
        obs = Observation(obs.points, obs.goal, cmd.v, cmd.omega)


def test_blocked_robot_turns_no_tighter_than_the_radius():
    """Nothing admissible (fast, a wall just ahead): brake, turn only as tight as allowed."""
    slow_turner = dataclasses.replace(SNAKY, min_turn_radius=1.0)
    ctrl = Controller(slow_turner, "iwgp", "grid", window_center="measured")
    wall = np.array([[0.12, y] for y in np.linspace(-0.3, 0.3, 13)])
    cmd = ctrl.step(Observation(wall, (2.0, 1.0), 0.3, 0.0))
    assert cmd.status == "blocked"
    assert cmd.v == pytest.approx(0.3 - ROBOT.accel_max * ROBOT.period)
    assert 0 < abs(cmd.omega) <= cmd.v / 1.0 + 1e-12


def test_snake_plant_publishes_its_gait_turn_radius():
    import pymunk

    from mobo.sim.plants import PLANTS

    plant = PLANTS.get("snake")(pymunk.Space())
    assert plant.spec.min_turn_radius == pytest.approx(plant.gait.min_turn_radius)
    assert 0.08 < plant.spec.min_turn_radius < 0.2


def test_arrival_cap_keeps_a_followable_turn():
    """At the goal while turning hard, the arrival cap stops at the slowest followable speed.

    Found by CI's draw: v = 0.125 m/s, omega at the turn limit, goal at the robot. The cap alone
    (0.1 m/s, the slowest reachable) left no turn of the window followable; the cap now stops at
    r_min * min|omega| of the window.
    """
    v = 0.125
    ctrl = Controller(SNAKY, "weighted", "grid")
    ctrl.previous = (v, SNAKY.turn_limit(v))
    cmd = ctrl.step(Observation(np.zeros((0, 2)), (0.0, 0.0), v, SNAKY.turn_limit(v)))
    assert cmd.diagnostics["brake_safe"] is True
    assert abs(cmd.omega) * R_MIN <= cmd.v + 1e-9
    assert cmd.v < v  # still braking as hard as the turn allows
