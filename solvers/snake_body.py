"""How far the snake's body strays from its head's past path (the source of BODY_WIDTHS).

Open loop, default snake, ``frame="head"``: for each command schedule, 40 s (after the first
3 s), every control period, the distance of the head tip, the 9 joints and the tail end from
the polyline of the head tip's past positions (the body's straight start layout behind it
prepended). Prints the largest distance per point [cm]; ``BODY_WIDTHS`` in
``mobo/sim/plants/snake.py`` is, per link, the larger of its two end points' values over all
schedules plus the link's 0.025 m half-width.

    PYTHONPATH=. python solvers/snake_body.py
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pymunk

from mobo.control.trail import segment_distance
from mobo.sim.plants.snake import SnakePlant

Schedule = Callable[[float], tuple[float, float]]


def deviation(schedule: Schedule, duration: float = 40.0, period: float = 0.05,
              substeps: int = 10) -> np.ndarray:
    """Largest distance [m] of each body point (11,) from the head's past path."""
    space = pymunk.Space()
    plant = SnakePlant(space, (0.0, 0.0, 0.0), frame="head", radius=0.18)
    dt = period / substeps
    trail = [np.array([-s, 0.0]) for s in np.linspace(1.2, 0.0, 61)]
    worst = np.zeros(11)
    t = 0.0
    while t < duration:
        plant.apply(*schedule(t))
        for _ in range(substeps):
            plant.substep(dt)
            space.step(dt)
        t += period
        p = np.array(plant.pose()[:2])
        if np.hypot(*(p - trail[-1])) >= 0.005:
            trail.append(p)
        if t > 3.0:
            path = np.asarray(trail)
            segs = np.stack((path[:-1], path[1:]), axis=1)
            d = segment_distance(np.asarray(plant.joint_points()), segs)
            worst = np.maximum(worst, d)
    return worst


def schedules() -> dict[str, Schedule]:
    """The measured command schedules (v [m/s], omega [rad/s]) of time [s]."""
    rng = np.random.default_rng(1000)
    seq = [(rng.uniform(0.03, 0.27), rng.uniform(-0.69, 0.69)) for _ in range(40)]
    return {
        "straight": lambda t: (0.27, 0.0),
        "turn 0.3": lambda t: (0.27, 0.3),
        "turn 0.6": lambda t: (0.27, 0.6),
        "turn max": lambda t: (0.15, 0.69),
        "slow turn max": lambda t: (0.08, 0.69),
        "s-curve 4s": lambda t: (0.2, 0.6 if int(t / 4) % 2 == 0 else -0.6),
        "s-curve 2s": lambda t: (0.2, 0.69 if int(t / 2) % 2 == 0 else -0.69),
        "random 1s": lambda t: seq[int(t) % 40],
    }


def main() -> None:
    """Print the largest deviation per body point [cm] for every schedule."""
    for name, schedule in schedules().items():
        worst = deviation(schedule)
        cells = " ".join(f"{100 * x:4.1f}" for x in worst)
        print(f"{name:14s} head tip .. tail end [cm]: {cells}", flush=True)


if __name__ == "__main__":
    main()
