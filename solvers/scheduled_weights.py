"""Min-max vs scheduled IWGP on generated training worlds: outcomes and weight jumps.

Issue 14, item 4 (docs/formulation.md, "A second reading: scheduled weights"). Runs every
method on ``--worlds`` training worlds of the generator templates (``clutter``, ``cave``;
world and episode seeds drawn from the training range 1000-9999 with ``--draw-seed``; the
test seeds are refused) in this process, one episode at a time, and prints per method the
success, contact, stuck and timeout counts, the share of satisficed cycles and the
weight-jump statistics
(:func:`mobo.lab.jumps.weight_jumps`: share of cycles whose weights jump by more than 0.1 in
L-infinity, share whose nearest vertex of W changes, mean L-infinity change per cycle).

    PYTHONPATH=. python solvers/scheduled_weights.py --worlds 20 --json /tmp/sched.json
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from typing import Any

import numpy as np

from mobo.control.behaviours import default_behaviours
from mobo.control.methods.iwgp import polytope_vertices
from mobo.lab.jumps import WeightJumps, weight_jumps
from mobo.lab.metrics import episode_record
from mobo.lab.splits import TEMPLATES, training_worlds
from mobo.sim.loop import simulate


def run(world: Any, method: str, args: argparse.Namespace) -> tuple[dict[str, Any], Any]:
    """One episode: its record and its weight jumps."""
    opts = json.loads(args.method_options) if args.method_options else None
    ep = simulate(world.scenario, method=method, plant=args.plant, seed=world.seed,
                  solver=args.solver, record=False, time_limit=args.time_limit,
                  world_seed=world.world_seed,
                  controller_options=None if opts is None else {"method_options": opts})
    behaviours = default_behaviours()  # the paper's intervals: W's vertices
    lo = np.array([b.interval[0] for b in behaviours])
    hi = np.array([b.interval[1] for b in behaviours])
    jumps = weight_jumps(ep.weights, [b.name for b in behaviours], polytope_vertices(lo, hi))
    rec = episode_record(ep)
    rec["satisficed_cycles"] = sum(st == "satisficed" for st in ep.status)
    return rec, jumps


def main(argv: list[str] | None = None) -> int:
    """Run the comparison and print the summary."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--methods", default="iwgp,iwgp-scheduled")
    p.add_argument("--worlds", type=int, default=20, help="training worlds (default 20)")
    p.add_argument("--draw-seed", type=int, default=0, help="seed of the world draw")
    p.add_argument("--plant", default="cylinder")
    p.add_argument("--solver", default="grid")
    p.add_argument("--time-limit", type=float, default=60.0)
    p.add_argument("--method-options", default=None,
                   help="JSON method options over the preset's, e.g. '{\"time_constant\": 0}'")
    p.add_argument("--json", default=None, help="write the records (with jump counts) here")
    args = p.parse_args(argv)
    worlds = training_worlds(args.worlds, args.draw_seed, scenarios=TEMPLATES)
    out: list[dict[str, Any]] = []
    for method in args.methods.split(","):
        total = WeightJumps(0, 0, 0, 0.0)
        t0 = time.perf_counter()
        for w in worlds:
            rec, j = run(w, method, args)
            total = total + j
            out.append({**rec, "weight_pairs": j.pairs, "weight_jumps": j.jumps,
                        "vertex_changes": j.vertex_changes, "weight_change_sum": j.linf_sum})
            print(f"{method} {w.label()}: {rec['outcome']}", file=sys.stderr, flush=True)
        mine = [r for r in out if r["method"] == method]
        satisficed = sum(r["satisficed_cycles"] for r in mine) / max(1, sum(r["steps"]
                                                                      for r in mine))
        print(f"{method}: success {sum(r['success'] for r in mine)}/{len(mine)}, "
              f"contact {sum(r['collided'] for r in mine)}, stuck "
              f"{sum(r['stuck'] for r in mine)}, timeout "
              f"{sum(r['outcome'] == 'timeout' for r in mine)}; "
              f"cycles {total.pairs}: jump > 0.1 {100 * total.jump_rate:.2f} %, vertex change "
              f"{100 * total.vertex_rate:.2f} %, mean L-inf change {total.mean_change:.4f}, "
              f"satisficed cycles {100 * satisficed:.1f} % "
              f"({time.perf_counter() - t0:.0f} s)", flush=True)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
