"""Decision time of the BARN controller with the Jackal's rectangle and the 720-beam laser.

    PYTHONPATH=. python solvers/bench_polygon.py --worlds 6,12 --method iwgp --guide map
    PYTHONPATH=. python solvers/bench_polygon.py --voxel 0 --footprint disc    # compare

Runs BARN episodes of the ``barn-jackal-rect`` preset (grid back end), records every
observation the controller is given (after the preset's stages: memory, scan-map guide
waypoint, and the 5 cm voxel decimation unless ``--voxel 0``), then replays them on a fresh
controller of the same settings, each cycle from the recorded previous command, and prints
the median, p90, p99 and max of ``Controller.step`` [ms] and the number of points per cycle.
``--footprint disc`` replays on the circumscribed disc (the controller before the polygon).
Wall times depend on the machine's load: docs/performance.md gives the command and the load.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from typing import Any

import numpy as np

from mobo.lab import barn
from mobo.sim.loop import simulate
from mobo.sim.presets import get_preset
from mobo.types import Observation


class Recorder:
    """A controller wrapper that keeps (observation, previous command) of every cycle."""

    def __init__(self, ctrl: Any) -> None:
        self.ctrl = ctrl
        self.cycles: list[tuple[Observation, tuple[float, float]]] = []
        for name in ("behaviours", "method_name", "solver_name"):
            setattr(self, name, getattr(ctrl, name))

    def reset(self) -> None:
        """Start a new episode."""
        self.ctrl.reset()

    def step(self, obs: Observation) -> Any:
        """Record and step the wrapped controller."""
        inner = getattr(self.ctrl, "controller", self.ctrl)
        self.cycles.append((obs, inner.previous))
        return self.ctrl.step(obs)


def record(world: int, method: str, guide: str, voxel: float, preset: str,
           limit: float) -> list[tuple[Observation, tuple[float, float]]]:
    """The cycles of one episode (the preset's controller, recorded)."""
    pre = get_preset(preset)
    data = barn.load_barn()
    pp = dict(pre.plant_params)
    scn = barn.barn_scenario(world, data, pp, time_limit=limit, preset=pre)
    ctrl, opts = barn.barn_controller(method, "grid", pre)
    rec = Recorder(ctrl)
    g = barn._episode_guide(guide, world, data, pre, barn.planning_radius(pp),
                            float(pre.guide["lookahead"]), pre.guide.get("sight"))
    simulate(scn, method=method, seed=0, solver="grid", controller=rec,
             controller_options=opts, time_limit=limit, voxel=voxel, guide=g, preset=pre,
             inside_margin=None)
    return rec.cycles


def replay(cycles: list[tuple[Observation, tuple[float, float]]], method: str, preset: str,
           footprint: str, repeat: int) -> tuple[np.ndarray, np.ndarray]:
    """Step wall and CPU times [s] of a fresh controller on the recorded cycles.

    Each the best of ``repeat`` replays (the process CPU time is what the loaded machine's
    other processes change least).
    """
    from mobo.control.controller import Controller

    pre = get_preset(preset)
    opts = {**pre.controller}
    opts["method_options"] = pre.method_options_for(method) or {}
    fp = barn.planning_footprint(None, pre) if footprint == "polygon" else None
    ctrl = Controller(barn.jackal_spec(None, preset=pre), method, "grid",
                      behaviours=barn.behaviours(None, pre), footprint=fp, **opts)
    wall, cpu = np.full(len(cycles), np.inf), np.full(len(cycles), np.inf)
    for _ in range(repeat):
        for i, (obs, prev) in enumerate(cycles):
            ctrl.previous = prev
            t0, c0 = time.perf_counter(), time.process_time()
            ctrl.step(obs)
            c1, t1 = time.process_time(), time.perf_counter()
            wall[i], cpu[i] = min(wall[i], t1 - t0), min(cpu[i], c1 - c0)
    return wall, cpu


def main() -> None:
    """Parse the arguments, record, replay and print the table."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--worlds", default="6,12")
    ap.add_argument("--method", default="iwgp")
    ap.add_argument("--guide", default="map")
    ap.add_argument("--voxel", type=float, default=0.05)
    ap.add_argument("--footprint", choices=("polygon", "disc"), default="polygon")
    ap.add_argument("--preset", default="barn-jackal-rect")
    ap.add_argument("--time-limit", type=float, default=30.0)
    ap.add_argument("--repeat", type=int, default=3, help="replays; the best time per cycle")
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    cycles: list[tuple[Observation, tuple[float, float]]] = []
    for w in (int(x) for x in a.worlds.split(",")):
        cycles += record(w, a.method, a.guide, a.voxel, a.preset, a.time_limit)
    wall, cpu = replay(cycles, a.method, a.preset, a.footprint, a.repeat)
    npts = np.array([len(np.asarray(o.points).reshape(-1, 2)) for o, _ in cycles])
    out: dict[str, Any] = {"cycles": len(cycles)}
    for name, t in (("wall", 1e3 * wall), ("cpu", 1e3 * cpu)):
        out.update({f"{name}_median_ms": float(np.median(t)),
                    f"{name}_p90_ms": float(np.quantile(t, 0.9)),
                    f"{name}_p99_ms": float(np.quantile(t, 0.99)),
                    f"{name}_max_ms": float(t.max())})
    out.update(points_median=float(np.median(npts)), points_max=int(npts.max()),
               load1=os.getloadavg()[0], **vars(a))
    print(json.dumps(out, indent=1))
    if a.json:
        with open(a.json, "w") as f:
            json.dump(out, f, indent=1)


if __name__ == "__main__":
    main()
