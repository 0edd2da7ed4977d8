"""Classify contacts (issue 12): the mechanism of each run of negative clearance.

Re-simulates the episodes with a contact of a ``mobo compare --json`` file (same scenario, world
seed, method, plant, seed, grid back end, default preset) and records, every period, the raw
scan, the exact ranges of the same rays (no noise), the points the controller got (after the
observation stages), the memory's points and the command. At the first period of each contact
it takes the contact point C (the obstacle surface point nearest the robot's centre) and asks:

* ``never returned``: no ray with a return hit the obstacle surface within ``TOL`` of C
  before the contact (a sensing limit);
* ``plant/ramp``: C was known well enough: the last command is safe even against C itself
  (one period then braking along the commanded arc stays clear of C by the margin), so the
  plant left the commanded arc (speed/turn ramps, physics);
* otherwise the controller did not know where C was, and the pipeline stage that lost it is
  named: ``projected`` (a point near C reached the stages, sensor or memory, but the inside
  projection moved it out), ``erased`` (a return near C was stored in the memory and cleared
  by a later ray), ``replaced`` (a newer return in its memory cell took its place), ``aged``
  (dropped by age or distance), ``read long`` (C's rays all returned farther than C: range
  noise, nothing within ``TOL`` of C ever reached the controller).

The checks run in that order: a contact is ``projected`` when a point near C was there and
moved, whatever happened to other points before.

Usage (from the repository root, so that this tree's mobo is imported)::

    PYTHONPATH=. python solvers/classify_contacts.py records.json [--skip S1,S2] [-v]
"""
from __future__ import annotations

import argparse
import collections
import json
from typing import Any

import numpy as np

import mobo.sim.loop as loop
import mobo.sim.memory as memory_mod
from mobo.control.controller import Controller
from mobo.control.safety import SafetyFilter
from mobo.sim.plants.base import OBSTACLE_QUERY
from mobo.types import to_frame

#: A record's ``guide`` (when the scan-map guide engaged) -> ``simulate``'s guide option.
RECORDED_GUIDES = {"always": loop.GUIDE_MODES["map"], "stalled": loop.GUIDE_MODES["map-stalled"]}

#: Distance [m] within which a return (or a known point) counts as "at" the contact point.
TOL = 0.02


class Recorder:
    """Per-period records of one episode (filled by the hooks below)."""

    def __init__(self) -> None:
        self.rows: list[dict[str, Any]] = []
        self.space: Any = None
        self.stored: list[np.ndarray] = []   # world points added to the memory, per update
        self.memory: Any = None
        self.gone: list[dict[str, np.ndarray]] = []  # memory points removed, per update

    def reset(self) -> None:
        self.__init__()  # type: ignore[misc]


REC = Recorder()
_perceive, _stages, _step = loop.perceive, loop.run_stages, Controller.step
_update = memory_mod.ObstacleMemory.update


def _perceive_hook(sensor, space, pose, sensor_pose, t, target, scan):  # noqa: ANN001, ANN202
    p = _perceive(sensor, space, pose, sensor_pose, t, target, scan)
    REC.space = space
    true = sensor.true_ranges(space, sensor_pose)  # no random numbers: the episode is unchanged
    REC.rows.append({"pose": pose, "sensor_pose": sensor_pose, "angles": sensor.angles,
                     "ranges": p.ranges, "true": true, "raw": world(p.points, pose)})
    return p


def _stages_hook(stages, p, timing=None, clock=None):  # noqa: ANN001, ANN202
    out = _stages(stages, p, timing, clock)
    if REC.rows:
        REC.rows[-1]["known"] = out.points.copy()
        REC.rows[-1]["merged"] = (None if REC.memory is None else
                                  REC.memory.world_points)
    return out


def _step_hook(self, obs):  # noqa: ANN001, ANN202
    cmd = _step(self, obs)
    if REC.rows:
        REC.rows[-1].update(cmd=(cmd.v, cmd.omega), status=str(cmd.status),
                            safety=cmd.diagnostics.get("safety"), ctrl=self)
    return cmd


def _update_hook(self, t, sensor_pose, angles, ranges, store=None):  # noqa: ANN001, ANN202
    REC.memory = self
    xy, ts = self.world_points, self._t.copy()
    sx, sy, sth = sensor_pose
    gone = {}
    if ts.size:
        old = (ts < t - self.duration - 1e-9) | (
            np.hypot(xy[:, 0] - sx, xy[:, 1] - sy) > self.keep_radius)
        gone["aged"] = xy[old]
        xy = xy[~old]
    if xy.shape[0] and self.clear_width > 0:
        rel = to_frame(xy, sensor_pose)
        a, r = np.asarray(angles, float), np.asarray(ranges, float)
        along = rel[:, :1] * np.cos(a) + rel[:, 1:] * np.sin(a)
        across = np.abs(-rel[:, :1] * np.sin(a) + rel[:, 1:] * np.cos(a))
        beyond = np.where(np.isfinite(r), r, np.inf)[None, :]
        margin = self.clearance_margin(along)
        free = (along > 0) & (across <= self.clear_width) & (beyond >= along + margin)
        free &= np.isfinite(beyond) | (along + margin <= self.max_range)
        gone["erased"] = xy[free.any(axis=1)]
        xy = xy[~free.any(axis=1)]
    _update(self, t, sensor_pose, angles, ranges, store)
    now = self.world_points
    if xy.shape[0]:
        kept = np.array([bool(np.all(np.isclose(now, p), axis=1).any()) for p in xy]) \
            if now.shape[0] else np.zeros(xy.shape[0], bool)
        gone["replaced"] = xy[~kept]
    REC.gone.append(gone)


loop.perceive, loop.run_stages, Controller.step = _perceive_hook, _stages_hook, _step_hook
memory_mod.ObstacleMemory.update = _update_hook


def world(points: np.ndarray, pose: Any) -> np.ndarray:
    """Robot-frame points (M, 2) to the world frame of ``pose``."""
    pts = np.asarray(points, float).reshape(-1, 2)
    x, y, th = pose
    c, s = np.cos(th), np.sin(th)
    return np.column_stack((x + c * pts[:, 0] - s * pts[:, 1], y + s * pts[:, 0] + c * pts[:, 1]))


def hits(row: dict[str, Any], ranges: np.ndarray) -> np.ndarray:
    """World points of the finite ``ranges`` of a row's rays."""
    x, y, th = row["sensor_pose"]
    r = np.asarray(ranges, float)
    ok = np.isfinite(r)
    a = th + np.asarray(row["angles"], float)[ok]
    return np.column_stack((x + r[ok] * np.cos(a), y + r[ok] * np.sin(a)))


def near(points: np.ndarray, c: np.ndarray, tol: float = TOL) -> bool:
    """Any of ``points`` (M, 2) within ``tol`` of ``c``."""
    return points.shape[0] > 0 and float(np.hypot(*(points - c).T).min()) <= tol


def mechanism(ep: Any, k: int) -> dict[str, Any]:
    """The mechanism of the contact whose first touching pose is ``ep.pose[k]``."""
    q = REC.space.point_query_nearest((float(ep.pose[k][0]), float(ep.pose[k][1])), 1.0,
                                      OBSTACLE_QUERY)
    c = np.array([q.point.x, q.point.y])
    rows = REC.rows[:k]
    returned = False
    for row in rows:
        r = np.where(np.isfinite(row["ranges"]), row["true"], np.inf)
        if near(hits(row, r), c):
            returned = True
            break
    last = rows[-1]
    ctrl = last["ctrl"]
    out = {"true_clearance_before_mm": 1e3 * float(ep.clearance[k - 1]),
           "depth_mm": -1e3 * float(ep.clearance[k]), "cmd": last["cmd"],
           "status": last["status"], "safety": last["safety"],
           "known_clearance_mm": 1e3 * (float(np.hypot(*last["known"].T).min()) - ep.radius)
           if last["known"].shape[0] else None}
    if not returned:
        return {**out, "mechanism": "never returned"}
    extra = {"standoff": ctrl.standoff} if hasattr(ctrl, "standoff") else {}
    cf = SafetyFilter(ctrl.geometry_spec, margin=ctrl.safety_margin, **extra)
    c_robot = to_frame(c[None, :], last["pose"])
    pts = np.vstack((last["known"], c_robot))
    v, w = last["cmd"]
    if bool(cf.safe(np.array([v]), np.array([w]), pts)[0]):
        return {**out, "mechanism": "plant/ramp"}
    raw_pre = [last["raw"]]
    if last.get("merged") is not None:
        raw_pre.append(last["merged"])
    if near(np.vstack(raw_pre), c):
        return {**out, "mechanism": "projected"}
    for reason in ("erased", "replaced", "aged"):
        if any(near(g.get(reason, np.zeros((0, 2))), c) for g in REC.gone[:k]):
            return {**out, "mechanism": reason}
    return {**out, "mechanism": "read long"}


def first_contacts(clearance: np.ndarray) -> list[int]:
    """Indices of the first pose of each run of negative clearance."""
    neg = np.asarray(clearance, float) < 0
    return [k for k in range(1, len(neg)) if neg[k] and not neg[k - 1]]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("records")
    ap.add_argument("--skip", default="")
    ap.add_argument("--limit", type=int, default=0)
    ap.add_argument("-v", "--verbose", action="store_true")
    args = ap.parse_args()
    skip = set(filter(None, args.skip.split(",")))
    recs = json.load(open(args.records))
    tot: collections.Counter[str] = collections.Counter()
    done = 0
    for r in recs:
        if not r["collided"] or r["scenario"] in skip:
            continue
        REC.reset()
        kw = {} if r.get("world_seed") is None else {"world_seed": r["world_seed"]}
        if r.get("guide") is not None:  # a record names when its map guide engaged
            kw["guide"] = RECORDED_GUIDES[r["guide"]]
        ep = loop.simulate(r["scenario"], r["method"], plant=r["plant"], seed=r["seed"],
                           solver="grid", record=False, **kw)
        res = [mechanism(ep, k) for k in first_contacts(ep.clearance)]
        for m in res:
            tot[m["mechanism"]] += 1
        print(r["scenario"], r["method"], r.get("guide"), r["seed"], ep.outcome,
              [m["mechanism"] for m in res], flush=True)
        if args.verbose:
            for m in res:
                print("   ", {k: (round(v, 3) if isinstance(v, float) else v)
                              for k, v in m.items()})
        done += 1
        if args.limit and done >= args.limit:
            break
    print("TOTAL", dict(tot))


if __name__ == "__main__":
    main()
