"""The snake before and after reversing (issue 15, items 2 and 5): training worlds and the suite.

Runs the snake with the grid back end, one process (``n_jobs=1``), reactive and guided
(``map-stalled``, the snake presets' guide), and prints per method: success, episodes with a
contact, stuck, never moved (path under :data:`NEVER_MOVED` m) and backward commands.

    PYTHONPATH=<checkout> python docs/experiments/reverse_study.py train 12 out.json
    PYTHONPATH=<checkout> python docs/experiments/reverse_study.py suite 3 out.json
    PYTHONPATH=<checkout> python docs/experiments/reverse_study.py train 12 out.json iwgp guided

``train N``: ``N`` training worlds (:func:`mobo.lab.splits.training_worlds`, seeds 1000-9999:
the only episodes any number here was chosen on) x the four methods. ``suite K``: the shipped
suite x seeds 0..K-1 x the four methods (reported only). Run it once with ``PYTHONPATH`` at
the base commit and once at the branch to compare.
"""

from __future__ import annotations

import json
import sys
from collections import defaultdict
from typing import Any

import numpy as np

from mobo.lab.compare import DEFAULT_METHODS, Job, make_jobs
from mobo.lab.splits import split_jobs, training_worlds

#: An episode whose path is shorter than this [m] never moved.
NEVER_MOVED = 0.10
GUIDES: dict[str, Any] = {"reactive": False, "guided": {"engage": "stalled"}}


def run(job: Job) -> dict[str, Any]:
    """One episode's outcome numbers."""
    from mobo.sim.loop import simulate

    ep = simulate(job.scenario, method=job.method, plant="snake", seed=job.seed, solver="grid",
                  record=False, **job.options)
    xy = ep.pose[:, :2]
    length = float(np.hypot(*np.diff(xy, axis=0).T).sum())
    return {"scenario": job.scenario, "method": job.method, "seed": job.seed,
            "outcome": ep.outcome, "contact": bool(ep.contacts), "length": length,
            "backward": int((ep.command[:, 0] < 0).sum()),
            "recovering": sum(1 for s in ep.status if s == "recovering")}


def jobs(split: str, n: int, guide: Any) -> list[Job]:
    """The episodes of one split and guide setting."""
    methods = list(DEFAULT_METHODS)
    if split == "train":
        out = split_jobs(training_worlds(n), methods, "snake", "grid")
    else:
        out = make_jobs(_suite(), methods, range(n), "snake", "grid")
    return [Job(j.scenario, j.method, "snake", j.seed, "grid", None,
                {**j.options, "guide": guide}) for j in out]


def _suite() -> list[str]:
    from mobo.sim.scenario import list_scenarios

    return list_scenarios(tag="suite")


def table(records: list[dict[str, Any]]) -> None:
    """Per-method rows and the u_trap row."""
    by: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for r in records:
        by[r["method"]].append(r)
    print(f"{'method':<14}{'n':>4}{'success%':>10}{'contact':>9}{'stuck':>7}{'never':>7}"
          f"{'back-eps':>9}")
    for m, rs in by.items():
        n = len(rs)
        print(f"{m:<14}{n:>4}{100 * sum(r['outcome'] == 'success' for r in rs) / n:>10.0f}"
              f"{sum(r['contact'] for r in rs):>9}{sum(r['outcome'] == 'stuck' for r in rs):>7}"
              f"{sum(r['length'] < NEVER_MOVED for r in rs):>7}"
              f"{sum(r['backward'] > 0 for r in rs):>9}")
    trap = [r for r in records if r["scenario"] == "u_trap"]
    if trap:
        ok = sum(r["outcome"] == "success" for r in trap)
        print(f"u_trap: {ok}/{len(trap)} success "
              f"({', '.join(sorted({r['outcome'] for r in trap}))})")


def main(argv: list[str]) -> None:
    """``split n [out.json [methods [guides]]]`` (comma-separated; default: all)."""
    split, n = argv[0], int(argv[1])
    methods = argv[3].split(",") if len(argv) > 3 else None
    guides = argv[4].split(",") if len(argv) > 4 else list(GUIDES)
    everything = []
    for name in guides:
        recs = []
        for j in jobs(split, n, GUIDES[name]):
            if methods is None or j.method in methods:
                recs.append(run(j))
                print(" ", name, recs[-1], flush=True)
        for r in recs:
            r["guide"] = name
        everything += recs
        print(f"== {split} {n}, {name}")
        table(recs)
        sys.stdout.flush()
    if len(argv) > 2:
        with open(argv[2], "w") as f:
            json.dump(everything, f)


if __name__ == "__main__":
    main(sys.argv[1:])
