"""Run training worlds with memory overrides: success / contact / stuck per method (issue 12).

Used to choose the cylinder memory's ``duration`` (docs/results.md, "Remaining static
contacts") on training worlds only::

    PYTHONPATH=. python solvers/contact_variants.py dur=3 20 0 weighted,hierarchical OUT.json
    PYTHONPATH=. python solvers/contact_variants.py dur=1.5 20 0 weighted,hierarchical OUT.json

Arguments: overrides (``k=`` clear_sigmas, ``dur=`` duration, comma-separated), the number of
worlds N (the first N of ``training_worlds(40, SEED0)``, the worlds of
``mobo compare --split train --worlds-per-template 40``), SEED0, methods, output JSON.
"""
from __future__ import annotations

import collections
import json
import multiprocessing as mp
import sys
from typing import Any

import numpy as np


def run(args: tuple[str, str, int | None, int, str]) -> dict[str, Any]:
    """One episode (cylinder, grid, the cylinder preset with the memory overrides)."""
    variant, scn, ws, seed, method = args
    import mobo.sim.loop as loop
    from mobo.sim.presets import get_preset

    mem = dict(get_preset("cylinder").memory)
    v = dict(kv.split("=") for kv in variant.split(",") if kv)
    if "k" in v:
        mem["clear_sigmas"] = float(v["k"])
    if "dur" in v:
        mem["duration"] = float(v["dur"])
    ep = loop.simulate(scn, method, plant="cylinder", seed=seed, solver="grid", record=False,
                       world_seed=ws, memory=mem)
    clr = np.asarray(ep.clearance)
    return {"scenario": scn, "world_seed": ws, "seed": seed, "method": method,
            "outcome": ep.outcome, "contact": bool((clr < 0).any()),
            "min_clearance_mm": float(clr.min()) * 1e3}


def main() -> None:
    """Run the worlds x methods on two processes and print the rates."""
    from mobo.lab.splits import training_worlds

    variant, n, seed0 = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
    methods, out = sys.argv[4].split(","), sys.argv[5]
    worlds = training_worlds(40, seed0)[:n]
    jobs = [(variant, w.scenario, w.world_seed, w.seed, m) for w in worlds for m in methods]
    with mp.Pool(2) as pool:
        res = pool.map(run, jobs, chunksize=1)
    with open(out, "w") as f:
        json.dump(res, f)
    by = collections.defaultdict(list)
    for r in res:
        by[r["method"]].append(r)
    for m, rs in by.items():
        k = len(rs)
        print(f"{variant:16s} {m:13s} n={k} "
              f"success {100 * sum(r['outcome'] == 'success' for r in rs) / k:5.1f}% "
              f"contact {100 * sum(r['contact'] for r in rs) / k:5.1f}% "
              f"stuck {100 * sum(r['outcome'] == 'stuck' for r in rs) / k:5.1f}%")


if __name__ == "__main__":
    main()
