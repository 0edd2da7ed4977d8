"""The observation stages of the closed loop, each on its own (mobo.sim.stages)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mobo.sim.guide import CostToGo
from mobo.sim.loop import build_stages, simulate
from mobo.sim.memory import ObstacleMemory
from mobo.sim.presets import get_preset
from mobo.sim.scenario import Circle, Scenario, SensorSpec
from mobo.sim.stages import (
    Decimation,
    GuideWaypoint,
    InsideProjection,
    KnownMapGuide,
    MapUpdate,
    ObstacleMemoryStage,
    Perception,
    decimate,
    project_inside,
    run_stages,
)
from mobo.types import Command


def perception(points, **kw) -> Perception:
    """A perception at the origin, heading +x, with ``points`` and the goal (5, 0)."""
    base = {"t": 0.0, "pose": (0.0, 0.0, 0.0), "sensor_pose": (0.0, 0.0, 0.0),
            "points": np.asarray(points, float).reshape(-1, 2), "target": (5.0, 0.0)}
    return Perception(**{**base, **kw})


def test_inside_projection_moves_only_the_points_inside_out_to_the_distance():
    """Points inside the disc land on its edge along their ray; the origin goes to (d, 0)."""
    p = perception([[0.05, 0.0], [0.0, -0.02], [1.0, 1.0], [0.0, 0.0]])
    out = InsideProjection(0.1)(p)
    assert out.points[0] == pytest.approx([0.1, 0.0])
    assert out.points[1] == pytest.approx([0.0, -0.1])
    assert out.points[2].tolist() == [1.0, 1.0]
    assert out.points[3].tolist() == [0.1, 0.0]
    assert p.points[0].tolist() == [0.05, 0.0]  # the input is not changed
    assert np.array_equal(out.points, project_inside(p.points, 0.1))


def test_decimation_keeps_the_nearest_point_of_each_cell():
    """One point per 5 cm cell, the nearest to the robot; a zero cell keeps every point."""
    pts = [[1.00, 0.01], [1.02, 0.02], [1.04, 0.04], [2.0, 0.0], [0.5, 0.5]]
    out = Decimation(0.05)(perception(pts, sensed=5))
    assert len(out.points) == 3 and [1.00, 0.01] in out.points.tolist()
    assert [1.02, 0.02] not in out.points.tolist()
    assert out.sensed == 5  # decimation does not change what was sensed
    assert np.array_equal(decimate(np.asarray(pts), 0.0), np.asarray(pts))


class _StubGuide:
    """A guide that returns a fixed offset from the pose and counts its calls."""

    def __init__(self) -> None:
        self.calls = 0

    def waypoint(self, pose):
        self.calls += 1
        return (pose[0] + 1.0, pose[1] + 2.0)


def test_guide_waypoint_stage_takes_any_waypoint_guide():
    """The target becomes guide.waypoint(pose) and the perception is marked guided."""
    g = _StubGuide()
    out = GuideWaypoint(g)(perception([], pose=(1.0, 1.0, 0.3)))
    assert out.target == (2.0, 3.0) and out.guided and g.calls == 1


def test_known_map_guide_is_the_cost_to_go_waypoint():
    """KnownMapGuide(field, lookahead, sight).waypoint(pose) equals field.waypoint(x, y, ...)."""
    field = CostToGo(np.array([[1.0, 0.0, 0.2]]), (2.0, 0.0), (-1.0, -1.0, 3.0, 1.0),
                     radius=0.1, resolution=0.05)
    g = KnownMapGuide(field, 0.8, 0.02)
    assert g.waypoint((0.0, 0.05, 1.0)) == field.waypoint(0.0, 0.05, 0.8, 0.02)
    out = GuideWaypoint(g)(perception([], pose=(0.0, 0.05, 1.0)))
    assert out.target == field.waypoint(0.0, 0.05, 0.8, 0.02)


def test_memory_stage_needs_the_scan_and_adds_remembered_points():
    """Without a raw scan the memory stage refuses; with scans it appends older returns."""
    stage = ObstacleMemoryStage(ObstacleMemory())
    assert stage.needs_scan
    with pytest.raises(ValueError, match="scan"):
        stage(perception([]))
    angles = np.array([0.0])
    first = perception([[0.4, 0.0]], angles=angles, ranges=np.array([0.4]), sensed=1)
    stage(first)
    later = perception([], t=0.5, angles=np.array([math.pi / 2]), ranges=np.array([math.inf]),
                       sensed=0)  # looks elsewhere: the first return is remembered
    out = stage(later)
    assert out.sensed == out.points.shape[0] == 1
    assert out.points[0] == pytest.approx([0.4, 0.0])


def test_map_update_feeds_the_scan_to_the_mapper():
    """MapUpdate passes (t, sensor_pose, angles, ranges) on and leaves the perception alone."""
    seen = []

    class Mapper:
        def update(self, t, sensor_pose, angles, ranges):
            seen.append((t, sensor_pose, angles.tolist(), ranges.tolist()))

    p = perception([[1.0, 0.0]], t=0.25, angles=np.array([0.1]), ranges=np.array([1.5]))
    assert MapUpdate(Mapper())(p) is p
    assert seen == [(0.25, (0.0, 0.0, 0.0), [0.1], [1.5])]


def test_build_stages_orders_and_omits_stages():
    """Projection, memory, waypoint, decimation; switched-off stages are left out."""
    pre = get_preset("cylinder")
    assert build_stages(pre, 0.1) == []
    g = _StubGuide()
    kinds = [type(s).__name__ for s in build_stages(pre, 0.1, ObstacleMemory(), g, 0.01, 0.05)]
    assert kinds == ["InsideProjection", "ObstacleMemoryStage", "GuideWaypoint", "Decimation"]
    kinds = [type(s).__name__ for s in build_stages(pre, 0.1, None, g, 0.01, 0.05)]
    assert kinds == ["InsideProjection", "GuideWaypoint", "Decimation"]


def test_run_stages_adds_each_stage_time_to_its_part():
    """run_stages applies the stages in order and books their wall time by part."""
    ticks = iter(range(100))
    timing: dict[str, float] = {}
    out = run_stages([InsideProjection(0.5), GuideWaypoint(_StubGuide())],
                     perception([[0.1, 0.0]]), timing, clock=lambda: float(next(ticks)))
    assert out.points[0].tolist() == [0.5, 0.0] and out.target == (1.0, 2.0)
    assert timing == {"sensor": 1.0, "guide": 1.0}


class _Straight:
    """A stub controller driving straight at 0.2 m/s."""

    behaviours: list = []

    def reset(self) -> None:
        pass

    def step(self, obs):
        return Command(0.2, 0.0)


def test_simulate_uses_a_guide_object_and_records_its_waypoints():
    """Any waypoint(pose) guide passed to simulate sets every period's target."""
    scn = Scenario(name="open", start=(0.0, 0.0, 0.0), goal=(3.0, 0.0), goal_tolerance=0.1,
                   obstacles=(Circle(1.5, 1.5, 0.1),), sensor=SensorSpec("infrared", {}),
                   time_limit=0.5)
    g = _StubGuide()
    ep = simulate(scn, controller=_Straight(), guide=g, solver="grid")
    assert g.calls == ep.steps and ep.targets.shape == (ep.steps, 2)
    assert ep.targets[0] == pytest.approx([1.0, 2.0])
    assert ep.options["guide"] == {"guide": "_StubGuide"}


def test_decimation_keeps_every_reading_near_the_body():
    """Readings within keep_within stay as they are; farther ones keep one per cell."""
    near = np.array([[0.31, 0.011], [0.32, 0.012], [0.315, 0.02]])    # one 5 cm cell
    far = np.array([[1.01, 0.011], [1.02, 0.012]])                     # another
    pts = np.vstack((near, far))
    out = Decimation(0.05, keep_within=0.4)(perception(pts, sensed=5)).points
    assert {tuple(p) for p in near} <= {tuple(p) for p in out}
    assert out.shape[0] == 4
    assert Decimation(0.05)(perception(pts, sensed=5)).points.shape[0] == 2


def test_near_field_is_radius_plus_two_cells():
    """The loop's decimation keeps readings within the radius plus two cells."""
    from mobo.sim.stages import near_field
    assert near_field(0.267, 0.05) == pytest.approx(0.367)
