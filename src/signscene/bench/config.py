"""One benchmark configuration (:class:`BenchConfig`) and the reasoner it names.

Perception reads no simulator truth unless asked: ``oracle`` names the stages (``signs``,
``paths``, ``structures``) whose backend becomes ``annotations`` (simulator truth), and every
summary says which stages used truth (:meth:`BenchConfig.label`). :meth:`BenchConfig.effective`
is the configuration as run: the method's forced settings (:mod:`signscene.bench.scenes`),
then the oracle stages.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

from signscene.bench.methods import METHODS, ORACLE_STAGES, parse_oracle
from signscene.build import TRUTH_BACKEND, resolve_structures, truth_roles
from signscene.errors import ConfigError
from signscene.map.render import RenderConfig
from signscene.reason.ground import Reasoner

__all__ = ["BenchConfig", "reasoner_for"]


@dataclass(frozen=True, slots=True, kw_only=True)
class BenchConfig:
    """One benchmark configuration (recorded in ``summary.json``).

    Attributes:
        method: one of :data:`~signscene.bench.methods.METHODS`.
        signs: sign detector.
        paths: path segmenter (``reasonnav`` forces ``geometric``).
        structures: structure detector (default ``geometric``, offline, from depth) or
            ``none``; ``annotations`` is simulator truth, the same as ``oracle`` ``structures``.
        oracle: stages (of :data:`~signscene.bench.methods.ORACLE_STAGES`) whose backend becomes simulator truth
            (``annotations``), for ablations; empty for perception only.
        parser: sign parser (``reasonnav`` forces its own vocabulary).
        reasoner: ``geometric`` or ``vlm``.
        vlm: VLM spec for VLM parsing/reasoning.
        threshold: location match threshold (0..100).
        render: how the map around a query's matched sign is drawn (in ``summary.json`` as a
            dict: ``RenderConfig(**summary["config"]["render"])`` gives it back).
        stride: use every n-th frame.
        keyframes: keyframes and tracking between them (:mod:`signscene.fuse.keyframes`);
            False runs every backend on every frame.
        max_views: views parsed per sign (``no-temporal``: 1).
        prompts: prompt set of the ``vlm`` parser: ``signscene`` (ours) or ``paper`` (the
            paper's appendix B prompts, verbatim); the summary names the set used.
        depth: depth estimator for the build, or None (sensor depth).
        masks: mask refiner for the detections' boxes (e.g. ``sam2``), or None.
        backend_options: extra options per perception role (e.g. ``models_dir``).
        seed: seed of the ``random`` method.
        min_confidence: query points are lifted from depth pixels of at least this confidence
            (0..2; 0 uses every pixel with depth).
    """

    method: str = "signscene"
    signs: str = "ocr"
    paths: str = "seeded"
    structures: str = "geometric"
    oracle: tuple[str, ...] = ()
    parser: str = "offline"
    reasoner: str = "geometric"
    vlm: str | None = None
    threshold: float = 90.0
    render: RenderConfig = field(default_factory=RenderConfig)
    stride: int = 1
    keyframes: bool = True
    max_views: int = 3
    prompts: str = "signscene"
    depth: str | None = None
    masks: str | None = None
    backend_options: dict[str, dict[str, Any]] = field(default_factory=dict)
    vlm_options: dict[str, Any] = field(default_factory=dict)
    """``cache_path``, ``no_cache``, ``replay`` for the VLM (never a key)."""
    seed: int = 0
    min_confidence: int = 1

    def effective(self) -> BenchConfig:
        """The configuration as run: the method's forced settings, then the oracle stages."""
        if self.method not in METHODS:
            raise ConfigError(f"unknown method {self.method!r}; choose one of {', '.join(METHODS)}")
        if self.min_confidence not in (0, 1, 2):
            raise ConfigError(f"min_confidence must be 0, 1 or 2 (depth confidence levels), got {self.min_confidence!r}")
        oracle = parse_oracle(self.oracle if isinstance(self.oracle, str) else ",".join(self.oracle))
        config = replace(self, structures=resolve_structures(self.structures) or "none", oracle=oracle)
        if self.method == "reasonnav":
            config = replace(config, paths="geometric", parser="reasonnav")
        elif self.method == "no-temporal":
            config = replace(config, max_views=1)
        from signscene.signs.understand import prompt_set_used

        prompt_set_used(config.parser, vlm_spec=config.vlm, prompts=config.prompts)  # raises on a bad combination
        return replace(config, **{stage: TRUTH_BACKEND for stage in oracle})

    def perception(self) -> dict[str, str]:
        """The resolved backend of each oracle-able stage (``signs``, ``paths``, ``structures``)."""
        if self.method == "random":
            return {stage: "none" for stage in ORACLE_STAGES}
        config = self.effective()
        return {stage: getattr(config, stage) for stage in ORACLE_STAGES}

    def truth_stages(self) -> list[str]:
        """The stages whose backend reads simulator truth, by ``oracle`` or by name."""
        return [stage for stage in ORACLE_STAGES if stage in truth_roles(self.perception())]

    def label(self) -> str:
        """The method, with the stages that used truth: ``signscene+oracle(structures)``."""
        truth = self.truth_stages()
        return self.method + (f"+oracle({','.join(truth)})" if truth else "")


def reasoner_for(config: BenchConfig) -> Reasoner:
    """The reasoner ``config`` names (``geometric``, or ``vlm`` with its VLM spec and options)."""
    from signscene.reason.factory import make_reasoner

    return make_reasoner(config.reasoner, vlm_spec=config.vlm, vlm_options=config.vlm_options if config.reasoner == "vlm" else None)
