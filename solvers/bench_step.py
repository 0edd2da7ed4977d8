"""Median and p99 ``Controller.step()`` time per method (and back end) on recorded observations.

Usage::

    python solvers/bench_step.py [--methods weighted,hierarchical,goal,iwgp]
                                 [--solvers ipopt,grid] [--repeat 1]

The observations are the 520 recorded closed-loop cycles of
``tests/regression/cycles.json`` (64-beam, 180 deg scans of four worlds); beams
without a return are given a point at the scan's 1.2 m range, as a laser with
max-range returns reports them, so every observation has exactly 64 points.
Each method's controller is built first (and warmed up on 5 observations), then
every observation is stepped in order with the recorded previous command.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import time
from pathlib import Path

import numpy as np

from mobo import Controller, Observation, RobotSpec

ROOT = Path(__file__).resolve().parents[1]
ROBOT = RobotSpec(radius=0.08, v_max=0.30, omega_max=1.5, accel_max=0.5, alpha_max=3.0,
                  period=0.05)
BEAMS, FOV, RANGE = 64, math.pi, 1.2


def observations() -> list[tuple[Observation, tuple[float, float]]]:
    """The recorded cycles, each padded to 64 points (max-range returns for missed beams)."""
    cycles = json.loads((ROOT / "tests" / "regression" / "cycles.json").read_text())
    beams = np.linspace(-FOV / 2, FOV / 2, BEAMS)
    out = []
    for c in cycles:
        pts = np.array(c["points"], float).reshape(-1, 2)
        hit = np.zeros(BEAMS, bool)
        if len(pts):
            ang = np.arctan2(pts[:, 1], pts[:, 0])
            hit[np.argmin(np.abs(ang[:, None] - beams[None]), axis=1)] = True
        miss = beams[~hit]
        pts = np.vstack([pts, RANGE * np.column_stack((np.cos(miss), np.sin(miss)))])
        out.append((Observation(points=pts, goal=c["goal"], v=c["v"], omega=c["omega"]),
                    (c["prev"][0], c["prev"][1])))
    return out


def bench(method: str, solver: str, obs, repeat: int) -> dict:
    """Time ``step`` on every observation ``repeat`` times."""
    ctrl = Controller(ROBOT, method=method, solver=solver)
    for o, prev in obs[:5]:
        ctrl.previous = prev
        ctrl.step(o)
    ts, statuses = [], {}
    for _ in range(repeat):
        for o, prev in obs:
            ctrl.previous = prev
            t0 = time.perf_counter()
            cmd = ctrl.step(o)
            ts.append(time.perf_counter() - t0)
            statuses[cmd.status] = statuses.get(cmd.status, 0) + 1
    a = np.array(ts) * 1e3
    return {"method": method, "solver": solver, "n": a.size, "median_ms": float(np.median(a)),
            "p99_ms": float(np.percentile(a, 99)), "max_ms": float(a.max()),
            "statuses": statuses}


def main() -> None:
    """Run the benchmark and print a markdown table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--methods", default="weighted,hierarchical,goal,iwgp")
    ap.add_argument("--solvers", default="ipopt,grid")
    ap.add_argument("--repeat", type=int, default=1)
    args = ap.parse_args()
    obs = observations()
    assert all(len(o.points) == BEAMS for o, _ in obs)
    print(f"{len(obs)} observations x {BEAMS} points; {platform.processor() or platform.machine()}"
          f", {platform.python_implementation()} {platform.python_version()}")
    print("| method | solver | n | median [ms] | p99 [ms] | max [ms] | statuses |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for solver in args.solvers.split(","):
        for method in args.methods.split(","):
            r = bench(method, solver, obs, args.repeat)
            st = ", ".join(f"{k} {v}" for k, v in sorted(r["statuses"].items()))
            print(f"| {method} | {solver} | {r['n']} | {r['median_ms']:.2f} | {r['p99_ms']:.2f} | "
                  f"{r['max_ms']:.2f} | {st} |", flush=True)


if __name__ == "__main__":
    main()
