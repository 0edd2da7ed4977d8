"""The safety filter (issue 12): one period plus braking never reaches a known point."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from mobo import Controller, Observation, RobotSpec
from mobo.control.faults import FaultModel
from mobo.control.footprint import Polygon
from mobo.control.geometry import arc_distance
from mobo.control.safety import RECOVERY_SLACK, SafetyFilter, stopping_distance
from mobo.control.window import Window
from tests.conftest import METHOD_NAMES, ROBOT

ISSUE_SPEC = RobotSpec(radius=0.08, v_max=0.3, omega_max=1.5, accel_max=0.5, alpha_max=3.0,
                       period=0.05)
SNAKY = dataclasses.replace(ROBOT, min_turn_radius=0.12)


def rollout_clear(v: float, w: float, points: np.ndarray, radius: float,
                  spec: RobotSpec, n: int = 400) -> bool:
    """Brute force: the disc centre sampled along the arc over the stopping path stays clear."""
    stop = float(stopping_distance(v, spec))
    if points.shape[0] == 0 or stop <= 1e-9:  # (no motion beyond the filter's rounding slack)
        return True
    s = np.linspace(0.0, stop, n)
    k = w / v
    if abs(k) < 1e-9:
        x, y = s, np.zeros_like(s)
    else:
        x, y = np.sin(k * s) / k, (1.0 - np.cos(k * s)) / k
    d = np.hypot(points[None, :, 0] - x[:, None], points[None, :, 1] - y[:, None])
    return bool(d.min() >= radius - 1e-7)


def checked_radius(points: np.ndarray, radius: float, margin: float) -> float:
    """The disc [m] a rollout must keep clear: radius + margin, or the current clearance.

    While a point lies inside the margin the filter lets the robot move along or away from it,
    never closer (:meth:`SafetyFilter.recovery_radius`), never inside the bare radius.
    """
    if points.shape[0] == 0 or margin <= 0:
        return radius + margin
    nearest = float(np.hypot(points[:, 0], points[:, 1]).min())
    if nearest > radius + margin:
        return radius + margin
    return max(radius, nearest - RECOVERY_SLACK)


@pytest.mark.parametrize("method", METHOD_NAMES)
@pytest.mark.parametrize("solver", ["grid", "ipopt"])
def test_issue12_reproduction_travel_within_the_free_arc(method, solver):
    """The issue's cycle: the command's period-plus-braking path fits in its free arc."""
    ctrl = Controller(ISSUE_SPEC, method, solver, budget=None)
    pts = np.array([[0.082, 0.0]])
    cmd = ctrl.step(Observation(pts, (3.0, 0.0), v=0.04, omega=0.0))
    free = float(arc_distance(cmd.v, cmd.omega, pts, 0.08, 0.8))
    assert cmd.v * ISSUE_SPEC.period <= free + 1e-12
    assert float(stopping_distance(cmd.v, ISSUE_SPEC)) <= free + 1e-12
    assert rollout_clear(cmd.v, cmd.omega, pts, 0.08, ISSUE_SPEC)


def test_arrived_is_checked_too():
    """At the goal while fast, a wall ahead: 'arrived' returns a safe braking command."""
    ctrl = Controller(ROBOT, "iwgp", "grid", budget=None)
    wall = np.array([[0.08 + 0.04, y] for y in np.linspace(-0.3, 0.3, 31)])
    cmd = ctrl.step(Observation(wall, (0.03, 0.0), v=0.3, omega=0.0))
    assert cmd.status == "arrived"
    assert cmd.diagnostics["safety"] == "braked"
    assert cmd.v == pytest.approx(0.3 - ROBOT.accel_max * ROBOT.period)
    assert bool(SafetyFilter(ROBOT).safe(cmd.v, cmd.omega, wall)) or \
        not cmd.diagnostics["brake_safe"]


def test_stuck_against_a_wall_turns_in_place_and_says_blocked():
    """Touching a wall across the path at rest: no forward motion (stand or turn), blocked."""
    ctrl = Controller(ROBOT, "weighted", "grid", budget=None)
    wall = np.array([[ROBOT.radius + 1e-4, y] for y in np.linspace(-0.4, 0.4, 81)])
    cmd = ctrl.step(Observation(wall, (2.0, 0.0), v=0.0, omega=0.0))
    assert cmd.status == "blocked"
    assert cmd.v == 0.0


def test_turn_limit_applied_inside_the_window():
    """A turn-limited robot braking: omega moves by at most alpha_max T (the issue's jump)."""
    ctrl = Controller(SNAKY, "iwgp", "grid", budget=None)
    wall = np.array([[0.1, y] for y in np.linspace(-0.3, 0.3, 31)])
    cmd = ctrl.step(Observation(wall, (2.0, 0.0), v=0.1, omega=0.72))
    assert abs(cmd.omega - 0.72) <= SNAKY.alpha_max * SNAKY.period + 1e-12
    assert abs(cmd.v - 0.1) <= SNAKY.accel_max * SNAKY.period + 1e-12


def test_polygon_turning_in_place_is_a_motion():
    """A rectangle may not turn on the spot into a point its corner sweeps; a disc may."""
    rect = Polygon.rectangle(0.42, 0.33)
    pts = np.array([[0.212, 0.0]])  # 2 mm beyond the front edge: contact after 0.137 rad
    filt = SafetyFilter(ROBOT, footprint=rect)
    assert not bool(filt.safe(0.0, 1.0, pts))  # 0.05 + 1/6 rad to stop
    assert bool(filt.safe(0.0, 0.3, pts))  # 0.015 + 0.015 rad
    assert bool(filt.safe(0.0, 0.0, pts))
    assert bool(SafetyFilter(ROBOT).safe(0.0, 1.0, pts))


pts_st = st.lists(st.tuples(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0)), max_size=25)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(pts=pts_st, gx=st.floats(-2, 2), gy=st.floats(-2, 2), v=st.floats(0, 0.3),
       w=st.floats(-1.5, 1.5), method=st.sampled_from(METHOD_NAMES),
       faulty=st.booleans(), margin=st.sampled_from([0.0, 0.02]))
@example(pts=[(0.0, 0.09375)], gx=0.0, gy=1.0, v=0.0, w=0.0, method="weighted", faulty=False,
         margin=0.02)  # a point inside the margin at the side: moving along it is allowed
def test_every_status_is_safe_and_in_the_window(pts, gx, gy, v, w, method, faulty, margin):
    """Random worlds and states: each command is in the window and safe by rollout (any status)."""
    faults = FaultModel(0.5, k=2, seed=3) if faulty else None
    ctrl = Controller(ROBOT, method, "grid", budget=None, safety_margin=margin, faults=faults,
                      inside_margin=None)  # the filter on the raw points
    p = np.array(pts, float).reshape(-1, 2)
    r = checked_radius(p, ROBOT.radius, margin)
    obs = Observation(p, (gx, gy), v, w)
    for _ in range(3):
        win = Window.around(ROBOT, obs.v, obs.omega)
        cmd = ctrl.step(obs)
        assert win.v_lo - 1e-12 <= cmd.v <= win.v_hi + 1e-12, cmd
        assert win.w_lo - 1e-12 <= cmd.omega <= win.w_hi + 1e-12, cmd
        if cmd.diagnostics.get("brake_safe", True):
            assert rollout_clear(cmd.v, cmd.omega, p, r, ROBOT), (cmd.v, cmd.omega, cmd.status)
        else:  # nothing was safe: then not even the slowest speed straight could be
            assert win.v_lo > 0
        obs = Observation(p, (gx, gy), cmd.v, cmd.omega)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(pts=pts_st, v=st.floats(0, 0.3), frac=st.floats(-1.0, 1.0),
       method=st.sampled_from(METHOD_NAMES))
def test_turn_limited_robot_keeps_window_and_turn_limit(pts, v, frac, method):
    """From a followable state, a turn-limited robot keeps both limits and stays safe."""
    w = frac * SNAKY.turn_limit(v)
    ctrl = Controller(SNAKY, method, "grid", budget=None, window_center="command",
                      inside_margin=None)  # the filter on the raw points
    ctrl.previous = (v, w)
    p = np.array(pts, float).reshape(-1, 2)
    obs = Observation(p, (1.5, 0.5), v, w)
    for _ in range(3):
        win = Window.around(SNAKY, *ctrl.previous)
        cmd = ctrl.step(obs)
        assert win.w_lo - 1e-12 <= cmd.omega <= win.w_hi + 1e-12
        assert abs(cmd.omega) * 0.12 <= cmd.v + 1e-9
        if cmd.diagnostics.get("brake_safe", True):
            assert rollout_clear(cmd.v, cmd.omega, p, SNAKY.radius, SNAKY)
        obs = Observation(p, (1.5, 0.5), cmd.v, cmd.omega)


def test_stopping_distance_formula():
    """v T + v^2 / (2 a_brake), zero at rest."""
    v = 0.2
    assert float(stopping_distance(v, ROBOT)) == pytest.approx(
        v * ROBOT.period + v * v / (2 * ROBOT.a_brake))
    assert float(stopping_distance(0.0, ROBOT)) == 0.0
    # backing up (issue 15) needs the stopping path of |v|
    assert float(stopping_distance(-v, ROBOT)) == float(stopping_distance(v, ROBOT))
