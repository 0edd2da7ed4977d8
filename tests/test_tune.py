"""mobo tune, the training/test splits and the preset files (docs/tuning.md)."""

import importlib.util
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mobo.cli import main
from mobo.exceptions import ConfigError
from mobo.lab.splits import (
    TEMPLATES,
    TEST_SEED0,
    TRAIN_SEEDS,
    World,
    check_seed_range,
    check_training,
    held_out_worlds,
    training_scenarios,
    training_worlds,
)
from mobo.lab.tune import (
    CONTACT_PENALTY,
    SPACES,
    TIME_PENALTY,
    TuneSpec,
    candidate,
    iwgp_intervals,
    objective,
    preset_file_data,
    space,
    start_values,
    tune,
    tuned_jobs,
    write_preset,
)
from mobo.sim.preset_files import preset_toml, read_preset_file
from mobo.sim.presets import build_preset_file, get_preset

ROOT = Path(__file__).resolve().parent.parent

#: The studies need optuna (the "tune" extra); the splits, spaces and files do not.
needs_optuna = pytest.mark.skipif(importlib.util.find_spec("optuna") is None,
                                  reason="optuna not installed (pip install 'mobo[tune]')")


# ----------------------------------------------------------------------------- splits
def test_test_split_is_fixed_large_and_disjoint_from_training():
    """The test split has >= 100 worlds over both generator kinds, all at seeds >= TEST_SEED0."""
    worlds = held_out_worlds()
    assert len(worlds) >= 100 and {w.scenario for w in worlds} == set(TEMPLATES)
    seeds = {w.world_seed for w in worlds} | {w.seed for w in worlds}
    assert min(seeds) >= TEST_SEED0 and not seeds & set(TRAIN_SEEDS)
    assert held_out_worlds() == worlds


def test_test_worlds_build_with_their_seeds():
    """The first test worlds of each template build, each with generated obstacles."""
    from mobo.sim.scenario import build_world

    worlds = held_out_worlds(2)
    layouts = [len(build_world(w.scenario, seed=w.world_seed).generated) for w in worlds]
    assert all(n > 0 for n in layouts)


def test_templates_have_one_generator_kind_each():
    """The templates are generator scenarios of distinct kinds (clutter, cave)."""
    from mobo.sim.scenario import load_scenario

    kinds = [tuple(g.kind for g in load_scenario(t).generators) for t in TEMPLATES]
    assert sorted(kinds) == [("cave",), ("clutter",)]


def test_training_worlds_are_seeded_and_in_the_training_range():
    """The same seed gives the same worlds; every seed lies in TRAIN_SEEDS; fixed layouts keep
    the file's layout."""
    a, b = training_worlds(12, seed=3), training_worlds(12, seed=3)
    assert a == b and a != training_worlds(12, seed=4)
    assert all(w.seed in TRAIN_SEEDS for w in a)
    fixed = [w for w in a if w.scenario in ("train_offset_wall", "train_posts")]
    assert fixed and all(w.world_seed is None for w in fixed)
    assert {w.scenario for w in a} == set(training_scenarios()) | set(TEMPLATES)


def test_training_scenarios_are_tagged_train_and_not_suite():
    """The train-tagged scenarios exist and none of them is in the suite."""
    from mobo.sim.scenario import load_scenario

    names = training_scenarios()
    assert len(names) >= 3
    assert all("suite" not in load_scenario(n).tags for n in names)


def test_test_seeds_are_refused():
    """A seed range or a world reaching the held-out seeds is a ConfigError that says so."""
    with pytest.raises(ConfigError, match="held-out test seeds"):
        check_seed_range(range(9_000, TEST_SEED0 + 5))
    with pytest.raises(ConfigError, match="held-out test seed"):
        check_training([World("clutter", TEST_SEED0 + 3, 5_000)])
    with pytest.raises(ConfigError, match="held-out test seed"):
        TuneSpec("iwgp", worlds=(World("cave", 2_000, TEST_SEED0),))
    with pytest.raises(ConfigError, match="outside the training seeds"):
        check_training([World("clutter", 7, 7)])


def test_cli_refuses_test_seeds(capsys):
    """`mobo tune --world-seeds` over the test seeds exits 2 before any episode."""
    rc = main(["tune", "--methods", "iwgp", "--world-seeds", f"{TEST_SEED0}-{TEST_SEED0 + 99}"])
    assert rc == 2
    assert "held-out test seeds" in capsys.readouterr().err


# ----------------------------------------------------------------------------- spaces
def test_iwgp_intervals_always_give_a_weight_polytope():
    """Any draw gives 0 <= lo <= hi <= 1 with sum(lo) <= 1 <= sum(hi)."""
    rng = np.random.default_rng(0)
    for _ in range(2000):
        iv = np.array(iwgp_intervals(rng.uniform(0.05, 1, 3), rng.uniform(0, 1, 3)))
        lo, hi = iv[:, 0], iv[:, 1]
        assert np.all(0 <= lo) and np.all(lo <= hi + 1e-15) and np.all(hi <= 1 + 1e-15)
        assert lo.sum() <= 1 + 1e-12 and hi.sum() >= 1 - 1e-12


def _draw(method, rng):
    out = {}
    for p in space(method):
        out[p.name] = (p.choices[int(rng.integers(len(p.choices)))] if p.choices
                       else float(rng.uniform(p.low, p.high)))
    return out


@pytest.mark.parametrize("method", sorted(SPACES))
def test_every_candidate_builds_a_controller(method):
    """Random parameters of every space give a preset whose controller builds and steps."""
    from mobo.control.catalogue import make_controller
    from mobo.types import Observation, RobotSpec

    spec = RobotSpec(radius=0.08, v_max=0.3, omega_max=1.5, accel_max=1.0, alpha_max=4.0)

    rng = np.random.default_rng(1)
    base = get_preset("cylinder")
    for _ in range(5):
        pre = candidate(base, method, _draw(method, rng), "x")
        ctrl = make_controller(method, spec, "grid", {}, **pre.controller,
                               behaviours=pre.make_behaviours(),
                               method_options=pre.method_options_for(method))
        cmd = ctrl.step(Observation(np.array([[0.5, 0.1]]), (2.0, 0.0), 0.1, 0.0))
        assert math.isfinite(cmd.v) and math.isfinite(cmd.omega)


def test_spaces_tune_their_own_parameters():
    """Weighted tunes weights, goal aspirations, hierarchical order and tolerance, IWGP
    intervals and aspirations; all of them beta, T_h and the safety margin."""
    names = {m: {p.name for p in space(m)} for m in SPACES}
    shared = {"heading.beta", "heading.horizon", "safety_margin"}
    assert all(shared <= n for n in names.values())
    assert {"forward.weight", "heading.weight", "clearance.weight"} <= names["weighted"]
    assert {"order", "tolerance"} <= names["hierarchical"]
    assert {"clearance.aspiration", "heading.high"} <= names["iwgp"]
    assert "clearance.aspiration" in names["goal"] and "order" not in names["goal"]


def test_unknown_method_has_no_space():
    """A peer (no tuning space) is a ConfigError naming the tunable methods."""
    with pytest.raises(ConfigError, match="weighted"):
        TuneSpec("dwa")


def test_objective_penalties():
    """Objective: success minus CONTACT_PENALTY per contact and TIME_PENALTY x time fraction."""
    recs = [{"success": True, "collided": False, "time_s": 30.0},
            {"success": False, "collided": True, "time_s": 60.0}]
    want = ((1 - TIME_PENALTY * 0.5) + (-CONTACT_PENALTY - TIME_PENALTY)) / 2
    assert objective(recs, [60.0, 60.0]) == pytest.approx(want)


def test_objective_charges_a_failure_the_whole_limit():
    """A failed episode that ends early (stuck at 10 s) costs as much as one that times out:
    failing fast is not rewarded; a success still gains by arriving sooner."""
    stuck = {"success": False, "collided": False, "time_s": 10.0}
    timeout = {"success": False, "collided": False, "time_s": 60.0}
    assert objective([stuck], [60.0]) == objective([timeout], [60.0]) == -TIME_PENALTY
    fast, slow = ({"success": True, "collided": False, "time_s": t} for t in (20.0, 40.0))
    assert objective([fast], [60.0]) > objective([slow], [60.0])


# ----------------------------------------------------------------------------- a study
def _spec(**kw):
    return TuneSpec("iwgp", "cylinder", **{"trials": 2, "episodes": 2, "solver": "grid",
                                           "time_limit": 2.0, **kw})


@needs_optuna
def test_tiny_study_resumes_and_writes_a_loadable_preset(tmp_path):
    """A 2 trials x 2 episodes study resumes from its journal and its preset file loads back
    with the same settings hash."""
    storage = f"journal:{tmp_path / 'study.log'}"
    first = tune(_spec(trials=1), storage)
    assert first.trials == 1
    result = tune(_spec(), storage)
    assert result.trials == 2 and result.provenance["budget_episodes"] == 4
    assert result.preset.name == "tuned-cylinder-iwgp"
    path = write_preset(result, tmp_path)
    data = read_preset_file(path)
    assert data["provenance"]["train_worlds"] == [w.label() for w in _spec().worlds]
    assert data["provenance"]["seed"] == 0 and "commit" in data["provenance"]
    again = build_preset_file(data, str(path))
    assert again.digest() == result.preset.digest()
    assert again.values() == result.preset.values()


@needs_optuna
def test_resume_with_other_settings_is_refused(tmp_path):
    """A stored study run with other episodes is not silently continued."""
    storage = f"journal:{tmp_path / 'study.log'}"
    tune(_spec(trials=1), storage)
    with pytest.raises(ConfigError, match="other settings"):
        tune(_spec(trials=1, episodes=3), storage)


def test_same_worlds_for_every_method():
    """Every method's study runs the same training worlds (the equal budget)."""
    worlds = {m: TuneSpec(m, episodes=6).worlds for m in SPACES}
    assert len({w for w in worlds.values()}) == 1


@needs_optuna
def test_bad_storage_text():
    """A storage that is neither a URL nor a journal file is a ConfigError."""
    from mobo.lab.tune import make_storage

    with pytest.raises(ConfigError, match="sqlite"):
        make_storage("study.db")


@needs_optuna
def test_cli_tiny_study_then_compare_with_tuned(tmp_path, capsys):
    """`mobo tune --write` prints the budget and writes the preset; `mobo compare --preset
    tuned` (in a process reading $MOBO_PRESETS) runs every method at its tuned preset."""
    rc = main(["tune", "--methods", "iwgp,weighted", "--trials", "2", "--episodes", "2",
               "--time-limit", "2", "--jobs", "1", "--write", "--out", str(tmp_path),
               "--quiet"])
    assert rc == 0
    out = capsys.readouterr().out
    assert "budget 2 trials x 2 episodes = 4 episodes per method" in out
    assert (tmp_path / "tuned-cylinder-iwgp.toml").is_file()
    assert main(["tune", "--methods", "iwgp", "--trials", "1", "--episodes", "1", "--write",
                 "--out", str(tmp_path), "--quiet"]) == 2  # exists: needs --force
    records = tmp_path / "records.json"
    env = {**os.environ, "MOBO_PRESETS": str(tmp_path)}
    subprocess.run([sys.executable, "-m", "mobo", "compare", "paper_fig6", "--methods",
                    "iwgp,weighted", "--preset", "tuned", "--solver", "grid", "--time-limit",
                    "2", "--jobs", "1", "--no-progress", "--json", str(records)],
                   check=True, capture_output=True, env=env, cwd=ROOT, timeout=300)
    recs = json.loads(records.read_text())
    assert [r["preset"] for r in recs] == ["tuned-cylinder-iwgp", "tuned-cylinder-weighted"]


def test_tuned_jobs_name_mobo_tune_when_missing():
    """`--preset tuned` without a tuned preset names the mobo tune command to run."""
    from mobo.lab.compare import Job

    with pytest.raises(ConfigError, match="mobo tune --method goal --plant jackal"):
        tuned_jobs([Job("paper_fig5", "goal", "jackal", 0)])


def test_preset_file_data_writes_only_known_keys():
    """The preset file of a result has the file format's keys and reads back as TOML."""
    import tomllib

    from mobo.lab.tune import TuneResult

    spec = _spec()
    values = _draw("iwgp", np.random.default_rng(2))
    pre = candidate(get_preset("cylinder"), "iwgp", values, "tuned-cylinder-iwgp")
    res = TuneResult(spec, 0.5, values, 0, 2, pre, {"seed": 0})
    text = preset_toml(preset_file_data(res))
    assert tomllib.loads(text)["base"] == "cylinder"
    assert build_preset_file(tomllib.loads(text), "x").digest() == pre.digest()


# ----------------------------------------------------------------------------- presets
def test_paper_preset_is_the_papers_literal_settings():
    """paper: T_h = the cylinder's control period, beta 45 deg, library intervals/aspirations."""
    from mobo.control.behaviours import Clearance, Forward, Heading

    pre = get_preset("paper")
    fwd, head, clr = pre.make_behaviours()
    assert head.horizon == pytest.approx(0.05) and head.beta == pytest.approx(math.pi / 4)
    assert head.interval == Heading().interval and head.aspiration == Heading().aspiration
    assert fwd.key() == Forward().key() and clr.key() == Clearance().key()
    assert pre.method_options == {}
    snake = get_preset("paper-snake")
    assert snake.plant_params == get_preset("snake").plant_params
    assert snake.make_behaviours()[1].beta == pytest.approx(math.pi / 4)


def test_preset_file_errors_name_the_file():
    """An unknown key or a built-in name in a preset file is a ConfigError naming it."""
    from mobo.sim.presets import preset_from_file

    with pytest.raises(ConfigError, match="f.toml: colour"):
        build_preset_file({"name": "x", "colour": 1}, "f.toml")
    with pytest.raises(ConfigError, match="built-in preset"):
        preset_from_file({"name": "cylinder"}, "f.toml")


def test_shipped_preset_files_are_packaged():
    """Every shipped preset file is read by the registry (and the wheel glob covers them)."""
    from mobo.sim.preset_files import PRESET_DIR
    from mobo.sim.presets import FILE_PRESETS

    shipped = sorted(PRESET_DIR.glob("*.toml"))
    assert {p.stem for p in shipped} <= set(FILE_PRESETS)


def test_compare_runs_the_test_split(tmp_path, capsys):
    """`mobo compare --split test` runs every method on the same held-out worlds and seeds."""
    out = tmp_path / "test.json"
    rc = main(["compare", "--split", "test", "--worlds-per-template", "1", "--methods",
               "iwgp,weighted", "--solver", "grid", "--time-limit", "1", "--jobs", "1",
               "--no-progress", "--json", str(out)])
    assert rc == 0
    assert "held-out test split (2 worlds)" in capsys.readouterr().out
    recs = json.loads(out.read_text())
    assert sorted((r["scenario"], r["method"]) for r in recs) == [
        ("cave", "iwgp"), ("cave", "weighted"), ("clutter", "iwgp"), ("clutter", "weighted")]
    assert {(r["seed"], r["world_seed"]) for r in recs} == {(TEST_SEED0, TEST_SEED0)}


def test_compare_split_and_scenarios_conflict(capsys):
    """Scenarios and --split test together are refused."""
    assert main(["compare", "paper_fig5", "--split", "test", "--no-progress"]) == 2
    assert "split" in capsys.readouterr().err


@pytest.mark.parametrize("method", sorted(SPACES))
def test_first_trial_is_the_untuned_preset(method):
    """start_values rebuilt as a candidate gives the base preset's episode bit for bit."""
    from mobo import simulate

    base = get_preset("cylinder")
    pre = candidate(base, method, start_values(base, method), "x")
    a = simulate("paper_fig5", method=method, solver="grid", record=False, time_limit=3.0)
    b = simulate("paper_fig5", method=method, solver="grid", record=False, time_limit=3.0,
                 preset=pre)
    assert np.array_equal(a.pose, b.pose) and np.array_equal(a.command, b.command)


@needs_optuna
def test_study_starts_from_the_untuned_preset():
    """Trial 0 of every study has the base preset's parameter values."""
    result = tune(_spec(trials=1, episodes=1))
    assert result.best_trial == 0
    want = start_values(get_preset("cylinder"), "iwgp")
    assert result.best_params == pytest.approx(want)


# ----------------------------------------------------------------------------- issue 14 loose ends
@pytest.mark.parametrize("plant", ["cylinder", "snake"])
def test_margin_is_bounded_below_by_the_derived_rule(plant):
    """Every space's safety margin starts at mobo.control.defaults.safety_margin of the plant's
    spec (never 0), and the sampler's draws stay in it."""
    from mobo.control.defaults import safety_margin
    from mobo.lab.tune import plant_spec

    want = safety_margin(plant_spec(get_preset(plant), plant))
    assert want > 0
    for method in SPACES:
        (margin,) = [p for p in space(method, plant) if p.name == "safety_margin"]
        assert margin.low == want and margin.high > margin.low


def test_margin_floor_follows_the_plants_spec():
    """A plant with a larger speed ramp gets a larger floor (the rule, not a constant):
    20 m/s^2 over 0.05 s gives 2.5 cm + 5 mm = 3 cm."""
    import dataclasses

    from mobo.lab.tune import margin_param

    fast = dataclasses.replace(get_preset("cylinder"), spec={"accel_max": 20.0})
    assert margin_param("cylinder", fast).low == pytest.approx(0.03)
    assert margin_param("cylinder").low == pytest.approx(0.01)


@needs_optuna
def test_study_never_samples_below_the_margin_floor():
    """A study's sampled trials (random start-up) all have safety_margin >= the floor."""
    import optuna

    from mobo.lab.tune import margin_param

    floor = margin_param("cylinder").low
    study = optuna.create_study(sampler=optuna.samplers.TPESampler(seed=0))
    params = space("goal", "cylinder")
    for _ in range(30):
        trial = study.ask()
        values = {p.name: p.suggest(trial) for p in params}
        study.tell(trial, 0.0)
        assert values["safety_margin"] >= floor


def test_start_values_of_a_derived_preset_are_the_controllers_own():
    """On the `defaults` preset (no behaviours, no margin, no method options) trial 0 holds
    what the controller derives: T_h, beta, the margin and the hierarchical tolerance."""
    from mobo.control import defaults
    from mobo.lab.tune import plant_spec

    base = get_preset("defaults")
    spec = plant_spec(base, "cylinder")
    v = start_values(base, "hierarchical", "cylinder")
    assert v["heading.horizon"] == defaults.heading_horizon(spec)
    assert v["heading.beta"] == defaults.HEADING_BETA
    assert v["safety_margin"] == defaults.safety_margin(spec)
    assert v["tolerance"] == defaults.method_options("hierarchical")["tolerance"]


@pytest.mark.parametrize(("base_name", "plant", "method"), [
    ("cylinder", "cylinder", "weighted"), ("cylinder", "cylinder", "iwgp-scheduled"),
    ("snake", "snake", "hierarchical"), ("snake", "snake", "iwgp"),
    ("defaults", "cylinder", "hierarchical"), ("defaults", "cylinder", "goal")])
def test_trial_zero_is_the_base_preset_on_a_training_world(base_name, plant, method):
    """Trial 0's candidate (start_values on the base preset) runs the first training world
    exactly as `mobo compare` does with the base preset: the same records and, bit for bit,
    the same poses and commands."""
    from mobo import simulate
    from mobo.lab.compare import Job, run_jobs

    base = get_preset(base_name)
    w = TuneSpec(method, plant, trials=1, episodes=1).worlds[0]
    pre = candidate(base, method, start_values(base, method, plant), "trial-0")
    kw = dict(method=method, plant=plant, seed=w.seed, world_seed=w.world_seed, solver="grid",
              time_limit=3.0, record=False)
    a, b = simulate(w.scenario, preset=base_name, **kw), simulate(w.scenario, preset=pre, **kw)
    assert np.array_equal(a.pose, b.pose) and np.array_equal(a.command, b.command)
    jobs = [Job(w.scenario, method, plant, w.seed, "grid", 3.0,
                options={"preset": p, "world_seed": w.world_seed}) for p in (base_name, pre)]
    ra, rb = run_jobs(jobs, 1, progress=False)
    # the preset's name and hash differ; decision times are wall-clock measurements
    same = [k for k in ra if not k.startswith(("preset", "decision_ms"))]
    assert len(same) > 20 and all(ra[k] == rb[k] for k in same)


@needs_optuna
def test_resume_under_other_bounds_is_refused(tmp_path):
    """A stored study whose space had other ranges (e.g. the old margin from 0) is refused,
    naming the space, rather than continued with trials outside the new bounds."""
    from mobo.lab.tune import _study

    storage = f"journal:{tmp_path / 'study.log'}"
    spec = _spec(trials=1)
    old = {**spec.settings(), "space": {**spec.settings()["space"], "safety_margin": [0, 0.05]}}
    study = _study(spec, storage)
    study.set_user_attr("settings", {k: v for k, v in old.items() if k != "trials"})
    with pytest.raises(ConfigError, match="space"):
        tune(spec, storage)


@pytest.mark.parametrize("method", sorted(SPACES))
def test_tuned_snake_presets_are_shipped_and_picked(method):
    """Every method has a shipped tuned-snake-<method> on the snake base, with a safety margin
    at or above the snake's derived floor, and `--preset tuned` with the snake picks it."""
    from mobo.lab.compare import Job
    from mobo.lab.tune import margin_param
    from mobo.sim.preset_files import PRESET_DIR

    name = f"tuned-snake-{method}"
    data = read_preset_file(PRESET_DIR / f"{name}.toml")
    assert data["base"] == "snake" and data["provenance"]["plant"] == "snake"
    assert get_preset(name).controller["safety_margin"] >= margin_param("snake").low
    (job,) = tuned_jobs([Job("train_posts", method, "snake", 1000)])
    assert job.options["preset"] == name
