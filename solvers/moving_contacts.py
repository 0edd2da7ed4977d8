"""Why episodes with moving obstacles touch (issue 12, item 4): every contact classified.

Re-runs episodes of :mod:`solvers.moving_worlds` with the loop instrumented (the physics step,
the sensor and the controller's situation are wrapped; nothing in an episode changes) and,
for each contact *event* (the first contact of each run of contacting periods, per obstacle),
prints what touched and why:

* ``obstacle``: static or ``moving[i]`` (the nearest surface to the contact point), its
  speed [m/s] and the robot's largest commanded speed ``v_max``;
* ``closing``: who closed the gap over the last 0.5 s before the contact: the robot's
  velocity toward the contact point vs the obstacle's velocity toward the robot [m/s];
* ``seen``: the obstacle was ever returned by a ray (a fresh return within 2 cm of its
  surface) before the contact; ``fan``: its bearing at contact was outside the sensor's fov;
* ``ever``: some observation point within 3 cm of it carried a velocity before the contact;
  ``tracked``: the last second's points within 3 cm of it carried a velocity, and the mean
  error of that velocity [m/s]; ``threat``: the controller's evasion rule fired in the
  last second; ``status`` and commanded v at the contact.

Mechanisms (``mech``): ``unseen`` (never returned: a sensing limit), ``static`` (a static
obstacle), ``never tracked`` (seen, never given a velocity), ``untracked`` (given one
earlier, not in the last second), ``no threat`` (tracked, the evasion
rule did not fire), ``evaded late`` (the rule fired: the robot could not get out), plus
``pushed`` when the robot closed faster than the obstacle.

Usage (from the repository root)::

    PYTHONPATH=. python solvers/moving_contacts.py --worlds generated --world-seeds 1000-1011
"""

from __future__ import annotations

import argparse
import math
import sys
from collections import Counter
from multiprocessing import Pool
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from moving_worlds import scenario_of, select_worlds  # noqa: E402

#: A fresh return this near an obstacle's surface [m] is a return of that obstacle.
SEEN = 0.02
#: An observation point this near an obstacle's surface [m] belongs to it (tracking check).
NEAR = 0.03
#: Look-back [s] for "tracked" and "threat", and [s] for who closed the gap.
LOOKBACK, CLOSING = 1.0, 0.5


class _Probe:
    """Per-period records of the instrumented loop (world state, raw returns, decisions)."""

    def __init__(self) -> None:
        self.rows: list[dict[str, Any]] = []
        self.raw: Any = None
        self.threat = False

    def cycle(self, obs: Any, cmd: Any, t: float, pose: Any, **_: Any) -> None:
        self.rows[-1].update(obs=obs, cmd=cmd, pose=np.asarray(pose, float), t=t,
                             raw=self.raw, threat=self.threat)

    def begin(self, **_: Any) -> None:
        pass

    def close(self, *_: Any, **__: Any) -> None:
        pass

    def abort(self) -> None:
        pass


def _instrument(probe: _Probe) -> None:
    """Wrap the loop's physics step, sensor read and the controller's situation."""
    import mobo.control.controller as cc
    import mobo.sim.loop as loop

    adv, per, sit = loop._advance, loop.perceive, cc.Controller._situation

    def advance(lp: Any, k: int, cmd: Any, dt: float) -> float:
        w, t = lp.world, k * lp.robot.spec.period
        shapes = w.moving_at(t)
        vel = [mo.motion.velocity_at(mo.shape.reference(), t) for mo in w.moving]
        probe.rows.append({"moving": shapes, "mvel": vel, "static": list(w.obstacles),
                           "fov": getattr(lp.sensor, "fov", 2 * math.pi)})
        return adv(lp, k, cmd, dt)

    def perceive(*a: Any, **k: Any) -> Any:
        p = per(*a, **k)
        probe.raw = np.asarray(p.points, float).reshape(-1, 2)
        return p

    def situation(self: Any, obs: Any) -> Any:
        out = sit(self, obs)
        probe.threat = out[0].threat is not None
        return out

    loop._advance, loop.perceive, cc.Controller._situation = advance, perceive, situation  # type: ignore[method-assign]


def _world(pts: np.ndarray, pose: np.ndarray) -> np.ndarray:
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return np.column_stack((pose[0] + c * pts[:, 0] - s * pts[:, 1],
                            pose[1] + s * pts[:, 0] + c * pts[:, 1]))


def _classify(rows: list[dict[str, Any]], contact: Any, v_max: float,
              period: float) -> dict[str, Any]:
    k = min(contact.step, len(rows) - 1)
    row = rows[k]
    cp = np.array([[contact.x, contact.y]])
    d_static = min([float(o.distance(cp)[0]) for o in row["static"]] or [math.inf])
    d_mov = [float(o.distance(cp)[0]) for o in row["moving"]]
    if not d_mov or d_static <= min(d_mov):
        return {"obstacle": "static", "mech": "static", "status": str(row["cmd"].status)}
    i = int(np.argmin(d_mov))
    u = np.asarray(row["mvel"][i], float)
    pose = row["pose"]
    to_c = cp[0] - pose[:2]
    n = to_c / max(float(np.hypot(*to_c)), 1e-9)
    k0 = max(0, k - int(round(CLOSING / period)))
    rv = (pose[:2] - rows[k0]["pose"][:2]) / max((k - k0) * period, period)
    uv = np.mean([np.asarray(r["mvel"][i], float) for r in rows[k0:k + 1]], axis=0)
    robot_close, obst_close = float(rv @ n), float(-uv @ n)
    bearing = math.remainder(math.atan2(n[1], n[0]) - pose[2], math.tau)
    seen = any(r["raw"] is not None and r["raw"].shape[0]
               and float(r["moving"][i].distance(_world(r["raw"], r["pose"])).min()) < SEEN
               for r in rows[:k + 1])
    errs, tracked, threat, ever = [], False, False, False
    recent = max(0, k - int(round(LOOKBACK / period)))
    for j, r in enumerate(rows[:k + 1]):
        if j >= recent:
            threat |= bool(r["threat"])
        pts = np.asarray(r["obs"].points, float).reshape(-1, 2)
        if not pts.shape[0]:
            continue
        near = r["moving"][i].distance(_world(pts, r["pose"])) < NEAR
        vel = r["obs"].point_velocities
        if vel is None or not near.any():
            continue
        vv = np.asarray(vel, float)[near]
        mov = (vv != 0).any(axis=1)
        ever |= bool(mov.any())
        if mov.any() and j >= recent:
            tracked = True
            c, s = math.cos(r["pose"][2]), math.sin(r["pose"][2])
            wv = np.column_stack((c * vv[mov, 0] - s * vv[mov, 1], s * vv[mov, 0] + c * vv[mov, 1]))
            errs.append(float(np.hypot(*(wv - np.asarray(r["mvel"][i])).T).mean()))
    mech = ("unseen" if not seen else "never tracked" if not ever
            else "untracked" if not tracked
            else "no threat" if not threat else "evaded late")
    return {"obstacle": f"moving[{i}]", "speed": float(np.hypot(*u)), "v_max": v_max,
            "robot_close": robot_close, "obst_close": obst_close,
            "pushed": robot_close > obst_close, "outside_fov": abs(bearing) > 0.5 * row["fov"],
            "bearing_deg": math.degrees(bearing), "seen": seen, "tracked": tracked, "ever": ever,
            "vel_err": float(np.mean(errs)) if errs else math.nan, "threat": threat,
            "status": str(row["cmd"].status), "v_cmd": float(row["cmd"].v), "mech": mech}


def _events(contacts: list[Any]) -> list[Any]:
    """The first contact of each run of consecutive contacting periods."""
    out, last = [], -10
    for c in contacts:
        if c.step > last + 1:
            out.append(c)
        last = c.step
    return out


def run(job: tuple[str, str, str, int, int | None]) -> dict[str, Any]:
    """One instrumented episode: its outcome and its classified contact events."""
    from mobo.sim.loop import simulate

    name, method, plant, seed, ring = job
    probe = _Probe()
    _instrument(probe)
    ep = simulate(scenario_of(name, ring), method=method, plant=plant, seed=seed,
                  solver="grid", record=False, log=probe)
    period = float(ep.t[1] - ep.t[0]) if len(ep.t) > 1 else 0.05
    ev = [_classify(probe.rows, c, float(ep.v_max), period) for c in _events(ep.contacts)]
    return {"job": job, "outcome": ep.outcome, "events": ev}


def main() -> None:
    """Parse the arguments, run, print one line per event and the mechanism counts."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--worlds", default="generated", choices=("suite", "train", "generated"))
    ap.add_argument("--seeds", default="0")
    ap.add_argument("--world-seeds", default="1000-1011")
    ap.add_argument("--methods", default="weighted,hierarchical,goal,iwgp")
    ap.add_argument("--plant", default="cylinder")
    ap.add_argument("--ring", type=int, default=None)
    ap.add_argument("--jobs", type=int, default=1)
    a = ap.parse_args()
    names, seeds = select_worlds(a.worlds, a.seeds, a.world_seeds)
    jobs = [(n, m, a.plant, s, a.ring) for n in names for m in a.methods.split(",")
            for s in seeds]
    with Pool(a.jobs) as pool:
        recs = list(pool.imap_unordered(run, jobs))
    mech: Counter[str] = Counter()
    for r in sorted(recs, key=lambda r: r["job"]):
        for e in r["events"]:
            key = e["mech"] + (", pushed" if e.get("pushed") else "")
            key += ", outside fov" if e.get("outside_fov") else ""
            mech[key] += 1
            extra = "" if e["obstacle"] == "static" else (
                f"speed {e['speed']:.2f} robot {e['robot_close']:+.2f} obst "
                f"{e['obst_close']:+.2f} bearing {e['bearing_deg']:+.0f} seen {e['seen']} "
                f"tracked {e['tracked']} err {e['vel_err']:.3f} threat {e['threat']} "
                f"v {e['v_cmd']:.2f}")
            print(f"{r['job'][0]} {r['job'][1]} s{r['job'][3]} {r['outcome']}: {e['obstacle']} "
                  f"{e['mech']} {e['status']} {extra}")
    n = len(recs)
    print(f"episodes {n}, with a contact {sum(bool(r['events']) for r in recs)}, "
          f"success {sum(r['outcome'] == 'success' for r in recs)}, "
          f"stuck {sum(r['outcome'] == 'stuck' for r in recs)}")
    for k, c in mech.most_common():
        print(f"  {c:3d}  {k}")


if __name__ == "__main__":
    main()
