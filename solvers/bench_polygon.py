"""Decision time of the BARN controller with the Jackal's rectangle and the 720-beam laser.

    PYTHONPATH=. python solvers/bench_polygon.py --worlds 6,12 --method iwgp --guide map
    PYTHONPATH=. python solvers/bench_polygon.py --voxel 0 --footprint disc    # compare
    PYTHONPATH=. python solvers/bench_polygon.py --worlds 271,176 --guide none \
        --save-cycles /tmp/c.pkl --commands /tmp/ref.npz      # record once, keep the commands
    PYTHONPATH=. python solvers/bench_polygon.py --load-cycles /tmp/c.pkl --check /tmp/ref.npz
    git archive <commit> mobo | tar -x -C /tmp/before      # the code before, side by side:
    PYTHONPATH=. python solvers/bench_polygon.py --load-cycles /tmp/c.pkl --against /tmp/before

Runs BARN episodes of the ``barn-jackal-rect`` preset (grid back end), records every
observation the controller is given (after the preset's stages: memory, scan-map guide
waypoint, and the 5 cm voxel decimation unless ``--voxel 0``), then replays them on a fresh
controller of the same settings, each cycle from the recorded previous command, and prints
the median, p90, p99 and max of ``Controller.step`` [ms] and the number of points per cycle;
``sweep_cpu`` is the CPU time inside the polygon sweep's native entry points (the C kernels
and their ctypes wrappers: ``polygon_prepare`` and ``polygon_sweep``, ``polygon_distance``
in code before them), ``rest_cpu`` the step less that.
``--footprint disc`` replays on the circumscribed disc (the controller before the polygon).

``--save-cycles`` / ``--load-cycles`` keep the recorded cycles (a pickle) so that two versions
of the code replay the same cycles; ``--commands`` writes the replay's commands (v, omega, the
status and the free distance of every cycle) and ``--check`` compares them bit for bit with
such a file (exit status 1 and the first differing cycles if any differs). ``--profile N``
prints the N functions of most own time (cProfile) of one more replay. ``--against TREE``
replays the same cycles with another tree's code and this code, alternately (``--rounds``),
checks that the commands are bit-identical and prints both rows (``side_by_side``).
Wall times depend on the machine's load: docs/performance.md gives the command and the load.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import json
import os
import pickle
import pstats
import sys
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


Cycles = list[tuple[Observation, tuple[float, float]]]


def replay_controller(method: str, preset: str, footprint: str) -> Any:
    """A fresh controller of the preset's settings (``footprint``: polygon or disc)."""
    from mobo.control.controller import Controller

    pre = get_preset(preset)
    opts = {**pre.controller}
    opts["method_options"] = pre.method_options_for(method) or {}
    fp = barn.planning_footprint(None, pre) if footprint == "polygon" else None
    return Controller(barn.jackal_spec(None, preset=pre), method, "grid",
                      behaviours=barn.behaviours(None, pre), footprint=fp, **opts)


def replay(cycles: Cycles, method: str, preset: str, footprint: str,
           repeat: int) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """Step wall and CPU times [s] of a fresh controller on the recorded cycles, and commands.

    Each time is the best of ``repeat`` replays (the process CPU time is what the loaded
    machine's other processes change least); the commands (v, omega, status, free distance)
    are those of the first replay.
    """
    ctrl = replay_controller(method, preset, footprint)
    wall, cpu = np.full(len(cycles), np.inf), np.full(len(cycles), np.inf)
    sweep = np.zeros(len(cycles))
    cmds: dict[str, list[Any]] = {"v": [], "omega": [], "status": [], "free": []}
    spent = _time_sweeps()
    for rep in range(repeat):
        for i, (obs, prev) in enumerate(cycles):
            ctrl.previous = prev
            spent[0] = 0.0
            t0, c0 = time.perf_counter(), time.process_time()
            cmd = ctrl.step(obs)
            c1, t1 = time.process_time(), time.perf_counter()
            if c1 - c0 < cpu[i]:
                sweep[i] = spent[0]
            wall[i], cpu[i] = min(wall[i], t1 - t0), min(cpu[i], c1 - c0)
            if rep == 0:
                for k, x in (("v", cmd.v), ("omega", cmd.omega), ("status", str(cmd.status)),
                             ("free", cmd.diagnostics.get("free_distance", np.nan))):
                    cmds[k].append(x)
    out = {k: np.asarray(x) for k, x in cmds.items()}
    out["sweep_cpu"] = sweep
    return wall, cpu, out


def _time_sweeps() -> list[float]:
    """Wrap the polygon sweep's native entry points to add their CPU time [s] to a counter.

    ``native.polygon_prepare`` and ``polygon_sweep`` (``polygon_distance`` in code before
    them) as the footprint calls them; returns the one-element counter the caller resets per
    cycle.
    """
    from mobo.control import native

    names = (("polygon_prepare", "polygon_sweep") if hasattr(native, "polygon_sweep") else
             ("polygon_distance",))
    spent = [0.0]

    def timed(inner: Any) -> Any:
        def call(*args: Any) -> Any:
            c0 = time.process_time()
            try:
                return inner(*args)
            finally:
                spent[0] += time.process_time() - c0
        return call

    for name in names:
        setattr(native, name, timed(getattr(native, name)))
    return spent


def check(cmds: dict[str, np.ndarray], path: str) -> int:
    """Number of cycles whose command differs (bit for bit) from those saved in ``path``."""
    ref = np.load(path)
    if ref["v"].shape != cmds["v"].shape:
        print(f"check: {cmds['v'].size} cycles against {ref['v'].size} in {path}")
        return max(ref["v"].size, cmds["v"].size)
    bad = np.zeros(cmds["v"].shape, bool)
    for k in ("v", "omega", "free"):
        a, b = np.asarray(cmds[k], float), np.asarray(ref[k], float)
        bad |= a.view(np.int64) != b.view(np.int64)
    bad |= cmds["status"] != ref["status"]
    for i in np.flatnonzero(bad)[:10]:
        print(f"check: cycle {i}: ({cmds['v'][i]!r}, {cmds['omega'][i]!r}, "
              f"{cmds['status'][i]}) != saved ({ref['v'][i]!r}, {ref['omega'][i]!r}, "
              f"{ref['status'][i]})")
    return int(bad.sum())


def profile(cycles: Cycles, method: str, preset: str, footprint: str, top: int) -> None:
    """Print the ``top`` functions of most own time over one replay (after a warm one)."""
    ctrl = replay_controller(method, preset, footprint)
    pr = cProfile.Profile()
    for rep in range(2):
        if rep:
            pr.enable()
        for obs, prev in cycles:
            ctrl.previous = prev
            ctrl.step(obs)
    pr.disable()
    s = io.StringIO()
    pstats.Stats(pr, stream=s).sort_stats("tottime").print_stats(top)
    print(s.getvalue())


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
    ap.add_argument("--save-cycles", default=None, help="pickle the recorded cycles here")
    ap.add_argument("--load-cycles", default=None, help="replay these cycles (no recording)")
    ap.add_argument("--commands", default=None, help="write the replay's commands (.npz)")
    ap.add_argument("--check", default=None, help="compare the commands with this .npz")
    ap.add_argument("--profile", type=int, default=0, help="cProfile: print this many rows")
    ap.add_argument("--against", default=None,
                    help="a source tree (e.g. a git archive of the commit before): replay the "
                         "same cycles with it and with this code, alternately, and compare")
    ap.add_argument("--rounds", type=int, default=3, help="alternations of --against")
    a = ap.parse_args()
    if a.against:
        side_by_side(a)
        return
    cycles = load_or_record(a)
    wall, cpu, cmds = replay(cycles, a.method, a.preset, a.footprint, a.repeat)
    sweep = 1e3 * cmds.pop("sweep_cpu")
    if a.commands:
        np.savez(a.commands, **cmds)
    if a.profile:
        profile(cycles, a.method, a.preset, a.footprint, a.profile)
    npts = np.array([len(np.asarray(o.points).reshape(-1, 2)) for o, _ in cycles])
    out: dict[str, Any] = {"cycles": len(cycles)}
    for name, t in (("wall", 1e3 * wall), ("cpu", 1e3 * cpu), ("sweep_cpu", sweep),
                    ("rest_cpu", 1e3 * cpu - sweep)):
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
    if a.check:
        bad = check(cmds, a.check)
        print(f"check: {bad} of {len(cycles)} commands differ from {a.check}")
        sys.exit(1 if bad else 0)


def side_by_side(a: argparse.Namespace) -> None:
    """Replay the same cycles with ``--against``'s code and this code, ``--rounds`` times each.

    Each replay is a process of this script with ``PYTHONPATH`` set to the tree (this
    script's own tree for "this"), alternating, so both see the same load; the first replay of
    ``--against`` writes its commands and every replay of this code is checked against them
    bit for bit. Prints a markdown table (CPU and wall times [ms], load) and the check.
    """
    import subprocess
    import tempfile
    from pathlib import Path

    here = str(Path(__file__).resolve().parents[1])
    tmp = Path(tempfile.mkdtemp(prefix="bench_polygon_"))
    cycles = a.load_cycles or str(tmp / "cycles.pkl")
    if not a.load_cycles:
        with open(cycles, "wb") as f:
            pickle.dump(load_or_record(a), f)
    base = ["--load-cycles", cycles, "--method", a.method, "--preset", a.preset,
            "--footprint", a.footprint, "--repeat", str(a.repeat)]
    rows, bad = [], 0
    for r in range(a.rounds):
        for name, tree in (("before", a.against), ("after", here)):
            out = tmp / f"{name}{r}.json"
            extra = (["--commands", str(tmp / "ref.npz")] if name == "before" and r == 0 else
                     ["--check", str(tmp / "ref.npz")] if name == "after" else [])
            env = {**os.environ, "PYTHONPATH": tree}
            p = subprocess.run([sys.executable, __file__, *base, "--json", str(out), *extra],
                               env=env, capture_output=True, text=True, check=False)
            bad += p.returncode != 0
            j = json.loads(out.read_text())
            rows.append((name, r, j))
    print("| code | round | CPU median | p90 | p99 | max | sweep median | rest median | "
          "wall median | wall p99 | load |")
    print("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    for name, r, j in rows:
        print(f"| {name} | {r} | {j['cpu_median_ms']:.2f} | {j['cpu_p90_ms']:.2f} | "
              f"{j['cpu_p99_ms']:.2f} | {j['cpu_max_ms']:.2f} | {j['sweep_cpu_median_ms']:.2f} | "
              f"{j['rest_cpu_median_ms']:.2f} | {j['wall_median_ms']:.2f} | "
              f"{j['wall_p99_ms']:.2f} | {j['load1']:.1f} |")
    print(f"\n{rows[0][2]['cycles']} cycles; commands of 'after' bit-identical to 'before': "
          f"{'yes' if bad == 0 else 'NO (' + str(bad) + ' replays differ or failed)'}")
    sys.exit(1 if bad else 0)


def load_or_record(a: argparse.Namespace) -> Cycles:
    """The cycles of ``--load-cycles``, else those recorded (and saved if ``--save-cycles``)."""
    if a.load_cycles:
        with open(a.load_cycles, "rb") as f:
            return list(pickle.load(f))
    cycles: Cycles = []
    for w in (int(x) for x in a.worlds.split(",")):
        cycles += record(w, a.method, a.guide, a.voxel, a.preset, a.time_limit)
    if a.save_cycles:
        with open(a.save_cycles, "wb") as f:
            pickle.dump(cycles, f)
    return cycles


if __name__ == "__main__":
    main()
