"""The sign parser registry: name -> factory, as the perception backends and VLM providers have.

Each :class:`ParserSpec` holds a factory that imports its parser when called, so importing this
module imports no parser (the offline one loads rapidocr, the VLM one the VLM clients). The
factory takes keyword arguments only: ``vlm_spec`` (``provider:model``, or None), ``vlm_options``
(for ``create_vlm``) and ``prompts``, the prompt set :func:`signscene.signs.understand.prompt_set_used`
resolved for this parser (``none`` when it asks no VLM).

Example:
    >>> parser_names()
    ['offline', 'vlm', 'agrawal', 'reasonnav']
    >>> parser_spec("sideways")
    Traceback (most recent call last):
    ...
    signscene.errors.ConfigError: unknown parser 'sideways'; choose one of offline, vlm, agrawal, reasonnav

Adding a parser is one :class:`ParserSpec` in ``_BUILTIN`` (or a :func:`register_parser` call from
a plugin or a test).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from signscene.registry import Registry
from signscene.signs.base import SignParser

__all__ = ["PARSERS", "ParserSpec", "parser_names", "parser_spec", "register_parser", "unregister_parser"]


@dataclass(frozen=True, slots=True, kw_only=True)
class ParserSpec:
    """One registry entry.

    Attributes:
        name: What ``--parser`` calls it (``"offline"``, ``"vlm"``, ...).
        factory: Builds the parser from ``vlm_spec=``, ``vlm_options=`` and ``prompts=``.
        description: One line.
    """

    name: str
    factory: Callable[..., SignParser]
    description: str


def _offline(**_: Any) -> SignParser:
    from signscene.signs.offline import OfflineSignParser

    return OfflineSignParser()


def _vlm(*, vlm_spec: str | None, vlm_options: dict[str, Any], prompts: str) -> SignParser:
    from signscene.signs import vlm_parser
    from signscene.vlm import create_vlm

    return vlm_parser.VLMSignParser(create_vlm(vlm_spec, **vlm_options), prompts=vlm_parser.prompt_set(prompts))


def _baseline(vocabulary: str) -> Callable[..., SignParser]:
    """A table 2 baseline: its own VLM prompts given a VLM, else the offline parse on its vocabulary."""

    def factory(*, vlm_spec: str | None, vlm_options: dict[str, Any], prompts: str) -> SignParser:
        if vlm_spec is not None:
            return _vlm(vlm_spec=vlm_spec, vlm_options=vlm_options, prompts=prompts)
        from signscene.signs import baselines

        return baselines.ReducedVocabularyParser(_offline(), getattr(baselines, vocabulary))

    return factory


_BUILTIN: tuple[ParserSpec, ...] = (
    ParserSpec(name="offline", factory=_offline, description="rapidocr text, symbol classifier and layout (offline)"),
    ParserSpec(name="vlm", factory=_vlm, description="a VLM asked with the signscene or the paper's prompts"),
    ParserSpec(
        name="agrawal",
        factory=_baseline("AGRAWAL_VOCABULARY"),
        description="Agrawal et al.'s prompts, or without a VLM the offline parse on their reduced vocabulary",
    ),
    ParserSpec(
        name="reasonnav",
        factory=_baseline("REASONNAV_VOCABULARY"),
        description="ReasonNav's prompts, or without a VLM the offline parse on its four directions",
    ),
)

_PARSERS: Registry[ParserSpec] = Registry("parser", _BUILTIN)

PARSERS = _PARSERS.builtin
"""The built-in parsers, in the order the CLI lists them."""

parser_names = _PARSERS.names
"""Registered names, built-ins first in :data:`PARSERS` order, then in registration order."""
parser_spec = _PARSERS.get
"""The entry called ``name`` (a ``ConfigError`` listing the known names if there is none)."""
register_parser = _PARSERS.register
"""Add a parser (a plugin's, or a test's canned one); a taken name needs ``replace=True``."""
unregister_parser = _PARSERS.unregister
"""Remove a parser added with ``register_parser`` (built-ins stay)."""
