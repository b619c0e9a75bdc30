"""The table 2 baselines' reduced vocabularies, and offline analogues of those baselines.

* Agrawal et al. read signs into ``left``, ``right``, ``straight``, ``straight-left``,
  ``straight-right`` and ``locational``, without a symbol dictionary.
* ReasonNav (Chandaka et al.) reads the four cardinal directions, without a dictionary.

Their VLM prompts are in :mod:`signscene.signs.vlm` (``AGRAWAL_PROMPTS``,
``REASONNAV_PROMPTS``). So that the ablation also runs without a VLM, :func:`project_cues`
maps a full parse onto a reduced vocabulary the way a reader limited to it would answer:
an arrow becomes the allowed arrow nearest its bearing (a compound arrow: nearest the
direction of its two legs together), if one is within ``tolerance_deg``; exact ties go to
the more lateral direction (a diagonal arrow read as ``left`` rather than ``forward``);
structures (stairs, escalators, lifts, travelators), and ``locational`` where it is not
allowed, are dropped.

Example:
    >>> project_instruction(Instruction.BACKWARDS_LEFT, AGRAWAL_VOCABULARY)
    <Instruction.LEFT: 'left'>
    >>> project_instruction(Instruction.FORWARD_THEN_RIGHT, REASONNAV_VOCABULARY)
    <Instruction.RIGHT: 'right'>
    >>> project_instruction(Instruction.UP_ESCALATOR, REASONNAV_VOCABULARY) is None
    True
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from signscene.errors import ConfigError
from signscene.instructions import Instruction, InstructionKind, meaning
from signscene.signs.base import ParseResult, SignParser
from signscene.types import Cue

__all__ = [
    "AGRAWAL_VOCABULARY",
    "REASONNAV_VOCABULARY",
    "ReducedVocabulary",
    "ReducedVocabularyParser",
    "project_cues",
    "project_instruction",
]


@dataclass(frozen=True, slots=True, kw_only=True)
class ReducedVocabulary:
    """A baseline's instruction set.

    Attributes:
        name: Short name, used in parser names (``offline-agrawal``).
        instructions: The instructions it can express.
        tolerance_deg: Largest bearing change when mapping an arrow onto it.
    """

    name: str
    instructions: tuple[Instruction, ...]
    tolerance_deg: float = 50.0

    def __post_init__(self) -> None:
        if not self.instructions:
            raise ConfigError("a vocabulary needs at least one instruction")
        if not 0.0 <= self.tolerance_deg <= 180.0:
            raise ConfigError(f"tolerance_deg must be in [0, 180], got {self.tolerance_deg}")


AGRAWAL_VOCABULARY = ReducedVocabulary(
    name="agrawal",
    instructions=(
        Instruction.LEFT,
        Instruction.RIGHT,
        Instruction.FORWARD,
        Instruction.FORWARD_LEFT,
        Instruction.FORWARD_RIGHT,
        Instruction.LOCATIONAL,
    ),
)
"""Agrawal et al.: left, right, straight, straight-left, straight-right, locational."""

REASONNAV_VOCABULARY = ReducedVocabulary(
    name="reasonnav",
    instructions=(Instruction.FORWARD, Instruction.BACKWARDS, Instruction.LEFT, Instruction.RIGHT),
)
"""ReasonNav: the four cardinal directions."""


def _direction_rad(instr: Instruction) -> float | None:
    m = meaning(instr)
    if m.kind is InstructionKind.ARROW:
        return m.bearing_rad
    if m.kind is InstructionKind.COMPOUND:
        assert m.first_leg_rad is not None and m.second_leg_rad is not None
        return math.atan2(
            math.sin(m.first_leg_rad) + math.sin(m.second_leg_rad), math.cos(m.first_leg_rad) + math.cos(m.second_leg_rad)
        )
    return None


def _angle_diff(a: float, b: float) -> float:
    return abs((a - b + math.pi) % (2 * math.pi) - math.pi)


def project_instruction(instr: Instruction, vocabulary: ReducedVocabulary) -> Instruction | None:
    """The instruction a reader limited to ``vocabulary`` would give, or None (dropped)."""
    if instr in vocabulary.instructions:
        return instr
    direction = _direction_rad(instr)
    if direction is None:
        return None
    options = [
        (i, b) for i in vocabulary.instructions if meaning(i).kind is InstructionKind.ARROW and (b := meaning(i).bearing_rad) is not None
    ]
    if not options:
        return None
    tolerance = math.radians(vocabulary.tolerance_deg)
    scored = [(_angle_diff(direction, b) - 1e-9 * abs(math.sin(b)), i) for i, b in options]
    diff, best = min(scored, key=lambda s: s[0])
    return best if diff <= tolerance else None


def project_cues(cues: Sequence[Cue], vocabulary: ReducedVocabulary) -> tuple[Cue, ...]:
    """Map every cue onto ``vocabulary``, dropping those it cannot express."""
    out = []
    for cue in cues:
        instr = project_instruction(cue.instruction, vocabulary)
        if instr is not None:
            out.append(Cue(location=cue.location, instruction=instr))
    return tuple(out)


class ReducedVocabularyParser:
    """A parser whose output is projected onto a baseline's vocabulary (offline ablation).

    Args:
        base: The full parser (e.g. :class:`~signscene.signs.offline.OfflineSignParser`).
        vocabulary: The baseline's vocabulary.
    """

    def __init__(self, base: SignParser, vocabulary: ReducedVocabulary) -> None:
        self.base = base
        self.vocabulary = vocabulary
        self.name = f"{base.name}-{vocabulary.name}"

    def parse(self, image: np.ndarray) -> ParseResult:
        full = self.base.parse(image)
        return ParseResult(cues=project_cues(full.cues, self.vocabulary), failures=full.failures, parser=self.name, raw=full.raw)
