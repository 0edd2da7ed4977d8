"""Tests of the short-term obstacle memory (mobo.sim.memory) and its use in the closed loop."""

from __future__ import annotations

import math

import numpy as np
import pymunk
import pytest

from mobo.exceptions import ConfigError
from mobo.sim.memory import ObstacleMemory
from mobo.sim.sensors import InfraredSensor, to_frame


def test_points_are_reexpressed_in_the_current_frame() -> None:
    """A stored return is the same world point seen from a later robot pose."""
    mem = ObstacleMemory()
    mem.update(0.0, (0.0, 0.0, 0.0), np.array([0.0]), np.array([0.5]))
    pose = (0.2, 0.1, math.pi / 2)
    got = mem.points(pose)
    want = to_frame(np.array([[0.5, 0.0]]), pose)
    np.testing.assert_allclose(got, want, atol=1e-12)
    np.testing.assert_allclose(got, [[-0.1, -0.3]], atol=1e-12)


def test_sensor_heading_rotates_the_stored_point() -> None:
    """A ray at +90 deg from a sensor looking along +y stores the point at -x."""
    mem = ObstacleMemory()
    mem.update(0.0, (1.0, 1.0, math.pi / 2), np.array([math.pi / 2]), np.array([0.4]))
    np.testing.assert_allclose(mem.world_points, [[0.6, 1.0]], atol=1e-12)


def test_old_points_are_forgotten_after_duration() -> None:
    """Points older than ``duration`` are dropped at the next update."""
    mem2 = ObstacleMemory(duration=1.0, clear_width=0.0)
    mem2.update(0.0, (0.0, 0.0, 0.0), np.array([0.0]), np.array([0.5]))
    mem2.update(0.9, (0.0, 0.0, 0.0), np.array([1.0]), np.array([np.inf]))
    assert len(mem2) == 1
    mem2.update(1.1, (0.0, 0.0, 0.0), np.array([1.0]), np.array([np.inf]))
    assert len(mem2) == 0


def test_far_returns_are_not_stored() -> None:
    """Returns beyond ``max_range`` (noisy) and misses are not stored."""
    mem = ObstacleMemory(max_range=0.5)
    mem.update(0.0, (0.0, 0.0, 0.0), np.array([-0.1, 0.0, 0.1]),
               np.array([0.4, 0.7, np.inf]))
    assert len(mem) == 1


def test_a_ray_through_a_stored_point_clears_it() -> None:
    """A ray that passes the stored point and returns well beyond it forgets the point."""
    mem = ObstacleMemory()
    mem.update(0.0, (0.0, 0.0, 0.0), np.array([0.0]), np.array([0.3]))
    mem.update(0.05, (0.0, 0.0, 0.0), np.array([0.0]), np.array([0.55]))
    np.testing.assert_allclose(mem.world_points, [[0.55, 0.0]], atol=1e-12)
    # a ray 10 cm aside does not clear it
    mem.update(0.1, (0.0, 0.1, 0.0), np.array([0.0]), np.array([np.inf]))
    assert len(mem) == 1


def test_clear_votes_needs_rays_of_that_many_updates() -> None:
    """With clear_votes=2 one grazing update keeps a stored point; a second update clears it."""
    grazing = (np.array([0.0]), np.array([np.inf]))   # passes 5 mm from the point, sees nothing
    for votes, kept_after_one in ((1, 0), (2, 1)):
        mem = ObstacleMemory(clear_width=0.01, clear_votes=votes, keep_radius=10.0)
        mem.update(0.0, (0.0, 0.0, 0.0), np.array([math.pi / 2]), np.array([0.3]))  # (0, 0.3)
        mem.update(0.1, (-0.3, 0.295, 0.0), *grazing)
        assert len(mem) == kept_after_one
        mem.update(0.2, (-0.3, 0.295, 0.0), *grazing)
        assert len(mem) == 0


def test_votes_by_returns_clears_a_single_return_at_once() -> None:
    """votes_by_returns: a point returned once goes with one grazing update; returned twice, two."""
    grazing = (np.array([0.0]), np.array([np.inf]))   # passes 5 mm from the point, sees nothing
    up = (np.array([math.pi / 2]), np.array([0.3]))   # a return at (0, 0.3)
    for returns, kept_after_one in ((1, 0), (2, 1), (3, 1)):
        mem = ObstacleMemory(clear_width=0.01, clear_votes=2, votes_by_returns=True,
                             keep_radius=10.0)
        for k in range(returns):  # the same cell returned by `returns` updates
            mem.update(0.01 * k, (0.0, 0.001 * k, 0.0), *up)
        assert len(mem) == 1 and mem._returns.tolist() == [returns]
        mem.update(0.1, (-0.3, 0.295, 0.0), *grazing)
        assert len(mem) == kept_after_one
        mem.update(0.2, (-0.3, 0.295, 0.0), *grazing)
        assert len(mem) == 0


def test_returns_count_updates_not_rays() -> None:
    """Two rays of one scan into one cell count one return; other cells keep their own counts."""
    mem = ObstacleMemory(cell=0.05, clear_width=0.0, keep_radius=10.0)
    two_rays = (np.array([0.0, 0.01]), np.array([0.51, 0.51]))  # both in the cell at x 0.5
    mem.update(0.0, (0.0, 0.0, 0.0), *two_rays)
    assert mem._returns.tolist() == [1]
    mem.update(0.05, (0.0, 0.0, 0.0), np.array([0.0, 1.0]), np.array([0.52, 0.4]))
    assert sorted(mem._returns.tolist()) == [1, 2]
    mem.forget_within(0.52, 0.0, 0.01)
    assert mem._returns.tolist() == [1] and len(mem) == 1


def test_one_point_per_cell_newest_wins() -> None:
    """Two returns in one cell keep only the newer one."""
    mem = ObstacleMemory(cell=0.05, clear_width=0.0)
    mem.update(0.0, (0.0, 0.0, 0.0), np.array([0.0]), np.array([0.51]))
    mem.update(0.05, (0.0, 0.0, 0.0), np.array([0.0]), np.array([0.52]))
    np.testing.assert_allclose(mem.world_points, [[0.52, 0.0]], atol=1e-12)
    assert mem.points((0, 0, 0), before=0.05).shape == (0, 2)


def test_max_points_keeps_the_newest() -> None:
    """With more points than ``max_points`` the oldest go first."""
    mem = ObstacleMemory(max_points=3, clear_width=0.0, keep_radius=10.0)
    for k in range(5):
        mem.update(0.01 * k, (0.0, 0.1 * k, 0.0), np.array([0.0]), np.array([0.4]))
    np.testing.assert_allclose(mem.world_points[:, 1], [0.2, 0.3, 0.4], atol=1e-12)


def test_time_going_backwards_is_refused() -> None:
    """An update older than the last one raises ConfigError naming t."""
    mem = ObstacleMemory()
    mem.update(1.0, (0.0, 0.0, 0.0), np.array([0.0]), np.array([0.4]))
    with pytest.raises(ConfigError, match="^t:"):
        mem.update(0.5, (0.0, 0.0, 0.0), np.array([0.0]), np.array([0.4]))


@pytest.mark.parametrize(("field", "value"), [
    ("duration", 0.0), ("cell", -1.0), ("max_range", math.inf), ("keep_radius", "1"),
    ("clear_width", -0.1), ("max_points", 0), ("max_points", 2.5), ("clear_votes", 0),
    ("clear_votes", 2.0), ("clear_votes", True), ("votes_by_returns", 1),
])
def test_bad_parameters_name_the_field(field: str, value: object) -> None:
    """Every bad parameter raises ConfigError naming memory.<field>."""
    with pytest.raises(ConfigError, match=f"^memory.{field}:"):
        ObstacleMemory(**{field: value})  # type: ignore[arg-type]


def test_mismatched_ranges_are_refused() -> None:
    """One range per angle is required."""
    with pytest.raises(ConfigError, match="^ranges:"):
        ObstacleMemory().update(0.0, (0.0, 0.0, 0.0), np.zeros(3), np.zeros(2))


def test_scan_and_to_points_equal_read() -> None:
    """scan() followed by to_points() gives read()'s points for the same seed."""
    space = pymunk.Space()
    wall = pymunk.Segment(space.static_body, (0.5, -1.0), (0.5, 1.0), 0.0)
    space.add(wall)
    a = InfraredSensor(n_rays=15, fov=math.radians(120), seed=3)
    b = InfraredSensor(n_rays=15, fov=math.radians(120), seed=3)
    pose = (0.0, 0.0, 0.2)
    frame = (-0.1, 0.0, 0.1)
    for _ in range(3):
        r = a.scan(space, pose)
        np.testing.assert_array_equal(a.to_points(r, pose, frame), b.read(space, pose, frame))


def test_simulate_memory_is_deterministic_and_recorded() -> None:
    """With memory the same seed gives the same episode; the options record the memory."""
    from mobo.sim.loop import simulate

    kw = dict(method="iwgp", plant="cylinder", seed=1, solver="grid", record=False,
              time_limit=4.0, memory={"duration": 2.0})
    a = simulate("corridor", **kw)
    b = simulate("corridor", **kw)
    np.testing.assert_array_equal(a.pose, b.pose)
    assert a.options["memory"]["duration"] == 2.0
    off = simulate("corridor", **{**kw, "memory": False})
    assert off.options["memory"] is None
    assert a.n_points.sum() >= off.n_points.sum()


def test_simulate_rejects_a_bad_memory() -> None:
    """A bad memory argument raises ConfigError naming memory."""
    from mobo.sim.loop import simulate

    with pytest.raises(ConfigError, match="^memory"):
        simulate("corridor", plant="cylinder", solver="grid", time_limit=0.1, memory="yes")
    with pytest.raises(ConfigError, match="^memory"):
        simulate("corridor", plant="cylinder", solver="grid", time_limit=0.1,
                 memory={"durration": 1.0})
