"""A small name -> object registry used for methods, back ends, plants and generators."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Generic, TypeVar

from mobo.exceptions import MissingDependency, SolverNotFound, UnknownNameError

T = TypeVar("T")


class Registry(Generic[T]):
    """Map names to objects; unknown names raise with a "did you mean" hint.

    Entries may also be registered as *missing*: known names whose optional
    package is not installed, which raise :class:`MissingDependency` naming the
    pip extra instead of an unknown-name error.
    """

    def __init__(self, kind: str) -> None:
        self.kind = kind
        self._items: dict[str, T] = {}
        self._missing: dict[str, tuple[str, str]] = {}

    def register(self, name: str) -> Callable[[T], T]:
        """Decorator registering ``obj`` under ``name``."""

        def deco(obj: T) -> T:
            self._items[name] = obj
            self._missing.pop(name, None)
            return obj

        return deco

    def add(self, name: str, obj: T) -> None:
        """Register ``obj`` under ``name``."""
        self.register(name)(obj)

    def add_missing(self, name: str, package: str, extra: str) -> None:
        """Record a known entry whose optional ``package`` is not importable."""
        if name not in self._items:
            self._missing[name] = (package, extra)

    def get(self, name: str) -> T:
        """Look ``name`` up.

        Raises:
            MissingDependency: a known entry whose optional package is missing.
            UnknownNameError: anything else (``SolverNotFound`` for solvers).

        """
        if name in self._items:
            return self._items[name]
        if name in self._missing:
            package, extra = self._missing[name]
            raise MissingDependency(f"{self.kind} {name!r}", package, extra)
        names = list(self._items) + list(self._missing)
        if self.kind == "solver":
            raise SolverNotFound(name, names)
        raise UnknownNameError(self.kind, name, names)

    def names(self) -> list[str]:
        """Available (importable) names, sorted."""
        return sorted(self._items)

    def known(self) -> list[str]:
        """All known names, including those with a missing optional package."""
        return sorted(set(self._items) | set(self._missing))

    def __contains__(self, name: object) -> bool:
        return name in self._items

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())
