"""The reasoner registry: name -> factory, as the sign parsers and perception backends have.

Each :class:`ReasonerSpec` holds a factory that imports its reasoner when called, so importing
this module imports no reasoner (the VLM one loads the VLM clients). The factory takes keyword
arguments only: ``vlm_spec`` (``provider:model``, or None: ``$SIGNSCENE_VLM``) and
``vlm_options`` (for ``create_vlm``); a reasoner that asks no VLM ignores them.

Example:
    >>> reasoner_names()
    ['geometric', 'vlm']
    >>> reasoner_spec("coin")
    Traceback (most recent call last):
    ...
    signscene.errors.ConfigError: unknown reasoner 'coin'; choose one of geometric, vlm

Adding a reasoner is one :class:`ReasonerSpec` in ``_BUILTIN`` (or a :func:`register_reasoner`
call from a plugin or a test); ``--reasoner`` then accepts its name.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from signscene.registry import Registry

if TYPE_CHECKING:
    from signscene.reason.ground import Reasoner

__all__ = ["REASONERS", "ReasonerSpec", "reasoner_names", "reasoner_spec", "register_reasoner", "unregister_reasoner"]


@dataclass(frozen=True, slots=True, kw_only=True)
class ReasonerSpec:
    """One registry entry.

    Attributes:
        name: What ``--reasoner`` calls it (``"geometric"``, ``"vlm"``, ...).
        factory: Builds the reasoner from ``vlm_spec=`` and ``vlm_options=``.
        description: One line.
    """

    name: str
    factory: Callable[..., Reasoner]
    description: str


def _geometric(**_: Any) -> Reasoner:
    from signscene.reason.geometric import GeometricReasoner

    return GeometricReasoner()


def _vlm(*, vlm_spec: str | None, vlm_options: dict[str, Any]) -> Reasoner:
    from signscene.reason.vlm import VLMReasoner
    from signscene.vlm import create_vlm

    return VLMReasoner(create_vlm(vlm_spec, **vlm_options))


_BUILTIN: tuple[ReasonerSpec, ...] = (
    ReasonerSpec(name="geometric", factory=_geometric, description="reads bearings and structures off the map (offline)"),
    ReasonerSpec(name="vlm", factory=_vlm, description="asks a VLM with the paper's grounding prompt on the rendered map"),
)

_REASONERS: Registry[ReasonerSpec] = Registry("reasoner", _BUILTIN)

REASONERS = _REASONERS.builtin
"""The built-in reasoners, in the order the CLI lists them."""

reasoner_names = _REASONERS.names
"""Registered names, built-ins first in :data:`REASONERS` order, then in registration order."""
reasoner_spec = _REASONERS.get
"""The entry called ``name`` (a ``ConfigError`` listing the known names if there is none)."""
register_reasoner = _REASONERS.register
"""Add a reasoner (a plugin's, or a test's canned one); a taken name needs ``replace=True``."""
unregister_reasoner = _REASONERS.unregister
"""Remove a reasoner added with ``register_reasoner`` (built-ins stay)."""
