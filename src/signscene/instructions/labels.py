"""The labels models see and write: the paper's numbered symbol dictionary, the keys of its parse
prompt, and the strict reading of a label from a reply (:func:`parse_instruction`).

Example:
    >>> parse_instruction("Backward Left")
    <Instruction.BACKWARDS_LEFT: 'backwards-left'>
    >>> dictionary()[13]
    <Instruction.U_TURN: 'u-turn'>
"""

from __future__ import annotations

import json
import re
import types
from collections.abc import Mapping

from signscene.errors import VLMResponseError
from signscene.instructions.vocabulary import Instruction, valid_labels

__all__ = ["EXTENSIONS", "PAPER_DICTIONARY", "PARSE_KEYS", "dictionary", "dictionary_labels_json", "parse_instruction"]

_I = Instruction

PAPER_DICTIONARY: Mapping[int, Instruction] = types.MappingProxyType(
    {
        1: _I.FORWARD,
        2: _I.BACKWARDS,
        3: _I.LEFT,
        4: _I.RIGHT,
        5: _I.FORWARD_RIGHT,
        6: _I.FORWARD_LEFT,
        7: _I.BACKWARDS_RIGHT,
        8: _I.BACKWARDS_LEFT,
        9: _I.FORWARD_THEN_LEFT,
        10: _I.FORWARD_THEN_RIGHT,
        11: _I.LEFT_THEN_FORWARD,
        12: _I.RIGHT_THEN_FORWARD,
        13: _I.U_TURN,
        14: _I.STAIRS,
        15: _I.UP_STAIRS,
        16: _I.DOWN_STAIRS,
        17: _I.TRAVELATOR,
        18: _I.ESCALATOR,
        19: _I.DOWN_ESCALATOR,
        20: _I.UP_ESCALATOR,
    }
)
"""The paper's symbol dictionary (appendix B): 1-based index -> instruction, in order."""

EXTENSIONS: tuple[Instruction, ...] = (_I.LIFT,)
"""Our symbols beyond the paper's dictionary, numbered on from 21 in the extended one."""

PARSE_KEYS: Mapping[str, Instruction] = types.MappingProxyType(
    {
        "forward": _I.FORWARD,
        "backwards": _I.BACKWARDS,
        "left": _I.LEFT,
        "right": _I.RIGHT,
        "forward-left": _I.FORWARD_LEFT,
        "forward-right": _I.FORWARD_RIGHT,
        "backward-right": _I.BACKWARDS_RIGHT,
        "backward-left": _I.BACKWARDS_LEFT,
        "forward-then-left": _I.FORWARD_THEN_LEFT,
        "forward-then-right": _I.FORWARD_THEN_RIGHT,
        "left-then-forward": _I.LEFT_THEN_FORWARD,
        "right-then-forward": _I.RIGHT_THEN_FORWARD,
        "up-stairs": _I.UP_STAIRS,
        "down-stairs": _I.DOWN_STAIRS,
        "down-escalator": _I.DOWN_ESCALATOR,
        "up-escalator": _I.UP_ESCALATOR,
        "locational": _I.LOCATIONAL,
    }
)
"""The keys of the paper's sign parsing prompt, spelled as there, in order."""

# Spellings seen in VLM replies and in the paper's own prompts, after normalisation
# (lower case, runs of spaces/underscores/hyphens -> one hyphen). Deliberately small and
# explicit: anything else is an error, never a guess.
_ALIASES: Mapping[str, Instruction] = types.MappingProxyType(
    {
        "backward": _I.BACKWARDS,
        "backward-left": _I.BACKWARDS_LEFT,
        "backward-right": _I.BACKWARDS_RIGHT,
        "straight": _I.FORWARD,
        "straight-left": _I.FORWARD_LEFT,
        "straight-right": _I.FORWARD_RIGHT,
        "uturn": _I.U_TURN,
        "elevator": _I.LIFT,
        "escalator-up": _I.UP_ESCALATOR,
        "escalator-down": _I.DOWN_ESCALATOR,
        "stairs-up": _I.UP_STAIRS,
        "stairs-down": _I.DOWN_STAIRS,
        "you-are-here": _I.LOCATIONAL,
    }
)

_SEPARATORS = re.compile(r"[\s_\-]+")


def _normalise(text: str) -> str:
    return _SEPARATORS.sub("-", text.strip().lower()).strip("-")


def parse_instruction(text: str, *, field_path: str = "") -> Instruction:
    """Read an instruction label from model output, strictly.

    Accepts the labels themselves and a small fixed set of spellings: any case, surrounding
    whitespace, underscores or spaces instead of hyphens, ``backward``/``backward-left``/
    ``backward-right`` (as the paper's parse prompt spells them), ``straight``,
    ``straight-left``/``straight-right``, ``uturn``, ``elevator``, ``escalator up``/``down``,
    ``stairs up``/``down`` and ``you are here``. There is no fuzzy matching.

    Args:
        text: The label as the model wrote it.
        field_path: Where in the reply the label was, for the error message.

    Returns:
        The instruction.

    Raises:
        VLMResponseError: ``text`` is not a string or names no instruction.

    Example:
        >>> parse_instruction("  Forward_Then_Left ")
        <Instruction.FORWARD_THEN_LEFT: 'forward-then-left'>
        >>> parse_instruction("straight-right")
        <Instruction.FORWARD_RIGHT: 'forward-right'>
        >>> parse_instruction("sideways")
        Traceback (most recent call last):
        ...
        signscene.errors.VLMResponseError: unknown instruction 'sideways'; ...
    """
    if not isinstance(text, str):
        raise VLMResponseError(
            f"expected an instruction label (a string), got {type(text).__name__} {text!r}",
            field_path=field_path,
        )
    key = _normalise(text)
    try:
        return Instruction(key)
    except ValueError:
        pass
    found = _ALIASES.get(key)
    if found is None:
        raise VLMResponseError(
            f"unknown instruction {text!r}; expected one of: {valid_labels()}",
            field_path=field_path,
        )
    return found


def dictionary(*, extended: bool = False) -> Mapping[int, Instruction]:
    """The symbol dictionary: 1-based index -> instruction.

    Args:
        extended: Also number our extensions (:data:`EXTENSIONS`) from 21 on.

    Example:
        >>> dictionary(extended=True)[21]
        <Instruction.LIFT: 'lift'>
    """
    if not extended:
        return PAPER_DICTIONARY
    table = dict(PAPER_DICTIONARY)
    for offset, instr in enumerate(EXTENSIONS, start=len(table) + 1):
        table[offset] = instr
    return types.MappingProxyType(table)


def dictionary_labels_json(extended: bool = False, *, indent: int | None = None) -> str:
    """The dictionary's labels as the JSON given to the VLM with the dictionary image.

    Args:
        extended: Add ``"21": "lift"``.
        indent: Passed to :func:`json.dumps`; ``None`` gives one line.

    Example:
        >>> dictionary_labels_json()[:40]
        '{"1": "forward", "2": "backwards", "3": '
    """
    labels = {str(index): instr.value for index, instr in dictionary(extended=extended).items()}
    return json.dumps(labels, indent=indent)
