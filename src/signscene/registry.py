"""Names to specs: the one lookup that the sign parsers and the reasoners are made through.

A :class:`Registry` holds specs (anything with a ``name``) of one kind, the built-ins first:
:func:`Registry.get` finds one or raises a :class:`~signscene.errors.ConfigError` that lists
the known names, :func:`Registry.register` adds a plugin's or a test's, and
:func:`Registry.unregister` removes it again (the built-ins stay).

Example:
    >>> from dataclasses import dataclass
    >>> @dataclass(frozen=True)
    ... class Spec:
    ...     name: str
    >>> shapes = Registry("shape", [Spec("disc"), Spec("square")])
    >>> shapes.names()
    ['disc', 'square']
    >>> shapes.get("star")
    Traceback (most recent call last):
    ...
    signscene.errors.ConfigError: unknown shape 'star'; choose one of disc, square
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Generic, Protocol, TypeVar

from signscene.errors import ConfigError

__all__ = ["Registry"]


class _Named(Protocol):
    @property
    def name(self) -> str: ...


S = TypeVar("S", bound=_Named)


class Registry(Generic[S]):
    """Specs of one ``kind`` (``"parser"``, ``"reasoner"``) by name, built-ins first.

    Args:
        kind: What the specs make, for error messages.
        builtin: The built-in specs, in the order :meth:`names` lists them.
    """

    def __init__(self, kind: str, builtin: Iterable[S]) -> None:
        self.kind = kind
        self._specs: dict[str, S] = {spec.name: spec for spec in builtin}
        self.builtin: tuple[str, ...] = tuple(self._specs)

    def names(self) -> list[str]:
        """Registered names, built-ins first, then in registration order."""
        return list(self._specs)

    def get(self, name: str) -> S:
        """The spec called ``name``.

        Raises:
            ConfigError: The name is unknown (the message lists the known ones).
        """
        spec = self._specs.get(name)
        if spec is None:
            raise ConfigError(f"unknown {self.kind} {name!r}; choose one of {', '.join(self.names())}")
        return spec

    def register(self, spec: S, *, replace: bool = False) -> None:
        """Add a spec (a plugin's, or a test's canned one).

        Raises:
            ConfigError: The name is taken and ``replace`` is False.
        """
        if spec.name in self._specs and not replace:
            raise ConfigError(f"a {self.kind} named {spec.name!r} is already registered; pass replace=True")
        self._specs[spec.name] = spec

    def unregister(self, name: str) -> None:
        """Remove a spec added with :meth:`register` (built-ins stay).

        Raises:
            ConfigError: The name is unknown, or a built-in.
        """
        if name in self.builtin:
            raise ConfigError(f"cannot unregister the built-in {self.kind} {name!r}")
        self._specs.pop(self.get(name).name)
