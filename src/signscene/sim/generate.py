"""Procedural worlds: one junction region with signs, from an environment type and a seed.

>>> world = generate_world("hospital_a", 3)
>>> world.env.value, len(world.signs) >= 1
('hospital_a', True)

Everything random is drawn from one ``np.random.Generator`` seeded with ``(seed, env)``, in a
fixed order, so the same arguments give a byte-identical world JSON. A draw that gives an
unusable layout (arms overlapping, no place for a sign that is unambiguous about every
branch) is discarded and the generator draws again.

A ``difficulty`` other than ``easy`` (:mod:`signscene.sim.difficulty`) lets arms come closer
(and may turn one path arm into a narrow fork with its neighbour), allows schematic arrows,
and adds distractor boards and pillars in front of signs; its extra draws (the fork's while the
arms are planned, the rest after the easy world's) come from the same generator and are only
made at that difficulty, so ``easy`` worlds are unchanged.
"""

from __future__ import annotations

import math

import numpy as np
import shapely
from shapely.geometry import Polygon
from shapely.geometry.polygon import orient
from shapely.ops import unary_union

from signscene.errors import ConfigError
from signscene.instructions import StructureClass
from signscene.sim.difficulty import Difficulty, DifficultyPreset, preset
from signscene.sim.distractors import place_distractors, place_occluders
from signscene.sim.envs import EnvSpec, EnvType, Topology, env_spec, jitter_look
from signscene.sim.layout import Layout, LayoutRejected, build_layout, level_rise_m, plan_arms
from signscene.sim.props import place_props
from signscene.sim.sign_rules import ArrowRules
from signscene.sim.signage import place_signs
from signscene.sim.structures import floor_opening, footprint, place_bay
from signscene.sim.vocabulary import Vocabulary
from signscene.sim.world import Branch, BranchKind, Structure, Wall, World

__all__ = ["generate_world"]

_ENV_INDEX = {env: k for k, env in enumerate(EnvType)}


class _Names:
    """Draws destination names so that no name contains another (a goal matches one row)."""

    def __init__(self, rng: np.random.Generator) -> None:
        self.rng = rng
        self.used: list[str] = []

    def _clashes(self, name: str) -> bool:
        low = name.lower()
        return any(low in u.lower() or u.lower() in low for u in self.used)

    def take(self, pool: tuple[str, ...], count: int, prefix: str = "") -> tuple[str, ...]:
        out = []
        for k in self.rng.permutation(len(pool)):
            if len(out) == count:
                break
            name = pool[int(k)]
            if self._clashes(name):
                continue
            self.used.append(name)
            out.append(prefix + name if prefix else name)
        return tuple(out)


def _structure_names(names: _Names, vocab: Vocabulary, s: Structure, rng: np.random.Generator
                     ) -> tuple[str, ...]:
    count = int(rng.integers(1, 4))
    if s.structure_class is StructureClass.LIFT:
        up = names.take(vocab.upper, max(1, count - 1))
        return up + names.take(vocab.lower, 1)
    if s.structure_class is StructureClass.TRAVELATOR:
        return names.take(vocab.far, count)
    if s.level_change > 0:
        prefix = vocab.upper_prefix if rng.random() < 0.5 else ""
        return names.take(vocab.upper, count, prefix)
    prefix = vocab.lower_prefix if rng.random() < 0.5 else ""
    return names.take(vocab.lower, count, prefix)


def _branches(spec: EnvSpec, layout: Layout, rng: np.random.Generator, ceiling: float, names: _Names
              ) -> tuple[list[Branch], list[Structure]]:
    branches: list[Branch] = []
    structures: list[Structure] = []
    for arm in layout.arms:
        plan = arm.plan
        if not plan.structures:
            count = int(rng.integers(1, 3)) if plan.is_arrival else int(rng.integers(2, 5))
            entry = arm.direction * (arm.start_m + 0.5)
            turn = arm.turn_xy
            exit_xy = arm.exit_xy
            branches.append(Branch(
                id=len(branches), kind=BranchKind.PATH,
                centreline_xy=tuple((float(x), float(y)) for x, y in arm.centreline),
                width_m=plan.width_m, entry_point=(float(entry[0]), float(entry[1]), 0.0),
                exit_point=(float(exit_xy[0]), float(exit_xy[1]), 0.0),
                turn_point=None if turn is None else (float(turn[0]), float(turn[1]), 0.0),
                destinations=names.take(spec.vocabulary.destinations, count),
                extension_m=plan.extension_m))
            continue
        ids = [len(branches) + k for k in range(len(plan.structures))]
        placed = place_bay(plan.structures, first_id=len(structures), branch_ids=ids,
                           direction=arm.direction, start_xy=arm.direction * arm.start_m,
                           bay_width_m=plan.width_m, bay_length_m=plan.first_leg_m,
                           rise_m=level_rise_m(spec, ceiling), ceiling_m=ceiling)
        for s in placed:
            branches.append(Branch(
                id=len(branches), kind=BranchKind.STRUCTURE,
                centreline_xy=((0.0, 0.0), (s.entry_point[0], s.entry_point[1])),
                width_m=plan.width_m, entry_point=s.entry_point, exit_point=s.entry_point,
                turn_point=None, destinations=_structure_names(names, spec.vocabulary, s, rng),
                structure_id=s.id))
            structures.append(s)
    if any(not b.destinations for b in branches):
        raise LayoutRejected("ran out of destination names")
    return branches, structures


def _single(geometry: shapely.Geometry, what: str) -> Polygon:
    if not isinstance(geometry, Polygon) or not geometry.is_valid or geometry.is_empty:
        raise LayoutRejected(f"{what} is not one valid polygon")
    return orient(geometry, 1.0)


def _rules(p: DifficultyPreset) -> ArrowRules:
    return ArrowRules(arrow_tolerance_rad=math.radians(p.arrow_tolerance_deg),
                      min_separation_rad=math.radians(p.min_separation_deg),
                      schematic_probability=p.schematic_probability,
                      unambiguous_margin_rad=math.radians(p.unambiguous_margin_deg))


def _attempt(spec: EnvSpec, seed: int, rng: np.random.Generator, ceiling: float,
             level: DifficultyPreset) -> World:
    names_t, weights = zip(*spec.topologies, strict=True)
    w = np.asarray(weights, dtype=np.float64)
    topology = Topology(names_t[int(rng.choice(len(names_t), p=w / w.sum()))])
    plans = plan_arms(spec, topology, rng, ceiling_m=ceiling, spread=level.arm_spread,
                      close_pair_probability=level.close_pair_probability, close_pair_deg=level.close_pair_hub_deg)
    heading = float(rng.uniform(-math.pi, math.pi))
    layout = build_layout(plans, topology, heading, rng)
    names = _Names(rng)
    branches, structures = _branches(spec, layout, rng, ceiling, names)
    taken = [fp for s in structures if (fp := footprint(s)) is not None]
    holes = [h for s in structures if (h := floor_opening(s)) is not None]
    walkable = _single(layout.region.difference(unary_union(taken)) if taken else layout.region,
                       "walkable area")
    floor = _single(layout.region.difference(unary_union(holes)) if holes else layout.region,
                    "floor")
    header_count = int(rng.choice(3, p=[0.4, 0.45, 0.15]))
    header = names.take(spec.vocabulary.locational, header_count)
    count = int(rng.choice([1, 2, 3], p=[0.45, 0.4, 0.15]))
    signs = place_signs(layout, branches, structures, spec, topology, ceiling_m=ceiling,
                        count=count, header=header, rng=rng, rules=_rules(level))
    if not signs:
        raise LayoutRejected("no unambiguous place for the first sign")
    look = jitter_look(spec.look, rng)
    wall_rgb = look.wall.base_rgb if look.wall is not None else (200, 200, 200)
    props = place_props(layout, branches, structures, signs, spec, topology, ceiling_m=ceiling,
                        wall_rgb=wall_rgb, rng=rng)
    if level.difficulty is not Difficulty.EASY:
        lo, hi = level.distractor_boards
        props += place_distractors(layout, signs, structures, props, count=int(rng.integers(lo, hi + 1)),
                                   outdoor=spec.outdoor, rng=rng)
        allowed = floor.buffer(6.0) if spec.outdoor else walkable
        props += place_occluders(signs, structures, props, allowed,
                                 probability=level.occluder_probability,
                                 height_m=3.0 if spec.outdoor else ceiling, rng=rng)
    walls = () if spec.outdoor else tuple(
        Wall(id=k, start_xy=(float(a[0]), float(a[1])), end_xy=(float(b[0]), float(b[1])),
             height_m=ceiling)
        for k, (a, b) in enumerate(layout.wall_segments))
    return World(seed=seed, env=spec.env, topology=topology, outdoor=spec.outdoor, look=look,
                 ceiling_height_m=ceiling, walkable=walkable, floor=floor, arrival_branch_id=0,
                 branches=tuple(branches), structures=tuple(structures), signs=tuple(signs),
                 walls=walls, props=tuple(props))


def generate_world(env: EnvType | str, seed: int, *, difficulty: Difficulty | str = Difficulty.EASY,
                   max_attempts: int = 200) -> World:
    """Generate a world of environment type ``env`` from ``seed``.

    Args:
        env: Environment type (see :class:`signscene.sim.envs.EnvType`).
        seed: Any non-negative integer; equal arguments give identical worlds.
        difficulty: Preset name (see :mod:`signscene.sim.difficulty`).
        max_attempts: Layout draws to try before giving up.

    Raises:
        ConfigError: ``env`` or ``difficulty`` is unknown, or no usable layout was drawn.
    """
    spec = env_spec(env)
    level = preset(difficulty)
    if seed < 0:
        raise ConfigError(f"seed must be a non-negative integer, got {seed}")
    rng = np.random.default_rng([int(seed), _ENV_INDEX[spec.env]])
    ceiling = 3.0 if spec.outdoor else float(rng.uniform(*spec.wall_height_m))
    reasons: dict[str, int] = {}
    for _ in range(max_attempts):
        try:
            return _attempt(spec, seed, rng, ceiling, level)
        except LayoutRejected as exc:
            reasons[str(exc)] = reasons.get(str(exc), 0) + 1
    raise ConfigError(f"no usable {spec.env.value} layout for seed {seed} in {max_attempts} "
                      f"draws ({reasons}); try another seed")
