import math

import numpy as np
import pytest
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st

from mobo import arc_distance
from mobo.control.geometry import arc_pose, point_arc_distance, wrap_angle


def brute(v, w, pts, r, L, ds=2e-4):
    """First contact by stepping along the arc and bisecting the crossing step.

    ``v < 0`` rolls the backward arc out (arc_pose with v < 0, time = path length / |v|).
    """
    pts = np.asarray(pts, float).reshape(-1, 2)
    if len(pts) == 0:
        return L
    inside = (np.hypot(pts[:, 0], pts[:, 1]) <= r).any()
    if v == 0 or inside:
        return 0.0 if inside else L
    s = np.arange(0, L + ds, ds)
    x, y, _ = arc_pose(v, w, s / abs(v))
    d = np.hypot(x[:, None] - pts[None, :, 0], y[:, None] - pts[None, :, 1]).min(axis=1)
    idx = np.flatnonzero(d <= r)
    if idx.size == 0:
        return L
    i = idx[0]
    if i == 0:
        return 0.0
    lo, hi = s[i - 1], s[i]
    for _ in range(40):
        m = 0.5 * (lo + hi)
        xx, yy, _ = arc_pose(v, w, m / abs(v))
        if np.hypot(xx - pts[:, 0], yy - pts[:, 1]).min() <= r:
            hi = m
        else:
            lo = m
    return min(hi, L)


def test_thousands_of_random_cases_match_brute_force_to_1mm():
    """3000 random (v, omega, points, r, L) agree with a 0.2 mm rollout + bisection to 1 mm."""
    rng = np.random.default_rng(0)
    worst = 0.0
    for _ in range(3000):
        v = rng.uniform(0, 0.5) if rng.random() > 0.05 else 0.0
        w = rng.uniform(-3, 3) if rng.random() > 0.1 else 0.0
        pts = rng.uniform(-1.2, 1.2, size=(rng.integers(0, 8), 2))
        r, L = rng.uniform(0.02, 0.3), rng.uniform(0.3, 2.0)
        worst = max(worst, abs(float(arc_distance(v, w, pts, r, L)) - brute(v, w, pts, r, L)))
    assert worst <= 1e-3


@settings(max_examples=300, deadline=None)
# a point on the boundary dead ahead on an almost straight arc: the first contact rounded
# below 0 and wrapped to a full turn, D = L instead of 0 (CI's hypothesis draw, session 5)
@example(v=0.01171875, w=1e-09, x=0.09375, y=1e-09, r=0.09375)
@given(v=st.floats(0.01, 0.5), w=st.floats(-3, 3), x=st.floats(-1, 1), y=st.floats(-1, 1),
       r=st.floats(0.02, 0.2))
def test_single_point_property_matches_brute_force(v, w, x, y, r):
    """For any single point the closed form equals the rollout to 1 mm (exact tangency aside)."""
    k = w / v
    delta = (k * (x * x + y * y) - 2 * y) / (1 + math.hypot(k * x, 1 - k * y))
    assume(abs(abs(delta) - r) > 1e-6)  # grazing contact is a single instant a rollout can miss
    assert abs(float(arc_distance(v, w, [[x, y]], r, 1.0)) - brute(v, w, [[x, y]], r, 1.0)) <= 1e-3


def test_straight_hit_is_x_minus_half_chord():
    """omega = 0 and |y| <= r: D = x - sqrt(r^2 - y^2) (the paper's straight case)."""
    d = arc_distance(0.2, 0.0, [[0.5, 0.03]], 0.08, 2.0)
    assert d == pytest.approx(0.5 - math.sqrt(0.08**2 - 0.03**2), abs=1e-12)


def test_straight_miss_when_lateral_offset_exceeds_radius():
    """omega = 0 and |y| > r: no hit, D = max_range."""
    assert arc_distance(0.2, 0.0, [[0.5, 0.09]], 0.08, 2.0) == 2.0


def test_arc_hit_law_of_cosines():
    """A point on the arc's own circle is hit where the chord to it equals r (law of cosines)."""
    R, r = 0.5, 0.1
    phi = 1.0
    p = [R * math.sin(phi), R - R * math.cos(phi)]  # on the path circle, angle phi ahead
    dphi = 2 * math.asin(r / (2 * R))
    assert arc_distance(0.2, 0.2 / R, [p], r, 5.0) == pytest.approx(R * (phi - dphi), abs=1e-12)


def test_gap_narrower_than_2r_blocks_and_wider_passes():
    """Two points 0.12 m apart block a disc of r = 0.08 going through; 0.4 m apart let it pass."""
    narrow = [[0.5, 0.06], [0.5, -0.06]]
    wide = [[0.5, 0.2], [0.5, -0.2]]
    assert arc_distance(0.2, 0.0, narrow, 0.08, 2.0) < 0.5
    assert arc_distance(0.2, 0.0, wide, 0.08, 2.0) == 2.0


def test_point_inside_disc_gives_zero():
    """A point already inside the disc: D = 0 for any command, turning in place included."""
    for v, w in [(0.2, 0.0), (0.2, 1.0), (0.0, 1.0), (0.0, 0.0)]:
        assert arc_distance(v, w, [[0.03, 0.0]], 0.08, 1.0) == 0.0


def test_turning_in_place_is_free_unless_inside():
    """v = 0: the disc sweeps nothing new, D = max_range (the v -> 0+ limit)."""
    assert arc_distance(0.0, 1.0, [[0.1, 0.0]], 0.08, 0.8) == 0.8
    assert arc_distance(1e-9, 1.0, [[0.1, 0.0]], 0.08, 0.8) == pytest.approx(0.8)


def test_empty_points_is_free_space():
    """M = 0 gives max_range everywhere."""
    assert np.all(arc_distance([0.1, 0.2], [0.0, 1.0], np.zeros((0, 2)), 0.08, 0.8) == 0.8)


def test_broadcasting_over_candidates():
    """v and omega broadcast: a (3, 1) x (1, 4) grid gives a (3, 4) result equal pointwise."""
    v = np.array([[0.1], [0.2], [0.3]])
    w = np.array([[-1.0, 0.0, 0.5, 1.0]])
    pts = np.array([[0.4, 0.1], [0.3, -0.2], [-0.1, 0.3]])
    d = arc_distance(v, w, pts, 0.08, 1.0)
    assert d.shape == (3, 4)
    for i in range(3):
        for j in range(4):
            assert d[i, j] == arc_distance(v[i, 0], w[0, j], pts, 0.08, 1.0)


def test_nearly_straight_arcs_are_continuous():
    """Curvatures 1e-12 .. 1e-6 give the straight answer (no 1/kappa cancellation)."""
    base = float(point_arc_distance(0.0, 0.6, 0.05, 0.08, 2.0))
    for k in (1e-12, 1e-9, 1e-8, 1e-6):
        assert float(point_arc_distance(k, 0.6, 0.05, 0.08, 2.0)) == pytest.approx(base, abs=1e-6)


def test_wrap_angle_range():
    """wrap_angle maps to (-pi, pi]."""
    a = wrap_angle(np.array([-np.pi, np.pi, 3 * np.pi, -3 * np.pi + 1e-9, 0.5]))
    assert np.all(a > -np.pi) and np.all(a <= np.pi)
    assert a[0] == pytest.approx(np.pi)
