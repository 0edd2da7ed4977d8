"""Regression tests of the remaining static contacts (issue 12, docs/results.md).

Two mechanisms let the robot touch walls it had seen (solvers/classify_contacts.py on 40
training worlds): a noisy long reading erased a real wall point from the obstacle memory, and
remembered points projected out of the body each period moved with the robot, so a wall read
"1.5 cm away" however close it was. Each test builds the situation and checks that it no longer
touches (and, where cheap, that the old rule did).
"""

from __future__ import annotations

import dataclasses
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
    ring_exit,
    run_stages,
)
from mobo.types import Observation, RobotSpec

SPEC = RobotSpec(radius=0.08, v_max=0.3, omega_max=1.5, accel_max=0.5, alpha_max=3.0,
                 period=0.05)
ANGLES = np.radians(np.linspace(-60.0, 60.0, 15))


def _memory() -> ObstacleMemory:
    """The suite presets' memory with the infrared sensor's noise (as the closed loop sets)."""
    mem = ObstacleMemory(**get_preset("cylinder").memory)
    mem.noise = InfraredSensor(n_rays=15, fov=math.radians(120.0), seed=0).sigma_at
    return mem


def _two_long_readings(mem: ObstacleMemory, near: float, far: float) -> None:
    """A return at ``near`` ahead, then two updates whose ray returns ``far`` (two votes)."""
    mem.update(0.0, (0.0, 0.0, 0.0), np.array([0.0]), np.array([near]))
    for t in (0.05, 0.10):
        mem.update(t, (0.0, 0.0, 0.0), np.array([0.0]), np.array([far]))


def test_noisy_long_reading_does_not_erase_a_wall_point() -> None:
    """A wall point 8 cm ahead survives rays returning 11 cm beyond it (about 1 sigma there)."""
    mem = _memory()
    _two_long_readings(mem, 0.08, 0.19)
    assert np.hypot(*(mem.world_points - [0.08, 0.0]).T).min() < 1e-12
    fixed = ObstacleMemory(**{**get_preset("cylinder").memory, "clear_sigmas": 0.0})
    _two_long_readings(fixed, 0.08, 0.19)
    assert not (np.hypot(*(fixed.world_points - [0.08, 0.0]).T) < 1e-9).any()


def test_free_space_still_clears_a_spurious_point() -> None:
    """A short spurious reading in the open is erased by the presets' two votes of far rays."""
    mem = _memory()
    assert mem.clear_votes == 2
    mem.update(0.0, (0.0, 0.0, 0.0), np.array([0.0]), np.array([0.10]))
    mem.update(0.05, (0.0, 0.0, 0.0), np.array([0.0]), np.array([0.45]))
    assert (np.hypot(*(mem.world_points - [0.10, 0.0]).T) < 1e-9).any()  # one vote: kept
    mem.update(0.10, (0.0, 0.0, 0.0), np.array([0.0]), np.array([0.45]))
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
@given(st.floats(-0.05, 0.05), st.floats(-0.05, 0.05), st.floats(-math.pi, math.pi))
def test_ring_exit_is_on_the_ring(ox: float, oy: float, th: float) -> None:
    """Each ray from a sensor inside the ring leaves it at exactly the ring's distance."""
    d = 0.095
    r0 = ring_exit(ANGLES, (ox, oy, th), (0.0, 0.0, 0.3), d)
    a = th + ANGLES
    pts = np.column_stack((ox + r0 * np.cos(a), oy + r0 * np.sin(a)))
    assert (r0 > 0).all()
    np.testing.assert_allclose(np.hypot(pts[:, 0], pts[:, 1]), d, atol=1e-9)
    assert (ring_exit(ANGLES, (0.2, 0.0, th), (0.0, 0.0, 0.3), d) == 0).all()


def _creep(stages: list, steps: int = 120) -> float:
    """Drive at a wall seen exactly while 6 cm or more away, whose readings are 0 nearer.

    A kinematic loop (x += v T, the commanded speed exactly) starting 10 cm from a wall
    across the path at 5 cm/s, as in the recorded cave contact: beyond 6 cm of clearance the
    15 rays return the exact range, nearer every reading is 0 (the infrared noise there is
    ~10 cm). The stages make the controller's points; returns the least true clearance [m].
    """
    ctrl = Controller(SPEC, "weighted", "grid", safety_margin=0.01, budget=None)
    wall = SPEC.radius + 0.10
    x, v, least = 0.0, 0.05, math.inf
    for k in range(steps):
        pose = (x, 0.0, 0.0)
        clear = wall - x - SPEC.radius
        ranges = (wall - x) / np.cos(ANGLES) if clear > 0.06 else np.zeros(ANGLES.size)
        ranges = np.where(ranges <= 0.8, ranges, np.inf)
        hit = np.isfinite(ranges)
        pts = np.column_stack((ranges[hit] * np.cos(ANGLES[hit]),
                               ranges[hit] * np.sin(ANGLES[hit])))
        p = Perception(k * SPEC.period, pose, pose, pts, (3.0, 0.0), ANGLES, ranges,
                       sensed=int(hit.sum()))
        p = run_stages(stages, p)
        cmd = ctrl.step(Observation(p.points, (3.0 - x, 0.0), v, 0.0))
        v = cmd.v
        x += v * SPEC.period
        least = min(least, wall - x - SPEC.radius)
    return least


def test_projecting_remembered_points_creeps_into_the_wall() -> None:
    """The old pipeline (memory, then every point projected each period) touches."""
    old = [ObstacleMemoryStage(_memory()), InsideProjection(SPEC.radius + INSIDE_MARGIN)]
    assert _creep(old) <= 0.0


def test_remembered_points_stay_put_and_stop_the_robot() -> None:
    """The loop's stages (fresh readings projected, memory points kept) stop short of it."""
    stages = build_stages(get_preset("cylinder"), SPEC.radius, _memory(), None, INSIDE_MARGIN)
    assert [type(s).__name__ for s in stages] == ["InsideProjection", "ObstacleMemoryStage"]
    assert _creep(stages) > 0.0


def test_returns_inside_the_ring_are_not_stored_but_still_projected() -> None:
    """A return inside the projection ring is projected for this period only, never stored."""
    stages = build_stages(get_preset("cylinder"), SPEC.radius, _memory(), None, INSIDE_MARGIN)
    angles, ranges = np.array([0.0, 0.3]), np.array([0.05, 0.3])
    pts = np.column_stack((ranges * np.cos(angles), ranges * np.sin(angles)))
    pose = (0.0, 0.0, 0.0)
    out = run_stages(stages, Perception(0.0, pose, pose, pts, (1.0, 0.0), angles, ranges, 2))
    assert math.isclose(float(np.hypot(*out.points[0])), SPEC.radius + INSIDE_MARGIN)
    stage = stages[1]
    assert isinstance(stage, ObstacleMemoryStage)
    mem = stage.memory
    np.testing.assert_allclose(mem.world_points, pts[1:], atol=1e-12)


def test_points_inside_the_body_are_forgotten() -> None:
    """A remembered point deeper than body_slack inside the disc goes; one outside stays."""
    mem = _memory()
    stage = ObstacleMemoryStage(mem, None, SPEC.radius)
    mem.update(0.0, (0.0, 0.0, 0.0), np.array([0.0, 0.5]), np.array([0.3, 0.3]))
    pose = (0.25, 0.0, 0.0)  # the first point is now 5 cm inside the disc
    p = Perception(0.05, pose, pose, np.zeros((0, 2)), (1.0, 0.0), np.array([3.0]),
                   np.array([np.inf]))
    out = stage(p)
    assert len(mem) == 1 and out.points.shape == (1, 2)
    keep = ObstacleMemory(**{**get_preset("snake").memory})
    ObstacleMemoryStage(keep, None, SPEC.radius)(dataclasses.replace(p, t=0.0, pose=(0, 0, 0)))
    keep.update(0.0, (0.0, 0.0, 0.0), np.array([0.0]), np.array([0.3]))
    ObstacleMemoryStage(keep, None, SPEC.radius)(p)
    assert len(keep) == 1
