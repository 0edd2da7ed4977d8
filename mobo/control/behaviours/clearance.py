"""Avoid obstacles: b_ao = min(D, L) / L with D the exact arc distance (formulation eq. B3)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from mobo.control.behaviours.base import Behaviour
from mobo.control.situation import Candidates, Plan, Situation, SymbolicCandidate, SymbolicPlan


class Clearance(Behaviour):
    """Clearance behaviour: the free path length along the candidate's arc over the range L.

    The exact value uses :func:`mobo.control.geometry.arc_distance` over every observed
    point; the NLP uses the shared epigraph variable ``sym.free`` that is bounded
    by the smooth per-point surrogate (docs/formulation.md, section 5).
    """

    name = "clearance"

    def __init__(
        self,
        interval: tuple[float, float] = (0.0, 1.0),
        weight: float | None = 0.6,
        aspiration: float = 0.5,
        priority: int = 3,
    ) -> None:
        super().__init__(interval, weight, aspiration, priority)

    def evaluate(self, cands: Candidates) -> NDArray[np.float64]:
        """Exact min(D, L) / L."""
        L = cands.situation.sensing_range
        return np.minimum(cands.distance, L) / L

    def urgency(self, situation: Situation) -> float:
        """Proximity 1 - min(D_near, L) / L, D_near the disc's gap to the nearest point [m].

        0 with no point within L of the disc's edge, 1 when a point touches or is inside it
        (the disc's radius includes the safety margin). Every point counts, behind included.
        """
        pts = situation.points
        if pts.shape[0] == 0:
            return 0.0
        L = situation.sensing_range
        gap = float(np.sqrt(np.einsum("ij,ij->i", pts, pts).min())) - situation.spec.radius
        return 1.0 - min(max(gap, 0.0), L) / L

    def expression(self, sym: SymbolicCandidate) -> Any:
        """The surrogate free fraction (an NLP variable bounded by the per-point surrogates)."""
        return sym.free

    def evaluate_plan(self, plan: Plan) -> NDArray[np.float64]:
        """Exact min(F, L) / L with F the free path length along the predicted path."""
        L = plan.situation.sensing_range
        return np.minimum(plan.free, L) / L

    def plan_expression(self, sym: SymbolicPlan) -> Any:
        """The path clearance's epigraph variable (bounded per stage and point in the NLP)."""
        return sym.free
