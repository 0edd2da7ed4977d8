"""Memory over many consecutive ``Controller.step`` calls (issue 4: flat over 10^5 steps).

Usage::

    python solvers/bench_memory.py [--steps 100000] [--method iwgp] [--solver compiled]

Cycles through the 520 recorded observations (64 points each, see bench_step.py), and
prints the process's resident set size and the Python heap (tracemalloc) every tenth of
the run. Flat means the last reading is within noise of the first after warm-up.
"""

from __future__ import annotations

import argparse
import gc
import resource
import sys
import time
import tracemalloc
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from bench_step import ROBOT, observations  # noqa: E402

from mobo import Controller  # noqa: E402


def rss_mb() -> float:
    """Current resident set size [MB] (from /proc, Linux)."""
    with open("/proc/self/statm") as f:
        pages = int(f.read().split()[1])
    return pages * resource.getpagesize() / 2**20


def main() -> None:
    """Run and print the memory trace."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=100_000)
    ap.add_argument("--method", default="iwgp")
    ap.add_argument("--solver", default="compiled")
    ap.add_argument("--heap", action="store_true",
                    help="also trace the Python heap (tracemalloc; about 10x slower)")
    a = ap.parse_args()
    obs = observations()
    ctrl = Controller(ROBOT, method=a.method, solver=a.solver)
    for o, prev in obs:  # warm-up: every code path once
        ctrl.previous = prev
        ctrl.step(o)
    gc.collect()
    if a.heap:
        tracemalloc.start()
    print(f"{a.steps} steps, method {a.method}, solver {a.solver}")
    print("| steps | RSS [MB] | Python heap [MB] | elapsed [s] |")
    print("| --- | --- | --- | --- |")
    t0 = time.time()
    every = max(1, a.steps // 10)
    for i in range(a.steps + 1):
        if i % every == 0:
            gc.collect()
            heap = f"{tracemalloc.get_traced_memory()[0] / 2**20:.2f}" if a.heap else "-"
            print(f"| {i} | {rss_mb():.1f} | {heap} | {time.time() - t0:.0f} |", flush=True)
        o, prev = obs[i % len(obs)]
        ctrl.previous = prev
        ctrl.step(o)


if __name__ == "__main__":
    main()
