"""IWGP, a second reading: the weights scheduled by the situation (``iwgp-scheduled``).

docs/formulation.md, "A second reading: scheduled weights". The min-max reading
(:mod:`mobo.control.methods.iwgp`) lets an adversary pick the weights in the polytope
W = {w : lo_i <= w_i <= hi_i, sum_i w_i = 1}; here the situation picks them, and the
fusion is goal programming (M3) with those weights:

    min_u  sum_i w_i(t) d_i(u),    d_i(u) = max(0, g_i - b_i(u)),

with the same aspiration levels g_i and the same satisficing rule as ``iwgp`` (where every
aspiration can be met, the satisfactory command nearest the previous one), so the two
readings differ only in where the weights come from. The weights of cycle t:

1. **rule**: each behaviour with an urgency u_i (``Behaviour.urgency``: clearance the
   proximity 1 - D_near / L, heading |theta_target| / pi) asks for
   y_i = a_i + (b_i - a_i) min(1, k_i u_i), where [a_i, b_i] is the range w_i can take in W
   (a_i = max(lo_i, 1 - sum_{j != i} hi_j), b_i = min(hi_i, 1 - sum_{j != i} lo_j)) and k_i
   a gain; the behaviours without an urgency (forward) share the rest 1 - sum y_i in
   proportion to their ranges' widths;
2. **projection**: w*(t) is the Euclidean projection of y onto W (:func:`project_weights`,
   exact: the sum of the clipped coordinates is piecewise linear in the shift);
3. **filter**: w(t) = w(t-1) + alpha (w*(t) - w(t-1)), alpha = 1 - exp(-T / tau) (T the
   control period, tau the time constant; tau = 0 is no filter); the first cycle after
   ``reset`` starts at w*(t). A convex combination of points of W stays in W.

The filter's state lives in the method instance (one per engine of a controller, so under
behaviour faults each set of survivors keeps its own); ``Controller.reset`` clears it through
``Engine.reset`` -> :meth:`ScheduledIWGP.reset`. A cycle is recognised by its situation's
observation arrays (``points`` and ``goal``, fresh arrays every ``Controller.step``; the
receding-horizon planner's reference situation, a ``dataclasses.replace`` copy with another
previous command, shares them): the first call of the cycle advances the filter, every other
call of the cycle (coarse grid, back end, polish, realised weights) reads the same weights.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import casadi as ca
import numpy as np

from mobo.control.behaviours.base import Behaviour
from mobo.control.methods.base import METHODS, Method, NLPResult, Program, Run, lexmin
from mobo.control.methods.goal import TIE_EPS
from mobo.control.methods.iwgp import SATISFIED_TOL, Satisficing
from mobo.control.situation import Candidates, Situation, SymbolicCandidate
from mobo.exceptions import ConfigError
from mobo.types import positive

#: Default time constant tau of the weights' first-order filter [s]. With the paper's
#: intervals the widest range of a weight in W is 0.5 (clearance), so with T = 0.05 s a
#: cycle moves a weight by at most 0.5 (1 - exp(-T / tau)) = 0.091 < 0.1.
DEFAULT_TIME_CONSTANT = 0.25
#: Default gain k_i of every urgency (1: the full range at urgency 1).
DEFAULT_GAIN = 1.0


def weight_ranges(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The range [a_i, b_i] each weight takes over W = {lo <= w <= hi, sum w = 1}.

    Args:
        lo: lower bounds (n,), sum(lo) <= 1.
        hi: upper bounds (n,), sum(hi) >= 1.

    Returns:
        (a, b), each (n,): a_i = max(lo_i, 1 - sum_{j != i} hi_j), b_i = min(hi_i,
        1 - sum_{j != i} lo_j).
    """
    a = np.maximum(lo, 1.0 - (hi.sum() - hi))
    b = np.minimum(hi, 1.0 - (lo.sum() - lo))
    return a, b


def project_weights(y: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Euclidean projection of y onto W = {lo <= w <= hi, sum w = 1}, exactly.

    The projection is clip(y - lam, lo, hi) with the shift lam at which the clipped sum is
    1; that sum is non-increasing and piecewise linear in lam with breakpoints y - hi and
    y - lo, so lam is found on the segment where it crosses 1 and solved for linearly.

    Args:
        y: point (n,).
        lo: lower bounds (n,).
        hi: upper bounds (n,), with sum(lo) <= 1 <= sum(hi).

    Returns:
        The nearest point of W (n,).

    Raises:
        ConfigError: W is empty, or y is not finite.
    """
    y = np.asarray(y, float)
    if lo.sum() > 1.0 + 1e-12 or hi.sum() < 1.0 - 1e-12:
        raise ConfigError("intervals", "the weight polytope is empty: need sum(lo) <= 1 <= "
                                       "sum(hi)")
    if not np.isfinite(y).all():
        raise ConfigError("weights", f"the scheduled weights must be finite, got {y}")
    knots = np.unique(np.concatenate([y - hi, y - lo]))
    sums = np.array([np.clip(y - lam, lo, hi).sum() for lam in knots])
    k = int(np.flatnonzero(sums >= 1.0)[-1]) if (sums >= 1.0).any() else 0
    if k == knots.size - 1 or sums[k] == sums[k + 1]:
        lam = float(knots[k])
    else:  # linear on [knots[k], knots[k + 1]]: sums[k] >= 1 > sums[k + 1]
        lam = float(knots[k] + (sums[k] - 1.0) * (knots[k + 1] - knots[k])
                    / (sums[k] - sums[k + 1]))
    return np.clip(y - lam, lo, hi)


class ScheduledIWGP(Satisficing, Method):
    """Goal programming with weights scheduled by the situation inside the intervals.

    Args:
        behaviours: behaviours with their weight intervals, aspiration levels and urgencies.
        satisfice: the satisficing rule, as in ``iwgp`` (default True); without it, the
            goal-programming tie-break 1e-4 sum_i w_i b_i among commands of equal deviation.
        time_constant: tau of the weights' first-order filter [s] (default
            :data:`DEFAULT_TIME_CONSTANT`; 0: no filter).
        gains: behaviour name -> gain k_i of its urgency (default :data:`DEFAULT_GAIN`
            for each behaviour with an urgency).

    Raises:
        ConfigError: an empty polytope, a negative or non-finite time constant or gain,
            or a gain for a behaviour that is not there.

    """

    #: an identifier (CasADi builds function names from it); registered as "iwgp-scheduled"
    name = "iwgp_scheduled"

    def __init__(self, behaviours: Sequence[Behaviour], satisfice: bool = True,
                 time_constant: float = DEFAULT_TIME_CONSTANT,
                 gains: Mapping[str, float] | None = None) -> None:
        super().__init__(behaviours)
        if self.lo.sum() > 1 + 1e-12 or self.hi.sum() < 1 - 1e-12:
            raise ConfigError("intervals",
                              "the weight polytope is empty: need sum(lo) <= 1 <= sum(hi)")
        self.satisfice = bool(satisfice)
        self.time_constant = positive("time_constant", time_constant, allow_zero=True)
        self.gains = _check_gains(gains, [b.name for b in self.behaviours])
        self.a, self.b = weight_ranges(self.lo, self.hi)
        #: the weights before any situation: the behaviours' fixed weights, projected on W
        self._initial = project_weights(self.w, self.lo, self.hi)
        self.reset()

    def key(self) -> tuple[Any, ...]:
        """Include the satisficing flag, the time constant and the gains."""
        return super().key() + (self.satisfice, self.time_constant,
                                tuple(sorted(self.gains.items())))

    # ---- the schedule -------------------------------------------------------------------
    def reset(self) -> None:
        """Forget the filter's state: the next cycle starts at its own target."""
        self._cycle: tuple[np.ndarray, np.ndarray] | None = None
        self._current = self._initial

    def target(self, situation: Situation) -> np.ndarray:
        """The unfiltered weights w* of a situation: the rule projected onto W (n,)."""
        y = np.empty(self.n)
        rest = []
        for i, beh in enumerate(self.behaviours):
            u = beh.urgency(situation)
            if u is None:
                rest.append(i)
                continue
            u = float(u)
            if not math.isfinite(u):
                raise ConfigError(f"{beh.name}.urgency", f"must be finite, got {u}")
            share = min(1.0, self.gains.get(beh.name, DEFAULT_GAIN) * min(max(u, 0.0), 1.0))
            y[i] = self.a[i] + (self.b[i] - self.a[i]) * share
        if rest:
            width = self.b[rest] - self.a[rest]
            frac = width / width.sum() if width.sum() > 0 else np.full(len(rest), 1 / len(rest))
            left = 1.0 - float(np.delete(y, rest).sum())
            y[rest] = left * frac
        return project_weights(y, self.lo, self.hi)

    def alpha(self, situation: Situation) -> float:
        """The filter's gain per cycle, 1 - exp(-T / tau) (1 without a filter)."""
        if self.time_constant == 0.0:
            return 1.0
        return 1.0 - math.exp(-situation.spec.period / self.time_constant)

    def cycle_weights(self, situation: Situation) -> np.ndarray:
        """The filtered weights of this cycle (n,); the first call of a cycle advances them."""
        c = self._cycle
        if c is not None and c[0] is situation.points and c[1] is situation.goal:
            return self._current
        target = self.target(situation)
        if c is None:
            w = target
        else:
            w = self._current + self.alpha(situation) * (target - self._current)
        self._cycle = (situation.points, situation.goal)
        self._current = w
        return w

    # ---- exact face ---------------------------------------------------------------------
    def deviations(self, scores: np.ndarray) -> np.ndarray:
        """d_i = max(0, g_i - b_i), shape (K, n)."""
        return np.maximum(0.0, self.g - scores)

    def loss(self, scores: np.ndarray) -> np.ndarray:
        """Weighted deviation under the current cycle's weights (K,).

        Without the satisficing rule the goal-programming tie-break is subtracted.
        """
        w = self._current
        out = self.deviations(scores) @ w
        if not self.satisfice:
            out -= TIE_EPS * (scores @ w)
        return out

    def select(self, scores: np.ndarray, ok: np.ndarray, cands: Candidates) -> int:
        """Min weighted deviation; with satisficing, the nearest previous satisfactory one.

        Satisfactory: every aspiration met (each d_i <= 1e-6), as in ``iwgp``, whatever the
        weights (a zero weight does not make its behaviour's miss satisfactory). Where an
        admissible command is satisfactory, the nearest of them to the previous command;
        otherwise the least weighted deviation (ties: the nearest previous).
        """
        self.cycle_weights(cands.situation)
        idx = np.flatnonzero(ok)
        if idx.size == 0:
            return -1
        sub = scores if idx.size == ok.size else scores[idx]
        loss = self.loss(sub)
        if self.satisfice:
            met = self.deviations(sub).max(axis=1, initial=0.0) <= SATISFIED_TOL
            if met.any():
                loss = np.where(met, 0.0, np.inf)
        tb = self.tiebreak
        return int(idx[lexmin(np.round(loss, 12), lambda: tb(scores, cands)[idx])])

    def weights(self, scores: np.ndarray, situation: Situation) -> np.ndarray:
        """The scheduled weights of this cycle (the same for every command)."""
        return self.cycle_weights(situation).copy()

    # ---- NLP face -----------------------------------------------------------------------
    def programs(self, b: list[Any], sym: SymbolicCandidate) -> dict[str, Program]:
        """``main`` (goal programming, the weights as parameters) and ``satisfice``."""
        n = self.n
        d = ca.SX.sym("d", n)
        w = ca.SX.sym("w", n)
        f = ca.dot(w, d)
        if not self.satisfice:
            f = f - TIE_EPS * sum(w[i] * b[i] for i in range(n))
        main = Program(
            f=f, x=d, lbx=[0.0] * n, ubx=[ca.inf] * n,
            g=[d[i] + b[i] for i in range(n)], lbg=list(self.g), ubg=[ca.inf] * n, p=w,
            x0=lambda s: np.maximum(0.0, self.g - s),
        )
        spec = sym.spec
        near = (((sym.v - sym.params["prev.v"]) / spec.v_max) ** 2
                + ((sym.omega - sym.params["prev.omega"]) / spec.omega_max) ** 2)
        return {"main": main, "satisfice": Program(
            f=near, g=list(b), lbg=list(self.g), ubg=[ca.inf] * n,
        )}

    def solve(self, run: Run, warm: tuple[float, float], situation: Situation) -> NLPResult:
        """Goal programming at this cycle's weights, then (satisficing) the nearest previous.

        Where every aspiration can be met (optimal value <= 1e-4), the satisfactory command
        nearest the previous one, as in ``iwgp``.
        """
        res = run("main", warm, self.cycle_weights(situation))
        if self.satisfice and res.success and res.f <= 1e-4:
            res2 = run("satisfice", (res.v, res.omega), None)
            if res2.success:
                return res2
        return res


def _check_gains(gains: Mapping[str, float] | None, names: list[str]) -> dict[str, float]:
    """The gains as name -> float >= 0, every name a behaviour's; ConfigError otherwise."""
    if gains is None:
        return {}
    if not isinstance(gains, Mapping):
        raise ConfigError("gains", f"must be a table of behaviour name -> gain, got {gains!r}")
    out = {}
    for name, k in gains.items():
        if name not in names:
            raise ConfigError(f"gains.{name}", f"no behaviour {name!r}; behaviours: "
                                               f"{', '.join(names)}")
        out[str(name)] = positive(f"gains.{name}", k, allow_zero=True)
    return out


METHODS.add("iwgp-scheduled", ScheduledIWGP)
