"""Temporal merge, parse metrics and the baselines' vocabulary projections."""

from __future__ import annotations

import pytest

from signscene.errors import ConfigError
from signscene.instructions import Instruction
from signscene.signs.base import ParseResult
from signscene.signs.baselines import (
    AGRAWAL_VOCABULARY,
    REASONNAV_VOCABULARY,
    ReducedVocabularyParser,
    project_cues,
    project_instruction,
)
from signscene.signs.merge import merge_parses
from signscene.signs.metrics import location_similarity, match_locations, parse_success, score_sign
from signscene.types import Cue

I = Instruction


def view(*cues: tuple[str, Instruction]) -> ParseResult:
    return ParseResult(cues=tuple(Cue(location=loc, instruction=instr) for loc, instr in cues), parser="test")


# --- merge --------------------------------------------------------------------------------


def test_majority_vote_per_location() -> None:
    parses = [
        view(("Exit B", I.LEFT), ("Toilets", I.RIGHT)),
        view(("Exit B", I.FORWARD_LEFT), ("Toilets", I.RIGHT)),
        view(("Exit B", I.FORWARD_LEFT), ("Toilets", I.BACKWARDS_RIGHT)),
    ]
    assert merge_parses(parses) == (
        Cue(location="Exit B", instruction=I.FORWARD_LEFT),
        Cue(location="Toilets", instruction=I.RIGHT),
    )


def test_ties_go_to_the_better_ranked_view() -> None:
    parses = [view(("Exit B", I.LEFT)), view(("Exit B", I.RIGHT))]
    assert merge_parses(parses)[0].instruction is I.LEFT
    assert merge_parses(parses, ranks=[1.0, 0.0])[0].instruction is I.RIGHT
    assert merge_parses(parses, ranks=[-0.2, -0.9])[0].instruction is I.RIGHT


def test_fuzzy_unification_of_ocr_variants() -> None:
    parses = [
        view(("Discharge Pharmacy", I.LEFT)),
        view(("Dlscharge Pharmacy", I.LEFT)),
        view(("DISCHARGE PHARMACY", I.FORWARD)),
        view(("Discharge  Pharmacy", I.LEFT)),
    ]
    merged = merge_parses(parses)
    assert len(merged) == 1
    assert merged[0] == Cue(location="Discharge Pharmacy", instruction=I.LEFT)


def test_near_identical_distinct_places_are_kept_apart() -> None:
    parses = [
        view(("Platform 1", I.LEFT), ("Platform 2", I.RIGHT), ("Exit B", I.FORWARD)),
        view(("Platform 1", I.LEFT), ("Exit C", I.U_TURN)),
        view(("Platform 2", I.RIGHT), ("Specialist Clinic C", I.LIFT)),
        view(("Specialist Clinic B", I.STAIRS)),
    ]
    merged = {c.location: c.instruction for c in merge_parses(parses)}
    assert merged == {
        "Platform 1": I.LEFT,
        "Platform 2": I.RIGHT,
        "Exit B": I.FORWARD,
        "Exit C": I.U_TURN,
        "Specialist Clinic C": I.LIFT,
        "Specialist Clinic B": I.STAIRS,
    }


def test_one_view_votes_once_per_place_and_min_votes() -> None:
    parses = [view(("Exit B", I.LEFT), ("Exit  B", I.RIGHT)), view(("Taxi", I.LEFT))]
    merged = merge_parses(parses)
    assert [c.location for c in merged] == ["Exit B", "Exit  B", "Taxi"]
    assert merge_parses([view(("Taxi", I.LEFT)), view(("Taxi", I.LEFT)), view(("Bus", I.RIGHT))], min_votes=2) == (
        Cue(location="Taxi", instruction=I.LEFT),
    )


def test_merge_edge_cases() -> None:
    assert merge_parses([]) == ()
    assert merge_parses([view(), view()]) == ()
    with pytest.raises(ConfigError):
        merge_parses([view()], ranks=[0.0, 1.0])
    with pytest.raises(ConfigError):
        merge_parses([view()], min_votes=0)


# --- metrics ------------------------------------------------------------------------------


def test_location_matching_exact_keys_first_then_greedy() -> None:
    assert location_similarity("Exit  a", "EXIT A") == 1.0
    predicted = ["EXITB", "Exit A", "Toilet"]
    truth = ["Exit B", "Exit A", "Toilets", "Taxi"]
    matches = match_locations(predicted, truth)
    assert [(i, j) for i, j, _ in matches] == [(0, 0), (1, 1), (2, 2)]
    assert matches[2][2] == pytest.approx(2 * 6 / 13)
    assert match_locations(["Taxi"], ["Toilets"]) == []


def test_parse_success_hand_computed() -> None:
    cues = [Cue(location="Terrace", instruction=I.UP_STAIRS), Cue(location="Exit B", instruction=I.LEFT)]
    assert parse_success(cues, "terrace", I.UP_STAIRS)
    assert not parse_success(cues, "Terrace", I.UP_ESCALATOR)
    assert parse_success(cues, "Terrace", {I.UP_ESCALATOR, I.UP_STAIRS})
    assert not parse_success(cues, "Cinema", I.LEFT)
    assert parse_success(cues, "Exit  B", "left")


def test_score_sign_hand_computed() -> None:
    predicted = [
        Cue(location="Exit A", instruction=I.LEFT),
        Cue(location="Toilet", instruction=I.LEFT),
        Cue(location="Taxi", instruction=I.FORWARD),
        Cue(location="Cinema", instruction=I.RIGHT),
    ]
    truth = {"left": ["Exit A", "Toilets", "Lift Lobby"], "right": "Taxi"}
    s = score_sign(predicted, truth)
    # Matches: Exit A (left, right), Toilet~Toilets (left, right), Taxi (forward vs right: wrong).
    assert (s.correct, s.predicted, s.truth) == (2, 4, 4)
    assert s.precision == pytest.approx(0.5)
    assert s.recall == pytest.approx(0.5)
    # left: 2 of 3 hit, right: 0 of 1 -> mean 1/3.
    assert s.accuracy == pytest.approx(1 / 3)


def test_score_sign_empty_cases() -> None:
    assert score_sign([], []).precision == 1.0
    s = score_sign([], [Cue(location="A", instruction=I.LEFT)])
    assert (s.precision, s.recall, s.accuracy) == (0.0, 0.0, 0.0)
    s = score_sign([Cue(location="A", instruction=I.LEFT)], [])
    assert (s.precision, s.recall) == (0.0, 1.0)


# --- baselines ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("instr", "agrawal", "reasonnav"),
    [
        (I.FORWARD, I.FORWARD, I.FORWARD),
        (I.BACKWARDS, None, I.BACKWARDS),
        (I.FORWARD_LEFT, I.FORWARD_LEFT, I.LEFT),
        (I.BACKWARDS_RIGHT, I.RIGHT, I.RIGHT),
        (I.FORWARD_THEN_LEFT, I.FORWARD_LEFT, I.LEFT),
        (I.RIGHT_THEN_FORWARD, I.FORWARD_RIGHT, I.RIGHT),
        (I.U_TURN, None, I.BACKWARDS),
        (I.UP_ESCALATOR, None, None),
        (I.LIFT, None, None),
        (I.LOCATIONAL, I.LOCATIONAL, None),
    ],
)
def test_projection_onto_reduced_vocabularies(instr: Instruction, agrawal: Instruction | None, reasonnav: Instruction | None) -> None:
    assert project_instruction(instr, AGRAWAL_VOCABULARY) is agrawal
    assert project_instruction(instr, REASONNAV_VOCABULARY) is reasonnav


def test_reduced_vocabulary_parser_wraps_any_parser() -> None:
    class Fixed:
        name = "fixed"

        def parse(self, image: object) -> ParseResult:
            return view(("Taxi", I.BACKWARDS_LEFT), ("Lounge", I.UP_ESCALATOR))

    parser = ReducedVocabularyParser(Fixed(), REASONNAV_VOCABULARY)
    result = parser.parse(None)  # type: ignore[arg-type]
    assert parser.name == "fixed-reasonnav" and result.parser == "fixed-reasonnav"
    assert result.cues == (Cue(location="Taxi", instruction=I.LEFT),)
    assert project_cues(result.cues, AGRAWAL_VOCABULARY) == result.cues
