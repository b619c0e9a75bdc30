"""SiGNgapore2D scoring (the benchmark's rules), loaders, predictions from our parsers, ``eval-signs``.

Every dataset here is written by the test, in the published layout, with invented place names;
every expected number is worked out by hand in the comments.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from PIL import Image
from signs_synth import draw_board

from signscene.cli import main
from signscene.errors import ConfigError, DataError
from signscene.instructions import Instruction as I
from signscene.signs import signgapore2d as sg
from signscene.signs.signgapore2d.predict import benchmark_direction, crop_box, cues_to_response, vote_responses
from signscene.types import Cue

sys.path.insert(0, str(Path(__file__).parents[1] / "vlm"))
from vlm_fakes import FakeServer, Recorded, Reply, offline, openai_reply  # noqa: E402, F401 (offline: autouse, loopback only)

# ----------------------------------------------------------------------------- a hand-made dataset

GT: list[dict[str, Any]] = [
    {
        "imagePath": "alpha.jpg",
        "annotation": [
            {   # kept; text: NORTHGATE LEFT, BAKERY (RIGHT, STRAIGHT), CANTEEN dropped (DOWN), + mixed CLINIC RIGHT
                "objectID": 7, "boundingBox": [50, 40, 60, 30],
                "text labels": {"North Gate": "left", "Bakery": ["right", "straight"], "Canteen": "down"},
                "symbol labels": {"Lift": "straight"},  # + mixed CLINIC RIGHT
                "mixed": {"Clinic": "right"},
            },
            {"objectID": 3, "boundingBox": [10, 10, 5, 5], "text labels": {}, "symbol labels": {}},  # unreadable: skipped
            {   # named in the exclusion list (by index 2, not objectID 9)
                "objectID": 9, "boundingBox": [20, 20, 10, 10], "text labels": {"Ticket Office": "straight-left"},
                "symbol labels": {},
            },
            {"objectID": 4, "boundingBox": [30, 30, 10, 10], "text labels": {}, "symbol labels": {}, "mixed": {}},
        ],
    },
    {
        "imagePath": "beta.jpg",
        "annotation": [
            {   # text: EASTHALL (LEFT,) ("left and right" dropped: AND), WESTWING RIGHT; symbol: STAIRS (LEFT,)
                "objectID": 1, "boundingBox": [50, 50, 40, 40],
                "text labels": {"East Hall": ["left", "left and right"], "West Wing": "right"},
                "symbol labels": {"Stairs": ["left", "down-left"]},
            },
            {"objectID": 2, "boundingBox": [50, 50, 40, 40], "text labels": {"Garden": "right"}, "symbol labels": {}},
            {"objectID": 5, "boundingBox": [50, 50, 40, 40], "text labels": {"Pool": "left"}, "symbol labels": {}},
        ],
    },
]

PREDICTIONS = [
    {"frame_path": "crops/run1/alpha_0.jpg", "voted response": str({
        "T": {"north gate": "left", "Bakery Cafe": "right", "Clinic": "left", "Museum": "straight"},
        "S": {"lift": "straight", "clinic": "right"},
    })},
    {"frame_path": "crops/run2/alpha_0.jpg", "voted response": "{'T': {}, 'S': {}}"},  # duplicate: the first wins
    {"frame_path": "alpha_2.jpg", "voted response": "{'T': {'TICKET OFFICE': 'left'}, 'S': {}}"},  # excluded sign
    {"frame_path": "alpha_3.jpg", "voted response": "{'s': {'Taxi': 'left'}, 't': {}}"},  # lower-case S and T
    {"frame_path": "beta_0.jpg", "voted response": "{'T': {'EAST HALL': ['left', 'right'], 'WEST WING': ['right']}, "
                                                   "'S': {'STAIRS': 'left'}}"},
    {"frame_path": "beta_1.jpg", "voted response": "{'T': {'Garden': 'right'"},  # does not parse
    # beta_2: no prediction at all
]

# Per kept sign (alpha_0, alpha_3, beta_0, beta_1, beta_2), text:
#   alpha_0: truth 3, predicted 4. Verbatim: NORTHGATE (LEFT = LEFT: 1), CLINIC (LEFT vs RIGHT: 0).
#            Soft: BAKERY vs BAKERYCAFE = 6/8 chars and a substring -> 0.75; vs MUSEUM 0 -> matched;
#            RIGHT in (RIGHT, STRAIGHT) -> 1/2. Hard 1, soft 1.5; never right.
#   alpha_3: no truth, nothing predicted -> right.
#   beta_0:  EASTHALL {LEFT, RIGHT} & {LEFT} / 1 = 1; WESTWING tuple for a string: 0 -> 1 of 2.
#   beta_1, beta_2: bad input, empty, 1 truth key each.
# text: predicted 4 + 2 = 6, truth 3 + 2 + 1 + 1 = 7; hard score 2, soft 2.5; right: alpha_3 only.
# symbol: alpha_0 LIFT 1 + CLINIC 1 = 2 of 2; alpha_3 TAXI predicted for no truth: 0 of 0, right;
#   beta_0 STAIRS 'LEFT' in (LEFT,) / 1 = 1 of 1; beta_1, beta_2 no truth but bad input: not right.
#   score 3, predicted 4, truth 3; right 3 of 5.
EXPECTED = {
    "hard": {"text_precision": 2 / 6, "text_recall": 2 / 7, "text_sign_accuracy": 1 / 5,
             "symbol_precision": 3 / 4, "symbol_recall": 1.0, "symbol_sign_accuracy": 3 / 5},
    "soft": {"text_precision": 2.5 / 6, "text_recall": 2.5 / 7, "text_sign_accuracy": 1 / 5,
             "symbol_precision": 3 / 4, "symbol_recall": 1.0, "symbol_sign_accuracy": 3 / 5},
}


def _write(tmp_path: Path) -> tuple[Path, Path, Path]:
    gt = tmp_path / "gt.json"
    gt.write_text(json.dumps(GT), encoding="utf-8")
    exclude = tmp_path / "exclude.txt"
    exclude.write_text("\nalpha_2.jpg  \n\n", encoding="utf-8")
    preds = tmp_path / "preds.json"
    preds.write_text(json.dumps(PREDICTIONS), encoding="utf-8")
    return gt, exclude, preds


# ----------------------------------------------------------------------------- rules, one at a time


def test_normalise_labels_filters_down_and_and_merges_mixed() -> None:
    labels = {"North Gate": "left", "Canteen": "down right", "Hall": ["right", "Left And Right", "left", "down"]}
    assert sg.normalise_labels(labels, {"Clinic": "right", "north gate": "straight"}) == {
        "NORTHGATE": "STRAIGHT",  # mixed overrides and keeps the first position
        "HALL": ("LEFT", "RIGHT"),
        "CLINIC": "RIGHT",
    }
    assert list(sg.normalise_labels(labels, {"north gate": "straight"})) == ["NORTHGATE", "HALL"]
    assert sg.normalise_labels({"Stairs": ["down-left"]}) == {"STAIRS": ()}  # a list key stays, emptied


def test_key_similarity_is_jaccard_of_characters_times_substring() -> None:
    assert sg.key_similarity("BAKERY", "BAKERYCAFE") == 0.75  # {b,a,k,e,r,y} / {b,a,k,e,r,y,c,f}
    assert sg.key_similarity("bakery", "BAKERYCAFE") == 0.75  # lower-cased
    assert sg.key_similarity("BAKERYCAFE", "BAKERY") == 0.0  # the truth must lie inside the prediction
    assert sg.key_similarity("BAKERY", "YREKAB") == 0.0  # same characters, not a substring
    assert sg.key_similarity("", "") == 0.0


def test_match_keys_verbatim_then_greedy_first_in_row_major_order() -> None:
    # AB and BA both score 1 against ABBA: the first row wins; BA is left unmatched (columns used up).
    assert sg.match_keys(["AB", "BA"], ["ABBA"], soft=True) == (("AB", "ABBA"),)
    # X vs XYZ 1/3, vs XY 1/2: the best pair, not the first column.
    assert sg.match_keys(["X"], ["XYZ", "XY"], soft=True) == (("X", "XY"),)
    # Verbatim first, whatever the order; stop at similarity 0.
    assert sg.match_keys(["Q", "PARK"], ["PARK", "R"], soft=True) == (("PARK", "PARK"),)
    assert sg.match_keys(["PARK"], ["CARPARK"], soft=False) == ()
    # Ties between rows: (A, CA) and (B, CB) both 2/3; row A first, then B takes CB.
    assert sg.match_keys(["A", "B"], ["CB", "CA"], soft=True) == (("A", "CA"), ("B", "CB"))


@pytest.mark.parametrize(
    ("predicted", "truth", "score"),
    [
        ("LEFT", "LEFT", 1.0),
        ("RIGHT", "LEFT", 0.0),
        (("LEFT", "RIGHT"), ("LEFT", "STRAIGHT", "STRAIGHT"), 0.5),  # |{L,R} & {L,S}| / |{L,S}|
        ("LEFT", ("LEFT", "RIGHT", "STRAIGHT"), 1 / 3),
        ("DOWN", ("LEFT", "RIGHT"), 0.0),
        (("LEFT",), "LEFT", 0.0),  # a list predicted for one direction: nothing
        ("LEFT", (), 0.0),  # a truth list emptied by the DOWN/AND filter
    ],
)
def test_pair_score(predicted: Any, truth: Any, score: float) -> None:
    assert sg.pair_score(predicted, truth) == score


def test_crop_names_use_the_annotation_index() -> None:
    assert sg.crop_name("alpha.jpg", 2) == "alpha_2.jpg"
    assert sg.crop_name("dir/IMG_1.JPEG", 0) == "IMG_1_0.JPEG"


def test_parse_voted_response_accepts_the_authors_literals_and_rejects_others() -> None:
    pred = sg.parse_voted_response("{'t': {'Exit A': ['left', 'down']}, 'S': {'Toilet Sign': 'right'}}")
    assert (pred.text, pred.symbol) == ({"EXITA": ("LEFT",)}, {"TOILETSIGN": "RIGHT"})
    assert sg.parse_voted_response({"T": {"A": "left"}}).symbol == {}  # a dict, S missing
    for bad in ("{'T': {'A': 'left'}", "['T']", "{'X': {}}", "{'T': {'A': 3}}", "{'T': {}, 't': {}}", "__import__('os')"):
        with pytest.raises(DataError, match="voted response"):
            sg.parse_voted_response(bad)


# ----------------------------------------------------------------------------- a whole run by hand


def test_scores_a_predictions_file_by_hand(tmp_path: Path) -> None:
    gt, exclude, preds = _write(tmp_path)
    summary = sg.evaluate_predictions(sg.load_ground_truth(gt), sg.load_predictions(preds),
                                      exclusions=sg.load_exclusions(exclude))
    data = summary.to_json_dict()
    assert data["signs"] == 5
    assert data["skipped"] == {"unreadable": 1, "excluded": 1}
    assert data["issues"] == {"bad-prediction": 1, "no-prediction": 1}
    for mode in ("hard", "soft"):
        assert data[mode] == pytest.approx(EXPECTED[mode], abs=0, rel=1e-15), mode
    by_name = {r.crop_name: r for r in summary.signs}
    assert list(by_name) == ["alpha_0.jpg", "alpha_3.jpg", "beta_0.jpg", "beta_1.jpg", "beta_2.jpg"]
    a0 = by_name["alpha_0.jpg"]
    assert a0.text_truth == {"NORTHGATE": "LEFT", "BAKERY": ("RIGHT", "STRAIGHT"), "CLINIC": "RIGHT"}
    assert a0.symbol_truth == {"LIFT": "STRAIGHT", "CLINIC": "RIGHT"}
    assert a0.scores["soft"]["text"].matches == (("NORTHGATE", "NORTHGATE", 1.0), ("CLINIC", "CLINIC", 0.0),
                                                 ("BAKERY", "BAKERYCAFE", 0.5))
    assert a0.scores["hard"]["text"].score == 1.0
    assert by_name["alpha_3.jpg"].right("soft", "symbol")  # no truth keys: right, though TAXI was predicted
    assert not by_name["beta_1.jpg"].right("soft", "symbol")  # no truth keys either, but the literal is broken
    assert "not a Python literal" in by_name["beta_1.jpg"].message
    assert any("more than once" in n for n in data["notes"]) and any("no kept sign" in n for n in data["notes"])

    # Without the exclusion list, alpha_2 counts: TICKETOFFICE LEFT vs STRAIGHT-LEFT scores 0 of 1, 1 predicted.
    wider = sg.evaluate_predictions(sg.load_ground_truth(gt), sg.load_predictions(preds)).to_json_dict()
    assert wider["signs"] == 6 and wider["skipped"] == {"unreadable": 1, "excluded": 0}
    assert wider["soft"]["text_precision"] == 2.5 / 7 and wider["soft"]["text_recall"] == 2.5 / 8


def test_bad_ground_truth_names_the_file_and_field(tmp_path: Path) -> None:
    path = tmp_path / "gt.json"
    path.write_text(json.dumps([{"imagePath": "a.jpg", "annotation": [{"boundingBox": [1, 2, 3, 4], "text labels": {}}]}]))
    with pytest.raises(DataError, match=r"gt\.json.*annotation\[0\]\.symbol labels"):
        sg.load_ground_truth(path)
    path.write_text(json.dumps([{"imagePath": "a.jpg", "annotation": [{"boundingBox": [1, 2, 3], "text labels": {},
                                                                      "symbol labels": {}}]}]))
    with pytest.raises(DataError, match="boundingBox"):
        sg.load_ground_truth(path)
    path.write_text("[{")
    with pytest.raises(DataError, match=r"gt\.json:1.*not valid JSON"):
        sg.load_ground_truth(path)
    with pytest.raises(DataError, match="not found"):
        sg.load_ground_truth(tmp_path / "missing.json")
    (tmp_path / "p.json").write_text(json.dumps([{"voted response": "{}"}]))
    with pytest.raises(DataError, match=r"\[0\]\.frame_path"):
        sg.load_predictions(tmp_path / "p.json")


# ----------------------------------------------------------------------------- our parsers' output


def test_our_instructions_map_onto_the_benchmark_directions() -> None:
    expected = {I.FORWARD: "straight", I.FORWARD_LEFT: "straight-left", I.FORWARD_RIGHT: "straight-right",
                I.LEFT: "left", I.RIGHT: "right", I.LOCATIONAL: "locational", I.BACKWARDS: "down",
                I.BACKWARDS_LEFT: "down-left", I.BACKWARDS_RIGHT: "down-right", I.FORWARD_THEN_LEFT: "straight-left",
                I.LEFT_THEN_FORWARD: "straight-left", I.RIGHT_THEN_FORWARD: "straight-right", I.U_TURN: None}
    assert {i: benchmark_direction(i) for i in expected} == expected
    response, dropped = cues_to_response([
        Cue(location="Exit A", instruction=I.LEFT), Cue(location="Level 2", instruction=I.DOWN_ESCALATOR),
        Cue(location="Exit A", instruction=I.FORWARD), Cue(location="Exit A", instruction=I.LEFT),
        Cue(location="Hall", instruction=I.U_TURN), Cue(location="Lobby", instruction=I.LIFT),
    ])
    assert response == {"S": {"DOWN ESCALATOR": "locational", "LIFT": "locational"}, "T": {"Exit A": ["left", "straight"]}}
    assert dropped == ("Hall -> u-turn",)


def test_vote_keeps_majority_locations_and_values() -> None:
    a = {"S": {"LIFT": "left"}, "T": {"HALL": ["left", "right"], "GATE": "left"}}
    b = {"S": {}, "T": {"HALL": ["left", "right"], "GATE": "right"}}
    c = {"S": {"LIFT": "left"}, "T": {"HALL": "left", "PARK": "left"}}
    # LIFT 2/3 kept; HALL 3/3 with the list twice; GATE 2/3 with a tie left/right: the first given; PARK 1/3 dropped.
    assert vote_responses([a, b, c]) == {"S": {"LIFT": "left"}, "T": {"HALL": ["left", "right"], "GATE": "left"}}
    assert vote_responses([a, b]) == {"S": {}, "T": {"HALL": ["left", "right"], "GATE": "left"}}  # LIFT 1/2: not a majority


def test_crop_box_adds_the_margin_and_refuses_boxes_outside() -> None:
    image = np.arange(100 * 200 * 3, dtype=np.uint32).astype(np.uint8).reshape(100, 200, 3)
    crop = crop_box(image, [50, 50, 40, 20], margin=0.1)  # x 26..74, y 38..62
    assert crop.shape == (24, 48, 3) and np.array_equal(crop, image[38:62, 26:74])
    assert crop_box(image, [195, 50, 40, 20], margin=0.0).shape == (20, 25, 3)  # clipped at the right edge
    for box in ([300, 50, 40, 20], [199, 50, 10, 20], [50, 50, 0, 10], [50, 50, float("nan"), 10]):
        with pytest.raises(DataError, match="boundingBox"):
            crop_box(image, box)


# ----------------------------------------------------------------------------- commands


def test_cli_scores_a_predictions_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    gt, exclude, preds = _write(tmp_path)
    assert main(["eval-signs", str(gt), "--exclude", str(exclude), "--predictions", str(preds), "--json",
                 "--out", str(tmp_path / "run")]) == 0
    data = json.loads(capsys.readouterr().out)
    assert list(data)[:3] == ["signs", "hard", "soft"] and data["signs"] == 5
    assert data["soft"] == pytest.approx(EXPECTED["soft"], abs=0, rel=1e-15)
    assert data["source"]["prompts"] == "n/a (predictions file)"
    assert json.loads((tmp_path / "run" / "summary.json").read_text()) == data
    report = (tmp_path / "run" / "report.md").read_text()
    assert "| alpha_0.jpg | 1.5 / 3 (4) | 2 / 2 (2) | no |  |" in report
    assert "| beta_1.jpg | 0 / 1 (0) | 0 / 0 (0) | no | bad-prediction |" in report
    assert report.index("### alpha_0.jpg (lost 1.5)") < report.index("### beta_0.jpg (lost 1)")
    assert len((tmp_path / "run" / "signs.jsonl").read_text().splitlines()) == 5
    assert main(["eval-signs", str(gt), "--predictions", str(preds)]) == 0
    text = capsys.readouterr().out
    assert "6 signs scored" in text and "text recall" in text
    assert main(["eval-signs", str(gt), "--predictions", str(preds), "--parser", "offline"]) == 1
    assert "not both" in capsys.readouterr().err
    assert main(["eval-signs", str(gt), "--parser", "offline", "--votes", "3", "--images", str(tmp_path)]) == 1
    assert "--votes above 1" in capsys.readouterr().err


def _photo(board: np.ndarray, at: tuple[int, int], size: tuple[int, int] = (640, 420)) -> Image.Image:
    photo = np.full((size[1], size[0], 3), 185, np.uint8)
    photo[:, :, 2] = 160
    h, w = board.shape[:2]
    photo[at[1]:at[1] + h, at[0]:at[0] + w] = board
    return Image.fromarray(photo)


def test_cli_runs_the_offline_parser_end_to_end(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    one = draw_board([("Orchid Hall", I.LEFT), ("Maple Court", I.FORWARD), ("Level 3", I.UP_ESCALATOR)], row_px=48).image
    two = draw_board([("Cedar Lobby", I.RIGHT), ("Willow Lane", I.FORWARD_RIGHT)], row_px=48).image
    images = tmp_path / "images"
    images.mkdir()
    _photo(one, (150, 100)).save(images / "p1.jpg", quality=95)
    _photo(two, (40, 200)).save(images / "p3.jpg", quality=95)
    box = lambda b, x, y: [x + b.shape[1] / 2, y + b.shape[0] / 2, b.shape[1], b.shape[0]]  # noqa: E731
    gt = [
        {"imagePath": "p1.jpg", "annotation": [
            {"objectID": 1, "boundingBox": box(one, 150, 100), "text labels": {"Orchid Hall": "left", "Maple Court": "straight"},
             "symbol labels": {"Up Escalator": "locational"}},
            {"objectID": 2, "boundingBox": [900, 900, 100, 50], "text labels": {"Birch Walk": "left"}, "symbol labels": {}},
        ]},
        {"imagePath": "p2.jpg", "annotation": [  # no such photo
            {"objectID": 1, "boundingBox": [50, 50, 40, 40], "text labels": {"Aspen Row": "right"}, "symbol labels": {}},
        ]},
        {"imagePath": "p3.jpg", "annotation": [
            {"objectID": 1, "boundingBox": box(two, 40, 200),
             "text labels": {"Cedar Lobby": "right", "Willow Lane": "straight-right", "Pine Gate": "left"},
             "symbol labels": {}},
        ]},
    ]
    (tmp_path / "gt.json").write_text(json.dumps(gt))
    out = tmp_path / "run"
    assert main(["eval-signs", str(tmp_path / "gt.json"), "--out", str(out), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    # Text: p1_0 2 of 2, p1_1 bad box (1 key), p2_0 missing image (1 key), p3_0 2 of 3 (Pine Gate not on the board):
    # precision 4/4, recall 4/7, right 1/4. Symbols: p1_0 UP ESCALATOR 1 of 1, p3_0 none of none: 1/1, 1/1, right 2/4.
    assert data["signs"] == 4
    assert data["issues"] == {"bad-box": 1, "missing-image": 1}
    assert data["soft"] == pytest.approx({"text_precision": 1.0, "text_recall": 4 / 7, "text_sign_accuracy": 0.25,
                                          "symbol_precision": 1.0, "symbol_recall": 1.0, "symbol_sign_accuracy": 0.5})
    assert data["source"]["parser"] == "offline" and data["source"]["prompts"] == "none"
    written = json.loads((out / "predictions.json").read_text())
    assert [p["frame_path"] for p in written] == ["p1_0.jpg", "p3_0.jpg"]
    assert written[0]["voted response"] == repr({"S": {"UP ESCALATOR": "locational"},
                                                 "T": {"Orchid Hall": "left", "Maple Court": "straight"}})
    # The written predictions are in the authors' format: scoring them again gives the same numbers (less the issues,
    # which become signs without a prediction).
    assert main(["eval-signs", str(tmp_path / "gt.json"), "--predictions", str(out / "predictions.json"), "--json"]) == 0
    again = json.loads(capsys.readouterr().out)
    assert again["hard"] == data["hard"] and again["soft"] == data["soft"]
    assert again["issues"] == {"no-prediction": 2}
    assert "parser `offline` (prompt set `none`" in (out / "report.md").read_text()


# ----------------------------------------------------------------------------- --prompts


def test_prompts_choose_the_vlm_parsers_prompt_set(tmp_path: Path) -> None:
    from signscene.signs.vlm_parser import PAPER_PROMPTS, SIGNSCENE_PROMPTS
    from signscene.signs.understand import make_parser, prompt_set_used

    seen: list[str] = []

    def answer(call: Any) -> str:
        seen.append(call.prompt_text())
        if "Break down the directions sign" in seen[-1]:
            return json.dumps({"left": ["Orchid Hall"], "forward": ["Maple Court"], "up-escalator": ["Level 3"]})
        return "Understood."

    options = {"answers": answer, "no_cache": True}
    paper = make_parser("vlm", vlm_spec="scripted:test", vlm_options=options, prompts="paper")
    assert paper.prompts is PAPER_PROMPTS and paper.name == "vlm-paper:scripted:test"
    assert make_parser("vlm", vlm_spec="scripted:test", vlm_options=options).prompts is SIGNSCENE_PROMPTS
    with pytest.raises(ConfigError, match="vlm parser only"):
        prompt_set_used("offline", prompts="paper")
    assert prompt_set_used("reasonnav", vlm_spec="scripted:test") == "reasonnav"

    board = draw_board([("Orchid Hall", I.LEFT)], row_px=40).image
    (tmp_path / "images").mkdir()
    Image.fromarray(board).save(tmp_path / "images" / "v.png")
    truth = sg.load_ground_truth(_gt_file(tmp_path, board))
    summary, records = sg.evaluate_parser(truth, tmp_path / "images", paper, source={"prompts": "paper"})
    assert "Break down the directions sign you see in the image." in seen[-1]  # the paper's words, verbatim
    assert records[0]["voted response"] == repr({"S": {"UP ESCALATOR": "locational"},
                                                 "T": {"Orchid Hall": "left", "Maple Court": "straight"}})
    # Truth: Orchid Hall left (right), Maple Court straight-left (wrong): text 1 of 2; Maple Court is 1 of 3 predicted.
    assert summary.soft.text_recall == 0.5 and summary.soft.text_precision == 0.5
    assert summary.soft.symbol_precision == 0.0 and summary.soft.symbol_recall is None


def _paper_server(replies: list[dict[str, list[str]]]) -> FakeServer:
    """An OpenAI-compatible server on 127.0.0.1: the dictionary step gets a greeting, each parse the next reply."""
    parses = iter(replies)

    def respond(req: Recorded) -> Reply:
        if b"Break down the directions sign" in req.body:
            return openai_reply(json.dumps(next(parses)))
        return openai_reply("Understood: I know the symbols.")

    return FakeServer(respond)


def test_cli_vlm_parser_with_the_papers_prompts_and_votes(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    board = draw_board([("Orchid Hall", I.LEFT)], row_px=40).image
    (tmp_path / "images").mkdir()
    Image.fromarray(board).save(tmp_path / "images" / "v.png")
    gt = _gt_file(tmp_path, board)
    votes = [{"left": ["Orchid Hall"], "forward": ["Maple Court"]},
             {"left": ["Orchid Hall"], "forward-left": ["Maple Court"]},
             {"left": ["Orchid Hall", "Fern Plaza"], "forward-left": ["Maple Court"]}]
    with _paper_server(votes) as server:
        spec = f"openai:served-model@{server.url}/v1"
        assert main(["eval-signs", str(gt), "--parser", "vlm", "--vlm", spec, "--prompts", "paper", "--votes", "3",
                     "--no-cache", "--json", "--out", str(tmp_path / "run")]) == 0
        parse_bodies = [r.body for r in server.requests if b"Break down the directions sign" in r.body]
    data = json.loads(capsys.readouterr().out)
    assert len(parse_bodies) == 3 and len(server.requests) == 4  # one dictionary step, three votes
    assert data["source"]["prompts"] == "paper" and data["source"]["votes"] == 3
    assert data["source"]["parser"] == f"vlm-paper:openai:served-model@{server.url}/v1"
    # Majority: Orchid Hall left (3/3), Maple Court straight-left (2 of 3), Fern Plaza (1/3) dropped:
    # both truth keys right.
    written = json.loads((tmp_path / "run" / "predictions.json").read_text())
    assert written[0]["voted response"] == repr({"S": {}, "T": {"Orchid Hall": "left", "Maple Court": "straight-left"}})
    assert data["soft"]["text_recall"] == 1.0 and data["soft"]["text_sign_accuracy"] == 1.0
    assert "prompt set `paper`, 3 vote(s)" in (tmp_path / "run" / "report.md").read_text()

    with _paper_server([{"left": ["Orchid Hall"]}]) as server:
        spec = f"openai:served-model@{server.url}/v1"
        assert main(["parse", str(tmp_path / "images" / "v.png"), "--crop", "--parser", "vlm", "--vlm", spec,
                     "--prompts", "paper", "--no-cache", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["prompts"] == "paper" and out["cues"] == [{"location": "Orchid Hall", "instruction": "left"}]
    assert main(["parse", str(tmp_path / "images" / "v.png"), "--crop", "--prompts", "paper"]) == 1
    assert "applies to the vlm parser only" in capsys.readouterr().err


def _gt_file(tmp_path: Path, board: np.ndarray) -> Path:
    h, w = board.shape[:2]
    gt = [{"imagePath": "v.png", "annotation": [{"objectID": 0, "boundingBox": [w / 2, h / 2, w, h],
           "text labels": {"Orchid Hall": "left", "Maple Court": "straight-left"}, "symbol labels": {}}]}]
    path = tmp_path / "gt.json"
    path.write_text(json.dumps(gt))
    return path


def test_smoke_doctests() -> None:
    import doctest

    from signscene.signs import understand
    from signscene.signs.signgapore2d import data, predict, report, score

    for module in (data, score, predict, report, understand):
        result = doctest.testmod(module, extraglobs={"np": np, "Cue": Cue, "Instruction": I})
        assert result.failed == 0 and result.attempted > 0, module.__name__


def test_bench_config_records_and_checks_the_prompt_set() -> None:
    from signscene.bench.report import summarize_run
    from signscene.bench.config import BenchConfig
    from signscene.reason.factory import ReasonerConfig

    config = BenchConfig(parser="vlm", reasoner=ReasonerConfig(vlm="scripted:test"), prompts="paper").effective()
    summary = summarize_run([], [], config, dataset="data")
    assert summary["prompts"] == "paper" and summary["config"]["prompts"] == "paper"
    assert summarize_run([], [], BenchConfig().effective(), dataset="data")["prompts"] == "none"  # offline parser
    with pytest.raises(ConfigError, match="parser 'offline' asks no VLM"):
        BenchConfig(prompts="paper").effective()
    with pytest.raises(ConfigError, match="'reasonnav' has its own prompts"):
        BenchConfig(method="reasonnav", reasoner=ReasonerConfig(vlm="scripted:test"), prompts="paper").effective()
