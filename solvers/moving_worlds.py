"""Contacts with moving obstacles (issue 12, item 4): suite scenarios and generated worlds.

Runs scenarios with moving obstacles x methods x plants with the grid back end and prints,
per plant and sensor layout: episodes with a contact, success and stuck, and every contact
classified by where it hit: its bearing from the robot's heading (outside the suite's
120 deg fan or inside it) and whether the robot stood (|commanded v| < 1 cm/s).

Worlds:

* ``--worlds suite``: the suite's ``dynamic``, ``crossing`` and ``head_on`` (report only);
* ``--worlds train``: ``train_moving``;
* ``--worlds generated``: :func:`world_toml` with training seeds (1000-9999): an open 4 m
  run with 3 moving obstacles slower than the robot (crossers and oncoming ones) and 2 posts.

``--ring N`` replaces the scenario's sensor by an N-ray 360 deg ring of the same kind and
range (a sensing-layout option, not the suite's sensor). ``--tracking off`` runs the loop
without the tracker (main's behaviour: moving obstacles are plain returns).

Usage (from the repository root, so that this tree's mobo is imported)::

    PYTHONPATH=. python solvers/moving_worlds.py --worlds suite --seeds 0,1,2 --jobs 2
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import tempfile
import time
from multiprocessing import Pool
from pathlib import Path
from typing import Any

import numpy as np

from mobo.sim.scenario import Scenario, load_scenario

#: Half the suite fan's width [rad] (15 rays over 120 deg).
HALF_FOV = math.radians(60.0)
#: Commanded speed [m/s] below which the robot counts as standing.
STANDING = 0.01
SUITE = ("dynamic", "crossing", "head_on")


def world_toml(seed: int) -> str:
    """A generated moving world (TOML): 3 movers slower than the robot, 2 posts, a 4 m run."""
    rng = np.random.default_rng(seed)
    lines = [f'name = "moving_gen_{seed}"', 'description = "generated moving world"',
             'tags = ["train"]', "time_limit = 80.0", f"seed = {seed}",
             "[start]", "x = 0.0", "y = 0.0", "heading_deg = 0.0",
             "[goal]", "x = 4.0", "y = 0.0", "tolerance = 0.15",
             '[plant]', 'name = "cylinder"',
             '[sensor]', 'kind = "infrared"', '[sensor.params]', "n_rays = 15",
             "fov_deg = 120.0"]
    for _ in range(2):
        lines += ["[[obstacles]]", 'type = "circle"', f"x = {rng.uniform(1.0, 3.2):.3f}",
                  f"y = {rng.choice([-1, 1]) * rng.uniform(0.4, 0.9):.3f}",
                  f"radius = {rng.uniform(0.05, 0.12):.3f}"]
    for _ in range(3):
        r, speed = rng.uniform(0.08, 0.17), rng.uniform(0.05, 0.2)
        xc = rng.uniform(1.0, 3.2)
        if rng.random() < 0.6:  # crossing, back and forth
            side = rng.choice([-1.0, 1.0])
            a, b = (xc, side * 1.2), (xc + rng.uniform(-0.4, 0.4), -side * 1.2)
            loop = "true"
        else:  # oncoming, parks behind the start
            y0 = rng.uniform(-0.3, 0.3)
            a, b = (xc + 1.5, y0), (rng.uniform(-1.0, 0.5), y0 + rng.uniform(-0.3, 0.3))
            loop = "false"
        lines += ["[[moving]]", 'type = "circle"', f"x = {a[0]:.3f}", f"y = {a[1]:.3f}",
                  f"radius = {r:.3f}", "[moving.motion]", 'kind = "waypoints"',
                  f"waypoints = [[{b[0]:.3f}, {b[1]:.3f}]]", f"speed = {speed:.3f}",
                  f"loop = {loop}"]
    return "\n".join(lines) + "\n"


def scenario_of(name: str, ring: int | None) -> Scenario:
    """The scenario (a name or ``gen:<seed>``), its sensor a 360 deg ring of ``ring`` rays."""
    if name.startswith("gen:"):
        with tempfile.TemporaryDirectory() as d:
            path = Path(d) / "world.toml"
            path.write_text(world_toml(int(name[4:])))
            scn = load_scenario(path)
    else:
        scn = load_scenario(name)
    if ring is None:
        return scn
    params = {**scn.sensor.params, "n_rays": ring, "fov": 2.0 * math.pi}
    return dataclasses.replace(scn, sensor=dataclasses.replace(scn.sensor, params=params))


def set_horizon(horizon: float | None) -> None:
    """Pool initializer: the evasion look-ahead [s] to measure (``None``: the default)."""
    if horizon is not None:
        import mobo.control.moving

        mobo.control.moving.EVASION_HORIZON = horizon


def run(job: tuple[str, str, str, int, int | None, bool | dict[str, Any]]) -> dict[str, Any]:
    """One episode: its outcome, contact flag and the contacts' bearing/standing classes."""
    from mobo.sim.loop import simulate

    name, method, plant, seed, ring, tracking = job
    t0 = time.perf_counter()
    ep = simulate(scenario_of(name, ring), method=method, plant=plant, seed=seed,
                  solver="grid", record=False,
                  tracking=tracking if isinstance(tracking, dict) else None if tracking else False)
    classes = []
    for c in ep.contacts:
        k = min(c.step, len(ep.command) - 1)
        x, y, th = ep.pose[k]
        b = math.atan2(c.y - y, c.x - x) - th
        b = math.atan2(math.sin(b), math.cos(b))
        classes.append(("outside fan" if abs(b) > HALF_FOV else "in fan")
                       + (", standing" if abs(ep.command[k][0]) < STANDING else ", moving"))
    dt = np.asarray(ep.decision_time, float)
    return {"scenario": name, "method": method, "plant": plant, "seed": seed,
            "outcome": ep.outcome, "contact": bool(ep.contacts), "classes": classes,
            "median_ms": 1e3 * float(np.median(dt)) if dt.size else math.nan,
            "cruise": float(np.median(np.asarray(ep.command, float)[:, 0]))
            if len(ep.command) else math.nan,
            "wall": time.perf_counter() - t0}


def select_worlds(worlds: str, seeds: str, world_seeds: str) -> tuple[list[str], list[int]]:
    """The scenario names and episode seeds of ``--worlds`` / ``--seeds`` / ``--world-seeds``.

    ``generated``: the generated moving worlds at the training world seeds ``LO-HI`` (within
    1000-9999), one episode each; ``suite`` / ``train``: the suite's moving scenarios or
    ``train_moving`` at the comma-separated seeds.
    """
    if worlds == "generated":
        lo, hi = (int(x) for x in world_seeds.split("-"))
        if not (1000 <= lo <= hi <= 9999):
            raise SystemExit("--world-seeds: training seeds are 1000-9999")
        return [f"gen:{s}" for s in range(lo, hi + 1)], [0]
    names = list(SUITE) if worlds == "suite" else ["train_moving"]
    return names, [int(s) for s in seeds.split(",")]


def main() -> None:
    """Parse the arguments, run the episodes, print the table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--worlds", default="train", choices=("suite", "train", "generated"))
    ap.add_argument("--seeds", default="0", help="episode seeds (suite/train), comma list")
    ap.add_argument("--world-seeds", default="1000-1011", help="generated: a-b (1000-9999)")
    ap.add_argument("--methods", default="weighted,hierarchical,goal,iwgp")
    ap.add_argument("--plants", default="cylinder")
    ap.add_argument("--ring", type=int, default=None, help="a 360 deg ring of N rays")
    ap.add_argument("--tracking", default="on", choices=("on", "off"))
    ap.add_argument("--tracker", default="",
                    help="tracker parameters to measure, e.g. confirm=5,significance=9.21")
    ap.add_argument("--horizon", type=float, default=None,
                    help="evasion look-ahead [s] to measure (training only; 0: no evasion)")
    ap.add_argument("--jobs", type=int, default=1)
    a = ap.parse_args()
    names, seeds = select_worlds(a.worlds, a.seeds, a.world_seeds)
    params = {k: float(v) if "." in v else int(v)
              for k, v in (kv.split("=") for kv in a.tracker.split(",") if kv)}
    on: bool | dict[str, Any] = (params or True) if a.tracking == "on" else False
    jobs = [(n, m, p, s, a.ring, on) for p in a.plants.split(",")
            for n in names for m in a.methods.split(",") for s in seeds]
    with Pool(a.jobs, set_horizon, (a.horizon,)) as pool:
        recs = list(pool.imap_unordered(run, jobs))
    for plant in a.plants.split(","):
        rs = [r for r in recs if r["plant"] == plant]
        n = len(rs)
        classes = [c for r in rs for c in r["classes"]]
        print(f"{plant} worlds={a.worlds} ring={a.ring} tracking={a.tracking} {a.tracker} "
              f"horizon={a.horizon}: "
              f"contact {sum(r['contact'] for r in rs)}/{n}, "
              f"success {sum(r['outcome'] == 'success' for r in rs)}/{n}, "
              f"stuck {sum(r['outcome'] == 'stuck' for r in rs)}/{n}, "
              f"timeout {sum(r['outcome'] == 'timeout' for r in rs)}/{n}, "
              f"median decision {np.nanmedian([r['median_ms'] for r in rs]):.3f} ms, "
              f"median commanded v {np.nanmedian([r['cruise'] for r in rs]):.3f} m/s")
        for c in sorted(set(classes)):
            print(f"  contacts {c}: {classes.count(c)}")
        for r in sorted(rs, key=lambda r: (r["scenario"], r["method"], r["seed"])):
            if r["contact"] or r["outcome"] != "success":
                print(f"  {r['scenario']} {r['method']} s{r['seed']}: {r['outcome']}"
                      f"{' contact ' + ';'.join(r['classes']) if r['contact'] else ''}")


if __name__ == "__main__":
    main()
