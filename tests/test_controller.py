import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import mobo
from mobo import (
    Command,
    ConfigError,
    Controller,
    Observation,
    RobotSpec,
    SolverNotFound,
    UnknownNameError,
    arc_distance,
)
from mobo.control.backends import BACKENDS, Backend, BackendResult
from mobo.control.behaviours import Clearance, Forward, Heading, Smoothness
from mobo.control.inside import project_inside
from mobo.control.window import Window
from tests.conftest import METHOD_NAMES, ROBOT

CTRLS = {}


def ctrl(method, solver="ipopt", **kw):
    key = (method, solver, tuple(sorted(kw.items())))
    if key not in CTRLS:
        CTRLS[key] = Controller(ROBOT, method=method, solver=solver, **kw)
    c = CTRLS[key]
    c.reset()
    return c


def test_public_api_names():
    """The issue's exact import line works and the command has the documented fields."""
    from mobo import Controller, Observation, RobotSpec, arc_distance  # noqa: F401

    robot = RobotSpec(radius=0.08, v_max=0.30, omega_max=1.5, accel_max=0.5, alpha_max=3.0,
                      period=0.05)
    cmd = Controller(robot, method="iwgp").step(
        Observation(points=np.array([[0.5, 0.1]]), goal=(2.0, 0.0), v=0.1, omega=0.0))
    for f in ("v", "omega", "weights", "scores", "status", "solve_time"):
        assert hasattr(cmd, f)
    assert set(cmd.weights) == set(cmd.scores) == {"forward", "heading", "clearance"}
    assert sorted(mobo.__all__) == mobo.__all__


def test_unknown_method_suggests_close_name():
    """An unknown method lists the valid ones with a did-you-mean."""
    with pytest.raises(UnknownNameError, match="Did you mean 'iwgp'") as e:
        Controller(ROBOT, method="iwpg")
    assert "hierarchical" in str(e.value)


def test_unknown_solver_suggests_close_name():
    """An unknown solver raises SolverNotFound listing the available back ends."""
    with pytest.raises(SolverNotFound, match="Did you mean 'grid'"):
        Controller(ROBOT, solver="gird")


@pytest.mark.parametrize("field,value", [("radius", -0.1), ("v_max", 0.0), ("omega_max", -1),
                                         ("accel_max", float("nan")), ("period", float("inf")),
                                         ("alpha_max", "fast")])
def test_invalid_robot_spec_names_the_field(field, value):
    """A bad RobotSpec value raises ConfigError naming the field."""
    kw = dict(radius=0.08, v_max=0.3, omega_max=1.5, accel_max=0.5, alpha_max=3.0)
    kw[field] = value
    with pytest.raises(ConfigError, match=field):
        RobotSpec(**kw)


def test_nan_points_are_dropped_and_counted():
    """NaN/inf points are dropped, counted in diagnostics, and never reach the command."""
    pts = np.array([[0.5, 0.0], [np.nan, 1.0], [np.inf, 0.0], [0.3, -np.inf]])
    cmd = ctrl("iwgp").step(Observation(points=pts, goal=(2, 0), v=0.1, omega=0.0))
    assert cmd.diagnostics["dropped_points"] == 3
    assert math.isfinite(cmd.v) and math.isfinite(cmd.omega)


def test_empty_points_is_free_space():
    """M = 0: full clearance score and a forward command."""
    cmd = ctrl("weighted").step(Observation(points=np.zeros((0, 2)), goal=(2, 0), v=0.2, omega=0))
    assert cmd.scores["clearance"] == 1.0 and cmd.v >= 0.2


def test_goal_at_robot_stops_with_arrived():
    """A goal at the robot: status arrived, decelerating."""
    cmd = ctrl("iwgp").step(Observation(points=[], goal=(0.0, 0.0), v=0.2, omega=0.5))
    assert cmd.status == "arrived"
    assert cmd.v == pytest.approx(0.2 - ROBOT.accel_max * ROBOT.period)


def test_bad_goal_is_refused():
    """A non-finite goal raises ConfigError naming the goal."""
    with pytest.raises(ConfigError, match="goal"):
        ctrl("iwgp").step(Observation(points=[], goal=(np.nan, 0.0)))


def test_blocked_brakes_and_turns_to_freest_side():
    """Nothing admissible (too fast for a wall just ahead): brake at the limit, status blocked."""
    ahead = np.c_[np.full(41, 0.12), np.linspace(-0.5, 0.5, 41)]
    right = np.c_[np.linspace(-0.5, 0.12, 20), np.full(20, -0.12)]
    wall = np.vstack([ahead, right])  # only the left is open
    cmd = ctrl("iwgp").step(Observation(points=wall, goal=(2, 0), v=0.3, omega=0.0))
    assert cmd.status == "blocked"
    assert cmd.v == pytest.approx(0.3 - ROBOT.accel_max * ROBOT.period)
    assert cmd.omega > 0


class _Failing(Backend):
    name = "failing"

    def solve(self, problem):
        raise RuntimeError("boom")


class _Garbage(Backend):
    name = "garbage"

    def solve(self, problem):
        return BackendResult(True, float("nan"), float("nan"))


@pytest.mark.parametrize("name,cls", [("_test_failing", _Failing), ("_test_garbage", _Garbage)])
def test_solver_failure_falls_back_to_grid(name, cls):
    """A back end that raises or returns NaN never breaks step(): status fallback, grid command."""
    BACKENDS.add(name, cls)
    try:
        c = Controller(ROBOT, method="weighted", solver=name)
        pts = np.array([[0.5, 0.05]])
        cmd = c.step(Observation(points=pts, goal=(2, 0.5), v=0.2, omega=0.0))
        assert cmd.status == "fallback"
        g = Controller(ROBOT, method="weighted", solver="grid").step(
            Observation(points=pts, goal=(2, 0.5), v=0.2, omega=0.0))
        assert (cmd.v, cmd.omega) == pytest.approx((g.v, g.omega))
    finally:
        BACKENDS._items.pop(name)


point_lists = st.lists(st.tuples(st.floats(-2, 2), st.floats(-2, 2)), max_size=40)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(pts=point_lists, gx=st.floats(-5, 5), gy=st.floats(-5, 5), v=st.floats(-0.5, 1.0),
       w=st.floats(-4, 4), method=st.sampled_from(METHOD_NAMES),
       nan=st.booleans())
def test_command_always_finite_and_inside_limits(pts, gx, gy, v, w, method, nan):
    """Random observations (measured velocities even outside the limits): the command is finite,
    inside the limits and inside the dynamic window."""
    p = np.array(pts, float).reshape(-1, 2)
    if nan and len(p):
        p[0, 0] = np.nan
    c = ctrl(method)
    cmd = c.step(Observation(points=p, goal=(gx, gy), v=v, omega=w))
    assert math.isfinite(cmd.v) and math.isfinite(cmd.omega)
    assert 0.0 <= cmd.v <= ROBOT.v_max and abs(cmd.omega) <= ROBOT.omega_max
    win = Window.around(ROBOT, v, w)
    assert win.v_lo - 1e-9 <= cmd.v <= win.v_hi + 1e-9
    assert win.w_lo - 1e-9 <= cmd.omega <= win.w_hi + 1e-9
    for s in cmd.scores.values():
        assert 0.0 <= s <= 1.0
    if cmd.status not in ("blocked", "arrived"):  # both brake at the limit already
        # the points the controller sees: readings inside the body projected out of it
        seen = project_inside(p[np.isfinite(p).all(axis=1)], c.inside_distance)
        d = float(arc_distance(cmd.v, cmd.omega, seen, ROBOT.radius, c.sensing_range))
        assert cmd.v <= math.sqrt(2 * ROBOT.a_brake * d) + 1e-9


@pytest.mark.parametrize("method", METHOD_NAMES)
def test_fourth_behaviour_every_method(method):
    """A user-added fourth behaviour (smoothness) works with every method and is reported."""
    behaviours = [Forward(), Heading(interval=(0.0, 0.3), weight=0.2), Clearance(weight=0.6),
                  Smoothness(weight=0.1)]
    for solver in ("ipopt", "grid"):
        c = Controller(ROBOT, method=method, solver=solver, behaviours=behaviours)
        cmd = c.step(Observation(points=[[0.6, 0.1]], goal=(2, 0.4), v=0.1, omega=0.0))
        assert set(cmd.scores) == {"forward", "heading", "clearance", "smoothness"}
        assert sum(cmd.weights.values()) == pytest.approx(1.0)
        assert isinstance(cmd, Command) and cmd.status in ("ok", "satisficed")


def test_duplicate_behaviour_names_refused():
    """Two behaviours with the same name are refused."""
    with pytest.raises(ConfigError, match="behaviours"):
        Controller(ROBOT, behaviours=[Forward(), Forward(), Clearance()])


def test_deterministic():
    """The same observation sequence gives the same commands."""
    obs = [Observation(points=[[0.6, 0.05 * k]], goal=(2, 0.3), v=0.1, omega=0.0)
           for k in range(5)]
    a = [(c.v, c.omega) for c in map(Controller(ROBOT).step, obs)]
    b = [(c.v, c.omega) for c in map(Controller(ROBOT).step, obs)]
    assert a == b


class _Slow(Backend):
    name = "slow"

    def solve(self, problem):
        import time

        time.sleep(1.0)
        return BackendResult(True, problem.window.v_hi, problem.window.w_hi)


def test_slow_back_end_answers_late_with_best_coarse_candidate():
    """A back end slower than the budget: step() returns the best exact coarse candidate with
    status late (never the slow answer), and the next step is late too while it still runs."""
    BACKENDS.add("_test_slow", _Slow)
    try:
        c = Controller(ROBOT, method="weighted", solver="_test_slow", budget=0.01)
        obs = Observation(points=[[0.6, 0.05]], goal=(2, 0.5), v=0.2, omega=0.0)
        cmd = c.step(obs)
        assert cmd.status == "late"
        ref = Controller(ROBOT, method="weighted", solver="grid", grid_shape=(7, 15)).step(obs)
        assert (cmd.v, cmd.omega) == pytest.approx((ref.v, ref.omega))
        assert c.step(obs).status == "late"
    finally:
        BACKENDS._items.pop("_test_slow")


def test_failing_back_end_with_budget_falls_back():
    """With a budget, a raising back end still gives status fallback and a grid command."""
    BACKENDS.add("_test_failing2", _Failing)
    try:
        c = Controller(ROBOT, method="weighted", solver="_test_failing2", budget=10.0)
        cmd = c.step(Observation(points=[[0.6, 0.05]], goal=(2, 0.5), v=0.2, omega=0.0))
        assert cmd.status == "fallback" and math.isfinite(cmd.v)
    finally:
        BACKENDS._items.pop("_test_failing2")


def test_budget_validation():
    """A non-positive budget is refused, naming the field."""
    with pytest.raises(ConfigError, match="budget"):
        Controller(ROBOT, budget=-1.0)


def test_previous_command_is_public_and_validated():
    from mobo.exceptions import ConfigError

    ctrl = Controller(RobotSpec(radius=0.08, v_max=0.3, omega_max=1.5, accel_max=0.5,
                                alpha_max=3.0, period=0.05), "iwgp", "grid")
    assert ctrl.previous == (0.0, 0.0)
    ctrl.previous = (0.2, -0.5)
    assert ctrl.previous == (0.2, -0.5)
    for bad in [(float("nan"), 0.0), (0.1,), "ab", None]:
        with pytest.raises(ConfigError, match="previous"):
            ctrl.previous = bad  # type: ignore[assignment]
    assert ctrl.previous == (0.2, -0.5)  # a rejected value loses nothing
    ctrl.reset()
    assert ctrl.previous == (0.0, 0.0)
