"""``mobo compare``: every scenario x method x seed, Table 1 as markdown, records as JSON.

With no scenario arguments the shipped suite (``list_scenarios(tag="suite")``) is run. The
episodes are independent and seeded, so the records do not depend on ``--jobs`` (only the
wall-clock decision times do). See docs/metrics.md for the columns and docs/results.md for
the tables this produced.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from typing import Any

from mobo.exceptions import ConfigError
from mobo.run import GUIDES, add_guide_argument

#: The four decision methods of the paper, in Table 1 order.
DEFAULT_METHODS = ("weighted", "hierarchical", "iwgp", "goal")


@dataclass(frozen=True)
class Job:
    """One episode to run: scenario, method, plant, seed and options."""

    scenario: str
    method: str
    plant: str | None
    seed: int
    solver: str = "ipopt"
    time_limit: float | None = None
    options: dict[str, Any] = field(default_factory=dict)


def run_job(job: Job) -> dict[str, Any]:
    """Run one episode and return its metric record (a worker function)."""
    from mobo.metrics import episode_record
    from mobo.simulate import simulate

    ep = simulate(job.scenario, method=job.method, plant=job.plant, seed=job.seed,
                  solver=job.solver, record=False, time_limit=job.time_limit, **job.options)
    return episode_record(ep)


def _worker_init() -> None:
    # one thread per worker: the processes are the parallelism
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")


def run_jobs(jobs: Sequence[Job], n_jobs: int | None = None,
             progress: bool = True) -> list[dict[str, Any]]:
    """Run episodes, in a local process pool when ``n_jobs > 1``.

    Args:
        jobs: the episodes.
        n_jobs: worker processes (default: every core; 1 runs in this process).
        progress: show a tqdm progress bar on stderr.

    Returns:
        The records in the order of ``jobs`` (independent of ``n_jobs``).

    """
    from tqdm import tqdm

    n = os.cpu_count() or 1 if n_jobs is None else int(n_jobs)
    if n < 1:
        raise ConfigError("jobs", f"must be >= 1, got {n_jobs}")
    n = min(n, max(1, len(jobs)))
    out: list[dict[str, Any] | None] = [None] * len(jobs)
    bar = tqdm(total=len(jobs), disable=not progress, file=sys.stderr, unit="episode",
               dynamic_ncols=True)
    try:
        if n == 1:
            for i, job in enumerate(jobs):
                out[i] = run_job(job)
                bar.update()
        else:
            with ProcessPoolExecutor(n, initializer=_worker_init) as ex:
                futs = {ex.submit(run_job, job): i for i, job in enumerate(jobs)}
                for f in as_completed(futs):
                    out[futs[f]] = f.result()
                    bar.update()
    finally:
        bar.close()
    return [r for r in out if r is not None]


def make_jobs(scenarios: Sequence[str], methods: Sequence[str], seeds: Sequence[int],
              plant: str | None = None, solver: str = "ipopt",
              time_limit: float | None = None) -> list[Job]:
    """Every scenario x method x seed, in that nesting order."""
    return [Job(s, m, plant, int(k), solver, time_limit) for s in scenarios for m in methods
            for k in seeds]


def _methods(text: str) -> list[str]:
    from mobo.methods import METHODS
    from mobo.registry import Registry

    names = [m.strip() for m in text.split(",") if m.strip()]
    if not names:
        raise ConfigError("methods", "give at least one method")
    reg: Registry = METHODS
    for m in names:
        reg.get(m)  # unknown names raise with "did you mean"
    return names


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
    parser.add_argument("--solver", default="ipopt", help="back end (default: %(default)s)")
    parser.add_argument("--time-limit", type=float, default=None,
                        help="override every scenario's time limit [s]")
    parser.add_argument("--jobs", type=int, default=None,
                        help="worker processes (default: all cores)")
    parser.add_argument("--json", metavar="OUT", default=None,
                        help="write the episode records to OUT as a JSON list")
    parser.add_argument("--extended", action="store_true",
                        help="add path length, collision/stuck/timeout and oscillation columns")
    parser.add_argument("--per-scenario", action="store_true",
                        help="also print the scenario x method outcome matrix")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_guide_argument(parser)


def run(args: argparse.Namespace) -> int:
    """Run ``mobo compare``."""
    from mobo.metrics import outcome_matrix_markdown, table1_markdown
    from mobo.scenario import list_scenarios, load_scenario

    scenarios = list(args.scenarios) or list_scenarios(tag="suite")
    for s in scenarios:
        load_scenario(s)  # fail early on a bad name or file
    methods = _methods(args.methods)
    if args.seeds < 1:
        raise ConfigError("seeds", f"must be >= 1, got {args.seeds}")
    plant = None if args.plant == "scenario" else args.plant
    seeds = range(args.seed0, args.seed0 + args.seeds)
    jobs = make_jobs(scenarios, methods, seeds, plant, args.solver, args.time_limit)
    if args.guide != "none":
        jobs = [dataclasses.replace(j, options={**j.options, "guide": GUIDES[args.guide]})
                for j in jobs]
    t0 = time.perf_counter()
    records = run_jobs(jobs, args.jobs, progress=not args.no_progress)
    wall = time.perf_counter() - t0
    print(f"# Table 1: {len(scenarios)} scenarios x {len(methods)} methods x {args.seeds} "
          f"seed(s), plant {args.plant}, solver {args.solver}"
          + ("" if args.guide == "none" else f", guide {args.guide}") + "\n")
    print(table1_markdown(records, extended=args.extended))
    if args.per_scenario:
        print()
        print(outcome_matrix_markdown(records))
    sim = sum(r["time_s"] for r in records)
    print(f"\n{len(records)} episodes, {sim:.0f} s simulated in {wall:.0f} s wall "
          "(t is the controller's decision time per cycle, in ms)")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(records, fh, indent=1)
            fh.write("\n")
        print(f"wrote {args.json}")
    return 0
