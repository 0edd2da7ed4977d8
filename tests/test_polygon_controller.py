"""The controller with a polygon footprint (issue 12 item 2, issue 16 items 2 and 5)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from mobo.control import native
from mobo.control.controller import Controller
from mobo.control.footprint import Disc, Polygon
from mobo.control.geometry import arc_pose
from mobo.control.safety import SafetyFilter
from mobo.control.situation import Candidates, Situation
from mobo.control.window import Window
from mobo.exceptions import ConfigError
from mobo.types import Observation, RobotSpec

#: A Jackal-like robot: the rectangle's circumscribed disc as its radius.
RECT = Polygon.rectangle(0.42, 0.33)
SPEC = RobotSpec(radius=RECT.circumradius, v_max=1.0, omega_max=2.0, accel_max=2.0,
                 alpha_max=6.0, period=0.05, brake_max=1.0)
METHODS = ["weighted", "hierarchical", "goal", "iwgp"]


def rollout_touches(v: float, w: float, points: np.ndarray, outline: Polygon,
                    spec: RobotSpec, n: int = 300) -> bool:
    """Brute force: the outline posed along one period then braking meets a point."""
    if points.shape[0] == 0:
        return False
    a, alpha, T = spec.a_brake, spec.alpha_max, spec.period
    if v > 0:
        tb = v / a
        ts = np.linspace(0.0, T + tb, n)
        s = np.where(ts <= T, v * ts, v * T + v * (ts - T) - 0.5 * a * (np.minimum(ts, T + tb)
                                                                        - T) ** 2)
        x, y, th = arc_pose(1.0, w / v, s)
    else:
        tb = abs(w) / alpha
        ts = np.linspace(0.0, T + tb, n)
        dt = np.clip(ts - T, 0.0, tb)
        th = np.sign(w) * (abs(w) * np.minimum(ts, T) + abs(w) * dt - 0.5 * alpha * dt * dt)
        x, y = np.zeros(n), np.zeros(n)
    for xi, yi, ti in zip(np.atleast_1d(x), np.atleast_1d(y), np.atleast_1d(th), strict=True):
        c, sn = np.cos(ti), np.sin(ti)
        dx, dy = points[:, 0] - xi, points[:, 1] - yi
        if outline.contains(np.column_stack((c * dx + sn * dy, -sn * dx + c * dy))).any():
            return True
    return False


pts_st = st.lists(st.tuples(st.floats(-1.2, 1.2), st.floats(-1.2, 1.2)), min_size=1,
                  max_size=30)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
# a point beside the rectangle but inside its circumscribed disc: the derived inside projection
# moved it out to the disc and the filter passed a turn whose corner sweeps it (CI, session 5)
@example(pts=[(0.0, -0.1875)], gx=0.0, gy=0.0, v=1.0, w=2.0, method="weighted", margin=0.0)
@given(pts=pts_st, gx=st.floats(-2, 2), gy=st.floats(-2, 2), v=st.floats(0, 1.0),
       w=st.floats(-2.0, 2.0), method=st.sampled_from(METHODS),
       margin=st.sampled_from([0.0, 0.03]))
def test_polygon_commands_never_touch_by_rollout(pts, gx, gy, v, w, method, margin):
    """Random worlds and states: a command safe by the filter never touches a point in its
    exact rollout (one period, then braking along the arc) of the rectangle."""
    p = np.array(pts, float).reshape(-1, 2)
    p = p[~RECT.contains(p)]
    ctrl = Controller(SPEC, method, "grid", budget=None, footprint=RECT, safety_margin=margin,
                      sensing_range=2.0)
    ctrl.previous = (v, w)
    obs = Observation(p, (gx, gy), v, w)
    for _ in range(3):
        win = Window.around(SPEC, obs.v, obs.omega)
        cmd = ctrl.step(obs)
        assert win.v_lo - 1e-12 <= cmd.v <= win.v_hi + 1e-12
        assert win.w_lo - 1e-12 <= cmd.omega <= win.w_hi + 1e-12
        if cmd.diagnostics.get("brake_safe", True):
            assert not rollout_touches(cmd.v, cmd.omega, p, RECT, SPEC), (cmd.v, cmd.omega,
                                                                          cmd.status)
        obs = Observation(p, (gx, gy), cmd.v, cmd.omega)


def test_polygon_passes_where_its_circumscribed_disc_cannot():
    """A 0.40 m wide corridor: the 0.33 m wide rectangle drives straight on, the 0.27 m disc
    (0.53 m wide) of the same robot is blocked."""
    xs = np.arange(-0.5, 3.0, 0.05)
    pts = np.vstack([np.column_stack((xs, np.full_like(xs, 0.2))),
                     np.column_stack((xs, np.full_like(xs, -0.2)))])
    obs = Observation(pts, (3.0, 0.0), 0.5, 0.0)
    poly = Controller(SPEC, "iwgp", "grid", budget=None, footprint=RECT, sensing_range=2.0)
    disc = Controller(SPEC, "iwgp", "grid", budget=None, sensing_range=2.0)
    poly.previous = disc.previous = (0.5, 0.0)
    assert poly.step(obs).v > 0.4
    assert disc.step(obs).v < 0.5


def test_turning_in_place_near_a_corner_is_refused_that_way():
    """A point 5.5 mm beside the front right corner: turning right in place would sweep it
    (after 0.03 rad), turning left would not (for 1.7 rad)."""
    pts = np.array([[0.183, -0.1705]])
    filt = SafetyFilter(SPEC, RECT)
    assert not bool(filt.safe(0.0, -1.0, pts)[()])
    assert bool(filt.safe(0.0, 1.0, pts)[()])


def test_inside_the_margin_the_robot_may_move_away():
    """A point inside the 3 cm margin behind the robot: driving forward stays admissible."""
    inflated = RECT.inflated(0.03)
    pts = np.array([[-0.225, 0.0]])  # 1.5 cm behind the rear edge
    filt = SafetyFilter(SPEC, inflated, margin=0.03)
    assert filt.intruders(pts).shape[0] == 1
    assert bool(filt.safe(0.3, 0.0, pts)[()])
    assert not bool(filt.safe(0.3, 0.0, np.array([[0.225, 0.0]]))[()])  # toward it: refused


def test_disc_footprint_is_the_disc_path():
    """Controller(footprint=Disc(r)) returns the commands of the footprint-less controller."""
    spec = RobotSpec(radius=0.2, v_max=0.5, omega_max=1.5, accel_max=1.0, alpha_max=3.0,
                     period=0.05)
    rng = np.random.default_rng(4)
    a = Controller(spec, "iwgp", "grid", budget=None, safety_margin=0.02)
    b = Controller(spec, "iwgp", "grid", budget=None, safety_margin=0.02, footprint=Disc(0.2))
    for _ in range(20):
        pts = rng.uniform(-1.0, 1.0, (15, 2))
        obs = Observation(pts, tuple(rng.uniform(-2, 2, 2)), float(rng.uniform(0, 0.5)),
                          float(rng.uniform(-1, 1)))
        ca, cb = a.step(obs), b.step(obs)
        assert (ca.v, ca.omega, ca.status) == (cb.v, cb.omega, cb.status)


def test_candidates_use_the_situation_footprint():
    """Candidates.distance is the footprint's sweep when the situation carries one."""
    pts = np.array([[0.6, 0.25], [1.0, -0.3]])
    s = Situation(pts, np.array([2.0, 0.0]), 0.0, 0.0, 0.0, 0.0, SPEC, 2.0, 0.0,
                  footprint=RECT)
    c = Candidates([0.5, 0.5, 0.0], [0.0, 0.8, 1.0], s)
    np.testing.assert_allclose(c.distance, RECT.arc_distance(c.v, c.omega, pts, 2.0))


def test_footprint_must_be_a_footprint():
    """A footprint that is not a Footprint is a ConfigError naming the field."""
    with pytest.raises(ConfigError, match="footprint"):
        Controller(SPEC, "iwgp", "grid", footprint=[(0.2, 0.1), (-0.2, 0.1), (0.0, -0.1)])


@pytest.mark.skipif(native.polygon_kernels() is None, reason="no C compiler")
@pytest.mark.parametrize("seed", range(6))
def test_native_polygon_kernel_agrees_with_numpy(seed):
    """The C sweep and rotation agree with numpy to 1e-12 (arcs, lines, turns, grazes)."""
    rng = np.random.default_rng(seed)
    poly = Polygon(tuple(map(tuple, rng.uniform(0.1, 0.4, 1)[0] * np.column_stack(
        (np.cos(np.linspace(0, 2 * np.pi, 7)[:-1]), 0.8 * np.sin(np.linspace(0, 2 * np.pi,
                                                                              7)[:-1])))))) \
        if seed % 2 else RECT.inflated(0.03)
    pts = rng.uniform(-3.0, 3.0, (int(rng.integers(1, 400)), 2))
    pts = pts[~poly.contains(pts)]
    v = rng.uniform(0.0, 2.0, 300)
    w = rng.uniform(-4.0, 4.0, 300)
    v[:30], w[30:50], v[50:55] = 0.0, 0.0, 1e-4
    fast = poly.arc_distance(v, w, pts, 3.0)
    ref = poly.arc_distance_numpy(v, w, pts, 3.0)
    assert np.max(np.abs(fast - ref)) <= 1e-12
    for d in (1.0, -1.0):
        assert abs(poly.turn_angle(d, pts) - poly.turn_angle_numpy(d, pts)) <= 1e-12


def test_numpy_fallback_without_native(monkeypatch):
    """With MOBO_NATIVE=0 the polygon sweep is numpy's and gives the same distances."""
    pts = np.array([[0.6, 0.25], [1.0, -0.3], [-0.4, 0.5]])
    v, w = np.array([0.5, 0.5, 0.0, 1.0]), np.array([0.0, 0.8, 1.0, -2.0])
    fast = RECT.arc_distance(v, w, pts, 2.0)
    monkeypatch.setenv("MOBO_NATIVE", "0")
    assert native.polygon_distance(v, w, pts, np.array(RECT.vertices), 0.3, 2.0) is None
    np.testing.assert_allclose(RECT.arc_distance(v, w, pts, 2.0), fast, atol=1e-12)
