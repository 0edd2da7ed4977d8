"""The point-set reduction before scoring (mobo/control/pointset.py, issue 13 item 10)."""

from __future__ import annotations

import dataclasses
import functools
import inspect

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import mobo.control.controller as controller_module
from mobo import Controller, Observation, RobotSpec
from mobo.control import pointset
from mobo.control.backends.ipopt import relevant_points
from mobo.control.geometry import arc_distance
from mobo.control.horizon import relevant_plan_points
from mobo.control.pointset import POINT_CAP, Reduction, reach, reduce_points, unique_rows
from mobo.control.safety import SafetyFilter, free_length
from mobo.control.window import Window
from mobo.exceptions import ConfigError

ROBOT = RobotSpec(radius=0.08, v_max=0.30, omega_max=1.5, accel_max=0.5, alpha_max=3.0,
                  period=0.05)
MARGIN = 0.01
GEOM = dataclasses.replace(ROBOT, radius=ROBOT.radius + MARGIN)
L = 0.8
SLOW = settings(max_examples=40, deadline=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


def _identity(points, spec, sensing_range, horizon=1, cap=POINT_CAP):
    """No reduction: the points as given (the controller before issue 13 item 10)."""
    return Reduction(points, points_in=int(points.shape[0]))


def _controller(method="iwgp"):
    # no derived inside projection: these tests check the filter against the raw points
    return Controller(ROBOT, method, "grid", budget=None, safety_margin=MARGIN,
                      sensing_range=L, inside_margin=None)


@st.composite
def observations(draw, max_points=40):
    """Random observations with exact duplicates and points beyond reach."""
    seed = draw(st.integers(0, 2 ** 31 - 1))
    rng = np.random.default_rng(seed)
    n = draw(st.integers(0, max_points))
    pts = rng.uniform(-2.5, 2.5, (n, 2))
    # and a ring from inside the sensing range to beyond reach, where points start to matter
    r, a = rng.uniform(0.6, 1.3, n), rng.uniform(-1.2, 1.2, n)
    pts = np.vstack([pts, np.column_stack((r * np.cos(a), r * np.sin(a)))])
    if n:
        pts = np.vstack([pts, pts[rng.integers(0, n, draw(st.integers(0, n)))]])
        pts = pts[rng.permutation(pts.shape[0])]
    goal = (float(rng.uniform(-3, 3)), float(rng.uniform(-3, 3)))
    v, w = float(rng.uniform(0, ROBOT.v_max)), float(rng.uniform(-1.5, 1.5))
    prev = (float(rng.uniform(0, ROBOT.v_max)), float(rng.uniform(-1.5, 1.5)))
    return Observation(points=pts, goal=goal, v=v, omega=w), prev


@SLOW
@given(observations(), st.sampled_from(["iwgp", "weighted", "hierarchical", "goal"]))
def test_reduction_is_exact_below_the_cap(sample, method):
    """Below the cap the commands, statuses, scores and weights equal those without reduction."""
    obs, prev = sample
    out = []
    for reducer in (reduce_points, _identity):
        ctrl = _controller(method)
        ctrl.previous = prev
        with pytest.MonkeyPatch.context() as mp:
            mp.setattr(controller_module, "reduce_points", reducer)
            out.append(ctrl.step(obs))
    a, b = out
    assert (a.v, a.omega, a.status) == (b.v, b.omega, b.status)
    assert a.scores == b.scores and a.weights == b.weights
    assert a.diagnostics["points_used"] <= b.diagnostics["points_used"]


@SLOW
@given(observations(max_points=200))
def test_exact_steps_keep_every_free_arc_and_safety_verdict(sample):
    """Beyond-reach and duplicate drops leave free arcs (capped at L and the safety cap) equal."""
    obs, _ = sample
    pts = np.asarray(obs.points, float).reshape(-1, 2)
    red = reduce_points(pts, GEOM, L)
    assert red.inflation == 0.0
    v, w = np.meshgrid(np.linspace(0, ROBOT.v_max, 11), np.linspace(-1.5, 1.5, 21))
    v, w = v.ravel(), w.ravel()
    assert np.array_equal(arc_distance(v, w, red.points, GEOM.radius, L),
                          arc_distance(v, w, pts, GEOM.radius, L))
    assert np.array_equal(free_length(v, w, red.points, GEOM.radius, GEOM),
                          free_length(v, w, pts, GEOM.radius, GEOM))
    window = Window.around(ROBOT, obs.v, obs.omega)
    f = SafetyFilter(GEOM, margin=MARGIN)
    assert f.brake(red.points, window, 0.3) == f.brake(pts, window, 0.3)


def test_nothing_dropped_keeps_the_array():
    """With no duplicate and nothing beyond reach, the points are the input array itself."""
    pts = np.array([[0.3, 0.1], [0.5, -0.2], [1.0, 0.0]])
    red = reduce_points(pts, GEOM, L)
    assert red.points is pts and red.inflation == 0.0


def test_unique_rows_keeps_first_occurrences_in_order():
    """Duplicates are dropped; the first occurrence of each row keeps its place."""
    pts = np.array([[1.0, 2.0], [0.0, 0.5], [1.0, 2.0], [3.0, 1.0], [0.0, 0.5]])
    assert unique_rows(pts).tolist() == [[1.0, 2.0], [0.0, 0.5], [3.0, 1.0]]


def test_reach_covers_the_active_set_margins():
    """The reach slack exceeds the NLP back ends' active-set inflation (selection unchanged)."""
    for fn in (relevant_points, relevant_plan_points):
        assert pointset.REACH_SLACK > inspect.signature(fn).parameters["margin"].default


def test_points_beyond_reach_cannot_change_the_safety_verdict():
    """A point just beyond reach leaves the safety filter's free arcs (capped) unchanged."""
    R = reach(GEOM, L)
    ang = np.linspace(-np.pi, np.pi, 73)
    far = (R + 1e-6) * np.column_stack((np.cos(ang), np.sin(ang)))
    v, w = np.meshgrid(np.linspace(0, ROBOT.v_max, 9), np.linspace(-1.5, 1.5, 13))
    cap = free_length(0.0, 0.0, np.zeros((0, 2)), GEOM.radius, GEOM)
    assert np.all(free_length(v.ravel(), w.ravel(), far, GEOM.radius, GEOM) == cap)


@pytest.mark.parametrize("sensing_range", [L, 1.5])
def test_a_point_just_inside_reach_matters_and_is_kept(sensing_range):
    """Reach is tight: 1 mm inside max(L, safety cap) + r a point shortens a free arc; kept."""
    cap = float(free_length(0.0, 0.0, np.zeros((0, 2)), GEOM.radius, GEOM))
    tight = max(sensing_range, cap) + GEOM.radius
    assert reach(GEOM, sensing_range) >= tight
    p = np.array([[tight - 1e-3, 0.0]])
    shorter = (free_length(ROBOT.v_max, 0.0, p, GEOM.radius, GEOM) < cap
               or arc_distance(ROBOT.v_max, 0.0, p, GEOM.radius, sensing_range) < sensing_range)
    assert bool(shorter) and reduce_points(p, GEOM, sensing_range).points.shape[0] == 1


@st.composite
def dense_clouds(draw):
    """Point clouds of 300-3000 distinct points, some inside the margin, thinned at cap 64-256."""
    rng = np.random.default_rng(draw(st.integers(0, 2 ** 31 - 1)))
    n = draw(st.integers(300, 3000))
    kind = draw(st.sampled_from(["uniform", "wall", "near"]))
    if kind == "uniform":
        pts = rng.uniform(-1.3, 1.3, (n, 2))
    elif kind == "wall":
        x = draw(st.floats(0.1, 0.8))
        pts = np.column_stack((x + rng.normal(0, 0.01, n), rng.uniform(-1.0, 1.0, n)))
    else:
        r = rng.uniform(0.05, 1.2, n)
        a = rng.uniform(-np.pi, np.pi, n)
        pts = np.column_stack((r * np.cos(a), r * np.sin(a)))
    return pts, draw(st.sampled_from([64, 128, 256]))


@SLOW
@given(dense_clouds())
def test_thinning_is_bounded_and_conservative(cloud):
    """Thinned: at most cap points, and every command safe for them is safe for every point."""
    pts, cap = cloud
    red = reduce_points(pts, GEOM, L, cap=cap)
    assert red.points.shape[0] <= cap
    full = SafetyFilter(GEOM, margin=MARGIN)
    if red.inflation == 0.0:
        return
    spec = dataclasses.replace(GEOM, radius=GEOM.radius + red.inflation)
    reduced = SafetyFilter(spec, margin=MARGIN + red.inflation)
    v, w = np.meshgrid(np.linspace(0, ROBOT.v_max, 16), np.linspace(-1.5, 1.5, 31))
    v, w = v.ravel(), w.ravel()
    ok_reduced = reduced.safe(v, w, red.points)
    ok_full = full.safe(v, w, pts)
    assert not np.any(ok_reduced & ~ok_full)
    d_red = free_length(v, w, red.points, spec.radius, spec)
    assert np.all(d_red <= free_length(v, w, pts, GEOM.radius, GEOM) + 1e-12)


@SLOW
@given(dense_clouds())
def test_controller_on_a_thinned_cloud_returns_commands_safe_for_every_point(cloud):
    """A command the thinned cycle calls safe is safe against the full point set."""
    pts, cap = cloud
    ctrl = _controller()
    ctrl.previous = (0.15, 0.0)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(controller_module, "reduce_points",
                   functools.partial(reduce_points, cap=cap))
        cmd = ctrl.step(Observation(points=pts, goal=(2.0, 0.5), v=0.15, omega=0.0))
    d = cmd.diagnostics
    assert d["points_used"] <= cap and d["points_in"] == pts.shape[0]
    if d.get("brake_safe", True):
        assert bool(ctrl.safety.safe(np.array([cmd.v]), np.array([cmd.omega]), pts)[0])


def test_two_thousand_duplicates_use_the_distinct_points():
    """Issue 13 item 10's reproduction: 2000 copies of 20 points score 20 points."""
    ang = np.linspace(-1.0, 1.0, 20)
    scan = np.column_stack((0.45 * np.cos(ang), 0.45 * np.sin(ang)))
    pts = np.tile(scan, (100, 1))
    cmd = _controller().step(Observation(points=pts, goal=(2.0, 0.0), v=0.1, omega=0.0))
    d = cmd.diagnostics
    assert d["points_in"] == 2000 and d["points_used"] == 20
    assert d["point_reduction"]["duplicates"] == 1980 and d["point_reduction"]["thinned"] == 0


def test_ten_thousand_points_are_bounded_by_the_cap():
    """10^4 random points near the robot score at most POINT_CAP points, and say so."""
    pts = np.random.default_rng(3).uniform(-1.5, 1.5, (10_000, 2))
    cmd = _controller().step(Observation(points=pts, goal=(2.0, 0.0), v=0.1, omega=0.0))
    d = cmd.diagnostics
    red = d["point_reduction"]
    assert d["points_used"] <= POINT_CAP and red["thinned"] > 0
    assert red["inflation"] == pytest.approx(red["cell"] / np.sqrt(2.0))
    assert d["points_in"] == 10_000 and red["beyond_reach"] > 0


def test_diagnostics_with_a_budget():
    """With a budget the diagnostics carry the point counts and over_budget."""
    ctrl = Controller(ROBOT, "iwgp", "grid", budget=0.025)
    cmd = ctrl.step(Observation(points=[[0.4, 0.0]], goal=(1.0, 0.0), v=0.1, omega=0.0))
    assert {"points_in", "points_used", "point_reduction", "over_budget"} <= set(cmd.diagnostics)


def test_cap_is_validated():
    """A cap below 64 points is refused, naming the field."""
    with pytest.raises(ConfigError, match="cap"):
        reduce_points(np.zeros((3, 2)), GEOM, L, cap=10)
