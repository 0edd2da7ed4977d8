"""Classify the contacts of the Jackal rectangle under ``Controller(robot, method)`` (issue 17).

Re-runs :mod:`defaults_shapes`'s BARN episodes (preset ``defaults`` or ``barn-jackal-rect``)
with a per-period log and the plant's body velocity every substep, and for the first contact
of each episode prints one line: the contact point C (pymunk's), where it lay on the outline
(robot frame at the last period), whether a point the controller got lay within
:data:`TOL` of C at the last period (``known``) or at any earlier one (``seen``), the status
and safety verdict of the last periods, and the body's largest sideways (skid) speed over the
:data:`WINDOW` periods before the contact's (whose collision pushes the body). The class:

* ``skid``: the body slid sideways faster than :data:`SKID` m/s in the last periods (the plant
  left the arc the filter checked: grip);
* ``unseen``: no point within ``TOL`` of C ever reached the controller (blind sector, between
  rays);
* ``known``: C was known and the robot did not skid (a filter defect or a prediction error).

Usage (from the repository root; one line per episode, a Python dict)::

    MOBO_BARN=... PYTHONPATH=. python solvers/jackal_contacts.py defaults 1,31,61 [METHODS]
    MOBO_BARN=... PYTHONPATH=. python solvers/jackal_contacts.py barn-jackal-rect 1,31 iwgp
"""
from __future__ import annotations

import math
import sys
from typing import Any

import numpy as np

from mobo.control.footprint import Polygon

#: Distance [m] within which a point counts as a return of the contact point.
TOL = 0.02
#: Sideways body speed [m/s] above which the last periods count as a skid.
SKID = 0.05
#: Periods before the contact looked at.
WINDOW = 6


class Log:
    """``simulate(log=...)``: every period's points (robot frame), pose, command, status."""

    def __init__(self) -> None:
        self.rows: list[dict[str, Any]] = []

    def begin(self, **header: Any) -> None:
        self.rows = []

    def cycle(self, obs: Any, cmd: Any, *, t: float, pose: Any = None, waypoint: Any = None,
              sensed: int | None = None) -> None:
        self.rows.append({"t": t, "pose": np.asarray(pose, float),
                          "pts": np.asarray(obs.points, float).reshape(-1, 2),
                          "v": obs.v, "w": obs.omega, "cmd": (cmd.v, cmd.omega),
                          "status": str(cmd.status), "safety": cmd.diagnostics.get("safety")})

    def close(self, outcome: Any, **end: Any) -> None:
        pass

    def abort(self) -> None:
        pass


def _world(p: np.ndarray, pose: np.ndarray) -> np.ndarray:
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return np.column_stack((pose[0] + c * p[:, 0] - s * p[:, 1],
                            pose[1] + s * p[:, 0] + c * p[:, 1]))


def _robot(p: np.ndarray, pose: np.ndarray) -> np.ndarray:
    c, s = math.cos(pose[2]), math.sin(pose[2])
    d = p - pose[:2]
    return np.column_stack((c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]))


def _skids(plant_cls: Any) -> list[float]:
    """Patch ``plant_cls.substep`` to record the body's sideways speed [m/s] every substep."""
    lateral: list[float] = []
    sub = plant_cls.substep

    def substep(self: Any, dt: float) -> None:
        sub(self, dt)
        b = self.body
        vx, vy = b.velocity
        lateral.append(-vx * math.sin(b.angle) + vy * math.cos(b.angle))

    plant_cls.substep = substep
    return lateral


def classify(ep: Any, log: Log, lateral: list[float], outline: Polygon) -> dict[str, Any]:
    """The first contact's class and its evidence (see the module docstring)."""
    c = ep.contacts[0]
    cp = np.array([[c.x, c.y]])
    rows = log.rows
    n = max(1, len(lateral) // max(1, len(rows)))

    def near(row: dict[str, Any]) -> float:
        pts = row["pts"]
        return float(np.hypot(*(_world(pts, row["pose"]) - cp).T).min()) if len(pts) else math.inf

    known = near(rows[-1]) <= TOL
    seen = any(near(r) <= TOL for r in rows)
    skid = float(np.abs(lateral[max(0, (len(rows) - WINDOW) * n):(len(rows) - 1) * n]).max())
    where = _robot(cp, rows[-1]["pose"])[0]
    kind = "skid" if skid > SKID else "known" if seen else "unseen"
    return {"class": kind, "t": c.t, "known": known, "seen": seen, "skid": round(skid, 3),
            "at": [round(float(x), 3) for x in where], "offset_mm": round(1e3 * float(
                outline.offset(where[None, :])[0]), 1),
            "last": [(r["status"], r["safety"], [round(float(x), 3) for x in r["cmd"]])
                     for r in rows[-3:]]}


def main() -> None:
    """Run and classify the episodes of the given worlds and methods."""
    import defaults_shapes as shapes  # beside this script (sys.path[0])

    from mobo.sim.plants import cylinder

    preset, worlds = sys.argv[1], [int(w) for w in sys.argv[2].split(",")]
    methods = (sys.argv[3] if len(sys.argv) > 3 else "weighted,hierarchical,goal,iwgp").split(",")
    lateral = _skids(cylinder.CylinderPlant)  # RectPlant inherits substep
    outline = Polygon.rectangle(0.42, 0.33)
    for w in worlds:
        for m in methods:
            log = Log()
            lateral.clear()
            ep = shapes.run_barn(w, m, preset, log=log)
            line = {"world": w, "method": m, "outcome": ep.outcome, "t": round(ep.end_time, 2)}
            if ep.contacts:
                line.update(classify(ep, log, lateral, outline))
            print(line, flush=True)


if __name__ == "__main__":
    main()
