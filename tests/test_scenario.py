"""Scenario files: schema validation, error messages, world building, generators, moving bodies."""

from __future__ import annotations

import math
import textwrap

import numpy as np
import pymunk
import pytest
from matplotlib.path import Path as MplPath

from mobo.exceptions import ConfigError, ScenarioError, UnknownNameError
from mobo.sim.plants.base import COLLISION_OBSTACLE
from mobo.sim.scenario import (
    Box,
    Circle,
    Motion,
    Polygon,
    Scenario,
    Wall,
    build_world,
    expand_generators,
    find_scenario,
    list_scenarios,
    load_scenario,
)

SHIPPED = list_scenarios()
REQUIRED = ["paper_fig5", "paper_fig6", "corridor", "u_trap", "narrow_gap", "slalom", "clutter",
            "dynamic", "crossing", "head_on", "cave"]
HEADER = """\
[start]
x = 0.0
y = 0.0
heading_deg = 0.0

[goal]
x = 4.0
y = 0.0
"""


def write(tmp_path, body: str, header: str = HEADER, name: str = "s.toml"):
    p = tmp_path / name
    p.write_text(header + textwrap.dedent(body))
    return p


# ------------------------------------------------------------------ shipped files


def test_required_scenarios_are_shipped():
    """Every scenario the issues ask for is shipped, and the suite tag marks the ten."""
    assert set(REQUIRED) <= set(SHIPPED)
    assert set(list_scenarios(tag="suite")) == set(REQUIRED) - {"cave"}


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_scenario_loads_and_builds(name):
    """A shipped file loads by name, builds a world, and keeps to the size and time budget."""
    scn = load_scenario(name)
    world = build_world(scn)
    assert scn.name == name and scn.path is not None
    assert 3.0 <= scn.distance <= 6.0
    assert 60.0 <= scn.time_limit <= 120.0
    assert scn.sensor.kind == "infrared"
    assert scn.sensor.params == {"n_rays": 15, "fov": pytest.approx(math.radians(120.0))}
    assert world.obstacles or world.moving
    assert all(s.collision_type == COLLISION_OBSTACLE for s in world.space.shapes)
    assert world.circles.ndim == 2 and world.circles.shape[1] == 3


def _free_grid(world, clearance: float, res: float = 0.02):
    """Rasterise the static obstacles at ``res`` and inflate them by ``clearance``."""
    x0, y0, x1, y1 = world.bounds(margin=0.5)
    xs = np.arange(x0, x1, res) + res / 2
    ys = np.arange(y0, y1, res) + res / 2
    gx, gy = np.meshgrid(xs, ys)
    pts = np.column_stack([gx.ravel(), gy.ravel()])
    occ = np.zeros(len(pts), dtype=bool)
    for o in world.obstacles_outline():
        if o.moving:
            continue
        if o.kind == "circle":
            occ |= np.hypot(*(pts - o.xy).T) <= o.radius
        else:
            occ |= MplPath(o.xy).contains_points(pts, radius=1e-9)
    occ = occ.reshape(gx.shape)
    k = int(math.ceil(clearance / res))
    inflated = occ.copy()
    for di in range(-k, k + 1):
        for dj in range(-k, k + 1):
            if math.hypot(di, dj) * res <= clearance:
                inflated |= np.roll(np.roll(occ, di, axis=0), dj, axis=1)
    return ~inflated, (x0, y0, res)


def _cell(p, frame):
    x0, y0, res = frame
    return int((p[1] - y0) // res), int((p[0] - x0) // res)


def _reachable(world, clearance: float, res: float = 0.02) -> bool:
    """BFS (4-neighbour flood fill) from start to goal on the inflated grid."""
    free, frame = _free_grid(world, clearance, res)
    s, g = _cell(world.scenario.start, frame), _cell(world.scenario.goal, frame)
    if not (free[s] and free[g]):
        return False
    reach = np.zeros_like(free)
    reach[s] = True
    while not reach[g]:
        grown = reach.copy()
        grown[1:] |= reach[:-1]
        grown[:-1] |= reach[1:]
        grown[:, 1:] |= reach[:, :-1]
        grown[:, :-1] |= reach[:, 1:]
        grown &= free
        if (grown == reach).all():
            return False
        reach = grown
    return True


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_scenario_is_solvable_with_clearance(name):
    """A path from start to goal keeps >= 0.15 m from every static obstacle (2 cm grid BFS)."""
    assert _reachable(build_world(name), clearance=0.15)


def test_solvability_check_detects_a_closed_room():
    """The grid check fails when the goal is walled in (so it can fail)."""
    walls = [Wall((3.5, -0.5), (4.5, -0.5)), Wall((4.5, -0.5), (4.5, 0.5)),
             Wall((4.5, 0.5), (3.5, 0.5)), Wall((3.5, 0.5), (3.5, -0.5))]
    world = build_world(Scenario("room", (0.0, 0.0, 0.0), (4.0, 0.0), obstacles=walls))
    assert not _reachable(world, clearance=0.15)


def test_narrow_gap_has_one_gap_either_side_of_2r():
    """narrow_gap's wall has a gap < 2 x 0.08 m on the line and one > 2 x 0.12 m + 0.15 m aside."""
    world = build_world("narrow_gap")
    ys = np.linspace(-1.9, 1.9, 3801)
    free = world.distance(np.column_stack([np.full_like(ys, 2.5), ys])) > 0
    edges = np.flatnonzero(np.diff(free.astype(int)))
    gaps = [(ys[a + 1], ys[b]) for a, b in zip(edges[::2], edges[1::2], strict=True)]
    assert len(gaps) == 2
    (lo0, hi0), (lo1, hi1) = gaps
    assert lo0 < 0.0 < hi0 and hi0 - lo0 < 0.16
    assert hi1 - lo1 > 0.24 + 0.15


@pytest.mark.parametrize("name", SHIPPED)
def test_room_behind_start_for_a_snake(name):
    """The metre behind the start pose is clear by a snake's half-width, moving obstacles too."""
    world = build_world(name)
    x, y, th = world.scenario.start
    s = np.linspace(0.0, 1.0, 21)
    pts = np.column_stack([x - s * math.cos(th), y - s * math.sin(th)])
    assert world.distance(pts, t=0.0).min() >= 0.12


def test_name_resolution_via_env_dir(tmp_path, monkeypatch):
    """A name is found in $MOBO_SCENARIOS before the shipped directory; paths work too."""
    write(tmp_path, "", name="mine.toml")
    monkeypatch.setenv("MOBO_SCENARIOS", str(tmp_path))
    assert find_scenario("mine") == tmp_path / "mine.toml"
    assert load_scenario("mine").name == "mine"
    assert load_scenario(tmp_path / "mine.toml").goal == (4.0, 0.0)
    assert "corridor" in list_scenarios()


def test_unknown_scenario_name_suggests():
    """An unknown name lists what is available with a "did you mean"."""
    with pytest.raises(UnknownNameError, match="(?i)did you mean 'corridor'"):
        load_scenario("coridor")
    with pytest.raises(ScenarioError, match="no such scenario file"):
        load_scenario("nowhere/corridor.toml")


# ------------------------------------------------------------------ errors


def test_unknown_top_level_key_did_you_mean(tmp_path):
    """A misspelt top-level key is refused with the closest known key and its line."""
    p = write(tmp_path, "", header="time_limt = 30\n" + HEADER)
    with pytest.raises(ScenarioError, match="did you mean 'time_limit'") as e:
        load_scenario(p)
    assert e.value.line == 1 and e.value.path == str(p)


def test_unknown_nested_key_did_you_mean(tmp_path):
    """A misspelt obstacle key names the obstacle, the suggestion and the line."""
    p = write(tmp_path, """
        [[obstacles]]
        type = "circle"
        x = 2.0
        y = 0.0
        raduis = 0.3
    """)
    with pytest.raises(ScenarioError, match=r"obstacles\[0\]\.raduis.*did you mean 'radius'") as e:
        load_scenario(p)
    assert e.value.line == 14
    assert e.value.key == "obstacles[0].raduis"


def test_radians_key_suggests_degrees(tmp_path):
    """Writing ``heading`` instead of ``heading_deg`` suggests the degree key."""
    p = write(tmp_path, "", header=HEADER.replace("heading_deg", "heading"))
    with pytest.raises(ScenarioError, match="did you mean 'heading_deg'"):
        load_scenario(p)


def test_missing_field_names_field_and_file(tmp_path):
    """A missing required key names the key, the file and the section's line."""
    p = write(tmp_path, """
        [[obstacles]]
        type = "circle"
        x = 2.0
        y = 1.0
    """)
    with pytest.raises(ScenarioError, match="missing required key 'radius'") as e:
        load_scenario(p)
    assert str(p) in str(e.value) and "obstacles[0].radius" in str(e.value)
    assert e.value.line == 10


def test_missing_goal_table(tmp_path):
    """A file without a goal is refused naming ``goal``."""
    p = write(tmp_path, "", header="[start]\nx = 0.0\ny = 0.0\n")
    with pytest.raises(ScenarioError, match="missing required key 'goal'"):
        load_scenario(p)


def test_ill_typed_field(tmp_path):
    """A string where a number belongs is refused with the key, type and line."""
    p = write(tmp_path, """
        [[obstacles]]
        type = "circle"
        x = 2.0
        y = 1.0
        radius = "big"
    """)
    with pytest.raises(ScenarioError, match="expected a number, got 'big'") as e:
        load_scenario(p)
    assert e.value.key == "obstacles[0].radius" and e.value.line == 14


def test_bool_is_not_a_number(tmp_path):
    """``true`` is not accepted as a number."""
    p = write(tmp_path, "", header="time_limit = true\n" + HEADER)
    with pytest.raises(ScenarioError, match="expected a number"):
        load_scenario(p)


@pytest.mark.parametrize("value, msg", [("-0.3", "> 0"), ("nan", "finite"), ("inf", "finite"),
                                        ("0.0", "> 0")])
def test_bad_radius_values(tmp_path, value, msg):
    """Radii must be finite and positive."""
    p = write(tmp_path, f"""
        [[obstacles]]
        type = "circle"
        x = 2.0
        y = 1.0
        radius = {value}
    """)
    with pytest.raises(ScenarioError, match=msg):
        load_scenario(p)


def test_unknown_obstacle_type(tmp_path):
    """An unknown obstacle type lists the known ones with a suggestion."""
    p = write(tmp_path, """
        [[obstacles]]
        type = "cirle"
        x = 2.0
    """)
    with pytest.raises(ScenarioError, match="did you mean 'circle'"):
        load_scenario(p)


def test_bad_toml_reports_line(tmp_path):
    """A TOML syntax error becomes a ScenarioError with the line, chained from tomllib."""
    p = write(tmp_path, "\n[[obstacles]]\ntype = circle\n")
    with pytest.raises(ScenarioError, match="TOML syntax error") as e:
        load_scenario(p)
    assert e.value.line == 11
    assert e.value.__cause__ is not None


def test_start_inside_obstacle_refused(tmp_path):
    """A start closer to an obstacle than the robot radius is refused."""
    p = write(tmp_path, """
        [[obstacles]]
        type = "box"
        x = 0.1
        y = 0.0
        width = 0.1
        height = 0.3
    """)
    with pytest.raises(ScenarioError, match=r"start .* inside obstacles\[0\] \(box\)") as e:
        load_scenario(p)
    assert e.value.key == "start" and e.value.line == 1


def test_start_radius_comes_from_plant_params(tmp_path):
    """The start check uses ``plant.params.radius`` when given."""
    body = """
        [plant]
        name = "cylinder"
        [plant.params]
        radius = {r}

        [[obstacles]]
        type = "circle"
        x = 0.3
        y = 0.0
        radius = 0.1
    """
    assert load_scenario(write(tmp_path, body.format(r=0.15))).robot_radius == 0.15
    with pytest.raises(ScenarioError, match="robot radius 0.25"):
        load_scenario(write(tmp_path, body.format(r=0.25)))


def test_goal_inside_obstacle_refused(tmp_path):
    """A goal inside an obstacle is refused."""
    p = write(tmp_path, """
        [[obstacles]]
        type = "wall"
        a = [4.0, -1.0]
        b = [4.0, 1.0]
        thickness = 0.1
    """)
    with pytest.raises(ScenarioError, match=r"goal .* inside obstacles\[0\] \(wall\)"):
        load_scenario(p)


def test_start_inside_moving_obstacle_refused(tmp_path):
    """A moving obstacle that starts on the robot is refused too."""
    p = write(tmp_path, """
        [[moving]]
        type = "circle"
        x = 0.05
        y = 0.0
        radius = 0.2
        [moving.motion]
        kind = "velocity"
        velocity = [0.0, 0.1]
    """)
    with pytest.raises(ScenarioError, match=r"inside moving\[0\]"):
        load_scenario(p)


def test_concave_polygon_refused(tmp_path):
    """Polygons must be convex."""
    p = write(tmp_path, """
        [[obstacles]]
        type = "polygon"
        vertices = [[2, 0], [3, 0], [3, 1], [2.5, 0.2], [2, 1]]
    """)
    with pytest.raises(ScenarioError, match="convex"):
        load_scenario(p)


def test_bad_sensor_kind(tmp_path):
    """An unknown sensor kind suggests the closest known one."""
    p = write(tmp_path, '[sensor]\nkind = "lazer"\n')
    with pytest.raises(ScenarioError, match="did you mean 'laser'"):
        load_scenario(p)


def test_degrees_become_radians(tmp_path):
    """``*_deg`` keys are stored in radians (start heading, box angle, sensor params)."""
    p = write(tmp_path, """
        [sensor]
        kind = "laser"
        [sensor.params]
        fov_deg = 270
        beams = 90

        [[obstacles]]
        type = "box"
        x = 2.0
        y = 1.0
        width = 0.4
        height = 0.2
        angle_deg = 90
    """, header=HEADER.replace("heading_deg = 0.0", "heading_deg = 45"))
    scn = load_scenario(p)
    assert scn.start[2] == pytest.approx(math.pi / 4)
    assert scn.obstacles[0].angle == pytest.approx(math.pi / 2)
    assert scn.sensor.params == {"fov": pytest.approx(1.5 * math.pi), "beams": 90}


def test_defaults(tmp_path):
    """A minimal file gets the documented defaults."""
    scn = load_scenario(write(tmp_path, ""))
    assert (scn.plant, scn.plant_params, scn.goal_tolerance) == ("cylinder", {}, 0.15)
    assert (scn.time_limit, scn.seed, scn.sensor.kind) == (120.0, 0, "infrared")
    assert scn.robot_radius == 0.08 and scn.obstacles == () and scn.name == "s"


def test_dataclasses_validate_fields():
    """Specs built in code refuse bad values with the field's name."""
    with pytest.raises(ConfigError, match="radius"):
        Circle(0.0, 0.0, -1.0)
    with pytest.raises(ConfigError, match="width"):
        Box(0.0, 0.0, 0.0, 1.0)
    with pytest.raises(ConfigError, match="b"):
        Wall((0.0, 0.0), (0.0, 0.0))
    with pytest.raises(ConfigError, match="time_limit"):
        Scenario("x", (0.0, 0.0, 0.0), (1.0, 0.0), time_limit=float("nan"))


# ------------------------------------------------------------------ geometry and world


def test_signed_distances():
    """Each shape's signed distance is exact on simple points (negative inside)."""
    pts = np.array([[0.0, 0.0], [2.0, 0.0]])
    assert Circle(0.0, 0.0, 0.5).distance(pts) == pytest.approx([-0.5, 1.5])
    assert Box(0.0, 0.0, 1.0, 2.0).distance(pts) == pytest.approx([-0.5, 1.5])
    assert Wall((0.0, -1.0), (0.0, 1.0), 0.2).distance(pts) == pytest.approx([-0.1, 1.9])
    tri = Polygon(((0.0, 1.0), (1.0, -1.0), (-1.0, -1.0)))  # clockwise input
    assert tri.distance(np.array([[0.0, -2.0]])) == pytest.approx([1.0])
    assert tri.distance(np.array([[0.0, 0.0]]))[0] < 0


def test_world_space_and_circles():
    """The world has zero gravity, unit damping, static shapes and a (K, 3) circle array."""
    world = build_world("paper_fig5")
    assert tuple(world.space.gravity) == (0.0, 0.0) and world.space.damping == 1.0
    assert world.circles.shape == (4, 3)
    assert world.circles[0] == pytest.approx([1.4, 0.15, 0.30])
    assert len(world.polygons) == 2 and world.polygons[0].shape == (4, 2)
    assert all(s.body.body_type == pymunk.Body.STATIC for s in world.space.shapes)
    assert all(s.friction == pytest.approx(0.5) for s in world.space.shapes)
    assert len(world.obstacles_outline()) == 6


def test_pymunk_geometry_matches_distance():
    """pymunk's nearest-point query agrees with the obstacle distances."""
    world = build_world("paper_fig5")
    rng = np.random.default_rng(0)
    for p in rng.uniform([0.0, -1.5], [5.0, 1.5], size=(50, 2)):
        q = world.space.point_query_nearest(tuple(p), 10.0, pymunk.ShapeFilter())
        assert q.distance == pytest.approx(world.distance(p)[0], abs=1e-6)


def test_walls_become_segments():
    """A wall is a pymunk segment of radius thickness/2; its outline is closed."""
    world = build_world("corridor")
    segs = [s for s in world.space.shapes if isinstance(s, pymunk.Segment)]
    assert len(segs) == 5 and all(s.radius == pytest.approx(0.025) for s in segs)
    assert world.walls.shape == (5, 5)


# ------------------------------------------------------------------ generators


def test_generator_same_seed_same_obstacles():
    """The same seed draws the same clutter and the same cave."""
    for name in ("clutter", "cave"):
        scn = load_scenario(name)
        assert expand_generators(scn, 11) == expand_generators(scn, 11)
        assert build_world(scn).obstacles == build_world(scn, seed=scn.seed).obstacles


def test_generator_different_seed_different_obstacles():
    """Different seeds draw different clutter and caves; the seed override reaches the world."""
    for name in ("clutter", "cave"):
        scn = load_scenario(name)
        assert expand_generators(scn, 1) != expand_generators(scn, 2)
        assert build_world(scn, seed=1).obstacles != build_world(scn, seed=2).obstacles


@pytest.mark.parametrize("seed", range(5))
def test_clutter_keeps_gaps_and_keep_out(seed):
    """Generated clutter leaves the start/goal keep-out and the minimum gap free."""
    scn = load_scenario("clutter")
    gen = scn.generators[0]
    obs = expand_generators(scn, seed)
    assert len(obs) > 5
    area = sum(math.pi * o.radius**2 if isinstance(o, Circle) else o.width * o.height for o in obs)
    x0, y0, x1, y1 = gen.region
    assert area >= 0.8 * gen.density * (x1 - x0) * (y1 - y0)
    ends = np.array([scn.start[:2], scn.goal])
    for i, a in enumerate(obs):
        assert a.distance(ends).min() >= gen.keep_out - 1e-9
        for b in obs[i + 1:]:
            ra = a.radius if isinstance(a, Circle) else math.hypot(a.width, a.height) / 2
            rb = b.radius if isinstance(b, Circle) else math.hypot(b.width, b.height) / 2
            assert math.hypot(a.x - b.x, a.y - b.y) >= ra + rb + gen.min_gap - 1e-9


@pytest.mark.parametrize("seed", range(6))
def test_cave_start_and_goal_connected(seed):
    """Every cave seed leaves start and goal connected with 0.15 m clearance."""
    assert _reachable(build_world("cave", seed=seed), clearance=0.15, res=0.04)


def test_unknown_generator_type(tmp_path):
    """An unknown generator type suggests a known one; a bad generator key too."""
    p = write(tmp_path, '[[generators]]\ntype = "clutterr"\n')
    with pytest.raises(ScenarioError, match="did you mean 'clutter'"):
        load_scenario(p)
    p = write(tmp_path, '[[generators]]\ntype = "cave"\nregion = [0, -1, 3, 1]\nfil = 0.5\n')
    with pytest.raises(ScenarioError, match="did you mean 'fill'") as e:
        load_scenario(p)
    assert e.value.line == 12


# ------------------------------------------------------------------ moving obstacles


def test_constant_velocity_body_moves_as_specified():
    """A constant-velocity obstacle is a kinematic body that pymunk moves at its velocity."""
    world = build_world("dynamic")
    body = world.moving_bodies[0]
    assert body.body_type == pymunk.Body.KINEMATIC
    dt, t = 1.0 / 200.0, 0.0
    for _ in range(400):
        world.step_moving(dt, t)
        world.space.step(dt)
        t += dt
    assert (body.position.x, body.position.y) == pytest.approx((1.6, -1.6 + 0.25 * 2.0))
    assert world.moving_at()[0].y == pytest.approx(-1.1)


def test_waypoint_body_loops_without_drift():
    """A looping waypoint obstacle goes there and back at its speed, tracking its motion exactly."""
    world = build_world("dynamic")
    body, mo = world.moving_bodies[1], world.moving[1]
    dt, t = 1.0 / 100.0, 0.0
    seen = []
    for _ in range(3600):  # 36 s: more than one 32 s period
        world.step_moving(dt, t)
        world.space.step(dt)
        t += dt
        seen.append(body.position.y)
        assert math.hypot(*body.velocity) <= mo.motion.speed + 1e-9
    assert min(seen) == pytest.approx(-1.2, abs=1e-6)
    assert (body.position.x, body.position.y) == pytest.approx(tuple(mo.at(t).reference()))
    assert body.position.y == pytest.approx(1.2 - 0.15 * 4.0)


def test_waypoints_stop_without_loop():
    """Without ``loop`` the obstacle stops at its last waypoint."""
    m = Motion("waypoints", waypoints=((1.0, 0.0), (1.0, 1.0)), speed=0.5)
    assert m.position((0.0, 0.0), 1.0) == pytest.approx([0.5, 0.0])
    assert m.position((0.0, 0.0), 3.0) == pytest.approx([1.0, 0.5])
    assert m.position((0.0, 0.0), 4.0) == pytest.approx([1.0, 1.0])
    assert m.position((0.0, 0.0), 100.0) == pytest.approx([1.0, 1.0])
    assert m.velocity_at((0.0, 0.0), 100.0) == pytest.approx([0.0, 0.0])


def test_update_teleports_and_outline_follows():
    """``update(t)`` places the bodies at time t; outlines mark moving obstacles."""
    world = build_world("dynamic")
    world.update(4.0)
    assert world.moving_bodies[0].position.y == pytest.approx(-1.6 + 1.0)
    outs = [o for o in world.obstacles_outline() if o.moving]
    assert len(outs) == 3 and outs[0].xy == pytest.approx([1.6, -0.6])
    q = world.space.point_query_nearest((1.6, -0.6), 0.01, pymunk.ShapeFilter())
    assert q is not None and q.shape.collision_type == COLLISION_OBSTACLE


try:
    from hypothesis import given
    from hypothesis import strategies as st
except ImportError:  # pragma: no cover - hypothesis is optional
    given = None

if given is not None:

    @given(st.lists(st.tuples(st.floats(-5, 5), st.floats(-5, 5)), min_size=1, max_size=5),
           st.floats(0.05, 1.0), st.booleans(), st.floats(0.0, 60.0), st.floats(1e-3, 0.5))
    def test_waypoint_motion_never_exceeds_speed(points, speed, loop, t, dt):
        """Waypoint motion never moves faster than its speed."""
        m = Motion("waypoints", waypoints=tuple(points), speed=speed, loop=loop)
        a, b = m.position((0.0, 0.0), t), m.position((0.0, 0.0), t + dt)
        assert math.hypot(*(b - a)) <= speed * dt + 1e-9
