"""Tests for signscene.instructions: vocabulary, meanings, paper dictionary, parsing."""

from __future__ import annotations

import doctest
import json
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import signscene.instructions as instructions_module
from signscene.errors import DataError, VLMResponseError
from signscene.instructions import (
    EXTENSIONS,
    PAPER_DICTIONARY,
    PARSE_KEYS,
    Instruction,
    InstructionKind,
    StructureClass,
    all_directional_instructions,
    as_instruction,
    bearing,
    dictionary,
    dictionary_labels_json,
    is_arrow,
    is_compound,
    is_directional,
    is_structure,
    meaning,
    parse_instruction,
    structure_class,
)

PI = math.pi

# The paper's appendix B, "Labels for symbol dictionary", verbatim.
PAPER_LABELS = [
    "forward", "backwards", "left", "right", "forward-right", "forward-left",
    "backwards-right", "backwards-left", "forward-then-left", "forward-then-right",
    "left-then-forward", "right-then-forward", "u-turn", "stairs", "up-stairs",
    "down-stairs", "travelator", "escalator", "down-escalator", "up-escalator",
]  # fmt: skip

# The keys of the paper's sign parsing prompt, verbatim and in order.
PAPER_PARSE_KEYS = [
    "forward", "backwards", "left", "right", "forward-left", "forward-right",
    "backward-right", "backward-left", "forward-then-left", "forward-then-right",
    "left-then-forward", "right-then-forward", "up-stairs", "down-stairs",
    "down-escalator", "up-escalator", "locational",
]  # fmt: skip

BEARINGS = {
    Instruction.FORWARD: 0.0,
    Instruction.LEFT: PI / 2,
    Instruction.RIGHT: -PI / 2,
    Instruction.BACKWARDS: PI,
    Instruction.FORWARD_LEFT: PI / 4,
    Instruction.FORWARD_RIGHT: -PI / 4,
    Instruction.BACKWARDS_LEFT: 3 * PI / 4,
    Instruction.BACKWARDS_RIGHT: -3 * PI / 4,
    Instruction.U_TURN: PI,
}

LEGS = {
    Instruction.FORWARD_THEN_LEFT: (0.0, PI / 2),
    Instruction.FORWARD_THEN_RIGHT: (0.0, -PI / 2),
    Instruction.LEFT_THEN_FORWARD: (PI / 2, 0.0),
    Instruction.RIGHT_THEN_FORWARD: (-PI / 2, 0.0),
}

STRUCTURES = {
    Instruction.STAIRS: (StructureClass.STAIRS, None),
    Instruction.UP_STAIRS: (StructureClass.STAIRS, 1),
    Instruction.DOWN_STAIRS: (StructureClass.STAIRS, -1),
    Instruction.TRAVELATOR: (StructureClass.TRAVELATOR, 0),
    Instruction.ESCALATOR: (StructureClass.ESCALATOR, None),
    Instruction.DOWN_ESCALATOR: (StructureClass.ESCALATOR, -1),
    Instruction.UP_ESCALATOR: (StructureClass.ESCALATOR, 1),
    Instruction.LIFT: (StructureClass.LIFT, None),
}


# --- smoke ----------------------------------------------------------------------------


def test_smoke_every_member_has_a_meaning() -> None:
    for instr in Instruction:
        m = meaning(instr)
        assert m is instr.meaning
        assert isinstance(m.kind, InstructionKind)
        assert m.description.endswith(".")


def test_smoke_instruction_is_a_plain_string() -> None:
    assert Instruction.FORWARD == "forward"
    assert json.dumps([Instruction.U_TURN]) == '["u-turn"]'
    assert meaning("left") is meaning(Instruction.LEFT)


@pytest.mark.parametrize("module", [instructions_module, instructions_module.vocabulary, instructions_module.labels])
def test_smoke_doctests(module: object) -> None:
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0
    assert result.failed == 0


# --- cardinality ------------------------------------------------------------------------


def test_cardinality_vocabulary() -> None:
    assert len(Instruction) == 22
    assert len(PAPER_DICTIONARY) == 20
    assert len(PARSE_KEYS) == 17
    assert EXTENSIONS == (Instruction.LIFT,)
    assert {i.value for i in Instruction} == set(PAPER_LABELS) | {"locational", "lift"}


def test_cardinality_kinds() -> None:
    kinds = [meaning(i).kind for i in Instruction]
    assert kinds.count(InstructionKind.ARROW) == 9
    assert kinds.count(InstructionKind.COMPOUND) == 4
    assert kinds.count(InstructionKind.STRUCTURE) == 8
    assert kinds.count(InstructionKind.LOCATIONAL) == 1
    assert all_directional_instructions() == tuple(PAPER_DICTIONARY[k] for k in range(1, 14))


# --- numerical correctness ------------------------------------------------------------------


@pytest.mark.parametrize(("instr", "expected"), BEARINGS.items(), ids=str)
def test_numerical_bearings(instr: Instruction, expected: float) -> None:
    m = meaning(instr)
    assert m.kind is InstructionKind.ARROW
    assert m.bearing_rad == pytest.approx(expected, abs=1e-12)
    assert bearing(instr) == pytest.approx(expected, abs=1e-12)
    assert (m.first_leg_rad, m.second_leg_rad, m.structure, m.level_change) == (None,) * 4


@pytest.mark.parametrize(("instr", "legs"), LEGS.items(), ids=str)
def test_numerical_compound_legs(instr: Instruction, legs: tuple[float, float]) -> None:
    m = meaning(instr)
    assert m.kind is InstructionKind.COMPOUND
    assert (m.first_leg_rad, m.second_leg_rad) == pytest.approx(legs, abs=1e-12)
    assert bearing(instr) == pytest.approx(legs[0], abs=1e-12)
    assert (m.bearing_rad, m.structure, m.level_change) == (None, None, None)


@pytest.mark.parametrize(("instr", "expected"), STRUCTURES.items(), ids=str)
def test_numerical_structures(
    instr: Instruction, expected: tuple[StructureClass, int | None]
) -> None:
    m = meaning(instr)
    assert m.kind is InstructionKind.STRUCTURE
    assert (m.structure, m.level_change) == expected
    assert structure_class(instr) is expected[0]
    assert (m.bearing_rad, m.first_leg_rad, m.second_leg_rad) == (None, None, None)


def test_numerical_locational_has_no_geometry() -> None:
    m = meaning(Instruction.LOCATIONAL)
    assert m.kind is InstructionKind.LOCATIONAL
    fields = (m.bearing_rad, m.first_leg_rad, m.second_leg_rad, m.structure, m.level_change)
    assert fields == (None,) * 5


def test_numerical_helpers_agree_with_kind() -> None:
    for instr in Instruction:
        kind = meaning(instr).kind
        assert is_arrow(instr) == (kind is InstructionKind.ARROW)
        assert is_compound(instr) == (kind is InstructionKind.COMPOUND)
        assert is_directional(instr) == (kind in (InstructionKind.ARROW, InstructionKind.COMPOUND))
        assert is_structure(instr) == (kind is InstructionKind.STRUCTURE)
        assert (structure_class(instr) is not None) == is_structure(instr)


def test_numerical_left_right_mirror() -> None:
    # Mirroring the sign left-right negates every bearing.
    pairs = [("left", "right"), ("forward-left", "forward-right"),
             ("backwards-left", "backwards-right")]  # fmt: skip
    for a, b in pairs:
        assert bearing(a) == pytest.approx(-bearing(b))


def test_meaning_is_frozen() -> None:
    with pytest.raises(AttributeError):
        meaning(Instruction.LEFT).bearing_rad = 0.0  # type: ignore[misc]


# --- the paper's dictionary ------------------------------------------------------------------


def test_paper_dictionary_order() -> None:
    assert list(PAPER_DICTIONARY) == list(range(1, 21))
    assert [i.value for i in PAPER_DICTIONARY.values()] == PAPER_LABELS
    assert dictionary() is PAPER_DICTIONARY
    extended = dictionary(extended=True)
    assert list(extended) == list(range(1, 22))
    assert extended[21] is Instruction.LIFT


def test_dictionary_labels_json_exactly_as_paper() -> None:
    text = dictionary_labels_json()
    assert text == json.dumps({str(k + 1): label for k, label in enumerate(PAPER_LABELS)})
    assert text.startswith('{"1": "forward", "2": "backwards",')
    assert text.endswith('"20": "up-escalator"}')
    assert "lift" not in text
    assert list(json.loads(text).values()) == PAPER_LABELS


def test_dictionary_labels_json_extended() -> None:
    labels = json.loads(dictionary_labels_json(True))
    assert len(labels) == 21
    assert labels["21"] == "lift"
    assert json.loads(dictionary_labels_json(extended=True, indent=4)) == labels


def test_parse_keys_as_in_paper() -> None:
    assert list(PARSE_KEYS) == PAPER_PARSE_KEYS
    for key, instr in PARSE_KEYS.items():
        assert parse_instruction(key) is instr
    assert PARSE_KEYS["backward-right"] is Instruction.BACKWARDS_RIGHT
    assert PARSE_KEYS["backward-left"] is Instruction.BACKWARDS_LEFT


def test_tables_are_read_only() -> None:
    with pytest.raises(TypeError):
        PAPER_DICTIONARY[21] = Instruction.LIFT  # type: ignore[index]
    with pytest.raises(TypeError):
        PARSE_KEYS["lift"] = Instruction.LIFT  # type: ignore[index]


# --- parsing ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("forward", Instruction.FORWARD),
        ("  FORWARD\n", Instruction.FORWARD),
        ("Forward_Then_Left", Instruction.FORWARD_THEN_LEFT),
        ("forward then right", Instruction.FORWARD_THEN_RIGHT),
        ("left - then - forward", Instruction.LEFT_THEN_FORWARD),
        ("backward", Instruction.BACKWARDS),
        ("backward-right", Instruction.BACKWARDS_RIGHT),
        ("Backward Left", Instruction.BACKWARDS_LEFT),
        ("backwards_right", Instruction.BACKWARDS_RIGHT),
        ("straight", Instruction.FORWARD),
        ("straight-left", Instruction.FORWARD_LEFT),
        ("Straight Right", Instruction.FORWARD_RIGHT),
        ("elevator", Instruction.LIFT),
        ("Lift", Instruction.LIFT),
        ("up escalator", Instruction.UP_ESCALATOR),
        ("escalator up", Instruction.UP_ESCALATOR),
        ("escalator_down", Instruction.DOWN_ESCALATOR),
        ("down-escalator", Instruction.DOWN_ESCALATOR),
        ("stairs up", Instruction.UP_STAIRS),
        ("up_stairs", Instruction.UP_STAIRS),
        ("uturn", Instruction.U_TURN),
        ("U-Turn", Instruction.U_TURN),
        ("u turn", Instruction.U_TURN),
        ("travelator", Instruction.TRAVELATOR),
        ("You are here", Instruction.LOCATIONAL),
        ("locational", Instruction.LOCATIONAL),
    ],
)
def test_parse_aliases(text: str, expected: Instruction) -> None:
    assert parse_instruction(text) is expected


def test_parse_every_label_round_trips() -> None:
    for instr in Instruction:
        assert parse_instruction(instr.value) is instr
        assert parse_instruction(instr.value.upper().replace("-", " ")) is instr


@pytest.mark.parametrize(
    "text",
    ["", "   ", "-", "sideways", "forwards", "fwd", "upstairs", "go left", "left!",
     "forward left then", "lifts", "escalators", "1", "north", "forward-leftt"],
)  # fmt: skip
def test_exception_parse_rejects(text: str) -> None:
    with pytest.raises(VLMResponseError) as info:
        parse_instruction(text)
    message = str(info.value)
    assert repr(text) in message
    assert "forward-then-left" in message and "lift" in message


@pytest.mark.parametrize("value", [None, 3, 2.5, ["left"], b"left"])
def test_exception_parse_rejects_non_strings(value: object) -> None:
    with pytest.raises(VLMResponseError, match="expected an instruction label"):
        parse_instruction(value)  # type: ignore[arg-type]


def test_exception_parse_reports_field_path() -> None:
    with pytest.raises(VLMResponseError) as info:
        parse_instruction("sideways", field_path="cues[2].instruction")
    assert info.value.field_path == "cues[2].instruction"
    assert str(info.value).startswith("cues[2].instruction: ")


@settings(max_examples=300, deadline=None)
@given(st.text(max_size=30))
def test_property_parse_returns_member_or_raises(text: str) -> None:
    try:
        result = parse_instruction(text)
    except VLMResponseError:
        return
    assert isinstance(result, Instruction)


@settings(max_examples=200, deadline=None)
@given(
    st.sampled_from(list(Instruction)),
    st.lists(st.sampled_from(["-", "_", " ", "  ", " - "]), min_size=3, max_size=3),
    st.booleans(),
    st.sampled_from(["", " ", "\t", "\n "]),
)
def test_property_parse_ignores_case_and_separators(
    instr: Instruction, separators: list[str], upper: bool, pad: str
) -> None:
    words = instr.value.split("-")
    text = words[0] + "".join(sep + word for sep, word in zip(separators, words[1:]))
    text = pad + (text.upper() if upper else text.title()) + pad
    assert parse_instruction(text) is instr


def test_exception_unknown_label_in_helpers() -> None:
    with pytest.raises(DataError, match="unknown instruction 'straight'"):
        meaning("straight")
    with pytest.raises(DataError, match="parse_instruction"):
        as_instruction("Forward")
    assert as_instruction("forward") is Instruction.FORWARD


@pytest.mark.parametrize("instr", ["stairs", "lift", "travelator", "locational"])
def test_exception_bearing_of_non_directional(instr: str) -> None:
    with pytest.raises(DataError, match="has no bearing"):
        bearing(instr)
