"""Moving obstacles: point velocities, the swept-path replacement, the tracker, the scenarios."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mobo.control.controller import Controller
from mobo.control.geometry import arc_pose
from mobo.control.moving import SWEEP_SPACING, prediction_horizon, swept_points
from mobo.control.safety import SafetyFilter, stopping_distance
from mobo.exceptions import ConfigError
from mobo.sim.memory import ObstacleMemory
from mobo.sim.scenario import build_world, list_scenarios, load_scenario
from mobo.sim.sensors import SENSORS
from mobo.sim.stages import (
    Decimation,
    ObstacleMemoryStage,
    Perception,
    TrackingStage,
)
from mobo.sim.tracking import Tracker, clusters, hull_distance, viewpoint_velocity
from mobo.types import Observation, RobotSpec, as_moving_points

SPEC = RobotSpec(radius=0.1, v_max=0.3, omega_max=1.5, accel_max=0.5, alpha_max=3.0)


# ----------------------------------------------------------------------------- observation
def test_point_velocities_none_or_zero_is_static():
    """None and all-zero velocities both come back as None (the static path)."""
    pts = np.array([[0.5, 0.1], [0.7, -0.2]])
    assert as_moving_points(pts, None)[1] is None
    assert as_moving_points(pts, np.zeros((2, 2)))[1] is None


def test_point_velocities_follow_dropped_points():
    """Rows of points with a NaN are dropped from the velocities too."""
    pts = np.array([[0.5, 0.1], [np.nan, 0.0], [0.7, -0.2]])
    vel = np.array([[0.1, 0.0], [9.0, 9.0], [0.0, -0.2]])
    p, v, dropped = as_moving_points(pts, vel)
    assert dropped == 1 and p.shape == (2, 2)
    assert v is not None and np.array_equal(v, [[0.1, 0.0], [0.0, -0.2]])


@pytest.mark.parametrize("vel", [np.zeros((3, 2)), np.zeros((2, 3)), [[np.nan, 0.0]] * 2,
                                 [[np.inf, 0.0], [0.0, 0.0]], "fast"])
def test_bad_point_velocities_name_the_field(vel):
    """A wrong shape, a non-finite or a non-numeric velocity is a ConfigError naming it."""
    with pytest.raises(ConfigError, match="point_velocities"):
        as_moving_points(np.array([[0.5, 0.1], [0.7, -0.2]]), vel)


def test_static_velocities_give_the_static_command():
    """A controller step with zero velocities returns exactly the command without them."""
    pts = np.array([[0.4, 0.05], [0.5, -0.1], [0.3, 0.25]])
    a = Controller(SPEC, "iwgp", "grid", budget=None).step(Observation(pts, (2.0, 0.0), 0.2, 0.0))
    b = Controller(SPEC, "iwgp", "grid", budget=None).step(
        Observation(pts, (2.0, 0.0), 0.2, 0.0, point_velocities=np.zeros((3, 2))))
    assert (a.v, a.omega, a.status) == (b.v, b.omega, b.status)


def test_oncoming_point_changes_the_command_safely():
    """A point coming head-on is planned at its predicted positions: another, safe command."""
    pts, vel = np.array([[0.62, 0.0]]), np.array([[-0.25, 0.0]])
    obs = dict(goal=(2.0, 0.0), v=0.25, omega=0.0)
    still = Controller(SPEC, "weighted", "grid", budget=None).step(Observation(pts, **obs))
    ctrl = Controller(SPEC, "weighted", "grid", budget=None)
    coming = ctrl.step(Observation(pts, **obs, point_velocities=vel))
    assert (coming.v, coming.omega) != (still.v, still.omega)
    swept = swept_points(pts, vel, prediction_horizon(SPEC))
    assert ctrl.safety.safe(np.array([coming.v]), np.array([coming.omega]), swept)[0]


# ----------------------------------------------------------------------------- swept paths
def test_swept_points_sample_the_path():
    """A moving point becomes samples from p to p + u H at most the spacing apart."""
    pts = np.array([[1.0, 0.0], [0.5, 0.5]])
    vel = np.array([[0.0, 0.0], [0.2, -0.1]])
    out = swept_points(pts, vel, 1.0)
    assert np.array_equal(out[0], pts[0])
    path = out[1:]
    assert np.allclose(path[0], pts[1]) and np.allclose(path[-1], pts[1] + vel[1])
    assert np.hypot(*np.diff(path, axis=0).T).max() <= SWEEP_SPACING + 1e-12


def test_swept_points_static_input_is_returned_as_is():
    """Without velocities (or all zero) the very same array comes back."""
    pts = np.array([[1.0, 0.0]])
    assert swept_points(pts, None, 1.0) is pts
    assert swept_points(pts, np.zeros((1, 2)), 1.0) is pts


def _rollout_min_distance(v: float, w: float, p: np.ndarray, u: np.ndarray) -> float:
    """Brute force: the robot runs one period at (v, w) then brakes along the arc (1 ms steps)."""
    T, a = SPEC.period, SPEC.a_brake
    t_stop = T + v / a
    t = np.arange(0.0, t_stop + 1e-3, 1e-3)
    s = np.where(t <= T, v * t, v * T + v * (t - T) - 0.5 * a * (t - T) ** 2)
    s = np.minimum(s, float(stopping_distance(v, SPEC)))
    kappa = w / v
    x, y, _ = arc_pose(1.0, kappa, s)
    q = p[None, :] + u[None, :] * t[:, None]
    return float(np.hypot(q[:, 0] - x, q[:, 1] - y).min())


@settings(max_examples=300, deadline=None)
@given(v=st.floats(0.02, 0.3), w=st.floats(-1.5, 1.5), r=st.floats(0.12, 0.6),
       bearing=st.floats(-math.pi, math.pi), speed=st.floats(0.0, 0.29),
       heading=st.floats(-math.pi, math.pi))
def test_safe_command_never_meets_a_moving_point(v, w, r, bearing, speed, heading):
    """A command the filter passes against the swept path keeps the disc off the moving point.

    Time-stepped rollout of one period and the braking against ``p + u t``: the distance
    never falls below the radius (less the sampling sag ``spacing^2 / (8 r)``).
    """
    p = np.array([r * math.cos(bearing), r * math.sin(bearing)])
    u = speed * np.array([math.cos(heading), math.sin(heading)])
    pts = swept_points(p[None, :], u[None, :], prediction_horizon(SPEC))
    if not bool(SafetyFilter(SPEC).safe(np.array([v]), np.array([w]), pts)[0]):
        return
    sag = SWEEP_SPACING ** 2 / (8 * SPEC.radius)
    assert _rollout_min_distance(v, w, p, u) >= SPEC.radius - sag - 1e-9


def test_swept_filter_blocks_what_the_static_one_passes():
    """A point about to cross the path: safe if it were static, unsafe at its predicted place."""
    p, u = np.array([[0.15, 0.3]]), np.array([[0.0, -0.4]])
    v, w = np.array([0.3]), np.array([0.0])
    filt = SafetyFilter(SPEC)
    assert filt.safe(v, w, p)[0]
    assert not filt.safe(v, w, swept_points(p, u, prediction_horizon(SPEC)))[0]
    assert _rollout_min_distance(0.3, 1e-9, p[0], u[0]) < SPEC.radius


# ----------------------------------------------------------------------------- tracker
def _drive(scenario: str, seed: int, turn: bool, steps: int = 200) -> tuple[int, int]:
    """Drive blindly down a scenario at 0.3 m/s; (returns, returns given a velocity)."""
    scn = load_scenario(scenario)
    world = build_world(scn)
    sensor = SENSORS.get(scn.sensor.kind)(**scn.sensor.params, seed=np.random.default_rng(seed))
    tracker = Tracker()
    x, y, th = -1.0, 0.0, 0.0
    total = moving = 0
    for k in range(steps):
        t = k * 0.05
        pose = (x, y, th)
        ranges = sensor.scan(world.space, pose)
        pts = sensor.to_points(ranges, pose, pose)
        vel = tracker.update(t, pose, pts, ranges)
        total += pts.shape[0]
        moving += int((vel != 0).any(axis=1).sum())
        w = 0.4 * math.sin(0.5 * t) if turn else 0.0
        x, y, th = x + 0.015 * math.cos(th), y + 0.015 * math.sin(th), th + 0.05 * w
    return total, moving


@pytest.mark.parametrize("turn", [False, True])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_walls_seen_from_a_moving_robot_stay_static(seed, turn):
    """Corridor walls seen from a robot driving (and weaving) down it never get a velocity."""
    total, moving = _drive("corridor", seed, turn)
    assert total > 500 and moving == 0


def test_crossing_disc_seen_from_a_still_robot_gets_its_velocity():
    """A disc crossing 0.5-0.7 m in front of a still robot is tracked within 0.06 m/s."""
    scn = load_scenario("train_moving")
    world = build_world(scn)
    sensor = SENSORS.get(scn.sensor.kind)(**scn.sensor.params, seed=np.random.default_rng(3))
    tracker, pose = Tracker(), (0.6, 0.0, 0.0)
    errors = []
    for k in range(200):
        t = k * 0.05
        world.update(t)
        ranges = sensor.scan(world.space, pose)
        pts = sensor.to_points(ranges, pose, pose)
        vel = tracker.update(t, pose, pts, ranges)
        on_disc = np.hypot(pts[:, 0] + 0.6 - 1.3, pts[:, 1] - (-1.0 + 0.15 * t)) < 0.3
        given_vel = on_disc & (vel != 0).any(axis=1)
        errors += list(np.hypot(vel[given_vel, 0], vel[given_vel, 1] - 0.15))
    assert len(errors) > 50
    assert float(np.median(errors)) < 0.06


def test_tracks_die_and_are_bounded():
    """Tracks without returns die after max_age; never more than max_tracks are kept."""
    tr = Tracker(max_tracks=3, max_age=0.2)
    posts = np.array([[0.4 + 0.5 * i, 0.0] for i in range(6)])
    tr.update(0.0, (0.0, 0.0, 0.0), posts)
    assert len(tr.tracks) == 3
    tr.update(0.1, (0.0, 0.0, 0.0), np.zeros((0, 2)))
    assert len(tr.tracks) == 3
    tr.update(0.35, (0.0, 0.0, 0.0), np.zeros((0, 2)))
    assert tr.tracks == []


def test_structure_is_never_tracked():
    """A cluster wider than max_extent (a wall) births no track and gets no velocity."""
    wall = np.column_stack((np.full(12, 0.5), np.linspace(-0.5, 0.5, 12)))
    tr = Tracker()
    for k in range(40):
        vel = tr.update(0.05 * k, (0.0, 0.05 * k, 0.0), wall - [0.0, 0.05 * k])
        assert not vel.any()
    assert tr.tracks == []


def test_clusters_link_transitively():
    """Single linkage: a chain of close points is one cluster, a far point another."""
    pts = np.array([[0.0, 0.0], [0.15, 0.0], [0.3, 0.0], [1.0, 0.0]])
    assert clusters(pts, 0.2).tolist() == [0, 0, 0, 1]


def test_viewpoint_velocity_of_a_wall_alongside():
    """A wall parallel to the robot's motion slides with the robot (every hypothesis)."""
    wall = np.array([[0.3, 0.4], [0.5, 0.4], [0.7, 0.4]])
    views = viewpoint_velocity(wall, np.zeros(2), np.array([0.3, 0.0]), 0.0)
    assert np.allclose(views, [[0.3, 0.0]] * 3)


def test_hull_distance_is_zero_inside_and_metric_outside():
    """Inside the hull of the hypotheses 0; outside the squared whitened distance."""
    hyp = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    assert hull_distance(np.array([0.2, 0.2]), np.eye(2), hyp) == 0.0
    assert hull_distance(np.array([0.0, -2.0]), np.eye(2), hyp) == pytest.approx(4.0)
    assert hull_distance(np.array([0.0, -2.0]), 4 * np.eye(2), hyp) == pytest.approx(1.0)


@pytest.mark.parametrize("kw", [{"link": 0.0}, {"accel": -1.0}, {"confirm": 0},
                                {"band": (0.5, 0.2)}, {"max_tracks": 1.5}])
def test_bad_tracker_parameter_names_it(kw):
    """An out-of-range tracker parameter is a ConfigError naming it."""
    with pytest.raises(ConfigError, match="tracking." + next(iter(kw))):
        Tracker(**kw)


def test_ranges_must_match_the_points():
    """A scan whose finite ranges are not the points is refused, naming ``ranges``."""
    with pytest.raises(ConfigError, match="ranges"):
        Tracker().update(0.0, (0.0, 0.0, 0.0), np.array([[0.5, 0.0]]), np.array([np.inf] * 3))


# ----------------------------------------------------------------------------- stages
def test_stages_keep_velocities_row_for_row():
    """Tracking sets one velocity per reading; memory appends zeros; decimation keeps rows."""
    angles = np.linspace(-0.5, 0.5, 5)
    ranges = np.array([0.4, 0.41, np.inf, 0.6, 0.62])
    hit = np.isfinite(ranges)
    pts = np.column_stack((ranges[hit] * np.cos(angles[hit]), ranges[hit] * np.sin(angles[hit])))
    origin = (0.0, 0.0, 0.0)
    p = Perception(0.0, origin, origin, pts, (2.0, 0.0), angles, ranges)
    mem = ObstacleMemory()
    q = TrackingStage(Tracker())(p)
    assert q.velocities is not None and q.velocities.shape == pts.shape
    q = ObstacleMemoryStage(mem)(q)
    q = ObstacleMemoryStage(mem)(Perception(0.05, origin, origin, pts, (2.0, 0.0), angles,
                                            ranges, velocities=np.ones_like(pts)))
    assert q.velocities is not None and q.velocities.shape == q.points.shape
    assert np.array_equal(q.velocities[:4], np.ones((4, 2))) and not q.velocities[4:].any()
    d = Decimation(0.05)(q)
    assert d.velocities is not None and d.velocities.shape == d.points.shape


# ----------------------------------------------------------------------------- scenarios
@pytest.mark.parametrize("name", ["crossing", "head_on"])
def test_moving_scenarios_are_in_the_suite_and_slower_than_the_robot(name):
    """The two moving scenarios load, are suite-tagged, and every obstacle is slower (0.3 m/s)."""
    scn = load_scenario(name)
    assert name in list_scenarios(tag="suite") and scn.moving
    for mo in scn.moving:
        origin = mo.shape.reference()
        for t in np.arange(0.0, 60.0, 0.5):
            d = np.hypot(*(mo.motion.position(origin, t + 0.01) - mo.motion.position(origin, t)))
            assert d / 0.01 < 0.3


@pytest.mark.parametrize("name", ["crossing", "head_on"])
def test_moving_scenarios_run_with_tracking(name):
    """A short episode of each runs, with the tracker on (moving obstacles)."""
    from mobo import simulate

    ep = simulate(name, method="iwgp", solver="grid", record=False, time_limit=2.0)
    assert ep.options["tracking"] is not None and ep.command.shape[0] > 0


def test_static_scenario_runs_without_tracking():
    """A scenario without moving obstacles has no tracker (its episodes stay as they were)."""
    from mobo import simulate

    ep = simulate("paper_fig6", method="iwgp", solver="grid", record=False, time_limit=0.5)
    assert ep.options["tracking"] is None
