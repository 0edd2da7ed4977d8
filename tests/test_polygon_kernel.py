"""The polygon sweep's C kernel: its skips are exact, its caches follow the points (issue 16.5)."""

from __future__ import annotations

import numpy as np
import pytest

from mobo.control import native
from mobo.control.footprint import Polygon

pytestmark = pytest.mark.skipif(native.polygon_kernels() is None, reason="no C compiler")

#: The barn-jackal-rect planning outline: the 0.42 x 0.33 m rectangle, 3 cm of padding.
JACKAL = Polygon.rectangle(0.42, 0.33, padding=0.03)


def near_scan(rng: np.random.Generator, n: int = 360) -> np.ndarray:
    """A dense laser-like point set: wall segments passing 1-40 cm from the outline."""
    segs = []
    for _ in range(4):
        ang = rng.uniform(0.0, 2.0 * np.pi)
        gap = JACKAL.circumradius + rng.uniform(-0.2, 0.4)
        centre = gap * np.array([np.cos(ang), np.sin(ang)])
        along = np.array([-np.sin(ang), np.cos(ang)])
        t = np.linspace(-0.6, 0.6, n // 4)[:, None]
        segs.append(centre + t * along + rng.normal(0.0, 0.002, (n // 4, 2)))
    pts = np.concatenate(segs)
    return pts[~JACKAL.contains_numpy(pts)]


def window(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Commands of every kind: near-spins (arc centre inside the outline), arcs, lines."""
    v = np.concatenate([rng.uniform(1e-3, 0.05, 120), rng.uniform(0.05, 2.0, 200),
                        np.full(10, 0.7), np.zeros(6)])
    w = np.concatenate([rng.uniform(-2.5, 2.5, 320), np.zeros(10), [1.0, -1.0] * 3])
    return v, w


@pytest.mark.parametrize("seed", range(5))
def test_sweep_equals_the_minimum_of_single_point_sweeps(seed):
    """The skips are exact: the sweep through all points is, bit for bit, the minimum of the
    sweeps through each point alone (where nothing can be skipped but a miss)."""
    rng = np.random.default_rng(seed)
    pts = near_scan(rng)
    v, w = window(rng)
    a, r = np.array(JACKAL.vertices), JACKAL.circumradius
    for cap in (3.0, 2.1):
        whole = native.polygon_distance(v, w, pts, a, r, cap)
        single = np.min([native.polygon_distance(v, w, p[None], a, r, cap) for p in pts],
                        axis=0)
        assert whole is not None
        np.testing.assert_array_equal(whole.view(np.int64), single.view(np.int64))


@pytest.mark.parametrize("seed", range(3))
def test_sweep_agrees_with_numpy_on_near_scans(seed):
    """On dense near scans the C sweep agrees with the numpy reference to 1e-12 m, both ways."""
    rng = np.random.default_rng(10 + seed)
    pts = near_scan(rng)
    v, w = window(rng)
    v = np.where(np.arange(v.size) % 5 == 0, -v, v)  # backward arcs too (the mirrored sweep)
    fast = JACKAL.arc_distance(v, w, pts, 3.0)
    ref = JACKAL.arc_distance_numpy(v, w, pts, 3.0)
    assert np.max(np.abs(fast - ref)) <= 1e-12


def test_contains_is_the_numpy_rule():
    """The C containment test is numpy's, point for point, also within 1e-12 of an edge."""
    rng = np.random.default_rng(3)
    pts = rng.uniform(-0.4, 0.4, (4000, 2))
    edge = np.column_stack((np.full(200, JACKAL.vertices[0][0]), rng.uniform(-0.3, 0.3, 200)))
    pts = np.concatenate([pts, edge + rng.choice([-1e-12, 0.0, 1e-12], (200, 1)) * [1, 0]])
    np.testing.assert_array_equal(JACKAL.contains(pts), JACKAL.contains_numpy(pts))


def test_cached_rows_and_turns_follow_the_points():
    """The kept rows and turn angles are those of the points asked, not the last ones."""
    rng = np.random.default_rng(4)
    a, b = near_scan(rng), near_scan(rng)
    v, w = window(rng)
    poly = Polygon.rectangle(0.42, 0.33, padding=0.03)
    first = [poly.arc_distance(v, w, a, 3.0), poly.turn_angle(1.0, a), poly.turn_angle(-1.0, a)]
    other = [poly.arc_distance(v, w, b, 3.0), poly.turn_angle(1.0, b), poly.turn_angle(-1.0, b)]
    fresh = Polygon.rectangle(0.42, 0.33, padding=0.03)
    np.testing.assert_array_equal(other[0], fresh.arc_distance(v, w, b, 3.0))
    assert other[1:] == [fresh.turn_angle(1.0, b), fresh.turn_angle(-1.0, b)]
    a_moved = a.copy()
    a_moved[0] += 1e-3  # same shape, one point moved: not the kept set
    np.testing.assert_array_equal(poly.arc_distance(v, w, a_moved, 3.0),
                                  Polygon(poly.vertices).arc_distance(v, w, a_moved, 3.0))
    np.testing.assert_array_equal(poly.arc_distance(v, w, a, 3.0), first[0])
    assert [poly.turn_angle(1.0, a), poly.turn_angle(-1.0, a)] == first[1:]


def test_turn_angle_without_native_is_numpy(monkeypatch):
    """With MOBO_NATIVE=0 the turn angle is the numpy reference, not a kept C answer."""
    pts = near_scan(np.random.default_rng(5))
    poly = Polygon.rectangle(0.42, 0.33, padding=0.03)
    poly.turn_angle(1.0, pts)
    monkeypatch.setenv("MOBO_NATIVE", "0")
    assert poly.turn_angle(1.0, pts) == poly.turn_angle_numpy(1.0, pts)


def test_sweep_without_native_after_kept_rows_is_numpy(monkeypatch):
    """Rows kept while the kernel was on are not used once MOBO_NATIVE=0: numpy answers."""
    rng = np.random.default_rng(6)
    pts = near_scan(rng)
    v, w = window(rng)
    poly = Polygon.rectangle(0.42, 0.33, padding=0.03)
    poly.arc_distance(v, w, pts, 3.0)
    monkeypatch.setenv("MOBO_NATIVE", "0")
    np.testing.assert_array_equal(poly.arc_distance(v, w, pts, 3.0),
                                  poly.arc_distance_numpy(v, w, pts, 3.0))
