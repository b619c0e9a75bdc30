"""Sign understanding for a built scene: each fused sign's best views, rectified, parsed, merged.

Chooses the parser by name from :mod:`signscene.signs.registry` (``offline``, ``vlm``, and the
table 2 baselines ``agrawal`` and ``reasonnav``: VLM prompts when a VLM is given, else the offline
parser's output projected onto their reduced vocabularies) and applies it to every sign of a
scene, reading only the frames in the sign's own candidate views (memory stays bounded on long
recordings).

The ``vlm`` parser asks with one of two prompt sets (:data:`VLM_PROMPT_SETS`): ``signscene``
(ours, the default) or ``paper`` (the paper's appendix B prompts, verbatim);
:func:`prompt_set_used` names the set a parser choice runs with, for reports.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import Any

from signscene.errors import ConfigError, DataError
from signscene.io.signgapore import Scenario
from signscene.map.scene import SceneSign, SignParse, SignScene
from signscene.signs.base import SignParser
from signscene.signs.registry import PARSERS, parser_spec

__all__ = ["PARSERS", "VLM_PROMPT_SETS", "make_parser", "make_scene_parser", "parse_scene", "prompt_set_used"]

log = logging.getLogger(__name__)

VLM_PROMPT_SETS = ("signscene", "paper")
"""Prompt sets the ``vlm`` parser can use: ours (default) and the paper's, verbatim."""


def prompt_set_used(name: str, *, vlm_spec: str | None = None, prompts: str = "signscene") -> str:
    """The prompt set a parser choice asks its VLM with, or ``none`` for an offline parser.

    Raises:
        ConfigError: Unknown parser or prompt set, or ``prompts`` other than ``signscene``
            for a parser that does not take it (the baselines have their own prompts).

    Example:
        >>> prompt_set_used("vlm", vlm_spec="openai:gpt-5", prompts="paper")
        'paper'
        >>> prompt_set_used("agrawal", vlm_spec="openai:gpt-5"), prompt_set_used("offline")
        ('agrawal', 'none')
    """
    parser_spec(name)  # an unknown name raises here, listing the known ones
    if prompts not in VLM_PROMPT_SETS:
        raise ConfigError(f"unknown prompt set {prompts!r}; choose one of {', '.join(VLM_PROMPT_SETS)}")
    if prompts != "signscene" and name != "vlm":
        why = "asks no VLM" if name == "offline" else "has its own prompts"
        raise ConfigError(f"--prompts {prompts} applies to the vlm parser only; parser {name!r} {why}")
    if name == "offline" or (name in ("agrawal", "reasonnav") and vlm_spec is None):
        return "none"
    return prompts if name == "vlm" else name


def make_parser(
    name: str, *, vlm_spec: str | None = None, vlm_options: dict[str, Any] | None = None, prompts: str = "signscene"
) -> SignParser:
    """A sign parser by name (see the module docstring); ``vlm_options`` go to ``create_vlm``.

    Args:
        name: One of :data:`PARSERS`, or a parser added with
            :func:`~signscene.signs.registry.register_parser`.
        vlm_spec: The VLM (``provider:model``); needed by ``vlm``, optional for the baselines.
        vlm_options: ``cache_path``, ``no_cache``, ``replay``.
        prompts: The ``vlm`` parser's prompt set, one of :data:`VLM_PROMPT_SETS`.
    """
    used = prompt_set_used(name, vlm_spec=vlm_spec, prompts=prompts)
    return parser_spec(name).factory(vlm_spec=vlm_spec, vlm_options=dict(vlm_options or {}), prompts=used)


def parse_scene(scene: SignScene, scenario: Scenario, parser: SignParser, *, max_views: int = 3) -> SignScene:
    """Every sign of ``scene`` read from its best views in ``scenario`` (temporal merge)."""
    from signscene.signs.pipeline import read_sign

    signs: list[SceneSign] = []
    for sign in scene.signs:
        frames = []
        for view in sign.views:
            try:
                frames.append(scenario.frame_by_id(view.frame_index))
            except DataError as exc:
                log.warning("sign %d: cannot read frame %d: %s", sign.id, view.frame_index, exc)
        if not frames:
            reason = "no view within tau_dist / tau_angle" if not sign.views else "no readable frame"
            signs.append(sign.with_cues((), (SignParse(frame_index=-1, parser=parser.name, cues=(), failure=reason),)))
            continue
        signs.append(read_sign(sign, frames, parser, max_views=max_views))
    return scene.with_signs(tuple(signs))


def make_scene_parser(
    name: str,
    *,
    vlm_spec: str | None = None,
    vlm_options: dict[str, Any] | None = None,
    max_views: int = 3,
    prompts: str = "signscene",
) -> Callable[[SignScene, Scenario], SignScene]:
    """A ``parse_signs`` function for :func:`signscene.build.build_scene` (arguments as :func:`make_parser`).

    Inside an executor's task (:func:`signscene.parallel.in_task`: a benchmark scenario) an
    offline parser is made once per worker and kept for its next tasks (its OCR and symbol
    models take seconds to load); a VLM parser, which counts its calls, is made each time.
    """
    from signscene.parallel import in_task, worker_cache

    def made() -> SignParser:
        return make_parser(name, vlm_spec=vlm_spec, vlm_options=vlm_options, prompts=prompts)

    parser = worker_cache(("sign-parser", name, prompts), made) if in_task() and name != "vlm" and vlm_spec is None else made()

    def parse(scene: SignScene, scenario: Scenario) -> SignScene:
        return parse_scene(scene, scenario, parser, max_views=max_views)

    return parse
