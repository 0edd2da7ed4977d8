"""``mobo compare``: the command line of :mod:`mobo.lab.compare`."""

from __future__ import annotations

import argparse
import dataclasses
import time
from typing import Any

from mobo.cli.options import add_guide_argument, add_solver_argument
from mobo.cli.presets import add_preset_argument, check_preset
from mobo.control.catalogue import parse_methods
from mobo.exceptions import ConfigError, Interrupted
from mobo.lab.compare import DEFAULT_METHODS, Job, make_jobs, run_jobs
from mobo.lab.files import atomic_write_json, check_output
from mobo.sim.loop import GUIDE_MODES

#: Training worlds of ``mobo compare --split train`` by default.
TRAIN_WORLDS = 40


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``mobo compare``."""
    parser.add_argument("scenarios", nargs="*", metavar="SCENARIO",
                        help="scenario names or files (default: the shipped suite)")
    parser.add_argument("--methods", default=",".join(DEFAULT_METHODS),
                        help="comma-separated decision methods (default: %(default)s)")
    parser.add_argument("--plant", default="cylinder",
                        help="plant for every scenario: cylinder or snake (default: %(default)s;"
                             " 'scenario' keeps each file's plant)")
    parser.add_argument("--seeds", type=int, default=1,
                        help="number of seeds per scenario and method, 0..N-1 (default: 1)")
    parser.add_argument("--seed0", type=int, default=0, help="first seed (default: 0)")
    add_solver_argument(parser)
    parser.add_argument("--time-limit", type=float, default=None,
                        help="override every scenario's time limit [s]")
    parser.add_argument("--jobs", type=int, default=None,
                        help="worker processes (default: all cores)")
    parser.add_argument("--json", metavar="OUT", default=None,
                        help="write the episode records to OUT as a JSON list (atomically; "
                             "after Ctrl-C, the finished ones)")
    parser.add_argument("--force", action="store_true", help="overwrite an existing --json file")
    parser.add_argument("--extended", action="store_true",
                        help="add path length, collision/stuck/timeout and oscillation columns")
    parser.add_argument("--per-scenario", action="store_true",
                        help="also print the scenario x method outcome matrix")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--columns", choices=("faithful", "legacy"), default="faithful",
                        help="Table 1 columns: the paper's quantities (docs/metrics.md) or the "
                             "first tables' (minimum clearance, maximum deviation, decision "
                             "time as t) (default: %(default)s)")
    parser.add_argument("--split", choices=("test", "train", "safety"), default=None,
                        help="run a split instead of scenarios: 'test' = the held-out "
                             "generator templates at the fixed test seeds, 'train' = training "
                             "worlds (train-tagged scenarios and the templates at training "
                             "seeds drawn with --seed0, the worlds mobo tune draws from), "
                             "'safety' = the safety evaluation set (5 generated templates x "
                             "40 reserved seeds from 200000) (docs/tuning.md)")
    parser.add_argument("--worlds-per-template", type=int, default=None, metavar="N",
                        help="with --split test: the first N worlds of each template "
                             "(default: all 60; --split safety: all 40); with --split train: "
                             "N worlds in all "
                             f"(default: {TRAIN_WORLDS})")
    parser.add_argument("--versus", default=None, metavar="METHOD",
                        help="also print each method's success and contact-free rate paired "
                             "with METHOD's on the same episodes: Wilson 95 %% intervals and "
                             "the exact McNemar test (mobo.lab.paired)")
    add_guide_argument(parser)
    add_preset_argument(parser, "each plant's, <plant> or <plant>-guided with --guide; "
                                "'tuned': each method's tuned-<plant>-<method> (mobo tune)")


def _jobs(args: argparse.Namespace, scenarios: list[str], methods: list[str]) -> list[Job]:
    """The episodes of ``mobo compare``: scenarios x methods x seeds with guide and preset."""
    if args.seeds < 1:
        raise ConfigError("seeds", f"must be >= 1, got {args.seeds}")
    check_preset(None if args.preset == "tuned" else args.preset)
    plant = None if args.plant == "scenario" else args.plant
    seeds = range(args.seed0, args.seed0 + args.seeds)
    if args.split == "test":
        from mobo.lab.splits import TEST_WORLDS_PER_TEMPLATE, held_out_worlds, split_jobs

        n = args.worlds_per_template or TEST_WORLDS_PER_TEMPLATE
        jobs = split_jobs(held_out_worlds(n), methods, plant, args.solver, args.time_limit)
    elif args.split == "safety":
        from mobo.lab.splits import SAFETY_WORLDS_PER_TEMPLATE, safety_worlds, split_jobs

        n = args.worlds_per_template or SAFETY_WORLDS_PER_TEMPLATE
        jobs = split_jobs(safety_worlds(n), methods, plant, args.solver, args.time_limit)
    elif args.split == "train":
        from mobo.lab.splits import split_jobs, training_worlds

        worlds = training_worlds(args.worlds_per_template or TRAIN_WORLDS, seed=args.seed0)
        jobs = split_jobs(worlds, methods, plant, args.solver, args.time_limit)
    else:
        jobs = make_jobs(scenarios, methods, seeds, plant, args.solver, args.time_limit)
    extra: dict[str, Any] = {}
    if args.guide != "none":
        extra["guide"] = GUIDE_MODES[args.guide]
    if args.preset is not None:
        extra["preset"] = args.preset
    if extra:
        jobs = [dataclasses.replace(j, options={**j.options, **extra}) for j in jobs]
    if args.preset == "tuned":
        from mobo.lab.tune import tuned_jobs

        jobs = tuned_jobs(jobs)
    return jobs


def _print_paired(records: list[dict[str, Any]], reference: str) -> None:
    """The paired tables of ``--versus``: success and contact-free rate against ``reference``."""
    from mobo.lab.paired import paired_markdown, paired_table

    for field in ("success", "contact_free"):
        print(f"\n{field} paired with {reference} (Wilson 95 %, exact McNemar):\n")
        print(paired_markdown(paired_table(records, reference, field), reference, field))


def run(args: argparse.Namespace) -> int:
    """Run ``mobo compare``."""
    from mobo.lab.captions import beyond_paper
    from mobo.lab.metrics import outcome_matrix_markdown, table1_markdown
    from mobo.sim.scenario import list_scenarios, load_scenario

    if args.json:
        check_output(args.json, "--json", overwrite=args.force)
    if args.split and args.scenarios:
        raise ConfigError("split", "give either scenarios or --split test, not both")
    scenarios = list(args.scenarios) or ([] if args.split else list_scenarios(tag="suite"))
    for s in scenarios:
        load_scenario(s)  # fail early on a bad name or file
    methods = parse_methods(args.methods)
    if args.versus is not None and args.versus not in methods:
        raise ConfigError("versus", f"{args.versus!r} is not among --methods "
                                    f"({', '.join(methods)})")
    jobs = _jobs(args, scenarios, methods)
    t0 = time.perf_counter()
    try:
        records = run_jobs(jobs, args.jobs, progress=not args.no_progress)
    except Interrupted as e:
        if not (args.json and e.records):
            raise
        atomic_write_json(args.json, e.records)
        raise Interrupted(e.records, e.total, f"{len(e.records)} of {e.total} episodes "
                          f"finished; wrote their records to {args.json}") from None
    wall = time.perf_counter() - t0
    split_name = {"test": "held-out test", "safety": "safety"}.get(args.split, "training")
    what = (f"the {split_name} split ({len(jobs) // len(methods)} worlds)" if args.split
            else f"{len(scenarios)} scenarios")
    print(f"# Table 1: {what} x {len(methods)} methods"
          + ("" if args.split else f" x {args.seeds} seed(s)")
          + f", plant {args.plant}, solver {args.solver}"
          + ("" if args.guide == "none" else f", guide {args.guide}")
          + ("" if args.preset is None else f", preset {args.preset}") + "\n")
    print(table1_markdown(records, extended=args.extended, columns=args.columns))
    print("\n" + beyond_paper(records))
    if args.per_scenario:
        print()
        print(outcome_matrix_markdown(records))
    if args.versus:
        _print_paired(records, args.versus)
    sim = sum(r["time_s"] for r in records)
    print(f"\n{len(records)} episodes, {sim:.0f} s simulated in {wall:.0f} s wall "
          + ("(t is the controller's decision time per cycle, in ms)" if args.columns ==
             "legacy" else "(t: response time, docs/metrics.md; decision: ms per cycle)"))
    if args.json:
        atomic_write_json(args.json, records)
        print(f"wrote {args.json}")
    return 0
