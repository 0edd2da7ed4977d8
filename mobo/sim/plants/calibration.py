"""Calibration of the snake's gait model from open-loop runs of the plant.

:func:`calibrate` refits ``k_v``, ``gamma_0`` and ``k_w`` of
:class:`~mobo.sim.plants.gait.GaitModel` and the reverse gait's constants (docs/plants.md);
:func:`identify_turn_lag` fits a first-order turn-rate response (and, for comparison, a
pure dead time) to steps of the commanded turn rate at several speeds;
``python -m mobo.sim.plants.calibration`` prints both for the default snake, the
source of :data:`~mobo.sim.plants.gait.SHIPPED`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import pymunk

from mobo.exceptions import ConfigError
from mobo.sim.plants.gait import SHIPPED, GaitModel
from mobo.sim.plants.snake import SnakePlant


@dataclass(frozen=True)
class Calibration:
    """Result of :func:`calibrate`: the fitted model and the measured grid.

    The arrays hold every measured gait, forward (``f > 0``) and reverse (``f < 0``);
    ``rms_v`` and ``rms_omega`` are the forward gait's residuals [m/s, rad/s],
    ``rms_v_rev`` and ``rms_omega_rev`` the reverse gait's (nan when not measured).
    """

    model: GaitModel
    f: np.ndarray
    gamma: np.ndarray
    v: np.ndarray
    omega: np.ndarray
    rms_v: float
    rms_omega: float
    rms_v_rev: float = math.nan
    rms_omega_rev: float = math.nan


def measure(plant: Any, f: float, gamma: float, settle: float = 3.0, duration: float = 4.0,
            dt: float = 1 / 200) -> tuple[float, float]:
    """Run ``plant`` open loop on the gait (f, gamma); return its mean (v, omega).

    The mean is taken over a whole number of gait cycles after ``settle`` seconds:
    CoM displacement along the mean heading, and heading change, per second. A negative
    ``f`` runs the reverse gait (``v < 0``).
    """
    plant.set_gait(f, gamma)
    space = plant.space
    for _ in range(round(settle / dt)):
        plant.substep(dt)
        space.step(dt)
    cycles = max(1, round(duration * abs(f))) if f != 0 else 1
    n = round((cycles / abs(f) if f != 0 else duration) / dt)
    x0, y0, th0 = plant.pose()
    for _ in range(n):
        plant.substep(dt)
        space.step(dt)
    x1, y1, th1 = plant.pose()
    t = n * dt
    thm = 0.5 * (th0 + th1)
    return (((x1 - x0) * math.cos(thm) + (y1 - y0) * math.sin(thm)) / t, (th1 - th0) / t)


def _fit(f_a: np.ndarray, g_a: np.ndarray, v_a: np.ndarray, w_a: np.ndarray,
         k_w0: float, key: str) -> tuple[float, float, float]:
    """Least-squares ``(k_v, gamma_0, k_w)`` of one gait branch (all ``f`` of one sign).

    ``omega = k_w (f gamma)`` through the origin (``k_w0`` when every ``f gamma`` is 0),
    and ``log(v / f) = log k_v - gamma^2 / gamma_0^2`` over the runs that moved the way
    the wave drives (``v / f > 0``).

    Raises:
        ConfigError: (named ``key``) fewer than two offsets moved.
    """
    x = f_a * g_a
    k_w = float(x @ w_a / (x @ x)) if x @ x > 0 else k_w0
    ok = v_a / f_a > 1e-3 / np.abs(f_a)
    if ok.sum() < 2 or np.ptp(g_a[ok]) == 0:
        raise ConfigError(key, "needs at least two offsets with motion")
    a_mat = np.column_stack((np.ones(ok.sum()), -(g_a[ok] ** 2)))
    coef, *_ = np.linalg.lstsq(a_mat, np.log(v_a[ok] / f_a[ok]), rcond=None)
    gamma_0 = float(1.0 / math.sqrt(coef[1])) if coef[1] > 0 else 10.0
    return float(math.exp(coef[0])), gamma_0, k_w


def _rms(model: GaitModel, f: np.ndarray, g: np.ndarray, v: np.ndarray,
         w: np.ndarray) -> tuple[float, float]:
    """Root-mean-square (v [m/s], omega [rad/s]) residuals of ``model`` on the runs."""
    if len(f) == 0:
        return (math.nan, math.nan)
    pred = np.array([model.predict(fi, gi) for fi, gi in zip(f, g, strict=True)])
    return (float(np.sqrt(np.mean((pred[:, 0] - v) ** 2))),
            float(np.sqrt(np.mean((pred[:, 1] - w) ** 2))))


def calibrate(make_plant: Callable[[], Any] | None = None,
              f_grid: Sequence[float] = (0.45, 0.9),
              gamma_grid: Sequence[float] = (0.0, 0.12, 0.24, 0.35),
              settle: float = 3.0, duration: float = 4.0, dt: float = 1 / 200,
              base: GaitModel | None = None,
              f_grid_rev: Sequence[float] = (-0.45, -0.9)) -> Calibration:
    """Refit the forward and reverse constants from open-loop runs of the snake.

    Each (f, gamma) of the grids runs on a fresh plant (``make_plant()``, default: the
    default snake in an empty space). Each branch is two linear least squares (see
    :func:`_fit`): ``k_v``, ``gamma_0``, ``k_w`` from ``f_grid``, ``k_v_rev``,
    ``gamma_0_rev``, ``k_w_rev`` from ``f_grid_rev``.

    Args:
        make_plant: factory of a fresh plant with ``set_gait(f, gamma)``.
        f_grid: forward frequencies [Hz] (> 0).
        gamma_grid: offsets [rad] (non-negative; the model is odd in gamma).
        settle: time to reach the periodic regime [s].
        duration: measuring time [s] (rounded to whole cycles).
        dt: physics substep [s].
        base: model whose limits and gait shape are kept (default :data:`SHIPPED`).
        f_grid_rev: reverse frequencies [Hz] (< 0); empty keeps ``base``'s reverse
            constants.

    Returns:
        The :class:`Calibration` (model, grid, measurements, rms residuals).

    Raises:
        ConfigError: a grid of the wrong sign, or fewer than two offsets that moved.

    """
    base = SHIPPED if base is None else base
    if any(not f > 0 for f in f_grid) or any(not f < 0 for f in f_grid_rev):
        raise ConfigError("f_grid", "forward frequencies must be > 0 and reverse ones < 0")
    if make_plant is None:

        def make_plant() -> Any:
            return SnakePlant(pymunk.Space(), (0.0, 0.0, 0.0), gait=base)

    rows = [(f, g, *measure(make_plant(), f, g, settle, duration, dt))
            for f in (*f_grid, *f_grid_rev) for g in gamma_grid]
    f_a, g_a, v_a, w_a = (np.asarray(a, dtype=float).reshape(-1) for a in zip(*rows, strict=True))
    fwd, rev = f_a > 0, f_a < 0
    k_v, gamma_0, k_w = _fit(f_a[fwd], g_a[fwd], v_a[fwd], w_a[fwd], base.k_w, "gamma_grid")
    model = replace(base, k_v=k_v, gamma_0=gamma_0, k_w=k_w)
    if rev.any():
        k_v_r, gamma_0_r, k_w_r = _fit(f_a[rev], g_a[rev], v_a[rev], w_a[rev], base.k_w_rev,
                                       "f_grid_rev")
        model = replace(model, k_v_rev=k_v_r, gamma_0_rev=gamma_0_r, k_w_rev=k_w_r)
    rms_f = _rms(model, f_a[fwd], g_a[fwd], v_a[fwd], w_a[fwd])
    rms_r = _rms(model, f_a[rev], g_a[rev], v_a[rev], w_a[rev])
    return Calibration(model=model, f=f_a, gamma=g_a, v=v_a, omega=w_a,
                       rms_v=rms_f[0], rms_omega=rms_f[1],
                       rms_v_rev=rms_r[0], rms_omega_rev=rms_r[1])


#: Operating points of :func:`identify_turn_lag`: (v [m/s], omega before, omega after
#: [rad/s]) steps of the command at three forward speeds, both ways, and one reverse speed.
LAG_STEPS: tuple[tuple[float, float, float], ...] = (
    (0.08, 0.0, 0.35), (0.08, 0.35, 0.0), (0.15, 0.0, 0.35), (0.15, 0.35, 0.0),
    (0.22, 0.0, 0.35), (0.22, 0.35, 0.0), (-0.15, 0.0, 0.35))
#: Time constants [s] scanned by the lag fits (log-spaced).
_TAUS = np.geomspace(0.01, 5.0, 400)


@dataclass(frozen=True)
class TurnLag:
    """Result of :func:`identify_turn_lag`.

    Attributes:
        steps: the operating points, rows of (v [m/s], omega before, omega after [rad/s]).
        tau: first-order time constant of each step [s].
        gain: realised / commanded change of the steady turn rate of each step.
        dead_time: best pure dead time of each step [s] (the same gain, a delayed step).
        rms_first_order: rms heading residual of the first-order fit of each step [rad].
        rms_dead_time: rms heading residual of the dead-time fit of each step [rad].
        tau_all: one time constant fitted to all steps at once [s].
        dead_time_all: one dead time fitted to all steps at once [s].

    """

    steps: np.ndarray
    tau: np.ndarray
    gain: np.ndarray
    dead_time: np.ndarray
    rms_first_order: np.ndarray
    rms_dead_time: np.ndarray
    tau_all: float
    dead_time_all: float


def step_response(plant: Any, v: float, omega0: float, omega1: float, before: float = 4.0,
                  after: float = 6.0, period: float = 0.05,
                  dt: float = 1 / 200) -> tuple[np.ndarray, np.ndarray]:
    """Command (v, omega0) for ``before`` s, then (v, omega1); sample the heading.

    The command goes through ``plant.apply`` (the gait inversion and its slew limits, as
    in the closed loop); the heading is ``plant.pose()[2]`` (what the controller sees),
    sampled every ``period`` s over the last 3 s before the step and ``after`` s after.

    Returns:
        Times [s] (0 at the step) and headings [rad].

    """
    n_sub = max(1, round(period / dt))
    n_before, n_after = round(before / period), round(after / period)
    keep = min(n_before, round(3.0 / period))
    ts, ths = [], []
    plant.apply(v, omega0)
    for k in range(-n_before, n_after + 1):
        if k == 0:
            plant.apply(v, omega1)
        if k >= -keep:
            ts.append(k * period)
            ths.append(plant.pose()[2])
        for _ in range(n_sub):
            plant.substep(dt)
            plant.space.step(dt)
    return np.asarray(ts), np.asarray(ths)


def _lag_fit(t: np.ndarray, th: np.ndarray, shape: Callable[[np.ndarray, float], np.ndarray]
             ) -> tuple[np.ndarray, np.ndarray]:
    """Per scanned lag: the squared residual and the step size of the heading fit.

    ``th ~ a + w0 t + dw shape(t, lag)`` is linear least squares in (a, w0, dw) for each
    lag of :data:`_TAUS`; returns the sums of squared residuals and the ``dw`` [rad/s].
    """
    sse, dws = np.empty(len(_TAUS)), np.empty(len(_TAUS))
    for i, lag in enumerate(_TAUS):
        a_mat = np.column_stack((np.ones_like(t), t, shape(t, lag)))
        coef, *_ = np.linalg.lstsq(a_mat, th, rcond=None)
        sse[i] = float(np.sum((a_mat @ coef - th) ** 2))
        dws[i] = coef[2]
    return sse, dws


def _first_order(t: np.ndarray, tau: float) -> np.ndarray:
    """Heading of a unit turn-rate step through ``1 / (tau s + 1)`` (0 before the step)."""
    tp = np.maximum(t, 0.0)
    return tp - tau * (1.0 - np.exp(-tp / tau))


def _delayed(t: np.ndarray, lag: float) -> np.ndarray:
    """Heading of a unit turn-rate step delayed by ``lag`` s."""
    return np.maximum(t - lag, 0.0)


def _step_fits(make_plant: Callable[[], Any], step: tuple[float, float, float], phases: int,
               before: float, after: float, period: float, dt: float
               ) -> list[tuple[np.ndarray, np.ndarray]]:
    """Summed squared residuals and mean step sizes per scanned lag, first order then dead time.

    The step runs ``phases`` times on fresh plants, its time staggered over one gait
    period of the gait before the step (the response depends on the gait phase).
    """
    v, w0, w1 = step
    fits = [(np.zeros(len(_TAUS)), np.zeros(len(_TAUS))) for _ in range(2)]
    for k in range(phases):
        plant = make_plant()
        f0 = abs(plant.gait.invert(v, w0, plant.tight_turn)[0])
        t, th = step_response(plant, v, w0, w1, before + k / (phases * max(f0, 0.1)), after,
                              period, dt)
        for (sse_sum, dw_sum), shape in zip(fits, (_first_order, _delayed), strict=True):
            sse, dws = _lag_fit(t, th, shape)
            sse_sum += sse / len(t)
            dw_sum += dws / phases
    return fits


def identify_turn_lag(make_plant: Callable[[], Any] | None = None,
                      steps: Sequence[tuple[float, float, float]] = LAG_STEPS,
                      phases: int = 4, before: float = 5.0, after: float = 6.0,
                      period: float = 0.05, dt: float = 1 / 200) -> TurnLag:
    """Identify the turn-rate response of the snake from steps of the commanded turn rate.

    Each step (v [m/s], omega0 -> omega1 [rad/s]) runs ``phases`` times on fresh plants
    (default: the default snake with ``frame="head"``, as in the closed loop) through
    :func:`step_response`, the step at ``before`` s plus a fraction of a gait period. The
    heading is fitted with a first-order response ``omega' = (K domega_cmd - omega) / tau``
    and, for comparison, a pure dead time (a delayed step), one lag per step over its
    phases; ``tau_all`` and ``dead_time_all`` minimise the residuals of all steps at once.

    Args:
        make_plant: factory of a fresh plant with ``apply``, ``pose``, ``gait``,
            ``tight_turn``, ``substep`` and ``space``.
        steps: the operating points (see :data:`LAG_STEPS`).
        phases: runs per step, staggered over one gait period (>= 1).
        before: time at the first command before the step [s] (>= 3 s: the fit uses the
            last 3 s before the step to pin the turn rate there; longer settles better).
        after: time after the step [s].
        period: heading sampling period [s] (the control period).
        dt: physics substep [s].

    Raises:
        ConfigError: no steps, a step whose command does not change the turn rate, or
            ``phases < 1``.
    """
    if not steps or any(s[1] == s[2] for s in steps):
        raise ConfigError("steps", "needs steps with omega before != omega after")
    if phases < 1:
        raise ConfigError("phases", f"must be >= 1, got {phases!r}")
    if make_plant is None:

        def make_plant() -> Any:
            return SnakePlant(pymunk.Space(), (0.0, 0.0, 0.0), frame="head")

    rows: list[list[float]] = []
    totals = [np.zeros(len(_TAUS)), np.zeros(len(_TAUS))]
    for step in steps:
        row = []
        v, w0, w1 = step
        for total, (sse, dws) in zip(totals, _step_fits(make_plant, (v, w0, w1), phases, before,
                                                        after, period, dt), strict=True):
            total += sse
            i = int(np.argmin(sse))
            row += [float(_TAUS[i]), float(dws[i] / (w1 - w0)),
                    math.sqrt(sse[i] / phases)]
        rows.append(row)
    r = np.asarray(rows)
    return TurnLag(steps=np.asarray(steps, dtype=float), tau=r[:, 0], gain=r[:, 1],
                   dead_time=r[:, 3], rms_first_order=r[:, 2], rms_dead_time=r[:, 5],
                   tau_all=float(_TAUS[int(np.argmin(totals[0]))]),
                   dead_time_all=float(_TAUS[int(np.argmin(totals[1]))]))


def measure_manoeuvre(plant: Any, schedule: Callable[[float], tuple[float, float]],
                      duration: float, dt: float = 1 / 200) -> tuple[float, float, float]:
    """Drive ``plant`` open loop with a gait schedule; measure how much room it turns in.

    Args:
        plant: a fresh snake (``set_gait``, ``joint_points``, ``pose``).
        schedule: time [s] -> commanded (f [Hz], gamma [rad]), slewed (``ramp=True``).
        duration: run time [s].
        dt: physics substep [s].

    Returns:
        The mean turn rate [rad/s]; the body disc [m]: the largest distance of any body
        point (sampled every 0.05 s) from the centroid of all of them; the reference
        point's (``pose()``) net displacement [m].

    """
    x0, y0, th0 = plant.pose()
    pts = []
    n = round(duration / dt)
    every = max(1, round(0.05 / dt))
    for k in range(n):
        f, g = schedule(k * dt)
        plant.set_gait(f, g, ramp=True)
        plant.substep(dt)
        plant.space.step(dt)
        if k % every == 0:
            pts.append(plant.joint_points())
    p = np.asarray(pts, dtype=float).reshape(-1, 2)
    disc = float(np.max(np.hypot(*(p - p.mean(axis=0)).T)))
    x1, y1, th1 = plant.pose()
    return ((th1 - th0) / (n * dt), disc, math.hypot(x1 - x0, y1 - y0))


#: The operating points (v [m/s], omega [rad/s]) :func:`stopping` stops from (docs/plants.md).
STOP_POINTS = ((0.27, 0.0), (0.15, 0.0), (0.08, 0.0), (0.15, 0.4), (0.05, 0.4), (0.22, 0.6),
               (0.08, 0.69))


def stop_response(plant: Any, v: float, omega: float, before: float = 6.0, after: float = 4.0,
                  period: float = 0.05, dt: float = 1 / 200) -> tuple[float, float, float]:
    """Command (v, omega) for ``before`` s, then (0, 0) for ``after`` s: how the snake stops.

    The commands go through ``plant.apply`` (the gait inversion and its slew limits).

    Returns:
        The head tip's displacement [m] from where the stop was commanded, the chassis
        heading's change [rad] (``pose()``), and the time [s] until the head tip last moved
        faster than 1 cm/s (within one ``period``).

    """
    n_sub = max(1, round(period / dt))
    plant.apply(v, omega)
    for _ in range(round(before / dt)):
        plant.substep(dt)
        plant.space.step(dt)
    x0, y0, _ = plant.head_pose()
    th0 = plant.pose()[2]
    last, moving = (x0, y0), 0.0
    for k in range(round(after / period)):
        plant.apply(0.0, 0.0)
        for _ in range(n_sub):
            plant.substep(dt)
            plant.space.step(dt)
        x, y, _ = plant.head_pose()
        if math.hypot(x - last[0], y - last[1]) > 0.01 * period:
            moving = (k + 1) * period
        last = (x, y)
    return (math.hypot(last[0] - x0, last[1] - y0), plant.pose()[2] - th0, moving)


def stopping(make_plant: Callable[[], Any] | None = None,
             points: Sequence[tuple[float, float]] = STOP_POINTS
             ) -> list[tuple[float, float, float, float, float]]:
    """:func:`stop_response` from each operating point: rows (v, omega, disp, dtheta, time).

    ``make_plant`` builds a fresh plant per point (default: the closed loop's snake,
    ``frame="head"``).
    """
    make = make_plant or (lambda: SnakePlant(pymunk.Space(), frame="head", radius=0.18))
    return [(v, w, *stop_response(make(), v, w)) for v, w in points]


def _alternate(half: float) -> Callable[[float], tuple[float, float]]:
    """Forward (f_max, +gamma_max) and reverse (f_min, -gamma_max) every ``half`` seconds."""
    def schedule(t: float) -> tuple[float, float]:
        return (0.9, 0.35) if int(t // half) % 2 == 0 else (-0.9, -0.35)
    return schedule


def tight_manoeuvres(duration: float = 24.0) -> list[tuple[str, float, float, float]]:
    """The candidate tight turns of docs/plants.md: (name, turn rate, body disc, drift).

    The tightest forward turn, the forward/reverse three-point turn, and a standing wave
    (``delta = 0``, ``alpha = 0.6``) with an offset, each through :func:`measure_manoeuvre`
    on the default snake (``frame="com"``: the drift is the centre of mass's).
    """
    runs: list[tuple[str, GaitModel, Callable[[float], tuple[float, float]]]] = [
        ("forward f=0.9 gamma=0.35", SHIPPED, lambda t: (0.9, 0.35)),
        ("forward f=0.3 gamma=0.35", SHIPPED, lambda t: (0.3, 0.35)),
        ("forward/reverse every 2 s", SHIPPED, _alternate(2.0)),
        ("forward/reverse every 3 s", SHIPPED, _alternate(3.0)),
        ("forward/reverse every 4 s", SHIPPED, _alternate(4.0)),
        ("standing wave alpha=0.3 f=0.9 gamma=0.35", replace(SHIPPED, delta=0.0),
         lambda t: (0.9, 0.35)),
        ("standing wave alpha=0.6 f=0.5 gamma=0.35", replace(SHIPPED, delta=0.0, alpha=0.6),
         lambda t: (0.5, 0.35)),
        ("standing wave alpha=0.6 f=0.5 gamma=0.2", replace(SHIPPED, delta=0.0, alpha=0.6),
         lambda t: (0.5, 0.2)),
    ]
    return [(name, *measure_manoeuvre(SnakePlant(pymunk.Space(), gait=gait), sched, duration))
            for name, gait, sched in runs]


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
    print(f"reverse: k_v_rev = {m.k_v_rev:.4f} m, gamma_0_rev = {m.gamma_0_rev:.4f} rad, "
          f"k_w_rev = {m.k_w_rev:.4f}")
    print(f"reverse: rms v = {cal.rms_v_rev:.4f} m/s, rms omega = {cal.rms_omega_rev:.4f} rad/s")
    print(f"v_max = {m.v_max:.3f} m/s, omega_max = {m.omega_max:.3f} rad/s, "
          f"min turn radius = {m.min_turn_radius:.3f} m")
    print(f"v_min = {m.v_min:.3f} m/s, omega_max_rev = {m.omega_max_rev:.3f} rad/s, "
          f"min turn radius (reverse) = {m.min_turn_radius_rev:.3f} m")
    lag = identify_turn_lag()
    print("turn-rate lag (steps of the commanded omega through apply, frame='head'):")
    print("  v [m/s]  omega0 -> omega1  tau [s]  gain  rms [rad]   dead time [s]  rms [rad]")
    for k, (v, w0, w1) in enumerate(lag.steps):
        print(f"  {v:7.2f}  {w0:6.2f} -> {w1:5.2f}  {lag.tau[k]:7.2f}  {lag.gain[k]:4.2f}  "
              f"{lag.rms_first_order[k]:9.4f}   {lag.dead_time[k]:13.2f}  "
              f"{lag.rms_dead_time[k]:9.4f}")
    print(f"all steps: tau = {lag.tau_all:.2f} s, dead time = {lag.dead_time_all:.2f} s")
    print("stopping (command (0, 0) after 6 s at (v, omega), frame='head'):")
    print("  v [m/s]  omega [rad/s]  head tip moves [cm]  heading [deg]  moving for [s]")
    for v, w, disp, dth, t in stopping():
        print(f"  {v:7.2f}  {w:13.2f}  {100 * disp:19.1f}  {math.degrees(dth):13.1f}  {t:14.2f}")
    print("tight manoeuvres: turn rate [rad/s], body disc [m], CoM drift [m]")
    for name, w, disc, drift in tight_manoeuvres():
        print(f"  {name:42s} {w:7.3f} {disc:6.2f} {drift:6.2f}")


if __name__ == "__main__":
    main()
