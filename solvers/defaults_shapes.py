"""``Controller(robot, method)`` alone vs a shape's preset on training data (issue 17, item 2).

One JSON line per episode (scenario, world seed, method, outcome, contact, end time)::

    PYTHONPATH=. python solvers/defaults_shapes.py snake defaults 8 OUT.jsonl
    PYTHONPATH=. python solvers/defaults_shapes.py snake snake 8 OUT.jsonl
    PYTHONPATH=. python solvers/defaults_shapes.py disc02 defaults 12 OUT.jsonl
    PYTHONPATH=. python solvers/defaults_shapes.py disc02 cylinder 12 OUT.jsonl
    MOBO_BARN=... PYTHONPATH=. python solvers/defaults_shapes.py barn defaults 0 OUT.jsonl
    MOBO_BARN=... PYTHONPATH=. python solvers/defaults_shapes.py barn barn-jackal-rect 0 OUT.jsonl

Shapes: ``snake`` and ``disc02`` run the first N of ``training_worlds(40, 0)`` (the worlds of
``mobo compare --split train``) through ``simulate`` with the preset; ``disc02`` is the IR-SIM
robot of issue 17 in mobo's loop (the cylinder plant at radius 0.2 m, 1 m/s, 1 rad/s, 2 m/s^2,
4 rad/s^2, period 0.1 s, with a 360 deg, 5 m, 360-beam laser). ``barn`` runs the Jackal
rectangle reactively on BARN training worlds 1, 31, ..., 271 (N = 0; else N, N + 30, ...,
e.g. N = 16 for the second set 16, 46, ..., 286; seed 0): preset
``barn-jackal-rect`` through :func:`mobo.lab.barn.run_episode`, or ``defaults``: the same
robot, laser, decimation and protocol, the controller ``Controller(spec, method, "grid",
footprint=the rectangle, sensor_range=30, fov=270 deg, budget=None)`` told nothing else.
Methods: weighted, hierarchical, goal, iwgp (a fifth argument overrides).
"""
from __future__ import annotations

import dataclasses
import json
import math
import sys
import time
from typing import Any

import numpy as np

DISC = {"radius": 0.2, "v_max": 1.0, "omega_max": 1.0, "accel_max": 2.0, "alpha_max": 4.0,
        "period": 0.1}
BARN_WORLDS = list(range(1, 300, 30))


def barn_worlds(first: int) -> list[int]:
    """BARN worlds first, first + 30, ... < 300 (0: :data:`BARN_WORLDS`); train split only."""
    worlds = BARN_WORLDS if first == 0 else list(range(first, 300, 30))
    if any(w % 6 == 0 for w in worlds):
        raise SystemExit(f"BARN worlds from {first} include test worlds (i % 6 == 0)")
    return worlds


def run_barn(world: int, method: str, preset: str, log: Any = None) -> Any:
    """One reactive BARN episode of the Jackal rectangle (``log``: ``simulate``'s, or None)."""
    import functools

    from mobo import Controller
    from mobo.lab import barn
    from mobo.sim.loop import simulate
    from mobo.sim.presets import get_preset

    rect = get_preset("barn-jackal-rect")
    if preset != "defaults":
        run = barn.simulate
        barn.simulate = functools.partial(run, log=log)  # type: ignore[assignment]
        try:
            return barn.run_episode(world, method, guide="none", seed=0, solver="grid",
                                    preset=preset)
        finally:
            barn.simulate = run  # type: ignore[assignment]
    bare = dataclasses.replace(rect, name="barn-jackal-rect-defaults", behaviours={},
                               controller={"budget": None}, method_options={}, recovery=False,
                               inside_margin=None)
    ctrl = Controller(barn.jackal_spec(None, preset=rect), method, "grid",
                      footprint=barn.planning_footprint(None, rect),
                      sensor_range=float(rect.sensor["max_range"]),
                      fov=float(rect.sensor["fov"]), budget=None)
    return simulate(barn.barn_scenario(world, preset=rect), method=method, seed=0,
                    solver="grid", controller=ctrl, record=False, time_limit=barn.TIME_LIMIT,
                    stuck_time=rect.stuck_time, voxel=rect.voxel, guide=None, preset=bare,
                    inside_margin=None, log=log)


def _world(shape: str, w: Any, method: str, preset: str) -> Any:
    from mobo.sim.loop import simulate
    from mobo.sim.scenario import SensorSpec, load_scenario

    if shape == "disc02":
        scn = load_scenario(w.scenario)
        laser = SensorSpec("laser", {"fov": 2 * math.pi, "max_range": 5.0, "beams": 360})
        scn = dataclasses.replace(scn, plant="cylinder", sensor=laser,
                                  plant_params={**scn.plant_params, **DISC})
        return simulate(scn, method, seed=w.seed, solver="grid", record=False,
                        world_seed=w.world_seed, preset=preset)
    return simulate(w.scenario, method, plant=shape, seed=w.seed, solver="grid", record=False,
                    world_seed=w.world_seed, preset=preset)


def main() -> None:
    """Run the shape's worlds x methods under the preset, one JSON line per episode."""
    from mobo.lab.splits import training_worlds

    shape, preset, n, out = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4]
    methods = (sys.argv[5] if len(sys.argv) > 5 else "weighted,hierarchical,goal,iwgp").split(",")
    worlds: list[Any] = (barn_worlds(n) if shape == "barn" else training_worlds(40, 0)[:n])
    with open(out, "a") as f:
        for w in worlds:
            for m in methods:
                t0 = time.time()
                ep = run_barn(w, m, preset) if shape == "barn" else _world(shape, w, m, preset)
                name = f"barn:{w}" if shape == "barn" else w.scenario
                f.write(json.dumps({
                    "scenario": name, "ws": None if shape == "barn" else w.world_seed,
                    "method": m, "outcome": ep.outcome,
                    "contact": bool((np.asarray(ep.clearance) < 0).any()),
                    "t": ep.end_time, "wall": time.time() - t0}) + "\n")
                f.flush()


if __name__ == "__main__":
    main()
