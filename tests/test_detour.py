"""The turn-away rule after a back-out (mobo.control.detour)."""

import math

import numpy as np
import pytest

from mobo import Controller, Observation
from mobo.control.detour import Detour, DetourSettings, free_lengths, half_width
from mobo.control.footprint import Polygon
from mobo.control.recovery import Recovery, RecoverySettings
from mobo.exceptions import ConfigError
from mobo.types import Status
from tests.test_reverse import SPEC, _dead_end, _drive


def test_free_length_stops_at_the_first_point_in_the_strip():
    """A point 1 m ahead blocks the straight heading there; a heading it lies beside is free."""
    pts = np.array([[1.0, 0.0], [0.1, 0.6], [0.5, -0.6]])
    f = free_lengths(pts, np.array([0.0, math.pi / 2, -math.pi / 2]), 0.2, 3.0)
    assert f[0] == pytest.approx(1.0)
    assert f[1] == pytest.approx(0.6)  # 0.1 m off the +y heading: in its strip
    assert f[2] == 3.0  # 0.5 m off the -y heading: beside it


def test_free_length_is_zero_for_a_point_beside_the_robot():
    """A point inside the strip at the robot's own position leaves no free length."""
    f = free_lengths(np.array([[0.0, 0.1]]), np.array([0.0]), 0.2, 3.0)
    assert f[0] == 0.0


def test_half_width_of_a_rectangle_and_of_a_disc():
    """The strip is the rectangle's half width, or the disc radius without a footprint."""
    assert half_width(0.25) == 0.25
    assert half_width(0.3, Polygon.rectangle(0.42, 0.33)) == pytest.approx(0.165)


def test_bad_detour_settings_name_the_field():
    """Non-positive numbers, a zero count, an over-wide spread and unknown keys are refused."""
    with pytest.raises(ConfigError, match="recovery.detour.radius"):
        DetourSettings(radius=0.0)
    with pytest.raises(ConfigError, match="recovery.detour.headings"):
        DetourSettings(headings=0)
    with pytest.raises(ConfigError, match="recovery.detour.spread"):
        DetourSettings(spread=4.0)
    with pytest.raises(ConfigError, match="recovery.detour"):
        RecoverySettings(detour={"nonsense": 1})


def test_without_closed_places_the_goal_is_the_target_itself():
    """No back-out yet (or no rule): the very goal array comes back, bit for bit."""
    goal = np.array([3.0, 0.5])
    d = Detour(DetourSettings())
    assert d.target(goal, np.zeros((0, 2)), (0.0, 0.0, 0.0), 0.0, 0.2) is goal
    rec = Recovery(RecoverySettings(), 0.05)
    assert rec.detour is None
    assert rec.target(goal, np.zeros((0, 2)), 0.2) is goal


def test_a_closed_place_toward_the_goal_turns_the_target_to_an_open_heading():
    """With the dead end straight ahead and the goal beyond, the target avoids its disc."""
    st = DetourSettings(radius=0.4)
    d = Detour(st)
    d.close((1.0, 0.0))
    wall = np.column_stack((np.full(21, 1.3), np.linspace(-0.5, 0.5, 21)))
    goal = np.array([4.0, 0.0])
    t = d.target(goal, wall, (0.0, 0.0, 0.0), 0.0, 0.2)
    assert t is not goal and d.active
    bearing = math.atan2(t[1], t[0])
    # the target's heading passes the closed disc at more than its radius
    assert abs(math.sin(bearing)) * 1.0 >= st.radius or math.cos(bearing) <= 0.0
    # halfway along a free length of at most reach
    assert 0.0 < math.hypot(*t) <= 0.5 * st.reach + 1e-12


def test_the_goal_returns_once_its_way_passes_no_closed_place():
    """Beside the closed place (its disc off the way to the goal) the goal is the target."""
    d = Detour(DetourSettings(radius=0.4))
    d.close((1.0, 0.0))
    goal = np.array([3.0, 0.0])
    assert d.target(goal, np.zeros((0, 2)), (0.0, 1.0, 0.0), 0.0, 0.2) is goal
    assert not d.active


def test_backing_out_closes_the_place_where_it_began():
    """The recovery's trigger records its start as a closed place and ends any detour."""
    rec = Recovery(RecoverySettings(after=1.0, detour={}), 0.05)
    for _ in range(40):
        rec.observe(2.0, 0.0)
        rec.record(Status.OK)
    while not rec.backing:
        rec.observe(0.0, 0.0)
        rec.record(Status.BLOCKED)
    assert rec.detour is not None and not rec.detour.active
    goal = np.array([5.0, 0.0])
    assert rec.target(goal, np.zeros((0, 2)), 0.2) is goal  # never while backing
    for _ in range(12):  # backed 0.6 m straight back
        rec.observe(-1.0, 0.0)
    assert not rec.backing
    t = rec.target(goal, np.zeros((0, 2)), 0.2)  # the place is straight ahead, on the way
    assert t is not goal and abs(math.atan2(t[1], t[0])) > math.asin(0.4 / 0.6)


def test_follow_counts_the_other_controllers_status_toward_backing_out():
    """Blocked periods steered by another controller trigger the back-out all the same."""
    ctrl = Controller(SPEC, "iwgp", "grid", budget=None)
    x = 0.0
    for _ in range(40):  # a trail: driven forward at 0.3 m/s
        cmd = ctrl.step(Observation(np.zeros((0, 2)), (5.0 - x, 0.0), 0.3, 0.0,
                                    pose=(x, 0.0, 0.0)))
        x += 0.3 * SPEC.period
    blocked = cmd.__class__(0.0, 0.0, {}, {}, Status.BLOCKED, 0.0, {})
    for _ in range(int(round(ctrl.recovery.settings.after / SPEC.period)) + 1):
        ctrl.follow(Observation(np.zeros((0, 2)), (5.0 - x, 0.0), 0.0, 0.0,
                                pose=(x, 0.0, 0.0)), blocked)
    assert ctrl.recovery.backing


def test_in_a_dead_end_toward_the_goal_the_detour_keeps_the_robot_out_of_it():
    """Once backed out of a dead end in line with the goal, the robot stays out of it most of
    the time with the rule and keeps returning into it without (same world, steps, noise)."""
    goal, fov = (3.0, 0.0), math.radians(135.0)
    share = {}
    for name, det in (("rule", {}), ("none", None)):
        ctrl = Controller(SPEC, "iwgp", "grid", budget=None, recovery={"detour": det})
        poses, cmds, _ = _drive(ctrl, _dead_end(), goal, 900, fov=fov)
        assert np.isfinite(cmds).all()
        inside = (poses[300:, 0] > 0.5) & (np.abs(poses[300:, 1]) < 0.35)  # after backing out
        share[name] = float(inside.mean())
    assert share["none"] > 0.9
    assert share["rule"] < 0.5
