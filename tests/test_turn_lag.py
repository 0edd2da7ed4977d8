"""RobotSpec.turn_lag: a speed-dependent turn-rate lag in the controller's prediction."""

import numpy as np
import pytest

from mobo.control.controller import Controller, predict_frame
from mobo.exceptions import ConfigError
from mobo.sim.plants.snake import TURN_LAG
from mobo.types import Observation, RobotSpec

BASE = dict(radius=0.1, v_max=0.3, omega_max=1.0, accel_max=0.5, alpha_max=3.0)


def test_lag_interpolates_the_table_and_falls_back_to_the_dead_time():
    """lag(v) is the table's linear interpolation (end values beyond), else dead_time."""
    spec = RobotSpec(**BASE, dead_time=0.7, turn_lag=TURN_LAG)
    assert spec.lag(0.08) == pytest.approx(0.69)
    assert spec.lag(0.185) == pytest.approx(0.5 * (0.55 + 0.415))
    assert spec.lag(1.0) == pytest.approx(0.415) and spec.lag(-0.2) == pytest.approx(0.10)
    assert RobotSpec(**BASE, dead_time=0.7).lag(0.2) == 0.7


@pytest.mark.parametrize("table", [[(0.1, 0.2), (0.05, 0.3)], [(0.1, -0.2)], [], [(0.1,)]])
def test_bad_tables_name_the_field(table):
    """Unordered speeds, negative lags, an empty table or a bad pair: ConfigError('turn_lag')."""
    with pytest.raises(ConfigError, match="turn_lag"):
        RobotSpec(**BASE, turn_lag=table)


def test_the_controller_predicts_the_pose_the_lag_of_the_commanded_speed_ahead():
    """The situation's goal is seen from the pose lag(v_prev) ahead along the previous command."""
    obs = Observation([[0.5, 0.12]], (3.0, 0.4), v=0.2, omega=0.3)
    for kw in (dict(dead_time=0.5), dict(turn_lag=TURN_LAG)):
        spec = RobotSpec(**BASE, **kw)
        c = Controller(spec, "iwgp", "grid", budget=None)
        c.step(obs)
        pv, pw = c.previous
        assert pv > 0
        goal = c._situation(obs)[0].goal
        _, expected = predict_frame(np.zeros((0, 2)), np.array([3.0, 0.4]), pv, pw,
                                    spec.lag(pv))
        assert np.allclose(goal, expected)
    assert RobotSpec(**BASE, turn_lag=TURN_LAG).lag(pv) != 0.5
