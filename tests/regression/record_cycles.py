"""Regenerate ``cycles.json``: observations recorded in kinematic closed loops.

Run ``python tests/regression/record_cycles.py``. A unicycle (the RobotSpec of
tests/conftest.py, accelerations limited) is driven by the iwgp controller with
the grid back end through four small worlds; every second cycle's observation
(a 64-beam, 180 deg, 1.2 m scan of the world, robot frame) is recorded with the
measured (v, omega) and the previous command. These are the recorded cycles of
the NLP-vs-grid gap test.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent))

from conftest import ROBOT  # noqa: E402
from make_observations import scan  # noqa: E402

from mobo import Controller, Observation  # noqa: E402

WORLDS = {
    "field": ([], [(1.0, 0.1, 0.15), (1.6, -0.3, 0.12), (2.2, 0.35, 0.15), (2.8, -0.1, 0.1)],
              (3.6, 0.0)),
    "corridor": ([(-0.5, 0.35, 1.5, 0.35), (-0.5, -0.35, 2.2, -0.35), (1.5, 0.35, 1.5, 2.5),
                  (2.2, -0.35, 2.2, 2.5)], [], (1.85, 2.2)),
    "gap": ([(1.2, -2.0, 1.2, -0.4), (1.2, -0.25, 1.2, 0.05), (1.2, 0.19, 1.2, 2.0)], [],
            (2.5, 0.3)),
    "slalom": ([], [(0.8, 0.15, 0.1), (1.5, -0.15, 0.1), (2.2, 0.15, 0.1), (2.9, -0.15, 0.1)],
               (3.6, 0.0)),
}


def to_robot(segs, circs, pose):
    """World geometry in the robot frame of ``pose``."""
    x, y, th = pose
    c, s = math.cos(th), math.sin(th)

    def tf(px, py):
        dx, dy = px - x, py - y
        return c * dx + s * dy, -s * dx + c * dy

    rs = [(*tf(a, b), *tf(cx, cy)) for a, b, cx, cy in segs]
    rc = [(*tf(cx, cy), r) for cx, cy, r in circs]
    return rs, rc


def record(steps: int = 260, every: int = 2) -> list[dict]:
    """Run each world and return the recorded cycles."""
    out = []
    for name, (segs, circs, goal) in WORLDS.items():
        ctrl = Controller(ROBOT, method="iwgp", solver="grid")
        pose = [0.0, 0.0, 0.0]
        v = w = 0.0
        for k in range(steps):
            rs, rc = to_robot(segs, circs, pose)
            pts = scan(rs, rc)
            gx, gy = goal[0] - pose[0], goal[1] - pose[1]
            c, s = math.cos(pose[2]), math.sin(pose[2])
            g = (c * gx + s * gy, -s * gx + c * gy)
            if math.hypot(*g) < 0.1:
                break
            prev = ctrl.previous
            obs = Observation(points=np.array(pts).reshape(-1, 2), goal=g, v=v, omega=w)
            cmd = ctrl.step(obs)
            if k % every == 0:
                out.append({"world": name, "step": k, "points": pts, "goal": [g[0], g[1]], "v": v,
                            "omega": w, "prev": [prev[0], prev[1]]})
            # accel-limited unicycle
            dt = ROBOT.period
            v += float(np.clip(cmd.v - v, -ROBOT.accel_max * dt, ROBOT.accel_max * dt))
            w += float(np.clip(cmd.omega - w, -ROBOT.alpha_max * dt, ROBOT.alpha_max * dt))
            pose[0] += v * math.cos(pose[2]) * dt
            pose[1] += v * math.sin(pose[2]) * dt
            pose[2] += w * dt
    return out


if __name__ == "__main__":
    data = record()
    (HERE / "cycles.json").write_text(json.dumps(data) + "\n")
    print(f"wrote {len(data)} cycles from {len(WORLDS)} worlds")
