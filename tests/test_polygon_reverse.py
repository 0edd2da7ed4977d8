"""Backward arcs of a polygon footprint: the exact sweep against a brute-force backward rollout."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from mobo.control.footprint import Polygon
from tests.test_footprint import rollout as backward_rollout  # it steps backward arcs too

JACKAL = Polygon.rectangle(0.42, 0.33)
#: An outline with no front-back symmetry (a mirror mistake shows): offset rectangle, pentagon.
ASYMMETRIC = (Polygon.rectangle(0.42, 0.33, offset=0.08),
              Polygon(((0.3, 0.0), (0.1, 0.2), (-0.25, 0.15), (-0.2, -0.18), (0.05, -0.22))))


_POINTS = st.lists(st.tuples(st.floats(-1.5, 1.0), st.floats(-1.0, 1.0)), min_size=1,
                   max_size=5)


@settings(max_examples=60, deadline=None)
@given(v=st.floats(-1.0, -0.05), w=st.floats(-2.0, 2.0), pts=_POINTS)
def test_backward_sweep_matches_a_backward_rollout_within_a_millimetre(v, w, pts):
    """The rectangle's exact backward sweep equals a 0.2 mm-step backward rollout to 1 mm."""
    exact = float(JACKAL.arc_distance(v, w, pts, 1.2))
    assert abs(exact - backward_rollout(JACKAL, v, w, pts, 1.2)) <= 1e-3


@settings(max_examples=40, deadline=None)
@given(v=st.floats(-1.0, -0.05), w=st.floats(-2.0, 2.0), pts=_POINTS,
       which=st.integers(0, len(ASYMMETRIC) - 1))
def test_backward_sweep_of_an_asymmetric_outline_matches_the_rollout(v, w, pts, which):
    """Without front-back symmetry, the native and numpy backward sweeps equal the rollout."""
    fp = ASYMMETRIC[which]
    brute = backward_rollout(fp, v, w, pts, 1.2)
    assert abs(float(fp.arc_distance(v, w, pts, 1.2)) - brute) <= 1e-3
    assert abs(float(fp.arc_distance_numpy(v, w, pts, 1.2)[()]) - brute) <= 1e-3


def test_mixed_rows_keep_forward_values_and_order():
    """A batch with forward, backward and spinning rows gives each row its own sweep."""
    rng = np.random.default_rng(3)
    pts = rng.uniform(-1.2, 1.2, size=(12, 2))
    pts = pts[~JACKAL.inflated(0.01).contains(pts)]
    v = np.array([0.5, -0.4, 0.0, -0.2, 1.0, 0.0])
    w = np.array([0.3, -1.0, 1.0, 0.0, -2.0, 0.0])
    both = JACKAL.arc_distance(v, w, pts, 1.5)
    one = np.array([float(JACKAL.arc_distance(a, b, pts, 1.5)) for a, b in zip(v, w, strict=True)])
    assert np.array_equal(both, one)
    fwd = v >= 0
    assert np.array_equal(both[fwd], JACKAL.arc_distance(v[fwd], w[fwd], pts, 1.5))


def test_backing_hits_the_rear_edge_first():
    """Straight back, a point 0.5 m behind is met by the rear edge (0.21 m): 0.29 m of path."""
    d = float(JACKAL.arc_distance(-0.4, 0.0, [[-0.5, 0.05]], 2.0))
    assert abs(d - 0.29) < 1e-9
    assert float(JACKAL.arc_distance(0.4, 0.0, [[-0.5, 0.05]], 2.0)) == 2.0


def test_the_mirror_is_front_to_back():
    """The mirrored outline is (-x, y) of the vertices and mirrors back to the original."""
    fp = ASYMMETRIC[0]
    assert sorted(fp.mirrored.vertices) == sorted((-x, y) for x, y in fp.vertices)
    assert fp.mirrored.mirrored == fp


# ----------------------------------------------------------------------------- the filter
def _filter():
    from mobo.control.safety import SafetyFilter
    from mobo.types import RobotSpec

    spec = RobotSpec(radius=0.3, v_max=2.0, omega_max=4.0, accel_max=4.9, alpha_max=25.0,
                     period=0.05, brake_max=2.0, v_min=-0.4)
    return SafetyFilter(spec, JACKAL)


def _trail_behind(length=1.0):
    from mobo.control.trail import Corridor

    return Corridor(np.array([[[-length, 0.0], [0.0, 0.0]]]), 0.05)


def test_filter_admits_backing_along_the_trail_only_with_a_corridor():
    """A polygon backs straight along its trail; with no corridor nothing backward is safe."""
    sf, pts = _filter(), np.array([[1.0, 0.0], [0.0, 0.6]])
    v, w = np.array([-0.4, -0.2, 0.0]), np.zeros(3)
    assert sf.safe(v, w, pts, corridor=_trail_behind()).all()
    assert list(sf.safe(v, w, pts)) == [False, False, True]


def test_filter_refuses_backing_into_a_known_point_behind():
    """A remembered point 0.25 m behind the rear edge blocks a -0.4 m/s back-out (stop 0.06 m)."""
    sf, corridor = _filter(), _trail_behind()
    near, far = np.array([[-0.25, 0.1]]), np.array([[-0.40, 0.1]])
    v, w = np.array([-0.4]), np.array([0.0])
    assert not sf.safe(v, w, near, corridor=corridor)[0]
    assert sf.safe(v, w, far, corridor=corridor)[0]


def test_filter_refuses_backing_off_the_trail():
    """A robot that came from its right (then turned in place) may not back straight: the
    stopping path leaves the trail's 5 cm corridor, though nothing is near."""
    from mobo.control.trail import Corridor

    sf, none = _filter(), np.zeros((0, 2))
    v, w = np.array([-0.4]), np.array([0.0])
    side = Corridor(np.array([[[0.0, -1.0], [0.0, 0.0]]]), 0.05)
    assert not sf.safe(v, w, none, corridor=side)[0]
    assert sf.safe(v, w, none, corridor=_trail_behind())[0]


def test_polygon_brake_finds_standing_still_off_the_grid():
    """Hemmed in at 0.2 mm (both front corners, the front edge), with omega = 0 not on the
    grid, the rectangle's brake still finds the one safe command: standing still."""
    from mobo.control.window import Window

    sf = _filter()
    pts = np.array([[0.19, 0.1652], [0.19, -0.1652], [0.2102, 0.0]])
    window = Window(-0.245, 0.245, -1.2, 1.3)  # the 31-point omega grid misses 0
    v, w, safe = sf.brake(pts, window, prefer=1.3)
    assert safe and (v, w) == (0.0, 0.0)
