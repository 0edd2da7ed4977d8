"""Drive mobo's controller inside IR-SIM (``pip install "mobo[irsim]"``, IR-SIM 2.12).

IR-SIM owns the world, the robot's motion, the lidar and the end tests (its collision check and
its arrival check); mobo only decides the command. Every control period:

1. IR-SIM's lidar scan (ranges along evenly spaced angles, ``range_max`` for no return) becomes
   obstacle points (N, 2) in the robot frame with the lidar's mounting offset
   (:meth:`mobo.Observation.from_scan`);
2. the goal is expressed in the robot frame (:func:`mobo.types.point_to_frame`);
3. ``controller.step(observation)`` gives ``(v, omega)``, sent back with ``env.step``;
4. the run ends when IR-SIM says the robot arrived or collided, or after ``max_steps``.

Run it headless (no window, no animation)::

    MPLBACKEND=Agg python examples/irsim_navigate.py [--method iwgp] [--world my.yaml]

docs/integration.md walks through it.
"""

from __future__ import annotations

import argparse
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mobo import Controller, Observation, RobotSpec
from mobo.types import point_to_frame

#: The example world (a 0.2 m disc at 1 m/s with a 360 deg, 5 m lidar, five obstacles).
WORLD = Path(__file__).with_name("irsim_world.yaml")



def sensor_options(env: Any) -> dict[str, Any]:
    """What the Controller is told about the lidar: its largest range [m] and field of view [rad].

    Everything else (sensing range, safety margin, heading shape, inside-body projection) the
    Controller derives from the robot (:mod:`mobo.control.defaults`, docs/integration.md).
    """
    robot_sensor = env.robot.sensors[0]
    return {"sensor_range": float(robot_sensor.range_max),
            "fov": float(robot_sensor.angle_range)}


#: Acceleration limits [m/s^2, rad/s^2] assumed when the world leaves IR-SIM's default (inf).
DEFAULT_ACCEL = (2.0, 4.0)


@dataclass(frozen=True)
class Result:
    """How one IR-SIM run ended.

    Attributes:
        outcome: ``"success"`` (IR-SIM's arrival test), ``"collision"`` (its collision test)
            or ``"timeout"`` (``max_steps`` ran out).
        steps: control periods run.
        sim_time: simulated time [s].
        goal_distance: final distance from the robot centre to the goal [m].
        min_clearance: smallest range any lidar beam returned [m] (from the lidar).
        step_time: median wall time of ``controller.step`` [s].

    """

    outcome: str
    steps: int
    sim_time: float
    goal_distance: float
    min_clearance: float
    step_time: float


def robot_spec(robot: Any, step_time: float) -> RobotSpec:
    """The :class:`~mobo.RobotSpec` of an IR-SIM diff-drive robot.

    Args:
        robot: the IR-SIM robot (``env.robot``): a circle shape, ``vel_max = [v, omega]``.
        step_time: IR-SIM's ``world.step_time`` [s] (the control period).

    """
    acc = np.asarray(robot.info.acce, float).reshape(-1)
    accel = [a if np.isfinite(a) else d for a, d in zip(acc, DEFAULT_ACCEL, strict=True)]
    vmax = np.asarray(robot.vel_max, float).reshape(-1)
    return RobotSpec(radius=float(robot.radius), v_max=float(vmax[0]), omega_max=float(vmax[1]),
                     accel_max=float(accel[0]), alpha_max=float(accel[1]), period=step_time)


def observe(env: Any) -> Observation:
    """The :class:`~mobo.Observation` of IR-SIM's robot now (lidar, goal, measured speeds)."""
    robot = env.robot
    scan = env.get_lidar_scan()
    ranges = np.asarray(scan["ranges"], float).reshape(-1)
    angles = np.linspace(scan["angle_min"], scan["angle_max"], ranges.size)
    x, y, th = (float(s) for s in np.asarray(robot.state, float).reshape(-1)[:3])
    gx, gy = (float(g) for g in np.asarray(robot.goal, float).reshape(-1)[:2])
    v, omega = (float(s) for s in np.asarray(robot.velocity, float).reshape(-1)[:2])
    return Observation.from_scan(ranges, angles, tuple(env.get_lidar_offset()),
                                 goal=point_to_frame(gx, gy, (x, y, th)), v=v, omega=omega,
                                 max_range=float(scan["range_max"]))


def make_env(world: str | os.PathLike[str] = WORLD) -> Any:
    """IR-SIM's environment of ``world``, headless (no figure, no animation, quiet log)."""
    import irsim

    return irsim.make(str(world), display=False, disable_all_plot=True, save_ani=False,
                      log_level="WARNING")


def run(world: str | os.PathLike[str] = WORLD, method: str = "iwgp", solver: str = "grid",
        max_steps: int = 600, options: dict[str, Any] | None = None) -> Result:
    """Drive IR-SIM's robot to its goal with ``Controller(robot, method, solver)``.

    Args:
        world: the IR-SIM world file.
        method: mobo's decision method.
        solver: mobo's back end (``"grid"``: the fast, reproducible one).
        max_steps: most control periods before ``"timeout"``.
        options: more Controller keywords (default: none beyond :func:`sensor_options`).

    """
    env = make_env(world)
    robot = env.robot
    spec = robot_spec(robot, float(env.step_time))
    ctrl = Controller(spec, method, solver, **sensor_options(env), **(options or {}))
    times: list[float] = []
    nearest, outcome, k = np.inf, "timeout", 0
    for k in range(1, max_steps + 1):  # noqa: B007 (k is the number of periods run)
        obs = observe(env)
        if len(np.asarray(obs.points)):
            nearest = min(nearest, float(np.min(np.hypot(*np.asarray(obs.points).T))))
        cmd = ctrl.step(obs)
        times.append(cmd.solve_time)
        env.step(np.array([[cmd.v], [cmd.omega]]))
        if robot.collision or robot.arrive:
            outcome = "collision" if robot.collision else "success"
            break
    x, y = (float(s) for s in np.asarray(robot.state, float).reshape(-1)[:2])
    gx, gy = (float(g) for g in np.asarray(robot.goal, float).reshape(-1)[:2])
    env.end(0)
    return Result(outcome, k, k * float(env.step_time), float(np.hypot(gx - x, gy - y)),
                  nearest, float(np.median(times)))


def main(argv: list[str] | None = None) -> None:
    """Run one episode and print how it ended."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--world", default=str(WORLD), help="IR-SIM world YAML")
    ap.add_argument("--method", default="iwgp", help="weighted, hierarchical, goal, iwgp")
    ap.add_argument("--solver", default="grid", help="grid (default), ipopt, ...")
    ap.add_argument("--max-steps", type=int, default=600)
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    r = run(a.world, a.method, a.solver, a.max_steps)
    print(f"{a.method}/{a.solver} in {Path(a.world).name}: {r.outcome} after {r.steps} steps "
          f"({r.sim_time:.1f} s simulated, {time.perf_counter() - t0:.2f} s wall), "
          f"{r.goal_distance:.2f} m from the goal, nearest return {r.min_clearance:.2f} m "
          f"from the robot centre, median step {1e3 * r.step_time:.2f} ms")


if __name__ == "__main__":
    main()
