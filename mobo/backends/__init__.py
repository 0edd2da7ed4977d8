"""Solver back ends, registered by name in :data:`BACKENDS`."""

from mobo.backends import grid as _grid  # noqa: F401  (registers "grid")
from mobo.backends import ipopt as _ipopt  # noqa: F401  (registers "ipopt")
from mobo.backends.base import BACKENDS, Backend, BackendConfig, BackendResult, Problem

__all__ = ["BACKENDS", "Backend", "BackendConfig", "BackendResult", "Problem"]
