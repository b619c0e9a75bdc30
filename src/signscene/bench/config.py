"""One benchmark configuration (:class:`BenchConfig`): a build, a reasoner, and what the benchmark adds.

A :class:`BenchConfig` holds a :class:`~signscene.build.BuildConfig` (``build``: the perception
backends and fusion of each scenario's scene) and a
:class:`~signscene.reason.factory.ReasonerConfig` (``reasoner``: the reasoner, its VLM and the
location match threshold), beside the benchmark's own fields (method, oracle stages, sign
parser, map rendering, query lifting).

Perception reads no simulator truth unless asked: ``oracle`` names the stages (``signs``,
``paths``, ``structures``) whose backend becomes ``annotations`` (simulator truth), and every
summary says which stages used truth (:meth:`BenchConfig.label`). :meth:`BenchConfig.effective`
is the configuration as run: the method's forced settings (:mod:`signscene.bench.scenes`),
then the oracle stages.

``summary.json`` records the configuration as one flat object (:meth:`BenchConfig.to_json_dict`,
the keys summaries have always had); :meth:`BenchConfig.from_json_dict` reads it back.
"""

from __future__ import annotations

import copy
from dataclasses import asdict, dataclass, field, replace
from typing import Any

from signscene.bench.methods import METHODS, ORACLE_STAGES, parse_oracle
from signscene.errors import ConfigError
from signscene.fuse import FusionConfig
from signscene.fuse.keyframes import KeyframeConfig
from signscene.map.render import RenderConfig
from signscene.pipeline.config import BuildConfig, resolve_structures
from signscene.reason.factory import ReasonerConfig
from signscene.truth import TRUTH_BACKEND, truth_roles

__all__ = ["BenchConfig"]


@dataclass(frozen=True, slots=True, kw_only=True)
class BenchConfig:
    """One benchmark configuration (recorded in ``summary.json``).

    Attributes:
        method: the benchmarked method, by name (:data:`~signscene.bench.methods.METHODS`).
        build: perception backends and fusion of each scenario's scene (``reasonnav``
            forces ``geometric`` paths; ``structures="annotations"`` is simulator truth, the
            same as ``oracle`` ``structures``).
        reasoner: the reasoner, its VLM (also the ``vlm`` sign parser's) and the location
            match threshold.
        oracle: stages (of :data:`~signscene.bench.methods.ORACLE_STAGES`) whose backend becomes
            simulator truth (``annotations``), for ablations; empty for perception only.
        parser: sign parser (``offline``, ``vlm``, ``agrawal``, ``reasonnav``; the
            ``reasonnav`` method forces its own vocabulary).
        prompts: prompt set of the ``vlm`` parser: ``signscene`` (ours) or ``paper`` (the
            paper's appendix B prompts, verbatim); the summary names the set used.
        max_views: views parsed per sign (``no-temporal``: 1).
        render: how the map around a query's matched sign is drawn.
        seed: seed of the ``random`` method.
        min_confidence: query points are lifted from depth pixels of at least this confidence
            (0..2; 0 uses every pixel with depth).
    """

    method: str = "signscene"
    build: BuildConfig = field(default_factory=BuildConfig)
    reasoner: ReasonerConfig = field(default_factory=ReasonerConfig)
    oracle: tuple[str, ...] = ()
    parser: str = "offline"
    prompts: str = "signscene"
    max_views: int = 3
    render: RenderConfig = field(default_factory=RenderConfig)
    seed: int = 0
    min_confidence: int = 1

    def effective(self) -> BenchConfig:
        """The configuration as run: the method's forced settings, then the oracle stages."""
        if self.method not in METHODS:
            raise ConfigError(f"unknown method {self.method!r}; choose one of {', '.join(METHODS)}")
        if self.min_confidence not in (0, 1, 2):
            raise ConfigError(f"min_confidence must be 0, 1 or 2 (depth confidence levels), got {self.min_confidence!r}")
        oracle = parse_oracle(self.oracle if isinstance(self.oracle, str) else ",".join(self.oracle))
        build = replace(self.build, structures=resolve_structures(self.build.structures) or "none")
        config = replace(self, build=build, oracle=oracle)
        if self.method == "reasonnav":
            config = replace(config, build=replace(build, paths="geometric"), parser="reasonnav")
        elif self.method == "no-temporal":
            config = replace(config, max_views=1)
        from signscene.signs.understand import prompt_set_used

        prompt_set_used(config.parser, vlm_spec=config.reasoner.vlm, prompts=config.prompts)  # raises on a bad combination
        return replace(config, build=replace(config.build, **{stage: TRUTH_BACKEND for stage in oracle}))

    def perception(self) -> dict[str, str]:
        """The resolved backend of each oracle-able stage (``signs``, ``paths``, ``structures``)."""
        if self.method == "random":
            return {stage: "none" for stage in ORACLE_STAGES}
        config = self.effective()
        return {stage: getattr(config.build, stage) for stage in ORACLE_STAGES}

    def truth_stages(self) -> list[str]:
        """The stages whose backend reads simulator truth, by ``oracle`` or by name."""
        return [stage for stage in ORACLE_STAGES if stage in truth_roles(self.perception())]

    def label(self) -> str:
        """The method, with the stages that used truth: ``signscene+oracle(structures)``."""
        truth = self.truth_stages()
        return self.method + (f"+oracle({','.join(truth)})" if truth else "")

    def to_json_dict(self) -> dict[str, Any]:
        """The flat record of ``summary.json``'s ``config``, in its established key order.

        ``keyframes`` is ``build.keyframes.enabled`` while the other keyframe parameters are
        the defaults (the whole :class:`~signscene.fuse.keyframes.KeyframeConfig` otherwise);
        ``fusion`` is present only when it is not the default
        :class:`~signscene.fuse.FusionConfig`. ``render`` is a dict:
        ``RenderConfig(**record["render"])`` gives it back. ``oracle`` stays a tuple (a
        JSON list once written), as ``report.md`` has always shown it.
        """
        build, reasoner = self.build, self.reasoner
        keyframes = build.keyframes
        record: dict[str, Any] = {
            "method": self.method, "signs": build.signs, "paths": build.paths, "structures": build.structures,
            "oracle": self.oracle, "parser": self.parser,
            "reasoner": reasoner.name, "vlm": reasoner.vlm, "threshold": reasoner.threshold, "render": asdict(self.render),
            "stride": build.stride,
            "keyframes": keyframes.enabled if keyframes == KeyframeConfig(enabled=keyframes.enabled) else asdict(keyframes),
        }
        if build.fusion != FusionConfig():
            record["fusion"] = asdict(build.fusion)
        record.update({
            "max_views": self.max_views, "prompts": self.prompts, "depth": build.depth, "masks": build.masks,
            "backend_options": copy.deepcopy(build.backend_options), "vlm_options": copy.deepcopy(reasoner.vlm_options),
            "seed": self.seed, "min_confidence": self.min_confidence,
        })
        return record

    @classmethod
    def from_json_dict(cls, record: dict[str, Any]) -> BenchConfig:
        """The configuration a ``summary.json`` ``config`` record (:meth:`to_json_dict`) describes.

        Raises:
            ConfigError: a record without one of the keys summaries carry.
        """
        try:
            keyframes = record["keyframes"]
            build = BuildConfig(
                signs=record["signs"], structures=record["structures"], paths=record["paths"], depth=record["depth"],
                masks=record["masks"], stride=record["stride"],
                keyframes=KeyframeConfig(enabled=keyframes) if isinstance(keyframes, bool) else KeyframeConfig(**keyframes),
                fusion=FusionConfig(**record["fusion"]) if "fusion" in record else FusionConfig(),
                backend_options=copy.deepcopy(record["backend_options"]),
            )
            reasoner = ReasonerConfig(name=record["reasoner"], vlm=record["vlm"],
                                      vlm_options=copy.deepcopy(record["vlm_options"]), threshold=record["threshold"])
            return cls(
                method=record["method"], build=build, reasoner=reasoner, oracle=tuple(record["oracle"]),
                parser=record["parser"], prompts=record["prompts"], max_views=record["max_views"],
                render=RenderConfig(**record["render"]), seed=record["seed"], min_confidence=record["min_confidence"],
            )
        except KeyError as exc:
            raise ConfigError(f"a summary's config record has no {exc.args[0]!r}; was it written by `signscene bench`?") from exc
