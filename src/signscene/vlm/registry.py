"""Spec strings and the provider registry: ``create_vlm("openai:gpt-5")``.

Spec grammar::

    spec     := provider ":" model [ "@" base_url ]
    provider := [a-z][a-z0-9_-]*            openai | gemini | anthropic | scripted | registered
    model    := any text                    may contain ":" and "@" (qwen2.5vl:7b, name@2024)
    base_url := ("http://" | "https://") ...   the first "@http://" or "@https://" starts it

Examples: ``openai:gpt-5``, ``gemini:gemini-2.5-pro``, ``anthropic:claude-sonnet-4-5``,
``openai:qwen2.5-vl@http://127.0.0.1:8000/v1``, ``scripted:demo`` (answers given as an
option). The spec comes from the CLI's ``--vlm`` or the ``SIGNSCENE_VLM`` environment
variable.
"""

from __future__ import annotations

import importlib
import inspect
import os
import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from signscene.errors import BackendError, ConfigError
from signscene.vlm.base import VLM
from signscene.vlm.cache import VLMCache

__all__ = [
    "VLM_ENV",
    "VLMSpec",
    "create_vlm",
    "known_providers",
    "parse_spec",
    "register_provider",
    "unregister_provider",
]

VLM_ENV = "SIGNSCENE_VLM"
"""Environment variable holding the default spec string."""

_SPEC = re.compile(r"^(?P<provider>[a-z][a-z0-9_-]*):(?P<model>.*?)(?:@(?P<base_url>https?://\S+))?$", re.DOTALL)

_BUILTIN: dict[str, str] = {
    "openai": "signscene.vlm.openai_vlm:OpenAIVLM",
    "gemini": "signscene.vlm.gemini_vlm:GeminiVLM",
    "anthropic": "signscene.vlm.anthropic_vlm:AnthropicVLM",
    "scripted": "signscene.vlm.scripted:ScriptedVLM",
}
_registry: dict[str, str | Callable[..., VLM]] = dict(_BUILTIN)


@dataclass(frozen=True, slots=True, kw_only=True)
class VLMSpec:
    """A parsed spec string."""

    provider: str
    model: str
    base_url: str | None = None

    def __str__(self) -> str:
        return f"{self.provider}:{self.model}" + (f"@{self.base_url}" if self.base_url else "")


def parse_spec(spec: str) -> VLMSpec:
    """Parse ``provider:model[@base_url]``.

    Example:
        >>> parse_spec("openai:qwen2.5-vl@http://127.0.0.1:8000/v1")
        VLMSpec(provider='openai', model='qwen2.5-vl', base_url='http://127.0.0.1:8000/v1')
        >>> parse_spec("openai:qwen2.5vl:7b").model
        'qwen2.5vl:7b'
    """
    match = _SPEC.match(spec.strip()) if isinstance(spec, str) else None
    if match is None:
        raise ConfigError(
            f"VLM spec must look like provider:model[@base_url], e.g. openai:gpt-5 or "
            f"openai:qwen2.5-vl@http://127.0.0.1:8000/v1; got {spec!r} (providers: {', '.join(known_providers())})"
        )
    model = match["model"].strip()
    if not model and match["provider"] != "scripted":
        raise ConfigError(f"VLM spec {spec!r} names no model; e.g. {match['provider']}:MODEL")
    return VLMSpec(provider=match["provider"], model=model, base_url=match["base_url"])


def known_providers() -> list[str]:
    """Names that ``create_vlm`` accepts, sorted."""
    return sorted(_registry)


def register_provider(name: str, factory: str | Callable[..., VLM]) -> None:
    """Add a provider: a VLM class (or factory taking ``model=``, ``base_url=``, options),
    or its ``"module:Class"`` path (imported on first use)."""
    if not re.fullmatch(r"[a-z][a-z0-9_-]*", name):
        raise ConfigError(f"provider name must match [a-z][a-z0-9_-]*, got {name!r}")
    if name in _registry:
        raise ConfigError(f"VLM provider {name!r} is already registered")
    _registry[name] = factory


def unregister_provider(name: str) -> None:
    """Remove a provider added with :func:`register_provider` (built-ins stay)."""
    if name in _BUILTIN:
        raise ConfigError(f"cannot unregister the built-in provider {name!r}")
    _registry.pop(name, None)


def _factory(provider: str) -> Callable[..., VLM]:
    entry = _registry.get(provider)
    if entry is None:
        raise BackendError(f"unknown VLM provider {provider!r}; known providers: {', '.join(known_providers())}")
    if isinstance(entry, str):
        module_name, _, attr = entry.partition(":")
        return getattr(importlib.import_module(module_name), attr)  # type: ignore[no-any-return]
    return entry


def _accepted_options(factory: Callable[..., VLM]) -> set[str] | None:
    """Keyword options a provider accepts (its own and the base class's), None if open-ended."""
    names: set[str] = set()
    classes = factory.__mro__ if isinstance(factory, type) else ()
    targets = [c.__init__ for c in classes if c is not object and "__init__" in vars(c)] or [factory]
    for target in targets:
        try:
            params = inspect.signature(target).parameters.values()
        except (TypeError, ValueError):
            return None
        names |= {p.name for p in params if p.kind is inspect.Parameter.KEYWORD_ONLY}
        if not isinstance(factory, type) and any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params):
            return None
    return names


def create_vlm(
    spec: str | VLMSpec | None = None,
    *,
    cache_path: str | Path | None = None,
    no_cache: bool = False,
    replay: bool = False,
    **options: Any,
) -> VLM:
    """Create a VLM from a spec string (or ``$SIGNSCENE_VLM`` when ``spec`` is None).

    Args:
        spec: ``provider:model[@base_url]`` (see the module docstring).
        cache_path: Reply cache file; default ``$SIGNSCENE_CACHE`` or
            ``~/.cache/signscene/vlm.sqlite``. Offline providers (scripted) use a cache
            only when a path is given or ``replay`` is set.
        no_cache: Neither read nor write the cache.
        replay: Answer only from the cache; a miss raises
            :class:`~signscene.vlm.cache.ReplayMissError`.
        **options: Provider and :class:`~signscene.vlm.base.VLM` options (``retry``,
            ``image_max_side_px``, ``answers`` for scripted, ...).

    Raises:
        ConfigError: Bad spec or options.
        BackendError: Unknown provider (the message lists the known ones), missing extra
            (names ``pip install 'signscene[vlm]'``), or missing API key (names the
            variable to set).

    Example:
        >>> vlm = create_vlm("scripted:demo", answers=["[A]"])
        >>> vlm.spec
        'scripted:demo'
    """
    if spec is None:
        spec = os.environ.get(VLM_ENV, "").strip()
        if not spec:
            raise ConfigError(
                f"no VLM chosen: pass --vlm SPEC or set {VLM_ENV} (e.g. openai:gpt-5, gemini:gemini-2.5-pro, "
                "anthropic:claude-sonnet-4-5, openai:MODEL@http://127.0.0.1:8000/v1)"
            )
    parsed = spec if isinstance(spec, VLMSpec) else parse_spec(spec)
    if no_cache and replay:
        raise ConfigError("--no-cache and --replay contradict each other: replay answers only from the cache")
    if "cache" in options:
        raise ConfigError("pass cache_path= (or no_cache=True) to create_vlm, not cache=")
    factory = _factory(parsed.provider)
    accepted = _accepted_options(factory)
    if accepted is not None:
        unknown = sorted(set(options) - accepted)
        if unknown:
            raise ConfigError(
                f"unknown option(s) {', '.join(unknown)} for the {parsed.provider!r} VLM; "
                f"accepted: {', '.join(sorted(accepted - {'model', 'base_url'}))}"
            )
    offline = isinstance(factory, type) and not factory.uses_network
    cache = None
    if not no_cache and (not offline or cache_path is not None or replay):
        cache = VLMCache(cache_path)
    kwargs: dict[str, Any] = {"model": parsed.model, "cache": cache, "replay": replay, **options}
    if parsed.base_url is not None:
        kwargs["base_url"] = parsed.base_url
    if not parsed.model:
        kwargs.pop("model")
    return factory(**kwargs)
