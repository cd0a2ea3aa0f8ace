"""One registry helper for every family of named parts: stereo nets, reconstructors, losses,
matchers.

A :class:`Registry` maps names to entries (a class, a factory, a config class); adding a part is
one ``register`` call (or decorator) in the part's own file, and looking up an unknown name
raises :class:`~evstereo.errors.ConfigError` listing the known ones.

Examples:
    >>> shapes = Registry("shape")
    >>> @shapes.register("square")
    ... def square(side):
    ...     return side * side
    >>> shapes.get("square")(3)
    9
    >>> shapes.get("circle")
    Traceback (most recent call last):
    ...
    evstereo.errors.ConfigError: unknown shape 'circle'; known: ['square']
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Generic, TypeVar, overload

from evstereo.errors import ConfigError

T = TypeVar("T")


class Registry(Generic[T]):
    """Named entries of one kind.

    Args:
        kind: what the entries are, for messages (``"stereo net"``).
    """

    def __init__(self, kind: str) -> None:
        self.kind = kind
        self._entries: dict[str, T] = {}

    @overload
    def register(self, name: str) -> Callable[[T], T]: ...

    @overload
    def register(self, name: str, entry: T) -> T: ...

    def register(self, name: str, entry: T | None = None):  # type: ignore[no-untyped-def]
        """Add ``entry`` under ``name`` (or, without ``entry``, a decorator that does).

        Raises:
            ConfigError: ``name`` is taken.
        """

        def add(item: T) -> T:
            if name in self._entries:
                raise ConfigError(f"{self.kind} '{name}' is already registered")
            self._entries[name] = item
            return item

        return add if entry is None else add(entry)

    def get(self, name: str) -> T:
        """The entry of ``name``.

        Raises:
            ConfigError: an unknown name (the message lists the known ones).
        """
        if name not in self._entries:
            raise ConfigError(f"unknown {self.kind} '{name}'; known: {self.names()}")
        return self._entries[name]

    def names(self) -> list[str]:
        """The registered names, sorted."""
        return sorted(self._entries)

    def ordered(self) -> list[str]:
        """The registered names in registration order."""
        return list(self._entries)

    def __contains__(self, name: object) -> bool:
        return name in self._entries

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())

    def __len__(self) -> int:
        return len(self._entries)

    def __repr__(self) -> str:
        return f"Registry({self.kind!r}, {self.names()})"
