"""The dynamic window approach (Fox, Burgard and Thrun 1997) as a comparison controller.

D. Fox, W. Burgard, S. Thrun, "The dynamic window approach to collision avoidance", IEEE
Robotics & Automation Magazine 4(1), 23-33, 1997. The search space is the paper's:

- **circular trajectories**: one (v, omega) per candidate, held for the period (a grid of
  ``grid_shape`` over the window, :meth:`~mobo.control.window.Window.grid`);
- **admissible velocities** ``V_a``: ``v <= sqrt(2 dist(v, omega) a_brake)`` and
  ``|omega| <= sqrt(2 dist(v, omega) alpha_max)``, with ``dist`` the path length along the arc
  to the closest obstacle (:func:`~mobo.control.geometry.arc_distance`, exact for the disc). The
  paper writes the second test with the same ``dist`` in metres (its rotational braking
  distance is not separated); it is implemented as written for moving arcs (v > 0); turning on
  the spot sweeps nothing new and is not limited by it (else a robot touching its margin could
  never turn away). mobo adds the period (issue 12):
  ``dist >= v T + v^2 / (2 a_brake)``, so that the command applied for one period and then
  braked stops short of every point (the paper's test alone admits ``dist < v T`` at low speed);
- **dynamic window** ``V_d``: :meth:`~mobo.control.window.Window.around` the measured velocity.

The objective is ``G = sigma(alpha heading + beta dist + gamma velocity)`` over ``V_a`` within
``V_d``:

- ``heading = (pi - |theta|) / pi`` with ``theta`` the angle between the robot's heading and the
  goal direction, both at the pose the robot reaches when it keeps (v, omega) for the period and
  then brakes at its limits (along the same arc; braking time ``max(v / a_brake,
  |omega| / alpha_max)``, so it travels half the braking time's worth of the command);
- ``dist``: the arc distance capped at the sensing range (the paper's "large constant" when no
  obstacle is on the arc); standing still (v = omega = 0) gets the straight arc's distance, its
  limit v -> 0+, while turning on the spot sweeps nothing new and gets the constant;
- ``velocity = v / v_max``;
- each term normalised to [0, 1] over the admissible candidates. The paper says only that the
  terms are normalised; the default ``normalise="sum"`` divides each by its sum over the set
  (``x / sum(x)``, the normalisation of the widely copied MATLAB reference implementation of the
  paper). ``"minmax"`` (``(x - min) / (max - min)``, a term constant over the set counts 1)
  stretches the heading's small differences over the whole window to [0, 1], so that with
  ``alpha = 10 beta`` the robot stops in front of a wall and never turns (measured in
  tests/test_peers.py's wall scene: stuck at 0.36 m, 0 rad, for 20 s);
- ``sigma``: the paper's smoothing of the weighted sum over the velocity grid, here a box mean
  over ``(2 smoothing + 1)^2`` neighbouring cells in which non-admissible cells count 0 (which
  keeps the choice away from the edge of ``V_a``, the paper's "more side-clearance"); cells
  outside the grid are left out of the mean; ``smoothing=0`` switches it off.

Defaults ``alpha = 2.0, beta = 0.2, gamma = 0.2``: the weights usually quoted from the paper's
RHINO experiments; the paper text was not at hand to re-check them. (They are not the ROS
``dwa_local_planner`` parameters, whose path/goal/occupancy biases weigh a different cost.)

``Command.weights`` holds the three weights, ``Command.scores`` the three normalised terms of the
chosen command (names ``heading``, ``clearance``, ``velocity``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from mobo.control.geometry import arc_pose, wrap_angle
from mobo.control.peers.base import Peer, Seen, brake_command, free_length
from mobo.exceptions import ConfigError
from mobo.types import RobotSpec, Status, positive

#: Default weights (alpha, beta, gamma) of heading, clearance and velocity (see the module doc).
WEIGHTS = (2.0, 0.2, 0.2)
#: Default (nv, nw) of the velocity grid (the controller's dense grid).
GRID_SHAPE = (21, 31)
#: Normalisations of the three terms over the admissible set.
NORMALISATIONS = ("sum", "minmax")


class DWA(Peer):
    """The dynamic window approach: one circular arc per period from an exhaustive window grid.

    Args:
        robot: the robot's limits.
        alpha: weight of the heading term (default 2.0).
        beta: weight of the clearance term (default 0.2).
        gamma: weight of the velocity term (default 0.2).
        grid_shape: (nv, nw) of the window grid (default (21, 31)).
        smoothing: half-width of the smoothing box in grid cells (default 1; 0 = off).
        normalise: ``"sum"`` (default) or ``"minmax"``.
        **options: :class:`~mobo.control.peers.base.Peer` options (``sensing_range`` [m],
            ``safety_margin`` [m], ``arrive_radius`` [m], ``brake_grid``).

    """

    method_name = "dwa"
    solver_name = "grid"

    def __init__(self, robot: RobotSpec, *, alpha: float = WEIGHTS[0],
                 beta: float = WEIGHTS[1], gamma: float = WEIGHTS[2],
                 grid_shape: tuple[int, int] = GRID_SHAPE, smoothing: int = 1,
                 normalise: str = "sum", **options: Any) -> None:
        super().__init__(robot, **options)
        self.weights = {"heading": positive("alpha", alpha, allow_zero=True),
                        "clearance": positive("beta", beta, allow_zero=True),
                        "velocity": positive("gamma", gamma, allow_zero=True)}
        if len(grid_shape) != 2 or min(int(grid_shape[0]), int(grid_shape[1])) < 2:
            raise ConfigError("grid_shape", f"must be two integers >= 2, got {grid_shape}")
        self.grid_shape = (int(grid_shape[0]), int(grid_shape[1]))
        if isinstance(smoothing, bool) or int(smoothing) != smoothing or smoothing < 0:
            raise ConfigError("smoothing", f"must be an integer >= 0, got {smoothing!r}")
        self.smoothing = int(smoothing)
        if normalise not in NORMALISATIONS:
            raise ConfigError("normalise", f"must be one of {NORMALISATIONS}, got {normalise!r}")
        self.normalise = normalise

    def terms(self, v: np.ndarray, w: np.ndarray, seen: Seen
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The raw (heading, dist, velocity) terms and the admissible mask of candidates.

        Args:
            v: candidate speeds (K,) [m/s].
            w: candidate turn rates (K,) [rad/s].
            seen: the observation.

        Returns:
            heading in [0, 1], dist [m] in [0, sensing_range], v / v_max, admissible (K,).

        """
        spec = self.robot
        free = free_length(v, w, seen.points, seen.radius, spec)
        ok = (v <= np.sqrt(2.0 * free * spec.a_brake) + 1e-12)
        # (turning on the spot sweeps nothing new: the rotational test applies to moving arcs)
        ok &= (v <= 0.0) | (np.abs(w) <= np.sqrt(2.0 * free * spec.alpha_max) + 1e-12)
        ok &= seen.safe(v, w, spec, free)  # mobo's safety net (issue 12; also the turn radius)
        t_brake = np.maximum(v / spec.a_brake, np.abs(w) / spec.alpha_max)
        x, y, th = arc_pose(v, w, spec.period + 0.5 * t_brake)
        bearing = np.arctan2(seen.goal[1] - y, seen.goal[0] - x)
        heading = (np.pi - np.abs(wrap_angle(bearing - th))) / np.pi
        still = (v <= 0.0) & (w == 0.0)
        if still.any():
            # standing still is scored as the limit v -> 0+ of the straight arc (else its
            # "large constant" would make stopping the clearest choice and DWA never start)
            free = np.where(still, free_length(1.0, 0.0, seen.points, seen.radius, spec), free)
        dist = np.minimum(free, self.sensing_range)
        return heading, dist, v / spec.v_max, ok

    def _normalised(self, x: np.ndarray, ok: np.ndarray) -> np.ndarray:
        """``x`` normalised to [0, 1] over the admissible entries (a constant term counts 1)."""
        xa = x[ok]
        if self.normalise == "sum":
            total = float(xa.sum())
            return x / total if total > 0 else np.ones_like(x)
        lo, hi = float(xa.min()), float(xa.max())
        return (x - lo) / (hi - lo) if hi > lo else np.ones_like(x)

    def _smooth(self, g: np.ndarray, ok: np.ndarray) -> np.ndarray:
        """The paper's sigma: box mean of ``g`` over the grid, non-admissible cells count 0."""
        s = self.smoothing
        if s == 0:
            return g
        nv, nw = self.grid_shape
        val = np.pad(np.where(ok, g, 0.0).reshape(nv, nw), s)
        cnt = np.pad(np.ones((nv, nw)), s)
        acc, num = np.zeros((nv, nw)), np.zeros((nv, nw))
        for i in range(2 * s + 1):
            for j in range(2 * s + 1):
                acc += val[i:i + nv, j:j + nw]
                num += cnt[i:i + nv, j:j + nw]
        return (acc / num).reshape(-1)

    def decide(self, seen: Seen) -> tuple[float, float, Status, dict[str, float],
                                          dict[str, float], dict[str, Any]]:
        """Maximise the smoothed objective over the admissible window grid."""
        win = seen.window
        v, w = win.grid(*self.grid_shape)
        heading, dist, vel, ok = self.terms(v, w, seen)
        if not ok.any():
            toward = float(np.sign(np.arctan2(seen.goal[1], seen.goal[0]))) * self.robot.omega_max
            bv, bw, _ = brake_command(self.robot, seen, toward, self.brake_grid)
            return bv, bw, Status.BLOCKED, dict(self.weights), {}, {"admissible": 0}
        terms = {"heading": self._normalised(heading, ok),
                 "clearance": self._normalised(dist, ok),
                 "velocity": self._normalised(vel, ok)}
        g = sum(self.weights[n] * t for n, t in terms.items())
        gs = self._smooth(np.asarray(g, float), ok)
        # best smoothed objective; ties: the smaller turn, then the higher speed
        j = int(np.lexsort((-v, np.abs(w), -np.where(ok, gs, -np.inf)))[0])
        scores = {n: float(t[j]) for n, t in terms.items()}
        diag = {"admissible": int(ok.sum()), "objective": float(gs[j])}
        return float(v[j]), float(w[j]), Status.OK, dict(self.weights), scores, diag
