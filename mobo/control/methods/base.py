"""The decision-method contract (docs/formulation.md, section 4).

A method fuses n behaviour scores. It has two faces that must agree:

- exact: :meth:`Method.select` picks a candidate from a batch of exactly scored
  commands (the grid back end), and :meth:`Method.gap` compares two score vectors
  under the method's objective;
- NLP: :meth:`Method.programs` writes the method as one or more CasADi NLPs and
  :meth:`Method.solve` runs them in sequence through a ``run`` callback supplied
  by the back end.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mobo.control.behaviours.base import Behaviour
from mobo.control.situation import Candidates, Situation, SymbolicCandidate
from mobo.registry import Registry
from mobo.types import Status


@dataclass
class Program:
    """One NLP of a method, on top of the shared (v, omega, free) variables.

    Attributes:
        f: objective to minimise (SX scalar).
        x: extra decision variables (SX column, may be empty).
        lbx: lower bounds of ``x``.
        ubx: upper bounds of ``x``.
        g: extra constraints (list of SX scalars).
        lbg: lower bounds of ``g``.
        ubg: upper bounds of ``g``.
        p: extra parameters (SX column, may be empty) set per call.
        x0: function (score vector at the warm start (n,)) -> initial guess of ``x``.

    """

    f: Any
    x: Any = None
    lbx: Sequence[float] = ()
    ubx: Sequence[float] = ()
    g: list[Any] = field(default_factory=list)
    lbg: Sequence[float] = ()
    ubg: Sequence[float] = ()
    p: Any = None
    x0: Callable[[np.ndarray], np.ndarray] | None = None


@dataclass
class NLPResult:
    """What a back end's ``run`` returns for one program."""

    v: float
    omega: float
    f: float
    success: bool
    b: np.ndarray  # surrogate behaviour values at the solution (n,)
    iterations: int = 0
    lam_g: np.ndarray | None = None  # multipliers of the program's extra constraints
    x: np.ndarray | None = None  # the program's extra variables
    status: str = ""  # solver return status
    converged: bool = True  # the solver reported convergence (success: x is usable)


Run = Callable[[str, tuple[float, float], np.ndarray | None], NLPResult]


def lexmin(primary: np.ndarray, secondary: Callable[[], np.ndarray]) -> int:
    """Position of the lexicographic minimum of (primary, secondary), the first among equals.

    The same index as ``np.lexsort((secondary(), primary))[0]`` without sorting: the
    minima of ``primary``, then the first minimum of ``secondary`` among them.
    ``secondary`` is only called when ``primary`` has a tie at its minimum. Where NaN
    makes ``min`` and the sort disagree, it falls back to ``np.lexsort``.

    Args:
        primary: (K,) first key, K >= 1.
        secondary: returns the (K,) second key.

    Returns:
        An index into the keys.
    """
    m = primary.min()
    if m != m:  # a NaN: lexsort orders NaN last, min returns it
        return int(np.lexsort((secondary(), primary))[0])
    tie = np.flatnonzero(primary == m)
    if tie.size == 1:
        return int(tie[0])
    sec = secondary()
    if tie.size < sec.size:
        sec = sec[tie]
    j = int(sec.argmin())
    if sec[j] != sec[j]:  # a NaN among the ties (argmin returns the first NaN)
        return int(np.lexsort((secondary(), primary))[0])
    return int(tie[j])


class Method(ABC):
    """Base class of a decision method over any number of behaviours."""

    name = "method"

    def __init__(self, behaviours: Sequence[Behaviour]) -> None:
        self.behaviours = list(behaviours)
        self.lo = np.array([b.interval[0] for b in self.behaviours])
        self.hi = np.array([b.interval[1] for b in self.behaviours])
        self.w = np.array([b.weight for b in self.behaviours])
        self.g = np.array([b.aspiration for b in self.behaviours])

    @property
    def n(self) -> int:
        """Number of behaviours."""
        return len(self.behaviours)

    def key(self) -> tuple[Any, ...]:
        """Hashable description of everything that changes the NLPs."""
        return (self.name, tuple(b.key() for b in self.behaviours))

    # ---- exact face -------------------------------------------------------------------------
    @abstractmethod
    def loss(self, scores: np.ndarray) -> np.ndarray:
        """Exact scalar objective to minimise, shape (K,), from scores (K, n)."""

    def tiebreak(self, scores: np.ndarray, cands: Candidates) -> np.ndarray:
        """Secondary key among equal losses (lower first); default: nearest previous command."""
        s = cands.situation
        return (((cands.v - s.v_prev) / s.spec.v_max) ** 2
                + ((cands.omega - s.omega_prev) / s.spec.omega_max) ** 2)

    def select(self, scores: np.ndarray, ok: np.ndarray, cands: Candidates) -> int:
        """Index of the best admissible candidate (``ok`` mask); -1 if none is admissible."""
        idx = np.flatnonzero(ok)
        if idx.size == 0:
            return -1
        every = idx.size == ok.size  # all admissible: scores[idx] would be a copy of scores
        loss = np.round(self.loss(scores if every else scores[idx]), 12)
        tb = self.tiebreak
        return int(idx[lexmin(loss, lambda: tb(scores, cands) if every
                              else tb(scores, cands)[idx])])

    @property
    def may_keep_previous(self) -> bool:
        """Whether :meth:`keeps_previous` can ever say yes (the controller then checks it first).

        True for any method that overrides :meth:`keeps_previous`; such a method may narrow
        it further (IWGP: only with the satisficing rule).
        """
        return type(self).keeps_previous is not Method.keeps_previous

    def keeps_previous(self, scores_prev: np.ndarray, admissible_prev: bool) -> bool:
        """Whether the previous command (clipped to the window) is already this method's answer.

        Only satisficing methods say yes (when it meets every aspiration level):
        the controller then skips the solve, which is exact, not an approximation.
        """
        return False

    def status(self, scores: np.ndarray) -> Status:
        """The status of an accepted command with these exact scores (n,), in this method's terms.

        ``Status.OK`` by default; a satisficing method says ``Status.SATISFICED`` when the
        command meets every aspiration level (IWGP). The controller asks it for every command
        the decision accepted (status ``"ok"``), never for a fallback or a safe action.
        """
        return Status.OK

    def gap(self, s_cmd: np.ndarray, s_ref: np.ndarray) -> float:
        """How much worse the command's scores are than the reference's (0 if no worse)."""
        return float(self.loss(s_cmd[None])[0] - self.loss(s_ref[None])[0])

    def weights(self, scores: np.ndarray, situation: Situation) -> np.ndarray:
        """Realised weights at the chosen command (n,); fixed weights by default."""
        return self.w.copy()

    def reset(self) -> None:  # noqa: B027 - optional hook, a no-op by default
        """Forget what the method keeps across cycles (new episode); stateless by default.

        ``Controller.reset`` calls it through :meth:`mobo.control.engine.Engine.reset`.
        """

    # ---- NLP face ---------------------------------------------------------------------------
    @abstractmethod
    def programs(self, b: list[Any], sym: SymbolicCandidate) -> dict[str, Program]:
        """The method's NLPs over the behaviour expressions ``b`` (list of SX).

        ``sym`` gives the shared decision variables and parameters (``sym.params``
        holds ``"prev.v"`` and ``"prev.omega"``, the previous command).
        """

    def solve(self, run: Run, warm: tuple[float, float], situation: Situation) -> NLPResult:
        """Run the programs in sequence; default: the single program ``"main"``."""
        return run("main", warm, None)


#: Registry of decision methods by name.
METHODS: Registry = Registry("method")
