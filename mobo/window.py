"""The dynamic window and the admissibility test (docs/formulation.md, section 3)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mobo.controller import RobotSpec
from mobo.situation import Candidates


@dataclass(frozen=True)
class Window:
    """Commands reachable within one period: v in [v_lo, v_hi], omega in [w_lo, w_hi]."""

    v_lo: float
    v_hi: float
    w_lo: float
    w_hi: float

    @classmethod
    def around(cls, spec: RobotSpec, v: float, omega: float) -> Window:
        """The window around the measured (v [m/s], omega [rad/s]), inside the absolute limits."""
        dv = spec.accel_max * spec.period
        dw = spec.alpha_max * spec.period
        v = float(np.clip(v, 0.0, spec.v_max))
        omega = float(np.clip(omega, -spec.omega_max, spec.omega_max))
        return cls(
            max(0.0, v - dv), min(spec.v_max, v + dv),
            max(-spec.omega_max, omega - dw), min(spec.omega_max, omega + dw),
        )

    def clip(self, v: float, omega: float) -> tuple[float, float]:
        """Project a command into the window."""
        return (float(min(max(v, self.v_lo), self.v_hi)),
                float(min(max(omega, self.w_lo), self.w_hi)))

    def grid(self, nv: int, nw: int) -> tuple[np.ndarray, np.ndarray]:
        """A regular nv x nw grid over the window, flattened (K = nv * nw), v-major.

        The same values as ``np.meshgrid(np.linspace(v_lo, v_hi, nv), np.linspace(w_lo,
        w_hi, nw), indexing="ij")``, without its per-call overhead.
        """
        vs, ws = _linspace(self.v_lo, self.v_hi, nv), _linspace(self.w_lo, self.w_hi, nw)
        return np.repeat(vs, nw), np.tile(ws, nv)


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


def admissible(cands: Candidates) -> np.ndarray:
    """Candidates that can brake before the obstacle on their arc: v <= sqrt(2 a_brake D).

    With ``spec.min_turn_radius`` set, also the turn the robot can follow:
    |omega| <= v / min_turn_radius.

    Returns:
        Boolean mask (K,).

    """
    spec = cands.situation.spec
    ok = cands.v <= np.sqrt(2.0 * spec.a_brake * cands.distance) + 1e-12
    if spec.min_turn_radius is not None:
        # a robot that turns only while travelling (a snake): |omega| <= v / r_min
        ok &= np.abs(cands.omega) * spec.min_turn_radius <= np.maximum(cands.v, 0.0) + 1e-12
    return ok
