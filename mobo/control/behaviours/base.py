"""The behaviour contract (docs/formulation.md, section 2).

A behaviour scores candidate commands in [0, 1]. It knows its name, its weight
interval (used by the interval-weighted methods), its aspiration level (goal
programming), its priority (hierarchical method; larger first), how to evaluate
itself exactly on arrays of candidates (numpy) and how to write itself as a
CasADi expression for the NLP. Methods do the fusion arithmetic once for any
number of behaviours; adding a behaviour never touches a method.

For the receding horizon (``Controller(..., horizon=N)``, N > 1) a behaviour also scores
whole plans: :meth:`Behaviour.evaluate_plan` (numpy) and :meth:`Behaviour.plan_expression`
(CasADi) over a :class:`~mobo.control.situation.Plan` / ``SymbolicPlan`` (a one-step arc is a
plan of length 1). They are optional: a behaviour without them works for N = 1, and a
controller with N > 1 refuses it with a :class:`~mobo.exceptions.ConfigError` at
construction rather than scoring its plans by some silent default.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mobo.control.situation import (
    Candidates,
    Plan,
    Situation,
    SymbolicCandidate,
    SymbolicPlan,
)
from mobo.exceptions import ConfigError


class Behaviour(ABC):
    """Base class of every behaviour.

    Args:
        interval: (low, high) weight interval, 0 <= low <= high <= 1.
        weight: fixed weight for the fixed-weight methods, inside ``interval``.
        aspiration: aspiration level g in [0, 1] for goal programming / IWGP.
        priority: rank in the hierarchical method (larger is served first).

    """

    #: Unique behaviour name (key of ``Command.weights`` and ``Command.scores``).
    name: str = "behaviour"

    def __init__(
        self,
        interval: tuple[float, float] = (0.0, 1.0),
        weight: float | None = None,
        aspiration: float = 0.5,
        priority: int = 0,
    ) -> None:
        lo, hi = (float(interval[0]), float(interval[1]))
        if not (0.0 <= lo <= hi <= 1.0):
            raise ConfigError(f"{self.name}.interval",
                              f"need 0 <= low <= high <= 1, got {interval}")
        w = 0.5 * (lo + hi) if weight is None else float(weight)
        if not (lo - 1e-12 <= w <= hi + 1e-12):
            raise ConfigError(f"{self.name}.weight", f"{w} is outside the interval {interval}")
        if not (0.0 <= aspiration <= 1.0):
            raise ConfigError(f"{self.name}.aspiration", f"must be in [0, 1], got {aspiration}")
        self.interval = (lo, hi)
        self.weight = w
        self.aspiration = float(aspiration)
        self.priority = int(priority)

    @abstractmethod
    def evaluate(self, cands: Candidates) -> NDArray[np.float64]:
        """Exact score of every candidate, shape (K,), values in [0, 1]."""

    @abstractmethod
    def expression(self, sym: SymbolicCandidate) -> Any:
        """Smooth CasADi SX expression of the score for the NLP."""

    def urgency(self, situation: Situation) -> float | None:
        """How much this behaviour is at stake in this cycle, in [0, 1]; ``None``: no measure.

        Read by methods that schedule weights by the situation (``iwgp-scheduled``,
        :mod:`mobo.control.methods.scheduled`): a behaviour with a measure gets more of its
        weight range the more urgent it is; those without one share the rest. Default
        ``None``.
        """
        return None

    def parameters(self) -> dict[str, int]:
        """Per-cycle NLP parameters this behaviour needs: name -> length."""
        return {}

    def parameter_values(self, situation: Situation) -> dict[str, NDArray[np.float64]]:
        """Numeric values of :meth:`parameters` for this cycle."""
        return {}

    # ---- plans (receding horizon, N > 1; optional) ---------------------------------------
    def evaluate_plan(self, plan: Plan) -> NDArray[np.float64]:
        """Exact score of every plan, shape (K,), values in [0, 1] (mobo.control.horizon).

        Raises:
            NotImplementedError: the behaviour does not score plans (the default); a
                controller with ``horizon > 1`` refuses it at construction.

        """
        raise NotImplementedError(f"behaviour {self.name!r} does not score plans")

    def plan_expression(self, sym: SymbolicPlan) -> Any:
        """Smooth CasADi SX expression of the plan score for the plan NLP.

        Raises:
            NotImplementedError: the behaviour does not score plans (the default).

        """
        raise NotImplementedError(f"behaviour {self.name!r} does not score plans")

    def plan_parameters(self) -> dict[str, int]:
        """Per-cycle plan-NLP parameters: name -> length (default: :meth:`parameters`)."""
        return self.parameters()

    def plan_parameter_values(self, warm: Plan) -> dict[str, NDArray[np.float64]]:
        """Numeric values of :meth:`plan_parameters` around the warm-start plan ``warm`` (K = 1).

        ``warm.situation`` carries the tie-break's reference command (``v_prev``,
        ``omega_prev``); default: :meth:`parameter_values` of that situation.
        """
        return self.parameter_values(warm.situation)

    def scores_plans(self) -> bool:
        """Whether the behaviour implements :meth:`evaluate_plan` and :meth:`plan_expression`."""
        cls = type(self)
        return (cls.evaluate_plan is not Behaviour.evaluate_plan
                and cls.plan_expression is not Behaviour.plan_expression)

    def key(self) -> tuple[Any, ...]:
        """Hashable description of everything that changes the NLP (for solver caching)."""
        return (type(self).__qualname__, self.name, self.interval, self.weight, self.aspiration,
                self.priority)

    def __repr__(self) -> str:
        return (f"{type(self).__name__}(interval={self.interval}, weight={self.weight}, "
                f"aspiration={self.aspiration}, priority={self.priority})")
