"""The scheduled reading of IWGP (``iwgp-scheduled``) and the weight-jump statistic."""

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mobo import Controller, Observation
from mobo.control.backends.base import exact_select
from mobo.control.behaviours import default_behaviours
from mobo.control.methods import METHODS, ScheduledIWGP
from mobo.control.methods.iwgp import polytope_vertices
from mobo.control.methods.scheduled import project_weights, weight_ranges
from mobo.control.situation import Candidates, Situation
from mobo.exceptions import ConfigError
from mobo.lab.jumps import weight_jumps
from mobo.types import Status
from tests.conftest import ROBOT

LO = np.array([0.0, 0.0, 0.0])
HI = np.array([0.1, 0.4, 1.0])


def situation(points=(), goal=(2.0, 0.0)):
    return Situation(np.array(points, float).reshape(-1, 2), np.array(goal, float), 0.1, 0.0,
                     0.1, 0.0, ROBOT, 0.8)


def test_registered_and_steps_with_grid_and_ipopt():
    """METHODS has iwgp-scheduled; a Controller steps with it on grid and ipopt alike."""
    assert METHODS.get("iwgp-scheduled") is ScheduledIWGP
    pts = np.array([[0.5, 0.05], [0.5, -0.05]])
    for solver in ("grid", "ipopt"):
        cmd = Controller(ROBOT, "iwgp-scheduled", solver, budget=None).step(
            Observation(pts, (3.0, 0.5), 0.2, 0.0))
        assert math.isfinite(cmd.v) and math.isfinite(cmd.omega)
        assert sum(cmd.weights.values()) == pytest.approx(1.0)


def test_weight_ranges_of_the_papers_polytope():
    """With [0, 0.1], [0, 0.4], [0, 1] the weights range over [0, 0.1], [0, 0.4], [0.5, 1]."""
    a, b = weight_ranges(LO, HI)
    assert a == pytest.approx([0.0, 0.0, 0.5]) and b == pytest.approx([0.1, 0.4, 1.0])


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-2, 2), min_size=3, max_size=3),
       st.lists(st.floats(0, 1), min_size=3, max_size=3))
def test_projection_is_in_w_and_nearest(y, z):
    """project_weights lands in W and is no farther from y than any other point of W."""
    y = np.array(y)
    w = project_weights(y, LO, HI)
    assert w.sum() == pytest.approx(1.0, abs=1e-12)
    assert np.all(w >= LO - 1e-12) and np.all(w <= HI + 1e-12)
    other = project_weights(np.array(z), LO, HI)  # some point of W
    assert np.linalg.norm(w - y) <= np.linalg.norm(other - y) + 1e-9
    for v in polytope_vertices(LO, HI):
        assert np.linalg.norm(w - y) <= np.linalg.norm(v - y) + 1e-9


def test_projection_keeps_points_of_w():
    """A point of W projects onto itself."""
    w = np.array([0.05, 0.25, 0.7])
    assert project_weights(w, LO, HI) == pytest.approx(w, abs=1e-15)


def test_projection_refuses_nan_and_empty_polytope():
    """Non-finite weights and an empty polytope are ConfigErrors naming the field."""
    with pytest.raises(ConfigError, match="weights"):
        project_weights(np.array([np.nan, 0.5, 0.5]), LO, HI)
    with pytest.raises(ConfigError, match="intervals"):
        project_weights(np.array([0.3, 0.3, 0.4]), LO, np.array([0.1, 0.1, 0.1]))


def test_clearance_weight_rises_with_proximity():
    """As a point closes in, the target clearance weight rises monotonically to 1."""
    m = ScheduledIWGP(default_behaviours(), time_constant=0.0)
    w = [m.target(situation([[x, 0.0]]))[2] for x in (1.5, 0.8, 0.6, 0.4, 0.2, 0.08)]
    assert all(b >= a for a, b in zip(w, w[1:], strict=False)) and w[-1] == pytest.approx(1.0)
    assert w[0] < w[-1]


def test_heading_weight_rises_with_heading_error():
    """With no obstacle, the target heading weight rises with the goal's bearing."""
    m = ScheduledIWGP(default_behaviours(), time_constant=0.0)
    angles = np.radians([0, 30, 60, 90, 150, 180])
    w = [m.target(situation(goal=(math.cos(a), math.sin(a))))[1] for a in angles]
    assert all(b >= a - 1e-12 for a, b in zip(w, w[1:], strict=False)) and w[0] < w[-1]
    assert w[-1] == pytest.approx(0.4)


def test_filter_is_first_order_and_reset_restarts_it():
    """Cycle 1 starts at its target; cycle 2 moves alpha of the way; reset starts afresh."""
    m = ScheduledIWGP(default_behaviours(), time_constant=0.5)
    far, near = situation([[1.5, 0.0]]), situation([[0.15, 0.0]])
    w1 = m.cycle_weights(far)
    assert w1 == pytest.approx(m.target(far))
    w2 = m.cycle_weights(near)
    alpha = 1.0 - math.exp(-ROBOT.period / 0.5)
    assert w2 == pytest.approx(w1 + alpha * (m.target(near) - w1))
    m.reset()
    assert m.cycle_weights(near) == pytest.approx(m.target(near))


def test_one_advance_per_cycle_even_for_a_replaced_situation():
    """Repeated calls of a cycle, and its previous-command copy, read the same weights."""
    m = ScheduledIWGP(default_behaviours())
    m.cycle_weights(situation([[1.5, 0.0]]))
    s = situation([[0.15, 0.0]])
    w = m.cycle_weights(s).copy()
    assert m.cycle_weights(s) == pytest.approx(w)
    assert m.cycle_weights(dataclasses.replace(s, v_prev=0.0)) == pytest.approx(w)
    assert m.weights(np.ones(3), s) == pytest.approx(w)


def test_default_filter_never_jumps_more_than_a_tenth():
    """With the default time constant no weight moves by 0.1 or more in one cycle."""
    m = ScheduledIWGP(default_behaviours())
    rng = np.random.default_rng(0)
    prev = None
    for _ in range(300):
        pts = rng.uniform(-1.0, 1.0, (int(rng.integers(0, 6)), 2))
        goal = rng.uniform(-3.0, 3.0, 2)
        w = m.cycle_weights(situation(pts, goal))
        if prev is not None:
            assert np.abs(w - prev).max() < 0.1
        prev = w.copy()


def test_grid_select_is_the_exact_weighted_deviation_minimum():
    """The exact face picks the admissible candidate of least sum_i w_i d_i at the cycle's
    weights (ties aside), and the command reports those weights."""
    m = ScheduledIWGP(default_behaviours(), satisfice=False)
    s = situation([[0.45, 0.0], [0.45, 0.1]], goal=(2.0, 1.0))
    v, w = np.meshgrid(np.linspace(0.0, 0.3, 11), np.linspace(-1.5, 1.5, 21))
    i, _, scores, ok = exact_select(m, s, v.ravel(), w.ravel())
    wt = m.cycle_weights(s)
    loss = np.maximum(0.0, m.g - scores) @ wt - 1e-4 * (scores @ wt)
    assert ok[i] and loss[i] == pytest.approx(loss[ok].min(), abs=1e-12)


def test_controller_reset_gives_the_same_commands():
    """After Controller.reset the same observations give bit-identical commands."""
    obs = [Observation(np.array([[0.6 - 0.05 * k, 0.05]]), (3.0, 1.0), 0.15, 0.0)
           for k in range(6)]
    ctrl = Controller(ROBOT, "iwgp-scheduled", "grid", budget=None)
    first = [(c.v, c.omega, tuple(c.weights.values())) for c in map(ctrl.step, obs)]
    ctrl.reset()
    again = [(c.v, c.omega, tuple(c.weights.values())) for c in map(ctrl.step, obs)]
    assert first == again


def test_bad_options_name_the_field():
    """A negative time constant or a gain for an unknown behaviour is a ConfigError."""
    with pytest.raises(ConfigError, match="time_constant"):
        ScheduledIWGP(default_behaviours(), time_constant=-1.0)
    with pytest.raises(ConfigError, match="gains.speed"):
        ScheduledIWGP(default_behaviours(), gains={"speed": 1.0})
    with pytest.raises(ConfigError, match="gains.heading"):
        ScheduledIWGP(default_behaviours(), gains={"heading": math.nan})


def test_satisficed_when_every_aspiration_is_met():
    """With the satisficing rule the status says satisficed iff every aspiration is met."""
    m = ScheduledIWGP(default_behaviours())
    assert m.status(np.array([0.9, 0.9, 0.9])) == Status.SATISFICED
    assert m.status(np.array([0.9, 0.1, 0.9])) == Status.OK


def test_weight_jumps_counts_jumps_vertices_and_gaps():
    """Jumps > 0.1 and nearest-vertex changes are counted over finite consecutive pairs."""
    seq = np.array([[0.1, 0.4, 0.5], [0.1, 0.4, 0.5], [0.0, 0.0, 1.0], [np.nan] * 3,
                    [0.0, 0.05, 0.95], [0.0, 0.0, 1.0]])
    weights = {n: seq[:, i] for i, n in enumerate(("forward", "heading", "clearance"))}
    j = weight_jumps(weights, vertices=polytope_vertices(LO, HI))
    assert (j.pairs, j.jumps, j.vertex_changes) == (3, 1, 1)
    assert j.mean_change == pytest.approx((0.0 + 0.5 + 0.05) / 3)
    assert (j + j).jump_rate == pytest.approx(1 / 3)


def test_satisficing_needs_every_aspiration_even_at_zero_weight():
    """A command missing a zero-weight behaviour's level loses to one that meets every level."""
    m = ScheduledIWGP(default_behaviours())
    s = situation([[0.08, 0.0]])  # a point touching the disc: weights (0, 0, 1)
    assert m.cycle_weights(s) == pytest.approx([0.0, 0.0, 1.0])
    scores = np.array([[0.6, 0.8, 0.6], [0.0, 0.8, 0.6]])  # the second misses forward's 0.5
    cands = Candidates(np.array([0.3, 0.1]), np.array([0.0, 0.0]), s)  # the second is nearer
    assert m.select(scores, np.array([True, True]), cands) == 0
