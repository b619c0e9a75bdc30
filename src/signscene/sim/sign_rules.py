"""What a board says about a branch: the symbol rules of the simulator's signs.

A sign is always right about its world. For a board with frame ``world_from_sign`` and a
branch, the row's symbol is chosen from the branch's geometry seen in that frame:

* a path branch gets the single arrow nearest the bearing of its exit point, if that
  bearing is within :data:`ARROW_TOLERANCE_RAD` of the arrow (else it is left off);
* an L-shaped path branch gets the compound arrow whose first leg is nearest the bearing of
  the corner and whose second leg is nearest the direction after it (both within
  :data:`COMPOUND_TOLERANCE_RAD`);
* a structure branch gets its structure's symbol (``up-escalator``, ``lift``, ...).

A board may refer only to path branches at least :data:`MIN_SEPARATION_RAD` apart in bearing
(:func:`well_separated`). Those limits are the ``easy`` preset's; :class:`ArrowRules` carries a
preset's own (see :mod:`signscene.sim.difficulty`): closer branches, and *schematic* arrows
(:func:`schematic_arrow`), a neighbouring arrow 45 degrees on that is still within the
tolerance of its branch and clearly nearer to it than to any other path branch.
:mod:`signscene.sim.signage` puts the boards up.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from signscene.geometry import invert, transform_points
from signscene.instructions import Instruction, StructureClass, meaning
from signscene.sim.world import Branch, BranchKind, Structure

__all__ = [
    "ARROW_TOLERANCE_RAD",
    "COMPOUND_TOLERANCE_RAD",
    "MIN_SEPARATION_RAD",
    "ROW_ORDER",
    "ArrowRules",
    "BranchBearings",
    "angle_diff",
    "branch_bearings",
    "instruction_for_branch",
    "names_one_branch",
    "schematic_arrow",
    "well_separated",
]

ARROW_TOLERANCE_RAD = math.radians(17.5)
"""Largest gap between an exit's bearing and its arrow's (arrows are 45 degrees apart)."""
COMPOUND_TOLERANCE_RAD = math.radians(25.0)
"""Largest gap between each leg of an L-shaped branch and its compound arrow's legs."""
MIN_SEPARATION_RAD = math.radians(35.0)
"""Smallest bearing gap between two path branches a board may point to."""



@dataclass(frozen=True, slots=True, kw_only=True)
class ArrowRules:
    """How closely a board's arrows follow the junction (defaults: the ``easy`` preset).

    Attributes:
        arrow_tolerance_rad: Largest gap between an exit's bearing and its arrow's.
        min_separation_rad: Smallest bearing gap between two path branches a board may name.
        schematic_probability: Chance that a single arrow is swapped for its neighbour
            towards the branch (see the module docstring).
        unambiguous_margin_rad: A schematic arrow must be at least this much nearer its
            branch than any other path branch.
    """

    arrow_tolerance_rad: float = ARROW_TOLERANCE_RAD
    min_separation_rad: float = MIN_SEPARATION_RAD
    schematic_probability: float = 0.0
    unambiguous_margin_rad: float = 0.0


_ARROWS = (Instruction.FORWARD, Instruction.FORWARD_LEFT, Instruction.LEFT,
           Instruction.BACKWARDS_LEFT, Instruction.BACKWARDS, Instruction.BACKWARDS_RIGHT,
           Instruction.RIGHT, Instruction.FORWARD_RIGHT)
_COMPOUNDS = (Instruction.FORWARD_THEN_LEFT, Instruction.FORWARD_THEN_RIGHT,
              Instruction.LEFT_THEN_FORWARD, Instruction.RIGHT_THEN_FORWARD)
ROW_ORDER = {instr: k for k, instr in enumerate(
    (*_ARROWS[:3], *_COMPOUNDS, *_ARROWS[6:], *_ARROWS[3:6], Instruction.U_TURN))}


def angle_diff(a: float, b: float) -> float:
    """Absolute difference of two angles, radians in [0, pi]."""
    return abs((a - b + math.pi) % (2 * math.pi) - math.pi)


@dataclass(frozen=True, slots=True, kw_only=True)
class BranchBearings:
    """A branch's directions as seen from a sign, radians in the sign frame.

    Attributes:
        exit_rad: Bearing of the exit point from the board centre.
        first_leg_rad: L-shaped branches: bearing of the corner from the board centre.
        second_leg_rad: L-shaped branches: direction from the corner to the exit.
    """

    exit_rad: float
    first_leg_rad: float | None = None
    second_leg_rad: float | None = None


def _bearing(sign_from_world: np.ndarray, point: Sequence[float]) -> float:
    p = transform_points(sign_from_world, np.asarray([point], dtype=np.float64))[0]
    return math.atan2(p[1], p[0])


def branch_bearings(branch: Branch, world_from_sign: np.ndarray) -> BranchBearings:
    """Bearings of a branch in a sign's frame (see :class:`BranchBearings`)."""
    sign_from_world = invert(world_from_sign)
    exit_rad = _bearing(sign_from_world, branch.exit_point)
    if branch.turn_point is None:
        return BranchBearings(exit_rad=exit_rad)
    leg = np.subtract(branch.exit_point, branch.turn_point)
    leg_sign = sign_from_world[:3, :3] @ leg
    return BranchBearings(exit_rad=exit_rad,
                          first_leg_rad=_bearing(sign_from_world, branch.turn_point),
                          second_leg_rad=math.atan2(leg_sign[1], leg_sign[0]))


def _structure_symbol(structure: Structure, rng: np.random.Generator) -> Instruction:
    plain = rng.random() < 0.15
    kind = structure.structure_class
    if kind is StructureClass.ESCALATOR:
        if plain:
            return Instruction.ESCALATOR
        return Instruction.UP_ESCALATOR if structure.level_change > 0 else Instruction.DOWN_ESCALATOR
    if kind is StructureClass.STAIRS:
        if plain:
            return Instruction.STAIRS
        return Instruction.UP_STAIRS if structure.level_change > 0 else Instruction.DOWN_STAIRS
    return Instruction.LIFT if kind is StructureClass.LIFT else Instruction.TRAVELATOR


def instruction_for_branch(branch: Branch, world_from_sign: np.ndarray, *,
                           structure: Structure | None, rng: np.random.Generator,
                           tolerance_rad: float = ARROW_TOLERANCE_RAD) -> Instruction | None:
    """The symbol a sign at ``world_from_sign`` shows for ``branch``; ``None`` if no symbol fits.

    ``tolerance_rad`` bounds the gap between a single arrow and the branch's exit bearing.
    """
    if branch.kind is BranchKind.STRUCTURE:
        assert structure is not None
        return _structure_symbol(structure, rng)
    b = branch_bearings(branch, world_from_sign)
    if b.first_leg_rad is not None and b.second_leg_rad is not None:
        def cost(instr: Instruction) -> float:
            m = meaning(instr)
            assert m.first_leg_rad is not None and m.second_leg_rad is not None
            return max(angle_diff(b.first_leg_rad, m.first_leg_rad),
                       angle_diff(b.second_leg_rad, m.second_leg_rad))
        best = min(_COMPOUNDS, key=cost)
        return best if cost(best) <= COMPOUND_TOLERANCE_RAD else None
    best = min(_ARROWS, key=lambda i: angle_diff(b.exit_rad, meaning(i).bearing_rad or 0.0))
    if angle_diff(b.exit_rad, meaning(best).bearing_rad or 0.0) > tolerance_rad:
        return None
    return best


def schematic_arrow(instr: Instruction, branch: Branch, branches: Sequence[Branch],
               world_from_sign: np.ndarray, rules: ArrowRules) -> Instruction:
    """The neighbouring arrow towards ``branch``'s bearing, if it stays within the tolerance and
    unambiguous (nearer this branch, by the margin, than every other path branch); else ``instr``."""
    if branch.turn_point is not None or instr not in _ARROWS:
        return instr
    bearing = branch_bearings(branch, world_from_sign).exit_rad
    k = _ARROWS.index(instr)
    arrow = meaning(instr).bearing_rad or 0.0
    towards = 1 if (bearing - arrow + math.pi) % (2 * math.pi) - math.pi > 0 else -1
    candidate = _ARROWS[(k + towards) % len(_ARROWS)]
    at = meaning(candidate).bearing_rad or 0.0
    if angle_diff(bearing, at) > rules.arrow_tolerance_rad:
        return instr
    return candidate if names_one_branch(candidate, branch, branches, world_from_sign,
                                         rules.unambiguous_margin_rad) else instr


def names_one_branch(instr: Instruction, branch: Branch, branches: Sequence[Branch],
                     world_from_sign: np.ndarray, margin_rad: float) -> bool:
    """Whether the single arrow ``instr`` for straight path ``branch`` is at least ``margin_rad``
    nearer its exit's bearing than every other path branch's exit (or corner); other symbols and
    branches always are."""
    if branch.kind is not BranchKind.PATH or branch.turn_point is not None or instr not in _ARROWS:
        return True
    at = meaning(instr).bearing_rad or 0.0
    error = angle_diff(branch_bearings(branch, world_from_sign).exit_rad, at)
    for other in branches:
        if other.id == branch.id or other.kind is not BranchKind.PATH:
            continue
        ob = branch_bearings(other, world_from_sign)
        nearest = min(angle_diff(x, at) for x in (ob.exit_rad, ob.first_leg_rad) if x is not None)
        if nearest < error + margin_rad:
            return False
    return True


def well_separated(branches: Sequence[Branch], world_from_sign: np.ndarray,
               min_separation_rad: float = MIN_SEPARATION_RAD) -> bool:
    bearings = []
    for br in branches:
        if br.kind is not BranchKind.PATH:
            continue
        b = branch_bearings(br, world_from_sign)
        own = [b.exit_rad] if b.first_leg_rad is None else [b.exit_rad, b.first_leg_rad]
        bearings.append(own)
    for i in range(len(bearings)):
        for j in range(i + 1, len(bearings)):
            if min(angle_diff(a, c) for a in bearings[i] for c in bearings[j]) < min_separation_rad:
                return False
    return True
