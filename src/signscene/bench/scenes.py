"""The SignScene each benchmark method gets to see for a scenario (:func:`build_for_method`).

Methods (:data:`~signscene.bench.methods.METHOD_LABELS` is how reports name them):

* ``signscene``: the full map from every frame, signs parsed from their best views and merged.
* ``no-temporal``: the same, but each sign parsed from its single best view.
* ``reasonnav``: our ablation with ReasonNav's limitations as the paper describes them
  (cardinal directions, decide at first read, geometric paths): four cardinal directions
  only, paths from geometry alone, and the decision made right after the sign is read, from
  the frames seen up to then. It is not ReasonNav itself.
* ``egocentric``: no map: only the single frame that shows the sign best.
* ``random``: chance: a seeded uniform pick among the query's options (nothing is built;
  :func:`~signscene.bench.agents.random_letter`).
"""

from __future__ import annotations

from dataclasses import replace

from signscene.bench.config import BenchConfig
from signscene.build import build_scene, resolve_structures
from signscene.io.signgapore import Scenario
from signscene.map.scene import SignScene

__all__ = ["build_for_method"]


def _first_read_frame(scene: SignScene) -> int | None:
    views = [v.frame_index for s in scene.signs for v in s.views]
    return min(views) if views else None


def build_for_method(scenario: Scenario, config: BenchConfig) -> SignScene:
    """The SignScene a method gets to see for this scenario."""
    from signscene.signs.understand import make_scene_parser

    config = config.effective()
    build = replace(config.build, structures=resolve_structures(config.build.structures))
    parse = make_scene_parser(config.parser, vlm_spec=config.reasoner.vlm, vlm_options=config.reasoner.vlm_options,
                              max_views=config.max_views, prompts=config.prompts)
    if config.method in ("signscene", "no-temporal"):
        return build_scene(scenario, build, parse_signs=parse)
    full = build_scene(scenario, build)
    # The baselines decide from few frames (egocentric: one), where every sign may have been
    # seen once; the temporal filter on observations is part of what they lack.
    few = replace(build, stride=1, fusion=replace(build.fusion, sign_min_observations=1))
    if config.method == "reasonnav":
        # Decide right after the sign is first read well: frames up to then, nothing later.
        first = _first_read_frame(full)
        if first is None:
            return parse(full, scenario)
        upto = scenario.position_of(first)
        partial = _SubScenario(scenario, list(range(0, upto + 1, build.stride)))
        return build_scene(partial, few, parse_signs=parse)  # type: ignore[arg-type]
    # egocentric: the single frame that shows a sign best.
    best = max(((v.rank_score, v.frame_index) for s in full.signs for v in s.views), default=None)
    if best is None:
        return parse(full, scenario)
    partial = _SubScenario(scenario, [scenario.position_of(best[1])])
    return build_scene(partial, few, parse_signs=parse)  # type: ignore[arg-type]


class _SubScenario:
    """A view of a scenario restricted to some frame positions (same reader, same files)."""

    def __init__(self, scenario: Scenario, positions: list[int]) -> None:
        self._s = scenario
        self._positions = positions
        self.root = scenario.root
        self.frame_ids = scenario.frame_ids[positions]
        self.skipped_poses = scenario.skipped_poses
        self.annotations_dir = scenario.annotations_dir

    def __len__(self) -> int:
        return len(self._positions)

    def __getitem__(self, i: int):  # type: ignore[no-untyped-def]
        return self._s[self._positions[i]]

    def frame_by_id(self, frame_id: int):  # type: ignore[no-untyped-def]
        return self._s.frame_by_id(frame_id)

    def position_of(self, frame_id: int) -> int:
        return self._positions.index(self._s.position_of(frame_id))
