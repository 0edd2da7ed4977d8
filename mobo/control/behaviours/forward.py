"""Move forward fast: b_mf = a v / v_max + b with the paper's a = 1, b = 0 (formulation eq. B1).

Backing up (v < 0, a spec with ``v_min < 0``) scores 0: no progress (docs/formulation.md, 3.1).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from mobo.control.behaviours.base import Behaviour
from mobo.control.situation import Candidates, Plan, SymbolicCandidate, SymbolicPlan


class Forward(Behaviour):
    """Forward-speed behaviour, linear in v and independent of omega."""

    name = "forward"

    def __init__(
        self,
        interval: tuple[float, float] = (0.0, 0.1),
        weight: float | None = 0.1,
        aspiration: float = 0.5,
        priority: int = 1,
    ) -> None:
        super().__init__(interval, weight, aspiration, priority)

    def evaluate(self, cands: Candidates) -> NDArray[np.float64]:
        """Exact v / v_max, clipped to [0, 1]: backing up (v < 0) is no progress, 0."""
        x = cands.v / cands.situation.spec.v_max
        if x.size and x.min() >= 0.0 and x.max() <= 1.0:
            return x  # what np.clip returns (ties such as -0.0 keep x; NaN fails the test)
        return np.clip(x, 0.0, 1.0)

    def expression(self, sym: SymbolicCandidate) -> Any:
        """V / v_max (exact: the behaviour is linear); max(v, 0) / v_max if v_min < 0."""
        if sym.spec.v_min < 0:
            import casadi as ca

            return ca.fmax(sym.v, 0.0) / sym.spec.v_max
        return sym.v / sym.spec.v_max

    def evaluate_plan(self, plan: Plan) -> NDArray[np.float64]:
        """The mean over the N commands of the one-step value (the mean speed over v_max)."""
        K, N = plan.v.shape
        return self.evaluate(plan.commands()).reshape(K, N).mean(axis=1)

    def plan_expression(self, sym: SymbolicPlan) -> Any:
        """The mean of the N one-step expressions."""
        N = sym.horizon
        return sum(self.expression(sym.command(k)) for k in range(N)) / N
