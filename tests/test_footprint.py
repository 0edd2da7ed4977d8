"""Footprints: the exact polygon sweep against a brute-force rollout, the disc against geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mobo import ConfigError, arc_distance
from mobo.control.footprint import Disc, Polygon
from mobo.control.geometry import arc_pose

JACKAL = Polygon.rectangle(0.42, 0.33)


def rollout(fp, v, w, points, max_range, ds=2e-4):
    """First path length at which a point is inside the footprint, by small steps (v != 0).

    Steps the robot's pose itself (``arc_pose``, time = path length / |v|), forward or backward.
    """
    pts = np.asarray(points, float)
    s = np.arange(int(max_range / ds) + 1) * ds
    x, y, th = arc_pose(v, w, s / abs(v))
    for xi, yi, ti, si in zip(x, y, th, s, strict=True):
        c, sn = math.cos(ti), math.sin(ti)
        dx, dy = pts[:, 0] - xi, pts[:, 1] - yi
        if fp.contains(np.column_stack((c * dx + sn * dy, -sn * dx + c * dy))).any():
            return si
    return max_range


@settings(max_examples=60, deadline=None)
@given(v=st.floats(0.05, 1.0), w=st.floats(-2.0, 2.0),
       pts=st.lists(st.tuples(st.floats(-1.0, 1.5), st.floats(-1.0, 1.0)), min_size=1,
                    max_size=5))
def test_polygon_sweep_matches_a_rollout_within_a_millimetre(v, w, pts):
    """The exact polygon sweep equals a 0.2 mm-step rollout to within 1 mm."""
    exact = float(JACKAL.arc_distance(v, w, pts, 1.5))
    brute = rollout(JACKAL, v, w, pts, 1.5)
    assert abs(exact - brute) <= 1e-3, (exact, brute)


def test_disc_footprint_is_the_closed_form():
    """Disc.arc_distance is mobo.arc_distance of the same radius."""
    rng = np.random.default_rng(0)
    pts = rng.uniform(-1, 1, (40, 2))
    v, w = rng.uniform(0, 1, 30), rng.uniform(-2, 2, 30)
    d = Disc(0.1)
    assert np.array_equal(d.arc_distance(v, w, pts, 0.8), arc_distance(v, w, pts, 0.1, 0.8))


def test_polygon_straight_ahead_hits_the_front_edge():
    """A point 1 m ahead is hit after 1 - 0.21 m of straight travel by the 0.42 m rectangle."""
    assert float(JACKAL.arc_distance(0.5, 0.0, [[1.0, 0.0]], 2.0)) == pytest.approx(0.79)


def test_point_inside_gives_zero_and_spin_sees_the_corners():
    """A point inside gives 0; turning in place hits a point inside the corner circle only."""
    assert float(JACKAL.arc_distance(0.3, 0.1, [[0.1, 0.0]], 1.0)) == 0.0
    near = [[0.0, 0.2]]  # beside the long side, inside the corner circle (r = 0.267 m)
    assert JACKAL.turn_angle(1.0, near) < math.pi
    assert float(JACKAL.arc_distance(0.0, 1.0, near, 1.0)) == 0.0
    far = [[0.0, 0.3]]
    assert JACKAL.turn_angle(1.0, far) == 2 * math.pi
    assert float(JACKAL.arc_distance(0.0, 1.0, far, 1.0)) == 1.0


def test_turn_angle_matches_a_rotation_rollout():
    """The exact rotation before contact equals a 1e-4 rad rotation rollout."""
    pts = np.array([[0.15, 0.22], [-0.3, -0.1]])
    for direction in (1.0, -1.0):
        exact = JACKAL.turn_angle(direction, pts)
        for a in np.arange(0, 2 * math.pi, 1e-4):
            th = direction * a
            c, s = math.cos(th), math.sin(th)
            local = np.column_stack((c * pts[:, 0] + s * pts[:, 1], -s * pts[:, 0] + c * pts[:, 1]))
            if JACKAL.contains(local).any():
                break
        assert abs(exact - a) < 2e-4, (direction, exact, a)


def test_inflated_rectangle_grows_every_side():
    """Inflating the rectangle by 0.1 m gives the padded rectangle."""
    grown = JACKAL.inflated(0.1)
    padded = Polygon.rectangle(0.42, 0.33, padding=0.1)
    assert np.allclose(sorted(grown.vertices), sorted(padded.vertices))


def test_bad_polygons_are_refused():
    """Non-convex outlines, outlines missing the origin and degenerate ones raise ConfigError."""
    with pytest.raises(ConfigError):
        Polygon(((0, 0), (1, 0), (0.2, 0.2), (0, 1)))
    with pytest.raises(ConfigError):
        Polygon(((1, 1), (2, 1), (2, 2)))
    with pytest.raises(ConfigError):
        Polygon(((0, 0), (1, 0), (2, 0)))
    with pytest.raises(ConfigError):
        Disc(-0.1)
