"""Every decision maker by name: the paper's methods (fused by a Controller) and the peers.

``make_controller(name, robot, solver, **options)`` is the one place that turns a name from
the command line or a record into something with ``step(Observation) -> Command``: a
:class:`~mobo.control.controller.Controller` for a :data:`~mobo.control.methods.METHODS`
name, a classical peer (:data:`~mobo.control.peers.PEERS`: DWA, VFH+) otherwise.
"""

from __future__ import annotations

from typing import Any

from mobo.control.controller import Controller
from mobo.control.methods import METHODS, PAPER_METHODS
from mobo.control.peers import PEERS, build
from mobo.exceptions import ConfigError, UnknownNameError
from mobo.types import RobotSpec

#: The comparison controllers after the paper's methods, in table order.
PEER_METHODS = ("dwa", "vfh")

#: Other readings of the paper's methods, listed after them (docs/formulation.md).
VARIANT_METHODS = ("iwgp-scheduled",)

#: Every decision maker's name in table order (the paper's four first, then the variants).
TABLE_ORDER = (*PAPER_METHODS, *VARIANT_METHODS, *PEER_METHODS)


def names() -> list[str]:
    """Every registered method and peer name."""
    return sorted({*METHODS.names(), *PEERS.names()})


def is_peer(name: str) -> bool:
    """Whether ``name`` is a classical peer (not fused by a :class:`Controller`)."""
    return name in PEERS.names() and name not in METHODS.names()


def check(name: str) -> str:
    """``name`` if it is a method or a peer, else UnknownNameError with "did you mean"."""
    if name in METHODS.names() or name in PEERS.names():
        return name
    raise UnknownNameError("method", name, names())


def parse_methods(text: str) -> list[str]:
    """Comma-separated method or peer names -> list, each checked.

    Raises:
        ConfigError: no name given.
        UnknownNameError: an unknown name (with "did you mean").

    """
    out = [check(m.strip()) for m in str(text).split(",") if m.strip()]
    if not out:
        raise ConfigError("methods", "give at least one method")
    return out


def make_controller(name: str, robot: RobotSpec, solver: str = "grid",
                    peer_options: dict[str, Any] | None = None, **options: Any) -> Any:
    """The decision maker ``name`` for ``robot``.

    Args:
        name: a method (``"iwgp"``, ...) or a peer (``"dwa"``, ``"vfh"``).
        robot: the robot's limits.
        solver: the Controller's back end (peers ignore it).
        peer_options: a peer's own options (its ``__init__`` keywords).
        **options: :class:`Controller` keyword arguments; a peer takes the shared ones
            (:data:`mobo.control.peers.SHARED_OPTIONS`).

    """
    if is_peer(check(name)):
        return build(name, robot, options, **(peer_options or {}))
    return Controller(robot, name, solver, **options)
