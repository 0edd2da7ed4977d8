"""Keep the target heading: a Pi function of the predicted heading error (formulation eq. B2)."""

from __future__ import annotations

import math
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from mobo.control.behaviours.base import Behaviour
from mobo.control.geometry import wrap_angle
from mobo.control.situation import Candidates, Plan, Situation, SymbolicCandidate, SymbolicPlan
from mobo.exceptions import ConfigError

#: Default heading horizon T_h [s]; chosen by experiment (docs/formulation.md, section 2.2).
DEFAULT_HORIZON = 1.0


class Heading(Behaviour):
    """b_mh = 1 / (1 + (wrap(omega T_h - theta_target) / beta)^2).

    Args:
        horizon: T_h [s], the time over which the turn rate is projected; the
            paper's T (one control period) leaves the behaviour almost no
            authority, see docs/formulation.md.
        beta: width of the Pi function [rad] (paper: 45 deg).

    """

    name = "heading"

    def __init__(
        self,
        interval: tuple[float, float] = (0.0, 0.4),
        weight: float | None = 0.3,
        aspiration: float = 0.7,
        priority: int = 2,
        horizon: float = DEFAULT_HORIZON,
        beta: float = math.radians(45.0),
    ) -> None:
        super().__init__(interval, weight, aspiration, priority)
        if not (horizon > 0 and math.isfinite(horizon)):
            raise ConfigError("heading.horizon", f"must be > 0 [s], got {horizon}")
        if not (beta > 0 and math.isfinite(beta)):
            raise ConfigError("heading.beta", f"must be > 0 [rad], got {beta}")
        self.horizon = float(horizon)
        self.beta = float(beta)

    def evaluate(self, cands: Candidates) -> NDArray[np.float64]:
        """Exact score with the heading error wrapped to (-pi, pi]."""
        e = wrap_angle(cands.omega * self.horizon - cands.situation.theta_target)
        # 1 / (1 + (e / beta)^2), in place on the fresh array e
        e /= self.beta
        np.square(e, out=e)
        e += 1.0
        return np.divide(1.0, e, out=e)

    def urgency(self, situation: Situation) -> float:
        """The heading error to the target, |theta_target| / pi, in [0, 1]."""
        return abs(situation.theta_target) / math.pi

    def parameters(self) -> dict[str, int]:
        """The branch-shifted target bearing."""
        return {"heading.target": 1}

    def parameter_values(self, situation: Situation) -> dict[str, NDArray[np.float64]]:
        """Target bearing shifted by 2 pi k so the error is unwrapped around omega = omega_now.

        The Pi function of the wrapped error is continuous (the square is
        equal at +-pi), so the smooth branch is exact except where the window
        crosses the point of the goal being straight behind.
        """
        th = situation.theta_target
        e0 = situation.omega * self.horizon - th
        k = round(e0 / (2.0 * math.pi))
        return {"heading.target": np.array([th + 2.0 * math.pi * k])}

    def expression(self, sym: SymbolicCandidate) -> Any:
        """Pi function of the unwrapped error on the window's branch."""
        e = (sym.omega * self.horizon - sym.params["heading.target"]) / self.beta
        return 1.0 / (1.0 + e * e)

    def key(self) -> tuple[Any, ...]:
        """Include the horizon and width."""
        return super().key() + (self.horizon, self.beta)

    # ---- plans: the one-step rule at the end of the horizon --------------------------------
    @property
    def _plan_key(self) -> str:
        return f"{self.name}.plan_reference"

    def evaluate_plan(self, plan: Plan) -> NDArray[np.float64]:
        """The Pi function of wrap(theta_N + omega_{N-1} T_h - bearing_N).

        theta_N is the predicted heading after N periods and bearing_N the goal's bearing
        from the predicted position (mobo.control.horizon, module docstring).
        """
        N, poses = plan.horizon, plan.poses
        gx, gy = float(plan.situation.goal[0]), float(plan.situation.goal[1])
        xe, ye, the = poses[:, N, 0], poses[:, N, 1], poses[:, N, 2]
        e = wrap_angle(the + plan.omega[:, -1] * self.horizon - np.arctan2(gy - ye, gx - xe))
        return 1.0 / (1.0 + (e / self.beta) ** 2)

    def plan_parameters(self) -> dict[str, int]:
        """The reference bearing and its branch shift (2,)."""
        return {self._plan_key: 2}

    def plan_parameter_values(self, warm: Plan) -> dict[str, NDArray[np.float64]]:
        """The goal's bearing from the warm plan's end and the 2 pi k shift of its error.

        The NLP measures the bearing relative to this reference (an atan2 that stays
        continuous near the warm plan) and unwraps the error on the warm plan's branch.
        """
        N, goal = warm.horizon, warm.situation.goal
        xe, ye, the = warm.poses[0, N]
        ref = math.atan2(goal[1] - ye, goal[0] - xe)
        e0 = the + warm.omega[0, -1] * self.horizon - ref
        return {self._plan_key: np.array([ref, ref + 2.0 * math.pi * round(e0 / (2.0 * math.pi))])}

    def plan_expression(self, sym: SymbolicPlan) -> Any:
        """The Pi function of the unwrapped end-of-horizon error (relative to the reference)."""
        N = sym.horizon
        ref = sym.params[self._plan_key]
        gdx, gdy = sym.params["goal"][0] - sym.x[N], sym.params["goal"][1] - sym.y[N]
        cr, sr = ca.cos(ref[0]), ca.sin(ref[0])
        rel = ca.atan2(-sr * gdx + cr * gdy, cr * gdx + sr * gdy)
        e = (sym.theta[N] + sym.omega[N - 1] * self.horizon - ref[1] - rel) / self.beta
        return 1.0 / (1.0 + e * e)
