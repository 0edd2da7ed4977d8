"""BARN's rectangle backs out: the preset's reverse speed, and the trail kept through the twin."""

from __future__ import annotations

import numpy as np

from mobo.lab import barn
from mobo.sim.presets import get_preset
from mobo.types import Observation


def _rect():
    ctrl, _ = barn.barn_controller("iwgp", "grid", get_preset("barn-jackal-rect"))
    assert isinstance(ctrl, barn.RecoveryController)
    return ctrl


def test_rect_preset_backs_out_and_its_twin_does_not():
    """barn-jackal-rect's main controller may back up at 0.4 m/s; the bare twin is forward-only."""
    ctrl = _rect()
    assert ctrl.controller.robot.v_min == -0.4 and ctrl.controller.recovery is not None
    assert ctrl.recovery.robot.v_min == 0.0 and ctrl.recovery.recovery is None
    assert barn.jackal_spec(preset="barn-jackal").v_min == 0.0


def test_main_trail_follows_the_periods_the_twin_steers():
    """While the twin steers, the main controller still records each pose and the sent command."""
    ctrl = _rect()
    ctrl.reset()
    far = np.array([[2.0, 1.0]])
    near = np.array([[0.22, 0.0], [2.0, 1.0]])  # 1 cm ahead of the front edge: in the margin
    poses = [(0.1 * k, 0.0, 0.0) for k in range(8)]
    for k, pose in enumerate(poses):
        obs = Observation(points=near if k >= 4 else far, goal=(5.0, 0.0), v=0.5, omega=0.0,
                          pose=pose)
        cmd = ctrl.step(obs)
        if k >= 4:
            assert ctrl.controller.previous == (cmd.v, cmd.omega)
    assert ctrl.recoveries == 4
    assert ctrl.controller.recovery.trail.pose == poses[-1]
    path = ctrl.controller.recovery.trail.corridor().path()
    assert path.shape[0] >= 2 and np.isclose(path[:, 0].min(), -0.7)
