"""Per-cycle data shared by behaviours, methods and back ends (docs/formulation.md, section 2).

:class:`Situation` is the validated observation plus the robot's limits;
:class:`Candidates` is a batch of candidate commands with their exact arc
distances computed once and shared by every behaviour and the admissibility
test; :class:`SymbolicCandidate` is the CasADi counterpart inside the NLP.
:class:`Plan` and :class:`SymbolicPlan` are the same two faces for plans of N commands
(the receding horizon, :mod:`mobo.control.horizon`): a one-step arc is a plan of length 1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mobo.control.footprint import Footprint
from mobo.control.geometry import arc_distance
from mobo.control.moving import Threat
from mobo.control.trail import Corridor
from mobo.types import RobotSpec


@dataclass(frozen=True)
class Situation:
    """One cycle's validated inputs in SI units (robot frame).

    Attributes:
        points: finite obstacle points (M, 2) [m].
        goal: goal position (2,) [m].
        v: measured forward speed [m/s].
        omega: measured turn rate [rad/s].
        v_prev: previous commanded speed [m/s].
        omega_prev: previous commanded turn rate [rad/s].
        spec: the robot's limits.
        sensing_range: clearance range L [m].
        safety_margin: the margin [m] included in ``spec.radius`` (the safety filter's
            recovery while a point lies inside it, :mod:`mobo.control.safety`).
        corridor: the robot's own past path in this frame (:mod:`mobo.control.trail`), the
            only space behind it a backward command may enter; ``None``: no backward
            command is admissible.
        footprint: the outline the free arcs are computed for, inflated by the margin
            (``None``: the disc of ``spec.radius``; a polygon's ``spec.radius`` is then its
            circumscribed disc, the NLP back ends' conservative surrogate).
        standoff: how far [m] beyond the bare radius the filter's recovery reaches (at
            least ``safety_margin``; :mod:`mobo.control.standoff`).
        threat: moving points whose paths enter the disc while the robot stands (the
            evasion rule, :class:`mobo.control.moving.Threat`: the safety filter also asks
            for the predicted clearance); ``None``: no such point.

    """

    points: NDArray[np.float64]
    goal: NDArray[np.float64]
    v: float
    omega: float
    v_prev: float
    omega_prev: float
    spec: RobotSpec
    sensing_range: float
    safety_margin: float = 0.0
    corridor: Corridor | None = None
    footprint: Footprint | None = None
    standoff: float = 0.0
    threat: Threat | None = None

    @cached_property
    def theta_target(self) -> float:
        """Goal bearing in the robot frame [rad], in (-pi, pi] (computed once)."""
        return math.atan2(float(self.goal[1]), float(self.goal[0]))

    @cached_property
    def goal_distance(self) -> float:
        """Distance to the goal [m]."""
        return math.hypot(float(self.goal[0]), float(self.goal[1]))


@dataclass(init=False)
class Candidates:
    """A batch of candidate commands (any shape, flattened to K) with lazily computed distances.

    Args:
        v: speeds [m/s] (any array-like; flattened to (K,)).
        omega: turn rates [rad/s] (as many as ``v``).
        situation: this cycle's situation.

    """

    v: NDArray[np.float64]
    omega: NDArray[np.float64]
    situation: Situation

    def __init__(self, v: ArrayLike, omega: ArrayLike, situation: Situation) -> None:
        self.v = np.asarray(v, dtype=float).reshape(-1)
        self.omega = np.asarray(omega, dtype=float).reshape(-1)
        self.situation = situation

    def __len__(self) -> int:
        return int(self.v.shape[0])

    @classmethod
    def scored(cls, v: ArrayLike, omega: ArrayLike, situation: Situation,
               distance: ArrayLike) -> Candidates:
        """Candidates whose :attr:`distance` is already known (computed for this situation)."""
        c = cls(v, omega, situation)
        c.__dict__["distance"] = np.asarray(distance, dtype=float).reshape(-1)
        return c

    @cached_property
    def distance(self) -> NDArray[np.float64]:
        """Exact free arc length D(v, omega) [m] of the footprint, capped at the range L (K,)."""
        s = self.situation
        if s.footprint is not None:
            return s.footprint.arc_distance(self.v, self.omega, s.points, s.sensing_range)
        return arc_distance(self.v, self.omega, s.points, s.spec.radius, s.sensing_range)


@dataclass
class SymbolicCandidate:
    """The decision (v, omega) inside a CasADi NLP, with the surrogate free fraction.

    Attributes:
        v: CasADi SX speed variable [m/s].
        omega: CasADi SX turn-rate variable [rad/s].
        free: SX variable bounded above by the smooth surrogate of min(D, L) / L
            (an epigraph of the min over points; see docs/formulation.md, section 5).
        params: behaviour parameters by name (SX symbols).
        spec: the robot's limits.
        sensing_range: L [m].

    """

    v: Any
    omega: Any
    free: Any
    params: dict[str, Any]
    spec: RobotSpec
    sensing_range: float


@dataclass(frozen=True)
class Plan:
    """A batch of K plans of N piecewise-constant commands, rolled out (the exact face).

    Built by :func:`mobo.control.horizon.score_plans`; behaviours score it in
    :meth:`~mobo.control.behaviours.base.Behaviour.evaluate_plan`.

    Attributes:
        v: speeds (K, N) [m/s].
        omega: turn rates (K, N) [rad/s].
        poses: predicted poses (K, N + 1, 3) (x [m], y [m], theta [rad]) in the robot frame,
            pose 0 at the origin.
        free: free path length along the predicted path (K,) [m], capped at L.
        situation: this cycle's situation.

    """

    v: NDArray[np.float64]
    omega: NDArray[np.float64]
    poses: NDArray[np.float64]
    free: NDArray[np.float64]
    situation: Situation

    @property
    def horizon(self) -> int:
        """N, the number of commands of each plan."""
        return int(self.v.shape[1])

    def first(self) -> Candidates:
        """The first (applied) command u_0 of every plan, as K candidates."""
        return Candidates(self.v[:, 0], self.omega[:, 0], self.situation)

    def commands(self) -> Candidates:
        """Every command of every plan, as K * N candidates (plan-major)."""
        return Candidates(self.v.reshape(-1), self.omega.reshape(-1), self.situation)


@dataclass
class SymbolicPlan:
    """A plan of N commands inside the CasADi plan NLP (the symbolic face of :class:`Plan`).

    Attributes:
        v: SX speeds (N,) [m/s].
        omega: SX turn rates (N,) [rad/s].
        free: SX epigraph variable of the path clearance, a fraction of L.
        x: SX x of poses 0 .. N [m] (pose 0 is the origin).
        y: SX y of poses 0 .. N [m].
        theta: SX heading of poses 0 .. N [rad].
        params: NLP parameters by name (SX symbols): ``"points"``, ``"prev.v"``,
            ``"prev.omega"``, ``"goal"`` (2,) and the behaviours' own plan parameters.
        spec: the robot's limits (the geometry spec).
        sensing_range: L [m].

    """

    v: Any
    omega: Any
    free: Any
    x: list[Any]
    y: list[Any]
    theta: list[Any]
    params: dict[str, Any]
    spec: RobotSpec
    sensing_range: float

    @property
    def horizon(self) -> int:
        """N, the number of commands."""
        return len(self.x) - 1

    def command(self, k: int) -> SymbolicCandidate:
        """Command u_k as a one-step symbolic candidate (sharing ``free`` and ``params``)."""
        return SymbolicCandidate(self.v[k], self.omega[k], self.free, self.params, self.spec,
                                 self.sensing_range)
