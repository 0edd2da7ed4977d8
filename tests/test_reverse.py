"""Backing up (RobotSpec.v_min < 0): window, safety filter, the trail rule and recovery."""

import math

import numpy as np
import pytest

from mobo import Controller, Observation, RobotSpec
from mobo.control.geometry import arc_pose
from mobo.control.recovery import Recovery, RecoverySettings
from mobo.control.safety import SafetyFilter, stopping_distance
from mobo.control.trail import SAMPLE_STEP, Trail
from mobo.control.window import Window
from mobo.exceptions import ConfigError
from mobo.types import Status

SPEC = RobotSpec(radius=0.15, v_max=0.3, omega_max=0.7, accel_max=0.5, alpha_max=2.0,
                 v_min=-0.25)


def test_v_min_defaults_to_forward_only_and_refuses_positive_values():
    """v_min is 0 by default, negative values are kept and a positive one names the field."""
    assert RobotSpec(0.1, 0.3, 1.0, 0.5, 1.0).v_min == 0.0
    assert SPEC.v_min == -0.25 and SPEC.reverses
    with pytest.raises(ConfigError, match="v_min"):
        RobotSpec(0.1, 0.3, 1.0, 0.5, 1.0, v_min=0.1)
    with pytest.raises(ConfigError, match="v_min"):
        RobotSpec(0.1, 0.3, 1.0, 0.5, 1.0, v_min=float("nan"))


def test_window_spans_negative_speeds_only_when_the_spec_allows():
    """At rest the window reaches -dv for a reversing robot and stops at 0 otherwise."""
    fwd = RobotSpec(0.15, 0.3, 0.7, 0.5, 2.0)
    assert Window.around(fwd, 0.0, 0.0).v_lo == 0.0
    w = Window.around(SPEC, 0.0, 0.0)
    assert w.v_lo == pytest.approx(-SPEC.accel_max * SPEC.period)
    assert Window.around(SPEC, -1.0, 0.0).v_lo == SPEC.v_min


def test_stopping_distance_and_turn_limit_use_the_speed_magnitude():
    """Backing at -v needs the same stopping path and turn radius as going forward at v."""
    assert float(stopping_distance(-0.2, SPEC)) == float(stopping_distance(0.2, SPEC))
    snake = RobotSpec(0.18, 0.27, 0.69, 0.2, 0.5, min_turn_radius=0.12, v_min=-0.26)
    assert snake.turn_limit(-0.06) == snake.turn_limit(0.06) == pytest.approx(0.5)


def test_no_backward_command_is_safe_without_a_trail():
    """With nothing recorded behind the robot every backward command is refused."""
    f = SafetyFilter(SPEC)
    v, w = np.array([-0.1, -0.01, 0.1]), np.zeros(3)
    assert f.safe(v, w, np.zeros((0, 2))).tolist() == [False, False, True]


def test_a_trail_behind_admits_backing_along_it_and_not_across():
    """After 1 m straight ahead, straight back is safe; a tight backward turn at speed is not."""
    trail = Trail()
    for _ in range(100):
        trail.advance(0.2, 0.0, 0.05)
    corridor = trail.corridor()
    f = SafetyFilter(RobotSpec(0.15, 0.3, 0.7, 0.1, 2.0, v_min=-0.25))  # 0.33 m to stop
    ok = f.safe(np.array([-0.25, -0.25]), np.array([0.0, 0.7]), np.zeros((0, 2)),
                corridor=corridor)
    assert ok.tolist() == [True, False]


def test_backing_up_adds_nothing_to_the_trail():
    """Positions reached backwards are not recorded: the robot cannot creep into the unknown."""
    trail = Trail()
    for _ in range(20):
        trail.advance(0.2, 0.0, 0.05)
    before = trail.corridor().segments.shape[0]
    for _ in range(40):
        trail.advance(-0.2, 0.0, 0.05)
    assert trail.corridor().segments.shape[0] == before
    f = SafetyFilter(SPEC)
    # 0.4 m behind the far end of the 0.2 m trail: nothing backward is admissible any more
    assert not f.safe(np.array([-0.01]), np.zeros(1), np.zeros((0, 2)),
                      corridor=trail.corridor())[0]


def test_brake_picks_the_slowest_speed_magnitude_when_backing():
    """Braking from a backward speed slows down (towards 0), not faster backwards."""
    trail = Trail()
    for _ in range(100):
        trail.advance(0.2, 0.0, 0.05)
    f = SafetyFilter(SPEC)
    window = Window.around(SPEC, -0.2, 0.0)
    v, _, ok = f.brake(np.zeros((0, 2)), window, 0.0, corridor=trail.corridor())
    assert ok and v == pytest.approx(window.v_hi)


def _frame(points, pose):
    c, s = math.cos(pose[2]), math.sin(pose[2])
    d = points - pose[:2]
    return np.column_stack((c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]))


FOV = math.radians(60.0)


def _drive(ctrl, world_points, goal, steps, fov=FOV, seed=0):
    """Run a unicycle under ``ctrl`` with a forward-only sensor; poses, commands, statuses."""
    rng = np.random.default_rng(seed)
    pose = np.zeros(3)
    v = w = 0.0
    poses, cmds, statuses = [pose.copy()], [], []
    for _ in range(steps):
        pts = _frame(world_points, pose)
        seen = (np.hypot(pts[:, 0], pts[:, 1]) < 0.8) & (np.abs(np.arctan2(pts[:, 1],
                                                                            pts[:, 0])) < fov)
        g = _frame(np.asarray([goal], float), pose)[0]
        cmd = ctrl.step(Observation(pts[seen] + rng.normal(0, 1e-3, (int(seen.sum()), 2)),
                                    g, v, w))
        v, w = cmd.v, cmd.omega
        dx, dy, dth = (float(a) for a in arc_pose(v, w, ctrl.robot.period))
        c, s = math.cos(pose[2]), math.sin(pose[2])
        pose = pose + [c * dx - s * dy, s * dx + c * dy, dth]
        poses.append(pose.copy())
        cmds.append((v, w))
        statuses.append(cmd.status)
    return np.array(poses), np.array(cmds), statuses


def _dead_end():
    """A dead end: a wall across x = 1.2 with side walls at y = +-0.35 from x = 0.5."""
    across = np.column_stack((np.full(40, 1.2), np.linspace(-0.35, 0.35, 40)))
    side = np.linspace(0.5, 1.2, 40)
    return np.vstack((across, np.column_stack((side, np.full(40, 0.35))),
                      np.column_stack((side, np.full(40, -0.35)))))


def test_controller_never_reverses_off_the_path_it_came():
    """Every backward stopping path stays within the tolerance of the true forward path."""
    ctrl = Controller(SPEC, "iwgp", "grid", budget=None)
    poses, cmds, _ = _drive(ctrl, _dead_end(), (3.0, 0.0), 500)
    tol = ctrl.recovery.settings.tolerance
    assert (cmds[:, 0] < 0).any()  # it does back up
    for k in np.flatnonzero(cmds[:, 0] < 0):
        fwd = [i for i in range(k) if cmds[i, 0] > 0]
        path = np.vstack([poses[i][:2] for i in fwd] + [poses[i + 1][:2] for i in fwd])
        v, w = cmds[k]
        s = np.linspace(0.0, float(stopping_distance(v, SPEC)), 20)
        x, y, _ = arc_pose(v, w, s / -v)
        c, sn = math.cos(poses[k, 2]), math.sin(poses[k, 2])
        wx, wy = poses[k, 0] + c * x - sn * y, poses[k, 1] + sn * x + c * y
        # distance to the sampled forward positions (vertices): the polyline is nearer still,
        # so allow one period of travel between vertices
        gap = np.hypot(wx[:, None] - path[None, :, 0], wy[:, None] - path[None, :, 1]).min(1)
        assert gap.max() <= tol + SPEC.v_max * SPEC.period


def test_a_stationary_robot_never_reverses():
    """A robot that has not moved has no trail: blocked in front, it stands, never backs up."""
    ctrl = Controller(SPEC, "iwgp", "grid", budget=None)
    wall = np.column_stack((np.full(30, 0.2), np.linspace(-0.5, 0.5, 30)))
    for _ in range(100):
        cmd = ctrl.step(Observation(wall, (2.0, 0.0), 0.0, 0.0))
        assert cmd.v >= 0.0


def test_blocked_in_a_dead_end_the_robot_backs_out_and_says_so():
    """Driving into a dead end, the controller backs out (status recovering) for the set path."""
    ctrl = Controller(SPEC, "iwgp", "grid", budget=None)
    poses, cmds, statuses = _drive(ctrl, _dead_end(), (3.0, 0.0), 600)
    rec = [k for k, s in enumerate(statuses) if s == Status.RECOVERING]
    assert rec, "no recovery"
    backs = cmds[rec, 0]
    assert (backs < 0).any()
    assert np.all(np.isfinite(cmds))


def test_recovery_is_off_for_a_forward_only_robot():
    """A spec with v_min = 0 gets no recovery state and never a backward command."""
    ctrl = Controller(RobotSpec(0.15, 0.3, 0.7, 0.5, 2.0), "iwgp", "grid", budget=None)
    assert ctrl.recovery is None
    _, cmds, statuses = _drive(ctrl, _dead_end(), (3.0, 0.0), 200)
    assert (cmds[:, 0] >= 0).all() and Status.RECOVERING not in statuses


def test_recovery_triggers_after_the_documented_time_without_progress():
    """Standing still for `after` seconds with a trail behind starts backing out, not before."""
    rec = Recovery(RecoverySettings(after=1.0), 0.05)
    for _ in range(40):
        rec.observe(2.0, 0.0)  # 0.1 m per period: no earlier position lies within 5 cm
        rec.record(Status.OK)
    n = 0
    while not rec.backing:
        rec.observe(0.0, 0.0)
        rec.record(Status.OK)
        n += 1
        assert n < 100
    assert n * 0.05 == pytest.approx(1.0, abs=0.06)


def test_recovery_settings_name_the_bad_field():
    """A non-positive recovery number raises a ConfigError naming it."""
    with pytest.raises(ConfigError, match="recovery.distance"):
        RecoverySettings(distance=0.0)
    with pytest.raises(ConfigError, match="recovery"):
        Controller(SPEC, "iwgp", "grid", recovery={"nonsense": 1})


def test_trail_sampling_is_conservative():
    """The sample step leaves half a step of slack: the tolerance holds between samples."""
    assert SAMPLE_STEP / 2 < RecoverySettings().tolerance


def test_the_trail_follows_the_observed_pose_when_there_is_one():
    """With Observation.pose the trail is the poses themselves, whatever v and omega say."""
    ctrl = Controller(SPEC, "iwgp", "grid", budget=None)
    for k in range(30):  # drives along +y in the pose frame while reporting v = 0
        ctrl.previous = (0.1, 0.0)
        ctrl.step(Observation(None, (0.0, 5.0), 0.0, 0.0, pose=(1.0, 0.02 * k, math.pi / 2)))
    seg = ctrl.recovery.trail.corridor().segments
    # in the robot frame (heading +y) the path lies straight behind: x < 0, y ~ 0
    assert seg.shape[0] > 0 and (seg[..., 0] <= 1e-9).all()
    assert np.abs(seg[..., 1]).max() < 1e-9


def test_a_malformed_pose_names_the_field():
    """A pose that is not 3 finite numbers raises a ConfigError naming pose."""
    ctrl = Controller(SPEC, "iwgp", "grid", budget=None)
    with pytest.raises(ConfigError, match="pose"):
        ctrl.step(Observation(None, (1.0, 0.0), 0.0, 0.0, pose=(0.0, float("nan"), 0.0)))
