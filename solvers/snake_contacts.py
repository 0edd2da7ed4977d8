"""Snake contacts on training worlds, by link and phase (issue 12/15 measurement).

Runs the ``snake`` preset (grid back end, reactive) on ``training_worlds(N, 0)``: success,
stuck, contact episodes, and every contact event classified by the link nearest the contact
point (head 0-1, mid 2-7, tail 8-9 of the 10-link snake) and by the phase of the period it
began in (backing: command v < 0; braking: status ``blocked``; forward turning: |omega| > 0.1
rad/s; forward straight). Plant parameters and the preset's spec fields can be overridden
(``--plant-param k=v``, ``--spec k=v``).

    PYTHONPATH=. python solvers/snake_contacts.py --worlds 24 --methods iwgp \
        [--plant-param hold_on_stop=True] [--spec v_min=-0.15]
"""

from __future__ import annotations

import argparse
import ast
import collections
import dataclasses
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np

from mobo.lab.splits import training_worlds
from mobo.sim.loop import simulate
from mobo.sim.presets import get_preset


def _link(outline: Any, x: float, y: float) -> int:
    """Index of the outline segment (link, head first) nearest (x, y)."""
    pts = np.asarray(outline[0], float)
    a, b = pts[:-1], pts[1:]
    ab = b - a
    t = np.clip(((np.array([x, y]) - a) * ab).sum(1) / np.maximum((ab * ab).sum(1), 1e-12), 0, 1)
    d = np.hypot(*(a + t[:, None] * ab - np.array([x, y])).T)
    return int(np.argmin(d))


def _phase(ep: Any, k: int) -> str:
    v, w = ep.command[min(k, len(ep.command) - 1)]
    if v < 0:
        return "backing"
    if str(ep.status[min(k, len(ep.status) - 1)]).lower().endswith("blocked"):
        return "braking"
    return "turning" if abs(w) > 0.1 else "straight"


def run(job: tuple[str, int | None, int, str, dict[str, Any], dict[str, Any]]
        ) -> dict[str, Any]:
    """One episode; its outcome and classified contact events."""
    scn, world_seed, seed, method, params, spec = job
    preset = get_preset("snake")
    if spec:
        preset = dataclasses.replace(preset, spec={**preset.spec, **spec})
    ep = simulate(scn, method, plant="snake", seed=seed, solver="grid", world_seed=world_seed,
                  preset=preset, plant_params=params or None, record=True)
    events = []
    for c in ep.contacts:
        k = min(c.step + 1, len(ep.outlines) - 1)
        link = _link(ep.outlines[k][1], c.x, c.y)
        group = "head" if link <= 1 else "tail" if link >= 8 else "mid"
        events.append((group, _phase(ep, c.step)))
    return {"world": f"{scn}/{seed}", "method": method, "outcome": ep.outcome,
            "events": events, "time": ep.end_time}


def main() -> None:
    """Print the table."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--worlds", type=int, default=24)
    ap.add_argument("--methods", default="iwgp")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--plant-param", action="append", default=[])
    ap.add_argument("--spec", action="append", default=[], help="RobotSpec field=value")
    a = ap.parse_args()
    params = {k: ast.literal_eval(v) for k, v in (p.split("=", 1) for p in a.plant_param)}
    spec = {k: ast.literal_eval(v) for k, v in (p.split("=", 1) for p in a.spec)}
    jobs = [(w.scenario, w.world_seed, w.seed, m, params, spec)
            for m in a.methods.split(",") for w in training_worlds(a.worlds, 0)]
    with ProcessPoolExecutor(a.jobs) as ex:
        res = list(ex.map(run, jobs))
    for m in a.methods.split(","):
        rows = [r for r in res if r["method"] == m]
        out = collections.Counter(r["outcome"] for r in rows)
        ev = collections.Counter(e for r in rows for e in r["events"])
        touched = sum(1 for r in rows if r["events"])
        print(f"{m}: {len(rows)} episodes: success {out['success']}, stuck {out['stuck']}, "
              f"timeout {out['timeout']}, collision {out['collision']}; contact episodes "
              f"{touched}, events {sum(ev.values())}")
        for (g, ph), n in sorted(ev.items()):
            print(f"    {g:5s} {ph:9s} {n}")
        for r in rows:
            if r["events"]:
                print(f"    touched: {r['world']} {r['outcome']} {len(r['events'])} events")


if __name__ == "__main__":
    main()
