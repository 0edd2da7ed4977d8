"""The snake's stopping (issues 12 and 15): with ``hold_on_stop`` the gait holds its shape."""

from __future__ import annotations

import math

import pymunk
import pytest

from mobo.sim.plants.snake import SnakePlant

DT = 1 / 200


def _run(plant: SnakePlant, seconds: float) -> None:
    for _ in range(round(seconds / DT)):
        plant.substep(DT)
        plant.space.step(DT)


def _stop_from(v: float, omega: float, hold: bool) -> tuple[float, float]:
    """Head tip displacement [m] and final |gamma| [rad] 4 s after a stop command."""
    p = SnakePlant(pymunk.Space(), frame="head", radius=0.18, hold_on_stop=hold)
    p.apply(v, omega)
    _run(p, 6.0)
    x0, y0, _ = p.head_pose()
    p.apply(0.0, 0.0)
    _run(p, 4.0)
    x1, y1, _ = p.head_pose()
    return math.hypot(x1 - x0, y1 - y0), abs(p.gamma)


def test_a_stopped_gait_holds_its_offset():
    """A stop command while turning keeps the gait's offset (the shape), not straighten it."""
    _, gamma = _stop_from(0.15, 0.4, hold=True)
    assert gamma > 0.1
    _, straight = _stop_from(0.15, 0.4, hold=False)
    assert straight == 0.0


@pytest.mark.parametrize("v,omega", [(0.15, 0.4), (0.05, 0.4), (0.22, 0.6)])
def test_holding_the_shape_halves_the_coast_after_a_stop_in_a_turn(v, omega):
    """Straightening a stopped, bent body flicks the head 18-23 cm; holding it at most 13 cm."""
    held, _ = _stop_from(v, omega, hold=True)
    straightened, _ = _stop_from(v, omega, hold=False)
    assert held < 0.6 * straightened
    assert held < 0.14


def test_a_straight_stop_is_unchanged_by_the_hold():
    """Stopping from a straight gait does not depend on the hold (the offset is 0 anyway)."""
    assert _stop_from(0.15, 0.0, hold=True) == _stop_from(0.15, 0.0, hold=False)
