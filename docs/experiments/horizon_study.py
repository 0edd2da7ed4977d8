"""Does a prediction horizon N > 1 help? (issue 4, part 4; docs/results_horizon.md).

Runs ``mobo.simulate(name, method="iwgp", plant="cylinder", seed=s, solver="ipopt",
controller_options={"horizon": N})`` for every N, scenario and seed in a process pool, and
prints one markdown table per N and scenario: success rate, episodes with contacts and
contact events, mean time to goal over the successes, outcomes, the median and p99
decision time (wall time of ``Controller.step``; inflated when other jobs share the cores),
the median and p99 CPU time of ``Controller.step`` (``time.process_time``; the worker
processes use a ``Controller`` subclass that only records it) and the share of steps with
status ``ok`` (for N > 1: answered by the planner). Per-episode records go to a CSV. Usage::

    python docs/experiments/horizon_study.py [--horizons 1,3,5] [--seeds 0,1,2]
        [--scenarios u_trap,corridor,dynamic] [--jobs 2] [--out horizon_study.csv]
"""

from __future__ import annotations

import argparse
import csv
import os
import sys
import time
from collections import Counter
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np

from mobo import Controller, simulate
from mobo.metrics import episode_record


class TimedController(Controller):
    """A Controller that records the CPU time of every step [s]."""

    cpu: list[float] = []

    def step(self, obs):
        c0 = time.process_time()
        cmd = super().step(obs)
        TimedController.cpu.append(time.process_time() - c0)
        return cmd


def one(job: tuple[str, int, int]) -> dict:
    name, N, seed = job
    # this worker process only: the closed loop builds the timing subclass
    sys.modules["mobo.simulate"].Controller = TimedController
    TimedController.cpu = []
    c0, w0 = time.process_time(), time.perf_counter()
    ep = simulate(name, method="iwgp", plant="cylinder", seed=seed, solver="ipopt",
                  controller_options={"horizon": N}, record=False)
    cpu, wall = time.process_time() - c0, time.perf_counter() - w0
    step_cpu = 1000.0 * np.asarray(TimedController.cpu)
    r = episode_record(ep)
    st = Counter(ep.status)
    dt = np.asarray(ep.decision_time)
    r.update(horizon=N, episode_cpu_s=cpu, episode_wall_s=wall,
             cpu_ms_per_step=1000.0 * cpu / max(ep.steps, 1),
             status=" ".join(f"{k}:{v}" for k, v in sorted(st.items())),
             decision_ms_mean=1000.0 * float(dt.mean()) if dt.size else None,
             decision_cpu_ms_median=float(np.median(step_cpu)),
             decision_cpu_ms_p99=float(np.percentile(step_cpu, 99)))
    return r


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--horizons", default="1,3,5")
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--scenarios", default="u_trap,corridor,dynamic")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", default=str(Path(os.environ.get("MOBO_CACHE", Path.home() / ".cache"
                                                              / "mobo")) / "horizon_study.csv"))
    a = ap.parse_args()
    hs = [int(x) for x in a.horizons.split(",")]
    seeds = [int(x) for x in a.seeds.split(",")]
    names = a.scenarios.split(",")
    # longest jobs first (large N) so that the pool stays busy to the end
    jobs = [(n, h, s) for h in sorted(hs, reverse=True) for n in names for s in seeds]
    t0 = time.perf_counter()
    res = []
    with ProcessPoolExecutor(a.jobs) as ex:
        futs = [ex.submit(one, j) for j in jobs]
        for fut in as_completed(futs):
            r = fut.result()
            res.append(r)
            print(f"[{time.perf_counter() - t0:5.0f} s] {r['scenario']} N={r['horizon']} "
                  f"seed={r['seed']}: {r['outcome']}, {r['steps']} steps, "
                  f"{r['episode_wall_s']:.0f} s", file=sys.stderr, flush=True)
    wall = time.perf_counter() - t0
    out = Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    keys = list(res[0])
    with out.open("w", newline="") as f:
        w = csv.DictWriter(f, keys)
        w.writeheader()
        w.writerows(res)
    load = os.getloadavg()[0]
    print(f"{len(res)} episodes in {wall:.0f} s wall ({a.jobs} workers, load average at the end "
          f"{load:.1f}); records: {out}\n")
    print("| scenario | N | success | with contact | contact events | time to goal [s] "
          "| outcomes | decision wall median / p99 [ms] | decision CPU median / p99 [ms] "
          "| ok steps |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for n in names:
        for h in hs:
            rs = sorted((r for r in res if r["scenario"] == n and r["horizon"] == h),
                        key=lambda r: r["seed"])
            succ = sum(r["success"] for r in rs)
            coll = sum(r["collided"] for r in rs)
            events = sum(r["collisions"] for r in rs)
            tg = [r["time_to_goal_s"] for r in rs if r["success"]]
            outc = ", ".join(f"{r['seed']}:{r['outcome']}" for r in rs)
            med = np.median([r["decision_ms_median"] for r in rs])
            p99 = np.median([r["decision_ms_p99"] for r in rs])
            cmed = np.median([r["decision_cpu_ms_median"] for r in rs])
            c99 = np.median([r["decision_cpu_ms_p99"] for r in rs])
            ok = sum(int(dict(x.split(":") for x in r["status"].split()).get("ok", 0))
                     for r in rs)
            steps = sum(r["steps"] for r in rs)
            print(f"| {n} | {h} | {succ}/{len(rs)} | {coll}/{len(rs)} | {events} | "
                  f"{np.mean(tg) if tg else float('nan'):.1f} | {outc} | {med:.1f} / {p99:.1f} | "
                  f"{cmed:.1f} / {c99:.1f} | {100.0 * ok / steps:.0f} % |")


if __name__ == "__main__":
    main()
