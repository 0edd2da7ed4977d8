"""The trailing body's envelope (mobo.control.body): geometry, sweep, the filter, the plant."""

import math

import numpy as np
import pymunk
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mobo.control.body import SPACING, body_admits, body_path, envelope
from mobo.control.safety import SafetyFilter, stopping_distance
from mobo.control.trail import Trail
from mobo.exceptions import ConfigError
from mobo.sim.plants.snake import BODY_WIDTHS, SnakePlant
from mobo.types import RobotSpec, TrailingBody

BODY = TrailingBody((0.12, 0.14, 0.2), 0.1)


def _straight_corridor(length=2.0):
    """A trail recorded along a straight forward drive ending at the robot."""
    trail = Trail()
    for _ in range(int(length / 0.01)):
        trail.advance(0.2, 0.0, 0.05)
    return trail.corridor()


def test_widths_are_made_non_decreasing_and_bad_input_names_the_field():
    """Widths become non-decreasing toward the tail; a bad width or step names its field."""
    assert TrailingBody((0.2, 0.1, 0.3), 0.1).widths == (0.2, 0.2, 0.3)
    with pytest.raises(ConfigError, match="body.widths"):
        TrailingBody((0.1, -0.1), 0.1)
    with pytest.raises(ConfigError, match="body.step"):
        TrailingBody((0.1,), 0.0)
    with pytest.raises(ConfigError, match="body"):
        RobotSpec(0.1, 0.3, 1.0, 0.5, 3.0, body={"widths": [0.1]})
    spec = RobotSpec(0.1, 0.3, 1.0, 0.5, 3.0, body={"widths": [0.1, 0.2], "step": 0.1})
    assert spec.body == TrailingBody((0.1, 0.2), 0.1)


def test_body_path_follows_the_trail_then_goes_straight_on():
    """The body's path starts at the robot, follows the trail back and is ``length`` long."""
    p = body_path(np.zeros((0, 2)), 0.3)
    assert np.allclose(p[0], 0) and np.allclose(p[-1], (-0.3, 0))
    bent = np.array([[-0.1, -0.5], [-0.1, 0.0], [0.0, 0.0]])  # came up from below, turned
    p = body_path(bent, 0.8)
    seg = np.diff(p, axis=0)
    assert math.isclose(float(np.hypot(seg[:, 0], seg[:, 1]).sum()), 0.8, abs_tol=1e-9)
    assert np.allclose(p[-1], (-0.1, -0.7))  # straight on along the trail's oldest chord
    assert float(np.hypot(seg[:, 0], seg[:, 1]).max()) <= SPACING + 1e-12


def test_free_advance_of_a_point_beside_a_straight_body():
    """A point 0.15 m beside the trail is reached exactly at its free advance; 0 inside, inf far.

    At the free advance some stretch slid back by it is as wide as the point is far.
    """
    env = envelope(BODY, _straight_corridor())
    pts = np.array([[-0.05, 0.15], [-0.05, 0.11], [-0.05, 0.5]])
    free = env.free(pts)
    assert 0.0 < free[0] < 0.2 and free[1] == 0.0 and np.isinf(free[2])
    d, far = env.distances(pts[:1])
    assert (d[0] <= env.width_at(far + free[0]) + 1e-12).any()


@settings(max_examples=60, deadline=None)
@given(st.floats(-1.2, 0.2), st.floats(0.0, 0.35), st.floats(0.0, 0.5))
def test_free_advance_matches_a_brute_force_slide(px, py, s):
    """Before its free advance a point stays outside every stretch slid back along the trail."""
    env = envelope(BODY, _straight_corridor())
    p = np.array([[px, py]])
    free = float(env.free(p)[0])
    if free == 0.0 or s >= free:
        return
    # slide the body back by s along the straight trail: stretch at b covers x in [-b-step, -b]
    d, far = env.distances(p)
    assert (d[0] > env.width_at(far + s) - 1e-12).all()


def test_filter_refuses_a_stop_beyond_the_free_advance_and_exempts_points_inside():
    """The filter with ``spec.body`` keeps forward stops within the free advance."""
    spec = RobotSpec(0.1, 0.3, 1.0, 0.5, 3.0, body=BODY)
    corridor = _straight_corridor()
    pts = np.array([[-0.05, 0.15]])
    free = float(envelope(BODY, corridor).free(pts)[0])
    v = np.array([0.05, 0.3, 0.0, -0.05])
    stop = stopping_distance(v, spec)
    assert stop[1] > free
    ok = body_admits(BODY, corridor, pts, v, stop)
    assert ok.tolist() == [bool(stop[0] <= free), False, True, True]
    filt = SafetyFilter(spec)
    assert not bool(filt.safe([0.3], [0.0], pts, corridor=corridor)[0])
    inside = np.array([[-0.05, 0.11]])  # inside the envelope now: exempt
    assert bool(filt.safe([0.3], [0.0], inside, corridor=corridor)[0])


def test_the_snake_plant_stays_in_its_shipped_envelope():
    """In an open-loop rollout of the snake (random commands) its joints stay in the envelope.

    The envelope is built as the controller builds it: from the head's recorded forward path
    (the plant's pose each period) and the shipped widths less the links' half-width.
    """
    rng = np.random.default_rng(424242)
    body = TrailingBody(tuple(w - 0.025 for w in BODY_WIDTHS), 0.1)
    space = pymunk.Space()
    plant = SnakePlant(space, (0.0, 0.0, 0.0), frame="head", radius=0.18)
    trail = Trail(spacing=0.02, length=3.0)
    trail.reset(plant.pose())
    cmds = [(rng.uniform(0.05, 0.27), rng.uniform(-0.69, 0.69)) for _ in range(20)]
    worst = -np.inf
    for k in range(int(20 / 0.05)):
        plant.apply(*cmds[int(k * 0.05)])
        for _ in range(10):
            plant.substep(0.005)
            space.step(0.005)
        trail.move_to(plant.pose(), forward=True)
        if trail.travelled < 2.0 * body.length:  # until the start layout has left the trail
            continue
        env = envelope(body, trail.corridor())
        joints = np.asarray(plant.joint_points())
        x, y, th = plant.pose()
        c, s_ = math.cos(th), math.sin(th)
        local = np.column_stack((c * (joints[:, 0] - x) + s_ * (joints[:, 1] - y),
                                 -s_ * (joints[:, 0] - x) + c * (joints[:, 1] - y)))
        d, far = env.distances(local)
        worst = max(worst, float((d.min(axis=1) - body.widths[-1]).max()))
        assert env.inside(local).all(), f"a joint left the envelope at t = {k * 0.05:.2f} s"
    assert worst < 0


def test_seen_points_outlive_the_observation_in_the_trail_frame():
    """A point given once stays at its place as the robot moves on; one per cell; bounded."""
    from mobo.control.body import SeenPoints

    seen = SeenPoints(cell=0.03, keep=1.0, max_points=5)
    c = _straight_corridor()
    out = seen.remember(c, np.array([[0.2, 0.3], [0.201, 0.301]]), (0.0, 0.0, 0.0), (0, 0), 0)
    assert out.seen.shape == (1, 2) and np.allclose(out.seen, (0.2, 0.3))
    out = seen.remember(c, np.zeros((0, 2)), (0.5, 0.0, 0.0), (0, 0), 0)
    assert np.allclose(out.seen, (-0.3, 0.3))  # the robot moved 0.5 m ahead
    out = seen.remember(c, np.zeros((0, 2)), (1.5, 0.0, 0.0), (0, 0), 0)
    assert out.seen.shape == (0, 2)  # beyond keep
    many = np.column_stack((np.linspace(0.1, 0.9, 20), np.zeros(20)))
    assert seen.remember(c, many, (0.0, 0.0, 0.0), (0, 0), 0).seen.shape == (5, 2)


def test_a_controller_with_a_body_stops_before_its_tail_reaches_a_remembered_post():
    """A post seen ahead, passed by the head, later blocks a forward command as the tail nears."""
    from mobo.control.controller import Controller
    from mobo.types import Observation

    body = TrailingBody((0.12,) * 5 + (0.3,) * 5, 0.1)
    spec = RobotSpec(0.1, 0.3, 1.0, 0.5, 3.0, v_min=-0.2, body=body)
    free_spec = RobotSpec(0.1, 0.3, 1.0, 0.5, 3.0, v_min=-0.2)
    post = np.array([1.2, 0.25])  # world; 0.25 m beside the straight path
    cmds = {}
    for name, s in (("body", spec), ("disc", free_spec)):
        ctrl = Controller(s, "weighted", "grid", budget=None)
        x, out, v = 0.0, [], 0.0
        for _ in range(200):
            rel = post - (x, 0.0)
            pts = rel[None, :] if 0.0 < rel[0] < 0.8 else np.zeros((0, 2))
            cmd = ctrl.step(Observation(pts, (5.0 - x, 0.0), v=v, omega=0.0,
                                        pose=(x, 0.0, 0.0)))
            out.append(cmd.v)
            v = cmd.v
            x += max(cmd.v, 0.0) * s.period
        cmds[name] = (x, out)
    assert cmds["disc"][0] > cmds["body"][0]  # the disc drives on past the post
    assert 1.4 < cmds["body"][0] < 1.6  # stopped as the 0.3 m stretch (0.5 m back) nears it
