"""The step's budget: the reserve before the deadline, what a late step reports (issue 13)."""

from __future__ import annotations

import numpy as np
import pytest

from mobo import Controller, Observation, RobotSpec
from mobo.control.controller import RESERVE_DECAY, RESERVE_MAX, _next_reserve
from mobo.types import Status

ROBOT = RobotSpec(radius=0.08, v_max=0.30, omega_max=1.5, accel_max=0.5, alpha_max=3.0,
                  period=0.05)


def test_reserve_grows_by_the_overrun_and_is_capped():
    """An overrun adds itself to the reserve, never beyond RESERVE_MAX of the budget."""
    assert _next_reserve(0.0, 0.030, 0.025) == pytest.approx(0.005)
    assert _next_reserve(0.005, 0.027, 0.025) == pytest.approx(0.007)
    assert _next_reserve(0.010, 1.0, 0.025) == RESERVE_MAX * 0.025


def test_reserve_decays_within_the_budget():
    """A step within the budget shrinks the reserve by RESERVE_DECAY."""
    assert _next_reserve(0.01, 0.001, 0.025) == pytest.approx(0.01 * RESERVE_DECAY)
    assert _next_reserve(0.0, 0.001, 0.025) == 0.0


def test_no_budget_keeps_no_reserve():
    """Without a budget (reproducible runs) the reserve stays 0."""
    ctrl = Controller(ROBOT, "iwgp", "grid", budget=None)
    ctrl.step(Observation(points=[[0.4, 0.05]], goal=(2.0, 0.0), v=0.1, omega=0.0))
    assert ctrl._reserve == 0.0


def test_a_late_step_says_why_and_is_counted():
    """With a budget no solve can meet, IPOPT's step is late, says why, and over_budget is set."""
    pytest.importorskip("casadi")
    ctrl = Controller(ROBOT, "iwgp", "ipopt", budget=1e-6)
    obs = Observation(points=np.array([[0.35, 0.02], [0.5, -0.2]]), goal=(2.0, 1.0), v=0.2,
                      omega=0.0)
    late = 0
    for _ in range(3):
        ctrl.previous = (0.2, 0.6)
        cmd = ctrl.step(obs)
        d = cmd.diagnostics
        assert d["over_budget"] is True and np.isfinite([cmd.v, cmd.omega]).all()
        if cmd.status == Status.LATE:
            late += 1
            assert d["fallback_reason"].startswith(("late", "busy"))
    assert late >= 1
    assert ctrl._reserve == pytest.approx(RESERVE_MAX * 1e-6)
    ctrl.reset()


def test_blocked_command_is_the_filters_brake():
    """A blocked cycle returns the safety filter's braking command (computed once a cycle)."""
    ctrl = Controller(ROBOT, "iwgp", "grid", budget=None, safety_margin=0.01)
    wall = np.column_stack((np.full(40, 0.1), np.linspace(-0.5, 0.5, 40)))
    obs = Observation(points=wall, goal=(2.0, 0.0), v=0.25, omega=0.0)
    cmd = ctrl.step(obs)
    s, _ = ctrl._situation(obs)
    window = ctrl._window(s)
    v, w, _ = ctrl.safety.brake(s.points, window, ctrl._freest_turn(s, window))
    assert cmd.status == Status.BLOCKED and (cmd.v, cmd.omega) == (v, w)
