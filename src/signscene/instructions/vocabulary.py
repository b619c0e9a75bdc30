"""The instruction vocabulary as data: :class:`Instruction` and the meaning of each member.

Each member carries its meaning (:class:`InstructionMeaning`): a bearing in the sign frame for
an arrow, a first and a second leg for a compound, a structure class and level change for a
structure symbol. :func:`meaning` and the predicates read it; :func:`as_instruction` turns
an exact label (as our own files store it) into a member.

Example:
    >>> Instruction.FORWARD_LEFT.meaning.bearing_rad == math.pi / 4
    True
    >>> bearing("left") == math.pi / 2
    True
"""

from __future__ import annotations

import enum
import math
import types
from collections.abc import Mapping
from dataclasses import dataclass

from signscene.errors import DataError

__all__ = [
    "Instruction",
    "InstructionKind",
    "InstructionMeaning",
    "StructureClass",
    "all_directional_instructions",
    "as_instruction",
    "bearing",
    "is_arrow",
    "is_compound",
    "is_directional",
    "is_structure",
    "meaning",
    "structure_class",
    "valid_labels",
]


class Instruction(enum.StrEnum):
    """A navigational instruction; the value is the paper's label.

    Example:
        >>> Instruction("u-turn") is Instruction.U_TURN
        True
        >>> str(Instruction.FORWARD_THEN_LEFT)
        'forward-then-left'
    """

    FORWARD = "forward"
    BACKWARDS = "backwards"
    LEFT = "left"
    RIGHT = "right"
    FORWARD_RIGHT = "forward-right"
    FORWARD_LEFT = "forward-left"
    BACKWARDS_RIGHT = "backwards-right"
    BACKWARDS_LEFT = "backwards-left"
    FORWARD_THEN_LEFT = "forward-then-left"
    FORWARD_THEN_RIGHT = "forward-then-right"
    LEFT_THEN_FORWARD = "left-then-forward"
    RIGHT_THEN_FORWARD = "right-then-forward"
    U_TURN = "u-turn"
    STAIRS = "stairs"
    UP_STAIRS = "up-stairs"
    DOWN_STAIRS = "down-stairs"
    TRAVELATOR = "travelator"
    ESCALATOR = "escalator"
    DOWN_ESCALATOR = "down-escalator"
    UP_ESCALATOR = "up-escalator"
    LOCATIONAL = "locational"
    LIFT = "lift"
    """Extension: not in the paper's dictionary (see :data:`EXTENSIONS`)."""

    @property
    def meaning(self) -> InstructionMeaning:
        """This instruction's meaning; same as :func:`meaning`."""
        return _MEANINGS[self]


class InstructionKind(enum.StrEnum):
    """What kind of symbol an instruction is."""

    ARROW = "arrow"
    """A single arrow (or the u-turn hairpin): one bearing."""
    COMPOUND = "compound"
    """An L-shaped arrow: a first leg, then a second leg."""
    STRUCTURE = "structure"
    """A navigational structure (stairs, escalator, lift, travelator)."""
    LOCATIONAL = "locational"
    """"You are here": the listed places are where the sign stands."""


class StructureClass(enum.StrEnum):
    """Navigational structures a sign can point to, as the detector's class names."""

    ESCALATOR = "escalator"
    STAIRS = "stairs"
    LIFT = "lift"
    TRAVELATOR = "travelator"


@dataclass(frozen=True, slots=True, kw_only=True)
class InstructionMeaning:
    """What an instruction means; fields that do not apply are ``None``.

    Attributes:
        kind: The kind of symbol.
        description: One plain-English sentence, for prompts and documentation.
        bearing_rad: For arrows, the direction to go, radians in the sign frame (forward 0,
            left +pi/2, right -pi/2, backwards pi).
        first_leg_rad: For compounds, the direction of the first leg, sign frame, radians.
        second_leg_rad: For compounds, the direction of the second leg, sign frame, radians.
        structure: For structures, which class of structure.
        level_change: For structures, +1 goes up a level, -1 down, 0 stays on the level
            (travelator), ``None`` unknown (either way).
    """

    kind: InstructionKind
    description: str
    bearing_rad: float | None = None
    first_leg_rad: float | None = None
    second_leg_rad: float | None = None
    structure: StructureClass | None = None
    level_change: int | None = None


_FORWARD = 0.0
_LEFT = math.pi / 2
_RIGHT = -math.pi / 2
_BACKWARDS = math.pi


def _arrow(bearing_rad: float, description: str) -> InstructionMeaning:
    return InstructionMeaning(
        kind=InstructionKind.ARROW, description=description, bearing_rad=bearing_rad
    )


def _compound(first: float, second: float, description: str) -> InstructionMeaning:
    return InstructionMeaning(
        kind=InstructionKind.COMPOUND,
        description=description,
        first_leg_rad=first,
        second_leg_rad=second,
    )


def _structure(
    cls: StructureClass, level_change: int | None, description: str
) -> InstructionMeaning:
    return InstructionMeaning(
        kind=InstructionKind.STRUCTURE,
        description=description,
        structure=cls,
        level_change=level_change,
    )


_I = Instruction
_S = StructureClass
_MEANINGS: Mapping[Instruction, InstructionMeaning] = types.MappingProxyType(
    {
        _I.FORWARD: _arrow(_FORWARD, "Go straight ahead."),
        _I.BACKWARDS: _arrow(_BACKWARDS, "Go back, behind the reader."),
        _I.LEFT: _arrow(_LEFT, "Go to the left."),
        _I.RIGHT: _arrow(_RIGHT, "Go to the right."),
        _I.FORWARD_RIGHT: _arrow(-math.pi / 4, "Go ahead and to the right (diagonal)."),
        _I.FORWARD_LEFT: _arrow(math.pi / 4, "Go ahead and to the left (diagonal)."),
        _I.BACKWARDS_RIGHT: _arrow(-3 * math.pi / 4, "Go back and to the right (diagonal)."),
        _I.BACKWARDS_LEFT: _arrow(3 * math.pi / 4, "Go back and to the left (diagonal)."),
        _I.FORWARD_THEN_LEFT: _compound(_FORWARD, _LEFT, "Go straight ahead, then turn left."),
        _I.FORWARD_THEN_RIGHT: _compound(_FORWARD, _RIGHT, "Go straight ahead, then turn right."),
        _I.LEFT_THEN_FORWARD: _compound(_LEFT, _FORWARD, "Go left, then turn to go ahead."),
        _I.RIGHT_THEN_FORWARD: _compound(_RIGHT, _FORWARD, "Go right, then turn to go ahead."),
        _I.U_TURN: _arrow(_BACKWARDS, "Turn around and go back the way you came."),
        _I.STAIRS: _structure(_S.STAIRS, None, "Take the stairs."),
        _I.UP_STAIRS: _structure(_S.STAIRS, +1, "Take the stairs up."),
        _I.DOWN_STAIRS: _structure(_S.STAIRS, -1, "Take the stairs down."),
        _I.TRAVELATOR: _structure(_S.TRAVELATOR, 0, "Take the travelator (moving walkway)."),
        _I.ESCALATOR: _structure(_S.ESCALATOR, None, "Take the escalator."),
        _I.DOWN_ESCALATOR: _structure(_S.ESCALATOR, -1, "Take the escalator down."),
        _I.UP_ESCALATOR: _structure(_S.ESCALATOR, +1, "Take the escalator up."),
        _I.LOCATIONAL: InstructionMeaning(
            kind=InstructionKind.LOCATIONAL,
            description="You are here: the listed zone, floor or building is this place.",
        ),
        _I.LIFT: _structure(_S.LIFT, None, "Take the lift (elevator)."),
    }
)

def valid_labels() -> str:
    """Every instruction label, comma separated (for error messages)."""
    return ", ".join(member.value for member in Instruction)


def as_instruction(value: Instruction | str) -> Instruction:
    """Convert an exact label (as stored in our own files) to its instruction.

    Unlike :func:`parse_instruction`, accepts only the labels themselves.

    Raises:
        DataError: ``value`` is not an instruction label.

    Example:
        >>> as_instruction("up-escalator")
        <Instruction.UP_ESCALATOR: 'up-escalator'>
    """
    if isinstance(value, Instruction):
        return value
    try:
        return Instruction(value)
    except ValueError as exc:
        raise DataError(
            f"unknown instruction {value!r}; expected one of: {valid_labels()} "
            "(use parse_instruction() for free text)"
        ) from exc


def meaning(instr: Instruction | str) -> InstructionMeaning:
    """The meaning of an instruction.

    Args:
        instr: The instruction, or its exact label.

    Raises:
        DataError: ``instr`` is not an instruction label.

    Example:
        >>> m = meaning(Instruction.LEFT_THEN_FORWARD)
        >>> m.kind, m.first_leg_rad == math.pi / 2, m.second_leg_rad
        (<InstructionKind.COMPOUND: 'compound'>, True, 0.0)
    """
    return _MEANINGS[as_instruction(instr)]


def is_arrow(instr: Instruction | str) -> bool:
    """Whether ``instr`` is a single arrow (including the u-turn hairpin).

    Example:
        >>> is_arrow("u-turn"), is_arrow("forward-then-left")
        (True, False)
    """
    return meaning(instr).kind is InstructionKind.ARROW


def is_compound(instr: Instruction | str) -> bool:
    """Whether ``instr`` is an L-shaped compound arrow (``x-then-y``)."""
    return meaning(instr).kind is InstructionKind.COMPOUND


def is_directional(instr: Instruction | str) -> bool:
    """Whether ``instr`` gives a direction: a single or a compound arrow."""
    return meaning(instr).kind in (InstructionKind.ARROW, InstructionKind.COMPOUND)


def is_structure(instr: Instruction | str) -> bool:
    """Whether ``instr`` points to a navigational structure (stairs, escalator, ...).

    Example:
        >>> is_structure(Instruction.LIFT), is_structure(Instruction.LEFT)
        (True, False)
    """
    return meaning(instr).kind is InstructionKind.STRUCTURE


def structure_class(instr: Instruction | str) -> StructureClass | None:
    """The structure an instruction points to, or ``None`` for arrows and ``locational``.

    Example:
        >>> structure_class("down-escalator")
        <StructureClass.ESCALATOR: 'escalator'>
        >>> structure_class("left") is None
        True
    """
    return meaning(instr).structure


def bearing(instr: Instruction | str) -> float:
    """The direction a reader sets off in, radians in the sign frame.

    For a single arrow its bearing; for a compound its first leg (use
    :attr:`InstructionMeaning.second_leg_rad` for where it turns to).

    Raises:
        DataError: ``instr`` is a structure or ``locational``, which have no bearing.

    Example:
        >>> bearing("right") == -math.pi / 2
        True
        >>> bearing("forward-then-right")
        0.0
    """
    m = meaning(instr)
    if m.kind is InstructionKind.ARROW:
        assert m.bearing_rad is not None
        return m.bearing_rad
    if m.kind is InstructionKind.COMPOUND:
        assert m.first_leg_rad is not None
        return m.first_leg_rad
    raise DataError(
        f"instruction {str(instr)!r} is a {m.kind.value} symbol and has no bearing; "
        "check is_directional() first"
    )


def all_directional_instructions() -> tuple[Instruction, ...]:
    """Every single and compound arrow, in the paper's dictionary order.

    Example:
        >>> len(all_directional_instructions())
        13
    """
    return tuple(i for i in Instruction if is_directional(i))
