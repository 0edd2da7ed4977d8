"""One exception tree for mobo: everything raised on purpose derives from :class:`MoboError`."""

from __future__ import annotations

import difflib
from collections.abc import Iterable


class MoboError(Exception):
    """Root of every error mobo raises on purpose."""


class ConfigError(MoboError, ValueError):
    """An invalid specification value; ``field`` names the offending field."""

    def __init__(self, field: str, message: str) -> None:
        self.field = field
        super().__init__(f"{field}: {message}")


class UnknownNameError(MoboError, KeyError):
    """A name looked up in a registry (method, solver, plant, ...) that does not exist."""

    def __init__(self, kind: str, name: str, available: Iterable[str]) -> None:
        self.kind = kind
        self.name = name
        self.available = sorted(available)
        close = difflib.get_close_matches(str(name), self.available, n=3, cutoff=0.5)
        hint = f" Did you mean {' or '.join(repr(c) for c in close)}?" if close else ""
        self.message = (
            f"unknown {kind} {name!r}; available: {', '.join(self.available)}.{hint}"
        )
        super().__init__(self.message)

    def __str__(self) -> str:
        return self.message


class SolverNotFound(UnknownNameError):
    """An unknown solver back end name."""

    def __init__(self, name: str, available: Iterable[str]) -> None:
        super().__init__("solver", name, available)


class MissingDependency(MoboError, ImportError):
    """A known back end whose optional package is not installed."""

    def __init__(self, what: str, package: str, extra: str) -> None:
        self.what, self.package, self.extra = what, package, extra
        super().__init__(
            f"{what} needs the optional package {package!r}: pip install \"mobo[{extra}]\""
        )


class ScenarioError(MoboError, ValueError):
    """A scenario file that does not validate; names the file, the key and the line if known."""

    def __init__(self, path: str, key: str | None, message: str, line: int | None = None) -> None:
        self.path, self.key, self.line = path, key, line
        where = str(path)
        if line is not None:
            where += f":{line}"
        if key:
            where += f": {key}"
        super().__init__(f"{where}: {message}")


class SolverError(MoboError, RuntimeError):
    """A back end failed to produce a command (caught inside ``Controller.step``)."""
