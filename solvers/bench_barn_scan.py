"""CPU time of BARN episodes and of the laser / scan-map kernels (docs/performance.md).

    PYTHONPATH=<checkout> MOBO_BARN=/work/shared/benchmarks/barn/barn.npz \
        python solvers/bench_barn_scan.py [--worlds 1,2] [--kernels]

Per episode: process CPU time (``time.process_time``) of ``run_episode`` for each of iwgp, goal,
dwa and vfh with the scan-map guide on ``barn-jackal-rect`` (seed 0): what the protocol costs on
a free core, whatever the machine's load. ``--kernels``: CPU per call of the ray-circle cast and
the scan-map ray sampling, C kernel vs numpy (``MOBO_NATIVE=0``), on the first world's start.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np

from mobo.lab.barn import load_barn, run_episode


def _cpu(fn, repeat: int = 200) -> float:
    """Best-of-5 mean CPU time [ms] of ``fn()``."""
    best = float("inf")
    for _ in range(5):
        t = time.process_time()
        for _ in range(repeat):
            fn()
        best = min(best, (time.process_time() - t) / repeat)
    return best * 1e3


def kernels(world: int) -> None:
    """CPU per call of the two hot spots, native and numpy, at the world's start pose."""
    from mobo.sim.guide import GridSpec
    from mobo.sim.mapping_edt import EdtOccupancyGrid
    from mobo.sim.sensors import _cast_circles

    d = load_barn()
    cyl = d.cylinders(world)
    circles = np.column_stack((cyl, np.full(len(cyl), 0.075)))
    th = np.pi / 2 + np.linspace(-3 * np.pi / 4, 3 * np.pi / 4, 720)
    dirs = np.column_stack((np.cos(th), np.sin(th)))
    r0 = np.full(720, np.inf)
    r = _cast_circles(r0, -2.25, 5.0, dirs, circles, 30.0)
    grid = EdtOccupancyGrid(GridSpec((-6.0, -1.0), 0.05, (106, 276)), hit_range=3.0)
    for label, env in (("C kernel", "1"), ("numpy", "0")):
        os.environ["MOBO_NATIVE"] = env
        cast = _cpu(lambda: _cast_circles(r0, -2.25, 5.0, dirs, circles, 30.0))
        cells = _cpu(lambda: grid._scan_cells(-2.25, 5.0, th, r))
        print(f"{label}: cast {len(circles)} circles x 720 rays {cast:.3f} ms, "
              f"scan-map cells {cells:.3f} ms")
    os.environ.pop("MOBO_NATIVE")


def main() -> None:
    """Run the benchmark."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--worlds", default="1,2")
    ap.add_argument("--kernels", action="store_true")
    a = ap.parse_args()
    worlds = [int(w) for w in a.worlds.split(",")]
    if a.kernels:
        kernels(worlds[0])
    per: dict[str, list[float]] = {}
    for w in worlds:
        for m in ("iwgp", "goal", "dwa", "vfh"):
            t = time.process_time()
            ep = run_episode(w, m, "map", 0, preset="barn-jackal-rect")
            cpu = time.process_time() - t
            per.setdefault(m, []).append(cpu)
            print(f"world {w} {m}: {ep.outcome} in {ep.t[-1]:.1f} s sim, {len(ep.t)} steps, "
                  f"{cpu:.2f} s CPU ({1e3 * cpu / len(ep.t):.2f} ms/step)")
    allc = [c for v in per.values() for c in v]
    print(f"median episode CPU {statistics.median(allc):.2f} s, mean {statistics.mean(allc):.2f} s")


if __name__ == "__main__":
    main()
