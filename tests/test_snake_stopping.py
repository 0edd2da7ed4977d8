"""The snake's stopping (issues 12 and 15): with ``hold_on_stop`` the gait holds its shape."""

from __future__ import annotations

import pymunk
import pytest

from mobo.sim.plants.calibration import stop_response, stopping
from mobo.sim.plants.snake import SnakePlant


def _stop_from(v: float, omega: float, hold: bool) -> tuple[float, float]:
    """Head tip displacement [m] and final |gamma| [rad] 4 s after a stop command."""
    p = SnakePlant(pymunk.Space(), frame="head", radius=0.18, hold_on_stop=hold)
    moved, _, _ = stop_response(p, v, omega)
    return moved, abs(p.gamma)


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


def test_stopping_reports_every_operating_point_of_the_default_plant():
    """calibration.stopping gives one row per point; straight stops end within 1.3 s."""
    rows = stopping(points=((0.27, 0.0), (0.08, 0.0)))
    assert [r[:2] for r in rows] == [(0.27, 0.0), (0.08, 0.0)]
    fast, slow = rows
    assert 0.15 < fast[2] < 0.20 and fast[4] <= 1.3
    assert slow[2] < fast[2] and slow[4] < fast[4]
