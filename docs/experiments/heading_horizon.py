"""Experiment behind the heading horizon T_h and width beta (docs/formulation.md, section 8).

Runs a method (grid back end, cylinder plant, its preset's closed loop) for every
(T_h, beta) pair on the **training** worlds (:func:`mobo.lab.splits.training_worlds`: the
train-tagged scenarios and the generator templates at training seeds), where numbers may be
chosen, and prints success, contacts, stuck, time to goal and the smoothing angle per pair.
``--suite`` runs the shipped suite instead (report only: the suite is never tuned on).
Usage::

    python docs/experiments/heading_horizon.py [--horizons 0.05,0.25,0.5,1,2]
        [--betas 45,90] [--worlds 40] [--method iwgp] [--jobs 2] [--suite --seeds 3]
"""

from __future__ import annotations

import argparse
import math
from typing import Any

import numpy as np

from mobo import list_scenarios, simulate
from mobo.control.behaviours import Clearance, Forward, Heading
from mobo.lab.metrics import episode_record
from mobo.lab.pool import imap_unordered
from mobo.lab.splits import training_worlds
from mobo.sim.presets import get_preset


def one(job: tuple[str, int | None, int, str, float, float]) -> tuple[float, float, dict[str, Any]]:
    """One episode with the preset's behaviours and the heading's (T_h, beta) replaced."""
    name, world_seed, seed, method, th, beta_deg = job
    preset = get_preset("cylinder")
    b = preset.behaviours
    heading = {**b.get("heading", {}), "horizon": th, "beta": math.radians(beta_deg)}
    beh = [Forward(**b.get("forward", {})), Heading(**heading), Clearance(**b.get("clearance", {}))]
    ep = simulate(name, method=method, seed=seed, solver="grid", world_seed=world_seed,
                  controller_options={"behaviours": beh}, record=False)
    return th, beta_deg, episode_record(ep)


def main() -> None:
    """Print the (T_h, beta) table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--horizons", default="0.05,0.25,0.5,1,2")
    ap.add_argument("--betas", default="45,90")
    ap.add_argument("--worlds", type=int, default=40, help="training worlds")
    ap.add_argument("--suite", action="store_true", help="the shipped suite (report only)")
    ap.add_argument("--seeds", type=int, default=3, help="seeds per suite scenario")
    ap.add_argument("--method", default="iwgp")
    ap.add_argument("--jobs", type=int, default=2)
    a = ap.parse_args()
    hs = [float(x) for x in a.horizons.split(",")]
    bs = [float(x) for x in a.betas.split(",")]
    if a.suite:
        eps = [(n, None, s) for n in list_scenarios(tag="suite") for s in range(a.seeds)]
    else:
        eps = [(w.scenario, w.world_seed, w.seed) for w in training_worlds(a.worlds)]
    jobs = [(n, ws, s, a.method, h, b) for h in hs for b in bs for n, ws, s in eps]
    res = [r for _, r in imap_unordered(one, jobs, a.jobs)]
    where = "suite" if a.suite else f"{a.worlds} training worlds"
    print(f"{a.method}, cylinder preset, grid, {where}\n")
    print("| T_h [s] | beta [deg] | success | contact | stuck | time to goal [s] | "
          "smoothing [deg/period] |")
    print("|---:|---:|---:|---:|---:|---:|---:|")
    for h in hs:
        for b in bs:
            rs = [r for th, bb, r in res if th == h and bb == b]
            t = [r["time_s"] for r in rs if r["success"]]
            print(f"| {h:g} | {b:g} | {np.mean([r['success'] for r in rs]):.2f} | "
                  f"{np.mean([r['collided'] for r in rs]):.2f} | "
                  f"{np.mean([r['stuck'] for r in rs]):.2f} | "
                  f"{np.mean(t) if t else float('nan'):.1f} | "
                  f"{np.mean([r['smoothing_deg'] for r in rs]):.2f} |")


if __name__ == "__main__":
    main()
