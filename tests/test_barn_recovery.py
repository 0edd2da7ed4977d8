"""The BARN recovery controller's own margin (``Preset.recovery`` as a number)."""

from __future__ import annotations

import dataclasses
import math

import pytest

from mobo.exceptions import ConfigError
from mobo.lab import barn
from mobo.sim.presets import get_preset


def test_recovery_margin_values():
    """True means the bare outline (0 m); a number is that margin; bad numbers are refused."""
    assert barn.recovery_margin(True) == 0.0
    assert barn.recovery_margin(0.01) == 0.01
    for bad in (-0.01, math.nan, math.inf):
        with pytest.raises(ConfigError, match="recovery"):
            barn.recovery_margin(bad)


def test_rect_preset_recovery_keeps_its_margin():
    """barn-jackal-rect's recovery controller plans with 1 cm, the main one with its 3 cm."""
    pre = get_preset("barn-jackal-rect")
    ctrl, _ = barn.barn_controller("iwgp", "grid", pre)
    assert isinstance(ctrl, barn.RecoveryController)
    assert ctrl.recovery.safety.margin == pytest.approx(0.01)
    assert ctrl.controller.safety.margin == pytest.approx(0.03)
    disc, _ = barn.barn_controller("iwgp", "grid", get_preset("barn-jackal"))
    assert disc.recovery.safety.margin == 0.0


def test_recovery_margin_below_safety_margin():
    """A recovery margin not below the main safety margin is a ConfigError naming recovery."""
    pre = dataclasses.replace(get_preset("barn-jackal-rect"), recovery=0.03)
    with pytest.raises(ConfigError, match="recovery"):
        barn.barn_controller("iwgp", "grid", pre)
