"""The snake's gait layer: (v, omega) <-> serpenoid frequency and offset (f, gamma).

The calibrated model (docs/plants.md) of the gait-averaged motion of the snake plant is::

    v     = k_v * f * exp(-(gamma / gamma_0)^2)        [m/s]
    omega = k_w * f * gamma                           [rad/s]

for the serpenoid ``phi_i(t) = alpha sin(2 pi f t - i delta) + gamma`` with a fixed
amplitude ``alpha`` and phase lag ``delta``. :meth:`GaitModel.invert` turns a command
into a gait; :func:`calibrate` refits ``k_v``, ``gamma_0`` and ``k_w`` from open-loop
runs of the plant. The shipped constants (:data:`SHIPPED`) come from::

    python -c "from mobo.plants.gait import main; main()"
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from mobo.exceptions import ConfigError


@dataclass(frozen=True)
class GaitModel:
    """Calibrated serpenoid gait model and its limits.

    Args:
        k_v: forward distance per gait cycle on a straight gait [m].
        gamma_0: offset scale of the speed loss with turning [rad].
        k_w: turn rate per (Hz rad) of ``f * gamma`` [rad/s / (Hz rad)].
        f_max: largest gait frequency [Hz].
        gamma_max: largest |gamma| [rad] (sets the tightest turn).
        alpha: serpenoid amplitude [rad] the constants were fitted for.
        delta: phase lag between consecutive joints [rad].

    """

    k_v: float = 0.3023
    gamma_0: float = 0.3213
    k_w: float = 2.1944
    f_max: float = 0.9
    gamma_max: float = 0.35
    alpha: float = 0.3
    delta: float = 0.7

    def __post_init__(self) -> None:
        for name in ("k_v", "gamma_0", "k_w", "f_max", "gamma_max", "alpha"):
            x = getattr(self, name)
            if not (isinstance(x, int | float) and math.isfinite(x) and x > 0):
                raise ConfigError(name, f"must be a finite number > 0, got {x!r}")

    # -- forward model ----------------------------------------------------------------
    def predict(self, f: float, gamma: float) -> tuple[float, float]:
        """Gait-averaged (v [m/s], omega [rad/s]) of the gait (f [Hz], gamma [rad])."""
        return (self.k_v * f * math.exp(-((gamma / self.gamma_0) ** 2)), self.k_w * f * gamma)

    @property
    def v_max(self) -> float:
        """Top speed [m/s] (straight gait at ``f_max``)."""
        return self.k_v * self.f_max

    @property
    def omega_max(self) -> float:
        """Largest turn rate [rad/s]: ``k_w f_max gamma_max``."""
        return self.k_w * self.f_max * self.gamma_max

    @property
    def min_turn_radius(self) -> float:
        """Tightest turn radius v/omega [m], reached at ``gamma_max``."""
        g = self.gamma_max
        return self.k_v * math.exp(-((g / self.gamma_0) ** 2)) / (self.k_w * g)

    def _ratio(self, gamma: float) -> float:
        """Omega / v at offset ``gamma`` [1/m] (independent of f)."""
        return self.k_w * gamma * math.exp((gamma / self.gamma_0) ** 2) / self.k_v

    # -- inverse ----------------------------------------------------------------------
    def invert(self, v: float, omega: float, priority: str = "turn") -> tuple[float, float]:
        """Gait (f [Hz], gamma [rad]) realising the command (v [m/s], omega [rad/s]).

        Speeds are clipped to [0, v_max] and turn rates to [-omega_max, omega_max].
        A turn tighter than :attr:`min_turn_radius` (including turning on the spot,
        which a snake cannot do) uses ``gamma_max``; with ``priority="turn"`` the
        frequency gives the commanded turn rate and the speed becomes
        ``|omega| * min_turn_radius`` (faster than commanded), with ``priority="speed"``
        it gives the commanded speed and the turn rate becomes ``v / min_turn_radius``
        (a command to stop stops). Frequencies are clipped to [0, f_max].

        Raises:
            ConfigError: ``priority`` is not ``"turn"`` or ``"speed"``.
        """
        if priority not in ("turn", "speed"):
            raise ConfigError("priority", f"must be 'turn' or 'speed', got {priority!r}")
        v = min(max(float(v), 0.0), self.v_max) if math.isfinite(v) else 0.0
        w = float(omega) if math.isfinite(omega) else 0.0
        w = min(max(w, -self.omega_max), self.omega_max)
        aw = abs(w)
        if aw < 1e-9:
            return (min(v / self.k_v, self.f_max), 0.0)
        if v <= 0.0 or aw / v >= self._ratio(self.gamma_max):
            g = self.gamma_max
            if priority == "speed":
                f = v / (self.k_v * math.exp(-((g / self.gamma_0) ** 2)))
                return (min(f, self.f_max), math.copysign(g, w))
        else:
            target = aw / v
            lo, hi = 0.0, self.gamma_max
            for _ in range(40):  # bisection on the monotone omega/v ratio
                mid = 0.5 * (lo + hi)
                if self._ratio(mid) < target:
                    lo = mid
                else:
                    hi = mid
            g = 0.5 * (lo + hi)
        f = min(aw / (self.k_w * g), self.f_max)
        return (f, math.copysign(g, w))


#: The constants shipped with mobo, fitted by :func:`main` (see the module docstring)
#: (default snake: 10 x 0.10 m links, viscous friction, alpha 0.3 rad, delta 0.7 rad).
SHIPPED = GaitModel()


@dataclass(frozen=True)
class Calibration:
    """Result of :func:`calibrate`: the fitted model and the measured grid."""

    model: GaitModel
    f: np.ndarray
    gamma: np.ndarray
    v: np.ndarray
    omega: np.ndarray
    rms_v: float
    rms_omega: float


def measure(plant: Any, f: float, gamma: float, settle: float = 3.0, duration: float = 4.0,
            dt: float = 1 / 200) -> tuple[float, float]:
    """Run ``plant`` open loop on the gait (f, gamma); return its mean (v, omega).

    The mean is taken over a whole number of gait cycles after ``settle`` seconds:
    CoM displacement along the mean heading, and heading change, per second.
    """
    plant.set_gait(f, gamma)
    space = plant.space
    for _ in range(round(settle / dt)):
        plant.substep(dt)
        space.step(dt)
    cycles = max(1, round(duration * f)) if f > 0 else 1
    n = round((cycles / f if f > 0 else duration) / dt)
    x0, y0, th0 = plant.pose()
    for _ in range(n):
        plant.substep(dt)
        space.step(dt)
    x1, y1, th1 = plant.pose()
    t = n * dt
    thm = 0.5 * (th0 + th1)
    return (((x1 - x0) * math.cos(thm) + (y1 - y0) * math.sin(thm)) / t, (th1 - th0) / t)


def calibrate(make_plant: Callable[[], Any] | None = None,
              f_grid: Sequence[float] = (0.45, 0.9),
              gamma_grid: Sequence[float] = (0.0, 0.12, 0.24, 0.35),
              settle: float = 3.0, duration: float = 4.0, dt: float = 1 / 200,
              base: GaitModel | None = None) -> Calibration:
    """Refit ``k_v``, ``gamma_0`` and ``k_w`` from open-loop runs of the snake.

    Each (f, gamma) of the grid runs on a fresh plant (``make_plant()``, default: the
    default snake in an empty space). Both fits are linear least squares:
    ``omega = k_w (f gamma)`` through the origin, and
    ``log(v / f) = log k_v - gamma^2 / gamma_0^2``.

    Args:
        make_plant: factory of a fresh plant with ``set_gait(f, gamma)``.
        f_grid: frequencies [Hz].
        gamma_grid: offsets [rad] (non-negative; the model is odd in gamma).
        settle: time to reach the periodic regime [s].
        duration: measuring time [s] (rounded to whole cycles).
        dt: physics substep [s].
        base: model whose limits and gait shape are kept (default :data:`SHIPPED`).

    Returns:
        The :class:`Calibration` (model, grid, measurements, rms residuals).

    """
    base = SHIPPED if base is None else base
    if make_plant is None:
        import pymunk

        from mobo.plants.snake import SnakePlant

        def make_plant() -> Any:
            return SnakePlant(pymunk.Space(), (0.0, 0.0, 0.0), gait=base)

    fs, gs, vs, ws = [], [], [], []
    for f in f_grid:
        for g in gamma_grid:
            v, w = measure(make_plant(), f, g, settle, duration, dt)
            fs.append(f)
            gs.append(g)
            vs.append(v)
            ws.append(w)
    f_a, g_a, v_a, w_a = (np.asarray(a, dtype=float) for a in (fs, gs, vs, ws))
    x = f_a * g_a
    k_w = float(x @ w_a / (x @ x)) if x @ x > 0 else base.k_w
    ok = v_a > 1e-3
    if ok.sum() < 2 or np.ptp(g_a[ok]) == 0:
        raise ConfigError("gamma_grid", "needs at least two offsets with forward motion")
    a_mat = np.column_stack((np.ones(ok.sum()), -(g_a[ok] ** 2)))
    coef, *_ = np.linalg.lstsq(a_mat, np.log(v_a[ok] / f_a[ok]), rcond=None)
    k_v = float(math.exp(coef[0]))
    gamma_0 = float(1.0 / math.sqrt(coef[1])) if coef[1] > 0 else 10.0
    model = replace(base, k_v=k_v, gamma_0=gamma_0, k_w=k_w)
    pred = np.array([model.predict(f, g) for f, g in zip(f_a, g_a, strict=True)])
    return Calibration(
        model=model, f=f_a, gamma=g_a, v=v_a, omega=w_a,
        rms_v=float(np.sqrt(np.mean((pred[:, 0] - v_a) ** 2))),
        rms_omega=float(np.sqrt(np.mean((pred[:, 1] - w_a) ** 2))),
    )


def main() -> None:
    """Print the calibration of the default snake (the source of :data:`SHIPPED`)."""
    cal = calibrate()
    m = cal.model
    print("  f [Hz]  gamma [rad]  v [m/s]  omega [rad/s]   model v  model omega")
    for f, g, v, w in zip(cal.f, cal.gamma, cal.v, cal.omega, strict=True):
        pv, pw = m.predict(f, g)
        print(f"  {f:6.2f}  {g:11.3f}  {v:7.3f}  {w:13.3f}   {pv:7.3f}  {pw:11.3f}")
    print(f"k_v = {m.k_v:.4f} m, gamma_0 = {m.gamma_0:.4f} rad, k_w = {m.k_w:.4f}")
    print(f"rms v = {cal.rms_v:.4f} m/s, rms omega = {cal.rms_omega:.4f} rad/s")
    print(f"v_max = {m.v_max:.3f} m/s, omega_max = {m.omega_max:.3f} rad/s, "
          f"min turn radius = {m.min_turn_radius:.3f} m")


if __name__ == "__main__":
    main()
