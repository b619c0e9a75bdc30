"""The offline parser on real board layouts, painted with the simulator's held-out artwork.

Each layout of :class:`signscene.sim.boards.BoardLayoutKind`: one symbol per row (left or
right), several names under one arrow between rules, a header band, arrows over columns,
two panels side by side, a 16-row board; plus a name wrapped onto two lines and a thin
arrow that the recogniser reads as the digit 7.
"""

from __future__ import annotations

import pytest

from signscene.instructions import Instruction as I
from signscene.signs import OfflineSignParser, score_sign
from signscene.signs.offline import continues_name
from signscene.sim.board_families import get_family
from signscene.sim.boards import BoardLayoutKind as L
from signscene.sim.boards import paint_board


@pytest.fixture(scope="module")
def parser() -> OfflineSignParser:
    return OfflineSignParser()


def _read(parser: OfflineSignParser, board) -> tuple[int, int, list, list]:  # noqa: ANN001
    result = parser.parse(board.image)
    truth: dict[str, list[str]] = {}
    for cue in board.cues:
        truth.setdefault(cue.instruction.value, []).append(cue.location)
    score = score_sign(result.cues, truth)
    got = [(c.location, c.instruction.value) for c in result.cues]
    want = [(c.location, c.instruction.value) for c in board.cues]
    return score.correct, len(board.cues), got, want


CASES = {
    "rows-left": ((), [(I.LEFT, ["PHARMACY"]), (I.FORWARD_RIGHT, ["TOWER C"]), (I.UP_ESCALATOR, ["LEVEL 3 CLINICS"]), (I.BACKWARDS, ["TAXI STAND"])], "hospital_blue", L.ROWS),
    "rows-right": ((), [(I.RIGHT, ["Food Court"]), (I.FORWARD, ["Cinema @L5"]), (I.LIFT, ["Car Park B1/B2"])], "mall_white", L.ROWS),
    "grouped": (("LEVEL 2",), [(I.LEFT, ["WARD 21", "WARD 22", "DAY SURGERY"]), (I.RIGHT, ["RADIOLOGY", "PHARMACY"]), (I.FORWARD, ["MAIN LOBBY"])], "mall_gold", L.GROUPED),
    "header": (("ORCHARD GATE STATION",), [(I.FORWARD_LEFT, ["EXIT A"]), (I.DOWN_ESCALATOR, ["PLATFORMS 1 AND 2"]), (I.RIGHT, ["BUS INTERCHANGE"])], "metro_white", L.HEADER),
    "columns": ((), [(I.FORWARD_LEFT, ["Lecture Hall", "Library"]), (I.FORWARD, ["Main Office"]), (I.FORWARD_RIGHT, ["Sports Hall", "Canteen"])], "clinic_teal", L.COLUMNS),
    "panels": ((), [(I.LEFT, ["GATE A"]), (I.RIGHT, ["GATE B"]), (I.FORWARD, ["TRANSFER DESK"]), (I.BACKWARDS, ["BAGGAGE CLAIM"])], "civic_serif", L.PANELS),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_each_layout_is_read(parser: OfflineSignParser, case: str) -> None:
    header, groups, family, layout = CASES[case]
    board = paint_board(header, groups, family=get_family(family), layout=layout, row_px=48)
    right, total, got, want = _read(parser, board)
    assert right >= total - 1, (got, want)


def test_a_sixteen_row_board(parser: OfflineSignParser) -> None:
    arrows = [I.FORWARD, I.LEFT, I.RIGHT, I.FORWARD_LEFT, I.FORWARD_RIGHT, I.BACKWARDS_LEFT, I.BACKWARDS_RIGHT, I.BACKWARDS]
    names = ["WARD 11", "WARD 12", "CLINIC 3A", "CLINIC 3B", "PHARMACY", "RADIOLOGY", "LABORATORY", "CAFE",
             "ATM", "TOILETS", "PRAYER ROOM", "MAIN LOBBY", "TAXI STAND", "BUS BAY", "CAR PARK", "POST OFFICE"]
    groups = [(arrows[k % len(arrows)], [n]) for k, n in enumerate(names)]
    board = paint_board((), groups, family=get_family("mall_white"), layout=L.LONG, row_px=40)
    right, total, got, want = _read(parser, board)
    assert total == 16
    assert right >= 14, (got, want)


def test_thin_arrow_is_not_read_as_text(parser: OfflineSignParser) -> None:
    """A thin line-and-chevron arrow (which recognisers read as '7') is a symbol, never text."""
    board = paint_board((), [(I.FORWARD_RIGHT, ["TOWER C"]), (I.FORWARD_LEFT, ["TOWER D"])], family=get_family("mall_white"), layout=L.ROWS, row_px=48)
    result = parser.parse(board.image)
    assert {(c.location.upper(), c.instruction) for c in result.cues} == {("TOWER C", I.FORWARD_RIGHT), ("TOWER D", I.FORWARD_LEFT)}
    assert not any(c.location.startswith(("7", ">", "^")) for c in result.cues)


def test_a_wrapped_name_is_one_cue() -> None:
    assert continues_name("NATIONAL CENTRE FOR", "ORAL HEALTH, SINGAPORE", 1.0)
    assert continues_name("WARDS 20", "(EXIT C)", 1.0)
    assert continues_name("ORCHARD MRT", "@B1/B2", 1.0)
    assert continues_name("Dental", "Suite Office", 0.6)
    assert not continues_name("PHARMACY", "RADIOLOGY", 1.0)
    assert not continues_name("", "RADIOLOGY", 0.5)


@pytest.mark.parametrize("family", ["clinic_teal", "mall_gold", "metro_white"])
def test_a_wrapped_name_between_rules_is_one_cue(parser: OfflineSignParser, family: str) -> None:
    """Ruled rows hold one name each, so two lines under one symbol there are one name:
    their step is told from the steps across the rules, and the symbol (as tall as a line,
    set beside the middle of the two) is found on the whole board."""
    groups = [(I.LEFT, ["PHARMACY"]), (I.FORWARD_RIGHT, ["NEW COURT SPORTS HALL LOUNGE EAST WING"]),
              (I.RIGHT, ["TAXI STAND"]), (I.FORWARD, ["CAR PARK B1/B2"])]
    board = paint_board((), groups, family=get_family(family), layout=L.LONG, row_px=48)
    result = parser.parse(board.image)
    got = {(c.location.upper(), c.instruction) for c in result.cues}
    assert ("NEW COURT SPORTS HALL LOUNGE EAST WING", I.FORWARD_RIGHT) in got, got
    assert len(result.cues) == 4, got


def test_names_wrapped_under_a_column_arrow_are_joined(parser: OfflineSignParser) -> None:
    """Several wrapped names in one column: the wrapped steps are told from the steps
    between names (two clusters), and the feet of bold capitals are not a rule."""
    groups = [(I.BACKWARDS_RIGHT, ["ATM, BUS BAY", "FOOD HALL @L10", "TERMINAL K FOUNTAIN COURT"]),
              (I.FORWARD, ["TOILETS, FOOD HALL"]), (I.BACKWARDS_LEFT, ["VISITOR CENTRE 6G"])]
    board = paint_board(("SOUTH PIER",), groups, family=get_family("metro_white"), layout=L.COLUMNS, row_px=48)
    right, total, got, want = _read(parser, board)
    assert right == total, (got, want)


def test_a_list_symbol_at_the_far_edge_of_its_panel(parser: OfflineSignParser) -> None:
    """Grouped names with short lines: the group's symbol stands at the panel's far edge,
    many text heights from the names, level with the middle of the list."""
    groups = [(I.FORWARD, ["East Wing Cinema Entrance", "Food Hall", "Main Tower Concourse Centre"]),
              (I.U_TURN, ["Student Services", "Cinema 5B", "Tower A Food Hall"])]
    board = paint_board((), groups, family=get_family("mall_white"), layout=L.GROUPED, row_px=48)
    right, total, got, want = _read(parser, board)
    assert right == total, (got, want)


def test_symbols_are_not_paired_across_a_panel_divider(parser: OfflineSignParser) -> None:
    """Two panels whose rows do not line up (names wrapped on the right): a symbol at the
    right end of a left-panel row goes with that row's text, not with the nearer text just
    across the divider."""
    groups = [(I.TRAVELATOR, ["Dental Suite @L3"]), (I.BACKWARDS, ["Stalls 9 to 35"]), (I.FORWARD_RIGHT, ["Bays 1 to 6"]),
              (I.LEFT, ["Nursing Room"]), (I.UP_STAIRS, ["Levels 3 to 6"]), (I.RIGHT, ["Annex H Eye Centre Lounge"]),
              (I.FORWARD, ["Specialist Centre @L7"]), (I.LIFT, ["To Carpark B1/B3"])]
    board = paint_board((), groups, family=get_family("mall_white"), layout=L.PANELS, row_px=48)
    result = parser.parse(board.image)
    got = {(c.location.upper(), c.instruction) for c in result.cues}
    for name, instr in (("STALLS 9 TO 35", I.BACKWARDS), ("BAYS 1 TO 6", I.FORWARD_RIGHT), ("NURSING ROOM", I.LEFT)):
        assert (name, instr) in got, got


@pytest.mark.parametrize("family", ["civic_serif", "mall_gold", "hospital_blue"])
def test_an_arrow_between_the_middle_lines_of_a_list_of_four(parser: OfflineSignParser, family: str) -> None:
    """An arrow centred on a list of four names reaches none of its lines alone; with a second
    list and arrow below it in the same column, both lists keep their own arrow (the four
    names were once read as "you are here" lines)."""
    upper = ["Hill Field Annex", "Pier B Taxi Stand", "Hall H Drop-off Point", "Lift Lobby @L8"]
    lower = ["Departure Hall B1/B4", "Cross Market Tower", "Pharmacy @L4"]
    board = paint_board((), [(I.LEFT, upper), (I.BACKWARDS_RIGHT, lower)], family=get_family(family), layout=L.GROUPED, row_px=48)
    result = parser.parse(board.image)
    got = {c.location.upper(): c.instruction for c in result.cues}
    assert got == {**{n.upper(): I.LEFT for n in upper}, **{n.upper(): I.BACKWARDS_RIGHT for n in lower}}, got
