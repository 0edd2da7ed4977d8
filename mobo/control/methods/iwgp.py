"""Interval-weighted goal programming, robust (min-max) form (formulation eq. M4).

The weights are decision variables in the polytope
W = {w : lo_i <= w_i <= hi_i, sum_i w_i = 1} (paper: [0, 0.1] x [0, 0.4] x [0, 1]).
The literal max over (u, w) of sum_i w_i b_i(u) is degenerate (see
docs/formulation.md, section 4.4), so the reference formulation chooses u to be
satisfactory under every admissible weighting:

    min_u  max_{w in W}  sum_i w_i d_i(u),   d_i(u) = max(0, g_i - b_i(u)),

written as one NLP through the LP dual of the inner maximisation:

    min  mu + sum_i hi_i a_i - sum_i lo_i c_i
    s.t. mu + a_i - c_i >= d_i,  d_i + b_i(u) >= g_i,  a, c, d >= 0.

Satisficing: where every aspiration level can be met (optimal value 0) the
method returns the satisfactory command nearest the previous command (a second
NLP), the paper's "most satisfactory, not optimal" rule.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import casadi as ca
import numpy as np

from mobo.control.behaviours.base import Behaviour
from mobo.control.methods.base import METHODS, Method, NLPResult, Program, Run, lexmin
from mobo.control.situation import Candidates, Situation, SymbolicCandidate
from mobo.exceptions import ConfigError
from mobo.types import Status

#: Below this worst-case deviation every aspiration counts as met.
SATISFIED_TOL = 1e-6


def worst_case_weights(keys: np.ndarray, lo: Sequence[float] | np.ndarray,
                       hi: Sequence[float] | np.ndarray) -> np.ndarray:
    """Maximiser of sum_i w_i keys_i over W = {lo <= w <= hi, sum w = 1} (greedy water-filling).

    Ties (equal keys) share their mass in proportion to their free capacity, so
    the result is unique and symmetric.

    Args:
        keys: (n,) values to weight.
        lo: lower weight bounds (n,) (an array or a list of floats).
        hi: upper weight bounds (n,).

    Returns:
        Weights (n,) in W.

    """
    # plain Python floats: n is the number of behaviours (3), numpy calls would dominate
    kr = np.round(np.asarray(keys, float), 12).tolist()
    lo_l = [float(x) for x in lo]
    cap = [float(h) - float(x) for h, x in zip(hi, lo, strict=True)]
    w = list(lo_l)
    rem = 1.0 - sum(lo_l) if len(lo_l) < 8 else 1.0 - float(np.sum(lo))
    for val in sorted(set(kr), reverse=True):
        if rem <= 1e-15:
            break
        grp = [i for i, k in enumerate(kr) if k == val]
        c = sum(cap[i] for i in grp) if len(grp) < 8 else float(np.sum([cap[i] for i in grp]))
        if c <= 0:
            continue
        take = min(rem, c)
        for i in grp:
            w[i] += take * cap[i] / c
        rem -= take
    return np.array(w)


def worst_case_value(d: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """max_{w in W} sum_i w_i d_i for each row of d (K, n), vectorised."""
    order = np.argsort(-d, axis=1)
    ds = np.take_along_axis(d, order, axis=1)
    cap = (hi - lo)[order]
    rem = 1.0 - lo.sum()
    before = np.cumsum(cap, axis=1) - cap
    alloc = np.clip(rem - before, 0.0, cap)
    return d @ lo + (alloc * ds).sum(axis=1)


def row_max(a: np.ndarray) -> np.ndarray:
    """``a.max(axis=1)`` of a (K, m) array with few columns: m - 1 column-wise maxima.

    The same values (a maximum is exact; NaN propagates), up to the sign of a zero that
    ties with another zero, several times faster than numpy's short-row reduction.
    """
    if a.ndim != 2 or a.shape[1] == 0 or a.shape[1] > ROW_MAX_COLUMNS:
        return a.max(axis=1)
    out = a[:, 0].copy()
    for j in range(1, a.shape[1]):
        np.maximum(out, a[:, j], out=out)
    return out


#: Widest array :func:`row_max` reduces column by column (beyond, numpy's reduction).
ROW_MAX_COLUMNS = 16


def polytope_vertices(lo: np.ndarray, hi: np.ndarray) -> np.ndarray | None:
    """Vertices (m, n) of W = {lo <= w <= hi, sum w = 1}; ``None`` for n > 10 (too many).

    A vertex has every coordinate but one at a bound; the free one is fixed by the sum.
    """
    n = len(lo)
    if n > 10:
        return None
    out = []
    for free in range(n):
        others = [i for i in range(n) if i != free]
        for bits in range(2 ** (n - 1)):
            w = np.empty(n)
            for j, i in enumerate(others):
                w[i] = hi[i] if (bits >> j) & 1 else lo[i]
            w[free] = 1.0 - sum(w[i] for i in others)
            if lo[free] - 1e-12 <= w[free] <= hi[free] + 1e-12:
                w[free] = min(max(w[free], lo[free]), hi[free])
                out.append(w)
    return np.unique(np.array(out), axis=0) if out else None


class Satisficing:
    """The satisficing rule of IWGP's readings (the one home of it).

    With ``satisfice`` on, the previous command is kept while it meets every aspiration level
    ``g`` (and is admissible), and a command meeting every level has status ``satisficed``.
    Mixed in before :class:`~mobo.control.methods.base.Method` by :class:`IWGP` and
    :class:`~mobo.control.methods.scheduled.ScheduledIWGP`.
    """

    satisfice: bool
    g: np.ndarray

    @property
    def may_keep_previous(self) -> bool:
        """True with the satisficing rule."""
        return self.satisfice

    def keeps_previous(self, scores_prev: np.ndarray, admissible_prev: bool) -> bool:
        """The previous command is the nearest satisfactory one if it meets every aspiration."""
        return self.satisfice and admissible_prev and bool((scores_prev >= self.g).all())

    def status(self, scores: np.ndarray) -> Status:
        """``SATISFICED`` with the satisficing rule when every aspiration is met (to 1e-9)."""
        if self.satisfice and bool((scores >= self.g - 1e-9).all()):
            return Status.SATISFICED
        return Status.OK


class IWGP(Satisficing, Method):
    """Robust interval-weighted goal programming with the satisficing rule.

    Args:
        behaviours: behaviours with their weight intervals and aspiration levels.
        satisfice: apply the satisficing rule (default True).

    """

    name = "iwgp"

    def __init__(self, behaviours: Sequence[Behaviour], satisfice: bool = True) -> None:
        super().__init__(behaviours)
        if self.lo.sum() > 1 + 1e-12 or self.hi.sum() < 1 - 1e-12:
            raise ConfigError("intervals",
                              "the weight polytope is empty: need sum(lo) <= 1 <= sum(hi)")
        self.satisfice = bool(satisfice)
        # the inner max of a linear function over W is attained at a vertex: one small
        # matrix product instead of the sort-based water-filling (same value to 1e-16)
        self._vertices = polytope_vertices(self.lo, self.hi)
        # the bounds as Python floats for worst_case_weights (its arithmetic is in floats)
        self._lo_list, self._hi_list = self.lo.tolist(), self.hi.tolist()

    def key(self) -> tuple[Any, ...]:
        """Include the satisficing flag."""
        return super().key() + (self.satisfice,)

    def deviations(self, scores: np.ndarray) -> np.ndarray:
        """d_i = max(0, g_i - b_i), shape (K, n)."""
        d = self.g - scores
        return np.maximum(0.0, d, out=d)

    def loss(self, scores: np.ndarray) -> np.ndarray:
        """Worst-case weighted deviation over W (K,)."""
        d = self.deviations(scores)
        if self._vertices is None:
            return worst_case_value(d, self.lo, self.hi)
        return row_max(d @ self._vertices.T)

    def select(self, scores: np.ndarray, ok: np.ndarray, cands: Candidates) -> int:
        """Min worst case; among satisfactory commands (loss 0) the nearest previous one."""
        idx = np.flatnonzero(ok)
        if idx.size == 0:
            return -1
        every = idx.size == ok.size  # all admissible: scores[idx] would be a copy of scores
        loss = self.loss(scores if every else scores[idx])
        if self.satisfice:
            loss[loss <= SATISFIED_TOL] = 0.0  # (loss is a fresh array)
        tb = self.tiebreak
        return int(idx[lexmin(np.round(loss, 12), lambda: tb(scores, cands) if every
                              else tb(scores, cands)[idx])])

    def weights(self, scores: np.ndarray, situation: Situation) -> np.ndarray:
        """The maximising weighting at the command; ties broken by the largest shortfall 1 - b."""
        d = self.deviations(scores[None])[0]
        keys = d + 1e-6 * (1.0 - scores)
        return worst_case_weights(keys, self._lo_list, self._hi_list)

    def programs(self, b: list[Any], sym: SymbolicCandidate) -> dict[str, Program]:
        """``minmax`` (the LP-dual epigraph) and ``satisfice`` (nearest previous command)."""
        n = self.n
        mu = ca.SX.sym("mu")
        a = ca.SX.sym("a", n)
        c = ca.SX.sym("c", n)
        d = ca.SX.sym("d", n)
        x = ca.vertcat(mu, a, c, d)
        f = mu + ca.dot(ca.DM(self.hi), a) - ca.dot(ca.DM(self.lo), c)
        g = [mu + a[i] - c[i] - d[i] for i in range(n)] + [d[i] + b[i] for i in range(n)]

        def x0(s: np.ndarray) -> np.ndarray:
            dev = np.maximum(0.0, self.g - s)
            m = float(np.max(dev)) if dev.size else 0.0
            return np.concatenate([[m], np.zeros(n), m - dev, dev])

        minmax = Program(
            f=f, x=x,
            lbx=[-ca.inf] + [0.0] * (3 * n), ubx=[ca.inf] * (1 + 3 * n),
            g=g, lbg=[0.0] * n + list(self.g), ubg=[ca.inf] * (2 * n), x0=x0,
        )
        spec = sym.spec
        near = (((sym.v - sym.params["prev.v"]) / spec.v_max) ** 2
                + ((sym.omega - sym.params["prev.omega"]) / spec.omega_max) ** 2)
        return {"minmax": minmax, "satisfice": Program(
            f=near, g=list(b), lbg=list(self.g), ubg=[ca.inf] * n,
        )}

    def solve(self, run: Run, warm: tuple[float, float], situation: Situation) -> NLPResult:
        """Min-max first; if every aspiration can be met, the satisfactory one nearest u_prev."""
        res = run("minmax", warm, None)
        if self.satisfice and res.success and res.f <= 1e-4:
            res2 = run("satisfice", (res.v, res.omega), None)
            if res2.success:
                return res2
        return res


METHODS.add("iwgp", IWGP)
