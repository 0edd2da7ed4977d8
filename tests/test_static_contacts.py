"""Regression tests of the remaining static contacts (issue 12, docs/results.md).

Two mechanisms let the robot touch walls it had seen (solvers/classify_contacts.py on 40
training worlds): a noisy long reading erased a real wall point from the obstacle memory, and
readings projected out of the body each period moved with the robot, so a wall read "1.5 cm
away" however close it was. Each test builds the situation and checks that it no longer
touches (and, where cheap, that the old rule did).
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from mobo.control.controller import Controller
from mobo.sim.loop import build_stages
from mobo.sim.memory import ObstacleMemory
from mobo.sim.presets import INSIDE_MARGIN, get_preset
from mobo.sim.sensors import InfraredSensor
from mobo.sim.stages import (
    InsideProjection,
    ObstacleMemoryStage,
    Perception,
    ScanProjection,
    project_scan,
    run_stages,
)
from mobo.types import Observation, RobotSpec, to_frame

SPEC = RobotSpec(radius=0.08, v_max=0.3, omega_max=1.5, accel_max=0.5, alpha_max=3.0,
                 period=0.05)
ANGLES = np.radians(np.linspace(-60.0, 60.0, 15))


def _memory() -> ObstacleMemory:
    """The suite presets' memory with the infrared sensor's noise (as the closed loop sets)."""
    mem = ObstacleMemory(**get_preset("cylinder").memory)
    mem.noise = InfraredSensor(n_rays=15, fov=math.radians(120.0), seed=0).sigma_at
    return mem


def test_noisy_long_reading_does_not_erase_a_wall_point() -> None:
    """A wall point 8 cm ahead survives a ray returning 11 cm beyond it (about 1 sigma there)."""
    mem = _memory()
    mem.update(0.0, (0.0, 0.0, 0.0), np.array([0.0]), np.array([0.08]))
    mem.update(0.05, (0.0, 0.0, 0.0), np.array([0.0]), np.array([0.19]))
    assert np.hypot(*(mem.world_points - [0.08, 0.0]).T).min() < 1e-12
    fixed = ObstacleMemory(**{**get_preset("cylinder").memory, "clear_sigmas": 0.0})
    fixed.update(0.0, (0.0, 0.0, 0.0), np.array([0.0]), np.array([0.08]))
    fixed.update(0.05, (0.0, 0.0, 0.0), np.array([0.0]), np.array([0.19]))
    assert not (np.hypot(*(fixed.world_points - [0.08, 0.0]).T) < 1e-9).any()


def test_free_space_still_clears_a_spurious_point() -> None:
    """A short spurious reading in the open is erased by a ray returning far beyond it."""
    mem = _memory()
    mem.update(0.0, (0.0, 0.0, 0.0), np.array([0.0]), np.array([0.10]))
    mem.update(0.05, (0.0, 0.0, 0.0), np.array([0.0]), np.array([0.45]))
    assert not (np.hypot(*(mem.world_points - [0.10, 0.0]).T) < 1e-9).any()


def test_clearance_margin_is_k_sigma_or_the_fixed_margin() -> None:
    """The clearing margin is max(clear_margin, clear_sigmas * sigma(range))."""
    mem = _memory()
    assert mem.noise is not None
    along = np.array([0.05, 0.3, 0.7])
    want = np.maximum(0.10, 2.0 * mem.noise(along))
    np.testing.assert_array_equal(mem.clearance_margin(along), want)
    assert ObstacleMemory().clearance_margin(along).tolist() == [0.10, 0.10, 0.10]


@settings(max_examples=200, deadline=None)
@given(st.floats(-0.05, 0.05), st.floats(-0.05, 0.05), st.floats(-math.pi, math.pi),
       st.lists(st.floats(0.0, 0.8), min_size=15, max_size=15))
def test_projected_scan_points_lie_on_or_outside_the_ring(ox: float, oy: float, th: float,
                                                         ranges: list[float]) -> None:
    """Every projected return is at least the ring's distance from the centre; longer ones keep."""
    d = 0.095
    centre = (0.0, 0.0, 0.3)
    sensor = (ox, oy, th)
    r = np.array(ranges)
    got = project_scan(ANGLES, r, sensor, centre, d)
    a = th + ANGLES
    pts = np.column_stack((ox + got * np.cos(a), oy + got * np.sin(a)))
    assert (np.hypot(pts[:, 0], pts[:, 1]) >= d - 1e-9).all()
    moved = got != r
    assert (got[~moved] == r[~moved]).all()
    np.testing.assert_allclose(np.hypot(pts[moved, 0], pts[moved, 1]), d, atol=1e-9)


def _creep(stages: list, steps: int = 120) -> float:
    """Drive head-on at a wall 6 cm ahead whose every reading is 0 (short-range noise).

    A kinematic loop (x += v T, the commanded speed exactly) starting at 5 cm/s, as in the
    recorded cave contact: each period the 15 rays return range 0, the stages make the
    controller's points, the controller steps. Returns the smallest true clearance to the
    wall [m].
    """
    ctrl = Controller(SPEC, "weighted", "grid", safety_margin=0.01, budget=None)
    wall = SPEC.radius + 0.06
    x, v, least = 0.0, 0.05, math.inf
    for k in range(steps):
        pose = (x, 0.0, 0.0)
        ranges = np.zeros(ANGLES.size)
        p = Perception(k * SPEC.period, pose, pose, np.zeros((ANGLES.size, 2)), (3.0, 0.0),
                       ANGLES, ranges, sensed=ANGLES.size)
        p = run_stages(stages, p)
        cmd = ctrl.step(Observation(p.points, (3.0 - x, 0.0), v, 0.0))
        v = cmd.v
        x += v * math.cos(0.0) * SPEC.period
        least = min(least, wall - x - SPEC.radius)
    return least


def test_projection_that_moves_with_the_robot_creeps_into_the_wall() -> None:
    """The old pipeline (memory, then points projected every period) touches: the mechanism."""
    mem = _memory()
    old = [ObstacleMemoryStage(mem), InsideProjection(SPEC.radius + INSIDE_MARGIN)]
    assert _creep(old) <= 0.0


def test_projected_scan_stored_in_memory_stops_short_of_the_wall() -> None:
    """The loop's stages (scan projected, then remembered where projected) never touch."""
    stages = build_stages(get_preset("cylinder"), SPEC.radius, _memory(), None, INSIDE_MARGIN)
    assert [type(s).__name__ for s in stages] == ["ScanProjection", "ObstacleMemoryStage"]
    assert _creep(stages) > 0.0


def test_scan_projection_rebuilds_points_in_the_robot_frame() -> None:
    """The rebuilt points are the projected returns in the robot frame, misses dropped."""
    pose = (1.0, 2.0, 0.5)
    sensor = (1.0 + 0.03 * math.cos(0.5), 2.0 + 0.03 * math.sin(0.5), 0.5)
    angles = np.array([-0.5, 0.0, 0.5])
    ranges = np.array([0.01, np.inf, 0.3])
    p = Perception(0.0, pose, sensor, np.zeros((2, 2)), (0.0, 0.0), angles, ranges, sensed=2)
    out = ScanProjection(0.1)(p)
    assert out.ranges is not None and np.isinf(out.ranges[1]) and out.ranges[2] == 0.3
    a = 0.5 + angles[[0, 2]]
    world = np.column_stack((sensor[0] + out.ranges[[0, 2]] * np.cos(a),
                             sensor[1] + out.ranges[[0, 2]] * np.sin(a)))
    np.testing.assert_allclose(out.points, to_frame(world, pose), atol=1e-12)
    assert math.isclose(float(np.hypot(*out.points[0])), 0.1, abs_tol=1e-12)
