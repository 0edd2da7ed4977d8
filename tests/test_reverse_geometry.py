"""Backward arcs (v < 0): the exact free arc against a brute-force backward rollout."""

import numpy as np
import pytest

from mobo.control import native
from mobo.control.geometry import arc_distance, numpy_arc_distance
from tests.test_geometry import brute as brute_backward  # v < 0: the backward rollout


def test_backward_arcs_match_a_backward_rollout_to_1mm():
    """2000 random backward commands agree with a 0.2 mm backward rollout to 1 mm."""
    rng = np.random.default_rng(7)
    worst = 0.0
    for _ in range(2000):
        v = -rng.uniform(0.01, 0.5)
        w = rng.uniform(-3, 3) if rng.random() > 0.1 else 0.0
        pts = rng.uniform(-1.2, 1.2, size=(rng.integers(1, 8), 2))
        r, L = rng.uniform(0.02, 0.3), rng.uniform(0.3, 2.0)
        worst = max(worst, abs(float(arc_distance(v, w, pts, r, L))
                               - brute_backward(v, w, pts, r, L)))
    assert worst <= 1e-3


def test_a_wall_behind_blocks_backing_up_not_going_forward():
    """A point 0.5 m behind: backing straight hits it after 0.5 - r; forward is free."""
    pts = [[-0.5, 0.0]]
    assert float(arc_distance(-0.2, 0.0, pts, 0.1, 1.0)) == pytest.approx(0.4)
    assert float(arc_distance(0.2, 0.0, pts, 0.1, 1.0)) == 1.0


def test_native_and_numpy_agree_on_mixed_batches():
    """The C kernel and numpy give the same distances for forward and backward commands."""
    if native.arc_kernel() is None:
        pytest.skip("no C compiler: only the numpy kernel exists")
    rng = np.random.default_rng(3)
    v = rng.uniform(-0.4, 0.4, 400)
    v[::17] = 0.0
    w = rng.uniform(-2, 2, 400)
    pts = rng.uniform(-1.0, 1.0, size=(30, 2))
    fast = native.arc_distance(v, w, pts, 0.15, 0.8)
    ref = numpy_arc_distance(v, w, pts, 0.15, 0.8)
    assert np.max(np.abs(fast - ref)) <= 1e-12


def test_forward_batch_is_unchanged_by_backward_neighbours():
    """A forward command's distance is the same bits alone or batched with backward ones."""
    rng = np.random.default_rng(5)
    pts = rng.uniform(-1.0, 1.0, size=(20, 2))
    alone = numpy_arc_distance([0.3], [0.7], pts, 0.12, 0.8)
    mixed = numpy_arc_distance([-0.2, 0.3, -0.1], [0.1, 0.7, -1.0], pts, 0.12, 0.8)
    assert alone[0] == mixed[1]
