"""``Controller.step()`` time against the default budget, per back end, on large point sets.

Usage::

    python solvers/bench_budget.py [--solvers grid,ipopt,sqp,rti,compiled]
                                   [--cases dup,random,scan] [--steps 100] [--repeat 3]
                                   [--method iwgp] [--json FILE]

Issue 13 item 10. Observations are 15-ray, 120 deg infrared scans (range 0.8 m, the
cylinder's sensor) of seeded random worlds of discs in front of the robot (RobotSpec of the
cylinder: radius 0.08 m, v_max 0.3 m/s, period 0.05 s, so the default budget is 25 ms),
each with a random goal, measured velocity and previous command, in three cases:

- ``dup``: the scan's returns repeated to 2000 rows (issue 13's reproduction);
- ``random``: 10^4 points uniform in a 4 m x 4 m square around the robot (about 3000 within
  reach: the thinning runs);
- ``scan``: the 15-ray scan as it is.

Each back end's controller (``Controller(ROBOT, method, solver, safety_margin=0.01)``, the
default budget) is warmed up on 5 observations, then every observation is stepped with its
previous command; p50 / p99 / max are per repeat, and the table prints the median over
repeats, the steps over budget (of all repeats), the statuses and the fallback reasons.
"""

from __future__ import annotations

import argparse
import collections
import json
import math
import os
import platform
import time

import numpy as np

from mobo import Controller, Observation, RobotSpec
from mobo.control.backends import BACKENDS

ROBOT = RobotSpec(radius=0.08, v_max=0.30, omega_max=1.5, accel_max=0.5, alpha_max=3.0,
                  period=0.05)
RAYS, FOV, RANGE = 15, math.radians(120.0), 0.8
CASES = ("dup", "random", "scan")


def scan(rng: np.random.Generator) -> np.ndarray:
    """The returns (M >= 1, 2) of a 15-ray fan against 3-7 random discs ahead [m]."""
    n = int(rng.integers(3, 8))
    centres = np.column_stack((rng.uniform(0.25, 1.2, n), rng.uniform(-0.8, 0.8, n)))
    radii = rng.uniform(0.04, 0.2, n)
    ang = np.linspace(-FOV / 2, FOV / 2, RAYS)
    d = np.column_stack((np.cos(ang), np.sin(ang)))  # (RAYS, 2)
    b = d @ centres.T  # projections (RAYS, n)
    disc = b * b - (np.einsum("ij,ij->i", centres, centres) - radii * radii)[None]
    t = np.where(disc >= 0, b - np.sqrt(np.maximum(disc, 0.0)), np.inf)
    t = np.where(t > 0, t, np.inf).min(axis=1)
    hit = t <= RANGE
    if not hit.any():  # one return straight ahead at the range's end
        return np.array([[RANGE, 0.0]])
    return t[hit, None] * d[hit]


def observations(case: str, count: int, seed: int = 0) -> list[tuple[Observation, tuple]]:
    """``count`` seeded observations of a case, each with its previous command."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        pts = scan(rng)
        if case == "dup":
            pts = np.tile(pts, (math.ceil(2000 / pts.shape[0]), 1))[:2000]
        elif case == "random":
            pts = rng.uniform(-2.0, 2.0, (10_000, 2))
        goal = (float(rng.uniform(1.0, 3.0)), float(rng.uniform(-1.5, 1.5)))
        v, w = float(rng.uniform(0.0, ROBOT.v_max)), float(rng.uniform(-1.0, 1.0))
        prev = (float(np.clip(v + rng.normal(0, 0.02), 0, ROBOT.v_max)),
                float(np.clip(w + rng.normal(0, 0.2), -1.5, 1.5)))
        out.append((Observation(points=pts, goal=goal, v=v, omega=w), prev))
    return out


def run(solver: str, method: str, obs: list, repeat: int) -> dict:
    """Time ``step`` on every observation ``repeat`` times; the summary row."""
    ctrl = Controller(ROBOT, method, solver, safety_margin=0.01)
    for o, prev in obs[:5]:
        ctrl.previous = prev
        ctrl.step(o)
    p50, p99, mx, over, used = [], [], [], 0, 0
    statuses: collections.Counter = collections.Counter()
    reasons: collections.Counter = collections.Counter()
    for _ in range(repeat):
        ts = []
        for o, prev in obs:
            ctrl.previous = prev
            t0 = time.perf_counter()
            cmd = ctrl.step(o)
            ts.append(time.perf_counter() - t0)
            d = cmd.diagnostics
            over += bool(d.get("over_budget"))
            used = max(used, int(d.get("points_used", 0)))
            statuses[cmd.status.value] += 1
            if "fallback_reason" in d:
                reasons[str(d["fallback_reason"]).split(":")[0]] += 1
        ms = 1e3 * np.array(ts)
        p50.append(np.median(ms))
        p99.append(np.percentile(ms, 99))
        mx.append(ms.max())
    return {"solver": solver, "p50_ms": float(np.median(p50)), "p99_ms": float(np.median(p99)),
            "max_ms": float(np.median(mx)), "over": over, "steps": repeat * len(obs),
            "points_used": used, "budget_ms": 1e3 * (ctrl.budget or math.nan),
            "statuses": dict(statuses), "reasons": dict(reasons)}


def main() -> int:
    """Parse the arguments, run every (case, back end), print the table."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--solvers", default="grid,ipopt,sqp,rti,compiled")
    ap.add_argument("--cases", default=",".join(CASES))
    ap.add_argument("--method", default="iwgp")
    ap.add_argument("--steps", type=int, default=100, help="observations per case")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json", help="write the rows to this file")
    a = ap.parse_args()
    print(f"# {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"load {os.getloadavg()[0]:.1f}, python {platform.python_version()}, "
          f"method {a.method}")
    print(f"{'case':7} {'solver':9} {'p50 ms':>7} {'p99 ms':>7} {'max ms':>7} {'over':>9} "
          f"{'pts':>5}  statuses / fallback reasons")
    rows = []
    for case in a.cases.split(","):
        obs = observations(case, a.steps)
        for solver in a.solvers.split(","):
            try:
                BACKENDS.get(solver)
                r = run(solver, a.method, obs, a.repeat)
            except Exception as e:  # noqa: BLE001 - an unavailable back end is reported
                print(f"{case:7} {solver:9} unavailable: {type(e).__name__}: {e}")
                continue
            r["case"] = case
            rows.append(r)
            print(f"{case:7} {solver:9} {r['p50_ms']:7.2f} {r['p99_ms']:7.2f} "
                  f"{r['max_ms']:7.2f} {r['over']:>4}/{r['steps']:<4} {r['points_used']:>5}  "
                  f"{r['statuses']} {r['reasons'] or ''}", flush=True)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(rows, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
