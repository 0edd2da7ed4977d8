"""Decision cost with moving points (issue 12, item 4): median ms of ``Controller.step``.

Three cases on the issue's cylinder spec (r = 0.08 m, 0.3 m/s; grid back end, IWGP): a
15-ray wall fan (static), the same with a 7-point disc crossing 0.6 m ahead (swept paths, no
threat), and the disc about to cross the robot's position (the evasion rule). Each case
repeats one observation (the controller is reset before every step: cold decisions).

Usage (from the repository root)::

    PYTHONPATH=. python solvers/bench_moving.py --steps 400
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from mobo.control.controller import Controller
from mobo.control.moving import threat
from mobo.types import Observation, RobotSpec

SPEC = RobotSpec(radius=0.08, v_max=0.3, omega_max=1.5, accel_max=0.5, alpha_max=3.0,
                 period=0.05)


def cases() -> dict[str, Observation]:
    """The three observations (static, swept, threat)."""
    a = np.linspace(-math.pi / 3, math.pi / 3, 15)
    wall = np.column_stack((0.7 * np.ones(15), 0.7 * np.tan(a) * 0.5))
    arc = np.linspace(-2.6, -0.5, 7)
    far = np.column_stack((0.6 + 0.08 * np.cos(arc), 0.5 + 0.08 * np.sin(arc)))
    near = np.column_stack((0.08 * np.cos(arc), 0.3 + 0.08 * np.sin(arc)))
    vel = np.vstack((np.zeros((15, 2)), np.tile([0.0, -0.15], (7, 1))))
    goal = (3.0, 0.0)
    return {"static": Observation(wall, goal, 0.2, 0.0),
            "swept": Observation(np.vstack((wall, far)), goal, 0.2, 0.0, point_velocities=vel),
            "threat": Observation(np.vstack((wall, near)), goal, 0.2, 0.0,
                                  point_velocities=vel)}


def main() -> None:
    """Time each case and print the median [ms]."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--method", default="iwgp")
    a = ap.parse_args()
    ctrl = Controller(SPEC, a.method, "grid", budget=None)
    for name, obs in cases().items():
        times = []
        for _ in range(a.steps):
            ctrl.reset()
            t0 = time.perf_counter()
            ctrl.step(obs)
            times.append(time.perf_counter() - t0)
        pts = np.asarray(obs.points)
        vel = obs.point_velocities
        th = None if vel is None else threat(pts, np.asarray(vel), ctrl.geometry_spec.radius)
        print(f"{name:7s} threat={th is not None!s:5s} median {1e3 * np.median(times):.3f} ms "
              f"(p90 {1e3 * np.quantile(times, 0.9):.3f} ms, {a.steps} steps)")


if __name__ == "__main__":
    main()
