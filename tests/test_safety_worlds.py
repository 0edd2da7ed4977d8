"""The safety evaluation worlds (issue 12): generators, templates, reserved split, script."""

from __future__ import annotations

import dataclasses
import importlib.util
import json
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from scipy import ndimage

from mobo.exceptions import ConfigError, ScenarioError
from mobo.lab.contacts import classify_contacts, contact_runs
from mobo.lab.splits import (
    SAFETY_SEEDS,
    SAFETY_TEMPLATES,
    TEMPLATES,
    TEST_SEED0,
    World,
    check_training,
    held_out_worlds,
    safety_worlds,
    training_worlds,
)
from mobo.sim.generators import (
    GENERATORS,
    MAX_POST_RADIUS,
    CorridorGenerator,
    GapsGenerator,
    PostsGenerator,
    UPocketGenerator,
)
from mobo.sim.obstacles import Circle, Wall
from mobo.sim.scenario import build_world, expand_generators, load_scenario
from mobo.sim.structures import MAX_TURN, _path_clearance, _turns

ROOT = Path(__file__).resolve().parents[1]
SEEDS = [SAFETY_SEEDS.start + i for i in range(4)]
HEADER = "[start]\nx = 0.0\ny = 0.0\nheading_deg = 0.0\n\n[goal]\nx = 5.0\ny = 0.0\n\n"
#: The cylinder's radius [m]: every template must leave it a path.
RADIUS = 0.08


def _solvable(world, clearance: float, res: float = 0.03) -> bool:
    """Start and goal in one 4-connected component of cells farther than ``clearance``."""
    x0, y0, x1, y1 = world.bounds(margin=0.6)
    xs, ys = np.arange(x0, x1, res), np.arange(y0, y1, res)
    gx, gy = np.meshgrid(xs, ys)
    free = (world.distance(np.column_stack((gx.ravel(), gy.ravel()))) > clearance)
    labels, _ = ndimage.label(free.reshape(gx.shape))

    def cell(p):
        return labels[int(round((p[1] - ys[0]) / res)), int(round((p[0] - xs[0]) / res))]

    s, g = cell(world.scenario.start), cell(world.scenario.goal)
    return bool(s and s == g)


@pytest.mark.parametrize("name", SAFETY_TEMPLATES)
def test_template_is_deterministic_per_seed(name):
    """The same world seed draws the same obstacles; another seed draws others."""
    scn = load_scenario(name)
    assert expand_generators(scn, SEEDS[0]) == expand_generators(scn, SEEDS[0])
    assert expand_generators(scn, SEEDS[0]) != expand_generators(scn, SEEDS[1])


@pytest.mark.parametrize("name", SAFETY_TEMPLATES)
@pytest.mark.parametrize("seed", SEEDS)
def test_template_keeps_start_goal_free_and_a_path(name, seed):
    """Start and goal are clear and joined by a path keeping the cylinder's radius + 1 cm."""
    world = build_world(name, seed=seed)
    assert world.generated
    s, g = world.scenario.start, world.scenario.goal
    assert world.distance(np.array([s[:2]]))[0] > RADIUS
    assert world.distance(np.array([g]))[0] > RADIUS
    assert _solvable(world, RADIUS + 0.01)


def test_solvability_check_can_fail():
    """The path check fails when a wall closes the way (so the test above can fail)."""
    scn = load_scenario("safety_gaps")

    room = [(4.0, -1.0), (6.0, -1.0), (6.0, 1.0), (4.0, 1.0), (4.0, -1.0)]
    closed = dataclasses.replace(scn, generators=(), obstacles=tuple(
        Wall(a, b, 0.1) for a, b in zip(room[:-1], room[1:], strict=True)))
    assert not _solvable(build_world(closed), RADIUS + 0.01, res=0.05)


def test_registry_has_the_new_kinds():
    """posts, corridor, u_pocket and gaps are registered next to clutter and cave."""
    assert {"clutter", "cave", "posts", "corridor", "u_pocket", "gaps"} <= set(GENERATORS.names())


@pytest.mark.parametrize("seed", SEEDS)
def test_posts_respect_radius_gap_and_keep_out(seed):
    """Posts have radii in range, surfaces >= min_gap apart, keep_out from start and goal."""
    scn = load_scenario("safety_posts")
    gen = scn.generators[0]
    posts = expand_generators(scn, seed)
    assert len(posts) >= 20 and all(isinstance(p, Circle) for p in posts)
    xy = np.array([(p.x, p.y) for p in posts])
    r = np.array([p.radius for p in posts])
    assert np.all((r >= gen.radius[0]) & (r <= gen.radius[1]))
    d = np.hypot(*(xy[:, None, :] - xy[None, :, :]).transpose(2, 0, 1)) - r[:, None] - r[None, :]
    np.fill_diagonal(d, np.inf)
    assert d.min() >= gen.min_gap - 1e-12
    assert np.all(np.hypot(*xy.T) - r >= gen.keep_out - 1e-12)
    assert np.all(np.hypot(xy[:, 0] - 5.0, xy[:, 1]) - r >= gen.keep_out - 1e-12)


@pytest.mark.parametrize("seed", SEEDS)
def test_corridor_centre_line_keeps_half_width(seed):
    """The corridor's centre line keeps width/2 from its walls and turns at most MAX_TURN."""
    scn = load_scenario("safety_corridor")
    gen = scn.generators[0]
    rng = np.random.default_rng([seed, 0])
    pts, width = gen.centre_line(rng, scn)
    assert gen.width[0] <= width <= gen.width[1]
    assert gen.bends[0] <= len(pts) - 4 <= gen.bends[1]  # tail, start, bends, goal, end
    assert _turns(pts).max() <= MAX_TURN
    assert _path_clearance(pts[1:-1], gen.walls(pts, width)) >= width / 2 - 1e-9
    assert expand_generators(scn, seed) == gen.walls(pts, width)


@pytest.mark.parametrize("seed", SEEDS)
def test_u_pockets_are_three_walls_and_bounded(seed):
    """At most `count` pockets of three walls each, every wall of the given thickness."""
    scn = load_scenario("safety_u_pocket")
    gen = scn.generators[0]
    walls = expand_generators(scn, seed)
    assert walls and len(walls) % 3 == 0 and len(walls) // 3 <= gen.count
    assert all(isinstance(w, Wall) and w.thickness == gen.thickness for w in walls)


def _gap_widths(walls: list[Wall], x: float) -> list[float]:
    """Free widths between the wall pieces standing at station ``x`` (walls along y)."""
    ys = sorted((min(w.a[1], w.b[1]), max(w.a[1], w.b[1])) for w in walls
                if abs(w.a[0] - x) < 1e-9)
    t = walls[0].thickness
    return [(b0 - t / 2) - (a1 + t / 2) for (_, a1), (b0, _) in zip(ys[:-1], ys[1:], strict=True)]


@pytest.mark.parametrize("seed", SEEDS)
def test_gaps_walls_have_one_passage_each(seed):
    """Every wall has a gap >= passage; the gaps lie in gap_width or the passage range."""
    scn = load_scenario("safety_gaps")
    gen = scn.generators[0]
    walls = expand_generators(scn, seed)
    stations = sorted({round(w.a[0], 9) for w in walls})
    assert len(stations) == gen.walls
    for x in stations:
        assert 0.8 <= x <= 5.0 - 0.8
        widths = _gap_widths(walls, x)
        assert max(widths) >= gen.passage - 1e-9
        assert min(widths) >= gen.gap_width[0] - 1e-9


@pytest.mark.parametrize("body,key,text", [
    ('type = "posts"\nregion = [0, -1, 3, 1]\nradius = [0.1, 0.6]\n', "radius",
     f"<= {MAX_POST_RADIUS:g}"),
    ('type = "posts"\nradius = [0.02, 0.08]\n', "region", "missing required key"),
    ('type = "corridor"\nbends = [1, 3]\n', "bends", "<= max <= 2"),
    ('type = "corridor"\nbends = [1.5, 2]\n', "bends", "2 integers"),
    ('type = "corridor"\nwidth = [0.5, 80]\n', "width", "<= 50"),
    ('type = "u_pocket"\nregion = [1, -1, 3, 1]\nfacing = 1.5\n', "facing", "[0, 1]"),
    ('type = "u_pocket"\nregion = [1, -1, 3, 1]\ncount = 0\n', "count", "[1, 100]"),
    ('type = "gaps"\ngaps = 4\ngap_width = [0.1, 1.2]\n', "gap_width", "does not fit"),
    ('type = "gaps"\nwalls = 2\nwals = 3\n', "wals", "did you mean"),
])
def test_bad_generator_parameters_name_field_file_line(tmp_path, body, key, text):
    """A bad generator parameter is a ScenarioError naming the key, the file and its line."""
    p = tmp_path / "s.toml"
    p.write_text(HEADER + "[[generators]]\n" + body)
    with pytest.raises(ScenarioError) as info:
        load_scenario(p)
    err = info.value
    assert err.key == f"generators[0].{key}" and text in str(err) and str(p) in str(err)
    lines = p.read_text().splitlines()
    want = next((i + 1 for i, s in enumerate(lines) if s.startswith(key.split("[")[0] + " ")),
                None)
    assert err.line == (want or err.line) and err.line is not None


@pytest.mark.parametrize("make", [
    lambda: PostsGenerator((0, 0, 1, 1), radius=(0.0, 0.05)),
    lambda: CorridorGenerator(end=0.0),
    lambda: UPocketGenerator((0, 0, 1, 1), max_attempts=10**6),
    lambda: GapsGenerator(passage=3.0),
    lambda: GapsGenerator(span=float("nan")),
])
def test_bad_generator_in_code_is_config_error(make):
    """Generators built in code refuse bad values with a ConfigError."""
    with pytest.raises(ConfigError):
        make()


# ------------------------------------------------------------------ the reserved split


def test_safety_set_is_200_worlds_at_reserved_seeds():
    """The safety set: 5 templates x 40 seeds from 200000, disjoint from the test split."""
    worlds = safety_worlds()
    assert len(worlds) == 200 and {w.scenario for w in worlds} == set(SAFETY_TEMPLATES)
    assert all(w.world_seed in SAFETY_SEEDS and w.seed == w.world_seed for w in worlds)
    assert not {(w.scenario, w.seed) for w in worlds} & {(w.scenario, w.seed)
                                                          for w in held_out_worlds()}
    assert all(load_scenario(t).tags == ("safety",) for t in SAFETY_TEMPLATES)


def test_test_split_unchanged():
    """The held-out test split keeps its templates (clutter, cave) and seeds."""
    assert TEMPLATES == ("clutter", "cave")
    assert held_out_worlds(2) == [World("clutter", TEST_SEED0, TEST_SEED0),
                                  World("clutter", TEST_SEED0 + 1, TEST_SEED0 + 1),
                                  World("cave", TEST_SEED0, TEST_SEED0),
                                  World("cave", TEST_SEED0 + 1, TEST_SEED0 + 1)]


def test_tuning_refuses_safety_seeds_and_templates():
    """check_training refuses a safety seed (any scenario) and a safety template (any seed)."""
    with pytest.raises(ConfigError, match="safety evaluation seed"):
        check_training([World("clutter", SAFETY_SEEDS.start + 3, 5_000)])
    with pytest.raises(ConfigError, match="safety evaluation seed"):
        check_training([World("clutter", 5_000, SAFETY_SEEDS.start)])
    with pytest.raises(ConfigError, match="safety evaluation template") as info:
        check_training([World("safety_posts", 5_000, 5_000)])
    assert info.value.field == "scenarios"
    with pytest.raises(ConfigError):
        training_worlds(2, scenarios=["safety_corridor"])
    check_training([World("clutter", 5_000, 5_000)])  # a training world passes


def test_compare_split_safety_jobs():
    """`mobo compare --split safety` runs the safety worlds with their world seeds."""
    from mobo.cli import build_parser
    from mobo.cli.compare import _jobs

    args = build_parser().parse_args(["compare", "--split", "safety", "--worlds-per-template",
                                      "2", "--methods", "iwgp", "--solver", "grid"])
    jobs = _jobs(args, [], ["iwgp"])
    assert [(j.scenario, j.options["world_seed"]) for j in jobs] == \
        [(w.scenario, w.world_seed) for w in safety_worlds(2)]


# ------------------------------------------------------------------ contact classification


def _episode(clearance):
    n = len(clearance)
    pose = np.column_stack((np.linspace(0.0, 0.9, n), np.zeros(n), np.zeros(n)))
    return SimpleNamespace(clearance=np.array(clearance), pose=pose, t=np.arange(n) * 0.05,
                           radius=0.08)


def test_contact_runs():
    """Runs of negative clearance are found with their first and end index."""
    assert contact_runs([0.1, -0.01, -0.02, 0.1, -0.1]) == [(1, 3), (4, 5)]
    assert contact_runs([0.1, 0.2]) == []


def test_contact_seen_only_with_a_return_before_it():
    """A contact is 'seen' when a point on the touched obstacle was observed before it."""
    ep = _episode([0.2, 0.1, -0.01, 0.1])
    post = Circle(float(ep.pose[2, 0]) + 0.12, 0.0, 0.05)
    on_post = np.array([[post.x - 0.05, 0.0]])
    none = np.zeros((0, 2))
    seen = classify_contacts(ep, [post], [none, on_post, none, none])
    assert len(seen) == 1 and seen[0].seen and seen[0].period == 2
    assert seen[0].obstacle == "circle" and seen[0].size == 0.05
    assert abs(seen[0].bearing) < math.radians(5.01)
    late = classify_contacts(ep, [post], [none, none, on_post, none])
    assert not late[0].seen
    elsewhere = classify_contacts(ep, [post], [np.array([[3.0, 3.0]]), none, none, none])
    assert not elsewhere[0].seen and not elsewhere[0].seen_near


# ------------------------------------------------------------------ the benchmark script


def test_safety_script_end_to_end(tmp_path, capsys):
    """solvers/safety_worlds.py runs 2 worlds and writes records with classified contacts."""
    spec = importlib.util.spec_from_file_location("safety_worlds",
                                                  ROOT / "solvers" / "safety_worlds.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    out = tmp_path / "r.json"
    assert mod.main(["--worlds-per-template", "1", "--first", "2", "--methods", "weighted",
                     "--guides", "none", "--time-limit", "8", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "| cylinder | none | weighted | 2 |" in text
    recs = json.loads(out.read_text())
    assert [(r["scenario"], r["world_seed"]) for r in recs] == \
        [(w.scenario, w.world_seed) for w in safety_worlds(1)[:2]]
    assert all(isinstance(r["contacts"], list) for r in recs)
    fields = {"period", "t", "seen", "seen_near", "obstacle", "size", "bearing", "clearance"}
    assert all(set(c) == fields for r in recs for c in r["contacts"])
