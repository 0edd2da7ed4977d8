"""The dynamic window (docs/formulation.md, section 3).

The admissibility test lives in :mod:`mobo.control.safety`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from mobo.types import RobotSpec

__all__ = ["Window", "clip_scalar"]


@dataclass(frozen=True)
class Window:
    """Commands reachable within one period: v in [v_lo, v_hi], omega in [w_lo, w_hi]."""

    v_lo: float
    v_hi: float
    w_lo: float
    w_hi: float

    @classmethod
    def around(cls, spec: RobotSpec, v: float, omega: float) -> Window:
        """The window around the measured (v [m/s], omega [rad/s]), inside the absolute limits.

        Speeds span [spec.v_min, spec.v_max] (v_min = 0 for a forward-only robot).
        """
        dv = spec.accel_max * spec.period
        dw = spec.alpha_max * spec.period
        v = clip_scalar(float(v), spec.v_min, spec.v_max)
        omega = clip_scalar(float(omega), -spec.omega_max, spec.omega_max)
        return cls(
            max(spec.v_min, v - dv), min(spec.v_max, v + dv),
            max(-spec.omega_max, omega - dw), min(spec.omega_max, omega + dw),
        )

    def capped(self, v_cap: float) -> Window:
        """This window with its speeds capped at ``v_cap`` [m/s] where it can reach it.

        The cap lowers ``v_hi`` but never below ``v_lo`` (the robot cannot brake faster than
        ``accel_max``: the window then holds the slowest reachable speed). Returns ``self``
        when the cap is not binding (the same object: the window is unchanged bit for bit).
        """
        if not v_cap < self.v_hi:
            return self
        return Window(self.v_lo, max(self.v_lo, float(v_cap)), self.w_lo, self.w_hi)

    def clip(self, v: float, omega: float) -> tuple[float, float]:
        """Project a command into the window."""
        return (float(min(max(v, self.v_lo), self.v_hi)),
                float(min(max(omega, self.w_lo), self.w_hi)))

    def grid(self, nv: int, nw: int, extra_v: Sequence[float] = (),
             extra_w: Sequence[float] = ()) -> tuple[np.ndarray, np.ndarray]:
        """A regular nv x nw grid over the window, flattened (K = nv * nw), v-major.

        The same values as ``np.meshgrid(np.linspace(v_lo, v_hi, nv), np.linspace(w_lo,
        w_hi, nw), indexing="ij")``, without its per-call overhead.

        Args:
            nv: number of speeds.
            nw: number of turn rates.
            extra_v: speeds [m/s] of extra candidates appended after the grid.
            extra_w: their turn rates [rad/s] (as many as ``extra_v``).

        Returns:
            (v, omega), each of length ``nv * nw + len(extra_v)``.
        """
        vs, ws = _linspace(self.v_lo, self.v_hi, nv), _linspace(self.w_lo, self.w_hi, nw)
        n, m = nv * nw, len(extra_v)
        v, w = np.empty(n + m), np.empty(n + m)
        v[:n].reshape(nv, nw)[:] = vs[:, None]
        w[:n].reshape(nv, nw)[:] = ws
        if m:
            v[n:], w[n:] = extra_v, extra_w
        return v, w


def clip_scalar(x: float, lo: float, hi: float) -> float:
    """``float(np.clip(x, lo, hi))`` for Python floats, bit for bit, without numpy's overhead.

    numpy's scalar clip is ``min(max(x, lo), hi)`` with a NaN ``x`` passed through and ties
    (including -0.0 against 0.0) kept on ``x``; this repeats it exactly.
    """
    t = x if (x != x or x >= lo) else lo
    return t if (t != t or t <= hi) else hi


_ARANGE: dict[int, np.ndarray] = {}


def _linspace(a: float, b: float, n: int) -> np.ndarray:
    """``np.linspace(a, b, n)`` bit for bit (i * step + a, the last value exactly b)."""
    idx = _ARANGE.get(n)
    if idx is None:
        idx = _ARANGE[n] = np.arange(n, dtype=float)
    if n < 2:
        return np.full(n, float(a))
    step = (b - a) / (n - 1)
    out = idx * step + a if step != 0 else idx / (n - 1) * (b - a) + a
    out[-1] = b
    return out
