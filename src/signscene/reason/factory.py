"""Reasoners by name: the one place that turns ``--reasoner NAME`` into an object.

:class:`ReasonerConfig` is what grounding a goal is configured by (the reasoner, its VLM and
the location match threshold); :meth:`ReasonerConfig.create` makes its reasoner.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from signscene.reason.match import DEFAULT_MATCH_THRESHOLD
from signscene.reason.registry import REASONERS, reasoner_spec

if TYPE_CHECKING:
    from signscene.reason.ground import Reasoner

__all__ = ["REASONERS", "ReasonerConfig", "make_reasoner"]


def make_reasoner(name: str, *, vlm_spec: str | None = None, vlm_options: dict[str, Any] | None = None) -> Reasoner:
    """The reasoner called ``name`` (:mod:`signscene.reason.registry`: :data:`REASONERS`, or
    one added with ``register_reasoner``); ``vlm_options`` go to ``create_vlm``.

    Raises:
        ConfigError: an unknown name (and, from ``create_vlm``, a bad VLM spec; a spec of
            None means ``$SIGNSCENE_VLM``).
    """
    return reasoner_spec(name).factory(vlm_spec=vlm_spec, vlm_options=dict(vlm_options or {}))


@dataclass(frozen=True, slots=True, kw_only=True)
class ReasonerConfig:
    """How a goal is grounded: which reasoner decides on the map, and how goals match signs.

    Attributes:
        name: reasoner, ``geometric`` (offline, reads bearings off the map) or ``vlm`` (asks
            a VLM on the rendered map).
        vlm: VLM spec (``provider:model[@base_url]``) of a ``vlm`` reasoner, also used by a
            ``vlm`` sign parser; None means ``$SIGNSCENE_VLM``.
        vlm_options: options for ``create_vlm`` (``cache_path``, ``no_cache``, ``replay``;
            never a key).
        threshold: location match threshold (0..100): a goal matches a sign's location at
            a fuzzy score of at least this.
    """

    name: str = "geometric"
    vlm: str | None = None
    vlm_options: dict[str, Any] = field(default_factory=dict)
    threshold: float = DEFAULT_MATCH_THRESHOLD

    def create(self) -> Reasoner:
        """The reasoner this names (:func:`make_reasoner`; ``vlm_options`` reach only a VLM)."""
        return make_reasoner(self.name, vlm_spec=self.vlm, vlm_options=self.vlm_options if self.name == "vlm" else None)
