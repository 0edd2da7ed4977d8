"""The engine of one set of active behaviours: behaviours, method, back end and fallback.

A :class:`~mobo.control.controller.Controller` holds one engine for all its behaviours and,
under behaviour-output faults (:mod:`mobo.control.faults`), builds one more per set of
survivors the first time it occurs; each step runs on the engine of that step's survivors.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from mobo.control.backends import BACKENDS
from mobo.control.backends.base import Backend, BackendConfig
from mobo.control.behaviours.base import Behaviour
from mobo.control.methods.base import Method
from mobo.types import RobotSpec


@dataclass(frozen=True)
class Engine:
    """What one step decides with.

    Attributes:
        behaviours: the active behaviours, in the controller's order.
        method: the decision method over them.
        backend: the back end built for that method.
        fallback: the dense grid the controller falls back to when the back end fails
            (the back end itself when it is exact, :attr:`Backend.exact`).
        config: the configuration the back ends were built with.

    """

    behaviours: list[Behaviour]
    method: Method
    backend: Backend
    fallback: Backend
    config: BackendConfig

    def reset(self) -> None:
        """Start a new episode: the back end's warm starts and the method's state."""
        self.backend.reset()
        self.method.reset()


@dataclass(frozen=True)
class EngineSettings:
    """Everything but the behaviours that an engine is built from (fixed per controller).

    Attributes:
        spec: the geometry spec (robot radius incl. the safety margin).
        sensing_range: L [m].
        max_points: obstacle points the NLP is built for.
        grid_shape: (nv, nw) of the dense grid back end.
        method: the method's class (or factory) ``method(behaviours, **method_options)``.
        method_options: keyword arguments of the method.
        backend: the back end's factory ``backend(config)``.
        solver_options: options passed through to the back end.

    """

    spec: RobotSpec
    sensing_range: float
    max_points: int
    grid_shape: tuple[int, int]
    method: Callable[..., Method]
    method_options: dict[str, Any]
    backend: Callable[[BackendConfig], Backend]
    solver_options: dict[str, Any]

    def build(self, behaviours: Sequence[Behaviour]) -> Engine:
        """The engine for ``behaviours`` (their method, back end and fallback)."""
        behaviours = behaviours if isinstance(behaviours, list) else list(behaviours)
        method = self.method(behaviours, **self.method_options)
        config = BackendConfig(self.spec, method, self.sensing_range, self.max_points,
                               self.grid_shape, self.solver_options)
        backend = self.backend(config)
        fallback = backend if backend.exact else BACKENDS.get("grid")(config)
        return Engine(behaviours, method, backend, fallback, config)
