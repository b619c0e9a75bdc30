"""Matching and geometric grounding on hand-built maps with known answers."""

from __future__ import annotations

import numpy as np
import pytest

from scenes import level_camera_pose
from mapbuild import corridor, plaza, scene_from_polygon, structure, t_junction, y_junction
from signscene.geometry import transform_points
from signscene.reason.geometric import GeometricReasoner
from signscene.reason.ground import choose_option, ground, lift_pixel
from signscene.reason.match import best_match, match_locations
from signscene.types import Cue, Frame, Intrinsics

R = GeometricReasoner()


def _bearing_of(result) -> float:  # type: ignore[no-untyped-def]
    sign_from_world = np.linalg.inv(result.topdown.world_from_sign)
    p = transform_points(sign_from_world, result.subgoal[None])[0]
    return float(np.degrees(np.arctan2(p[1], p[0])))


T_CUES = (
    Cue(location="Pharmacy", instruction="left"),
    Cue(location="Radiology", instruction="right"),
    Cue(location="Main Entrance", instruction="backwards"),
    Cue(location="Level 1", instruction="locational"),
)


def test_match_is_fuzzy_and_case_folded() -> None:
    scene = scene_from_polygon(t_junction(), sign_xy=(2.9, 0.0), sign_forward=(1.0, 0.0), cues=T_CUES)
    m = best_match(scene, "pharmacy")
    assert m is not None and m.location == "Pharmacy" and m.score == 100.0
    assert best_match(scene, "RADIOLOGY dept") is not None
    assert best_match(scene, "Cinema") is None
    assert all(x.instruction.value != "locational" for x in match_locations(scene, "Level 1"))
    assert best_match(scene, "Pharmacie", threshold=80) is not None


@pytest.mark.parametrize("goal, bearing", [("Pharmacy", 90), ("Radiology", -90), ("Main Entrance", 180)])
def test_t_junction(goal: str, bearing: float) -> None:
    scene = scene_from_polygon(t_junction(), sign_xy=(2.9, 0.0), sign_forward=(1.0, 0.0), cues=T_CUES)
    g = ground(scene, goal, R)
    assert g.answer is not None and not g.failures
    assert abs(((_bearing_of(g) - bearing + 180) % 360) - 180) < 20


def test_y_junction_at_35_degrees() -> None:
    cues = (Cue(location="Food Court", instruction="forward-left"), Cue(location="Cinema", instruction="forward-right"))
    scene = scene_from_polygon(y_junction(35.0), sign_xy=(-2.0, 0.0), sign_forward=(1.0, 0.0), cues=cues)
    left, right = ground(scene, "food court", R), ground(scene, "cinema", R)
    assert left.answer != right.answer
    assert _bearing_of(left) > 5 and _bearing_of(right) < -5


def test_plaza_four_exits() -> None:
    area, exits = plaza()
    cues = tuple(Cue(location=f"Exit {name}", instruction=name if name != "back" else "backwards") for name in exits)
    scene = scene_from_polygon(area, sign_xy=(0.0, 0.0), sign_forward=(1.0, 0.0), cues=cues)
    answers = {name: ground(scene, f"Exit {name}", R) for name in exits}
    assert len({g.answer for g in answers.values()}) == 4
    for name, g in answers.items():
        assert abs(((_bearing_of(g) - exits[name] + 180) % 360) - 180) < 25, name


def test_escalator_beside_corridor() -> None:
    cues = (Cue(location="Restaurants", instruction="up-escalator"), Cue(location="Toilets", instruction="forward"))
    scene = scene_from_polygon(
        corridor((-8, 0), (10, 0), 3.0), sign_xy=(0.0, 1.5), sign_forward=(1.0, 0.0),
        structures=(structure("escalator", (2.0, 5.0), (4.0, 1.2), 0.0), structure("stairs", (-4.0, -4.0), (3.0, 1.5), 0.0)),
    )
    scene = scene.with_signs((scene.signs[0].with_cues(cues, ()),))
    g = ground(scene, "restaurants", R)
    assert g.answer == "escalator 1"
    np.testing.assert_allclose(g.subgoal, [2.0, 5.0, 1.0])
    assert ground(scene, "toilets", R).answer in {c.label for c in g.topdown.candidates}


def test_compound_forward_then_left() -> None:
    # A corridor ahead that turns left after 8 m, and a side corridor to the left right here.
    area = corridor((-6, 0), (8, 0), 3.0).union(corridor((8, -1.5), (8, 10), 3.0)).union(corridor((0, 0), (0, 9), 3.0))
    cues = (Cue(location="Library", instruction="forward-then-left"), Cue(location="Cafe", instruction="left"))
    scene = scene_from_polygon(area, sign_xy=(-1.6, 0.0), sign_forward=(1.0, 0.0), cues=cues)
    compound, plain = ground(scene, "library", R), ground(scene, "cafe", R)
    assert compound.answer != plain.answer
    assert compound.subgoal[0] > 6 and compound.subgoal[1] > 5  # the branch after the turn
    assert abs(plain.subgoal[0]) < 1.5 and plain.subgoal[1] > 5


def test_goal_absent_from_all_signs() -> None:
    scene = scene_from_polygon(t_junction(), sign_xy=(2.9, 0.0), sign_forward=(1.0, 0.0), cues=T_CUES)
    g = ground(scene, "Baggage Claim", R)
    assert g.matched is None and g.subgoal is None and g.answer is None
    assert g.failures[0].stage == "match"
    assert g.to_json_dict()["matched"] is None
    assert g.to_json_dict()["failures"] == [{"stage": "match", "message": "'Baggage Claim' is not on any sign (threshold 90)"}]


def test_missing_structure_is_an_explicit_failure() -> None:
    cues = (Cue(location="Sky Garden", instruction="lift"),)
    scene = scene_from_polygon(t_junction(), sign_xy=(2.9, 0.0), sign_forward=(1.0, 0.0), cues=cues)
    g = ground(scene, "sky garden", R)
    assert g.answer is None and g.decision.failure == "no_structure"


def test_out_of_tolerance_arrow() -> None:
    cues = (Cue(location="Gate", instruction="forward"),)
    scene = scene_from_polygon(t_junction(), sign_xy=(2.9, 0.0), sign_forward=(1.0, 0.0), cues=cues)
    g = ground(scene, "gate", GeometricReasoner(tolerance_deg=30.0))
    assert g.answer is None and g.decision.failure == "out_of_tolerance"


def test_highest_score_sign_wins() -> None:
    from signscene.geometry import world_from_sign_frame
    from signscene.map.scene import SceneSign

    other = SceneSign(
        id=2, world_from_sign=world_from_sign_frame(np.array([-8.0, 0.0, 2.0]), np.array([-1.0, 0.0, 0.0])),
        size_m=(1.0, 0.5), observations=2, cues=(Cue(location="Pharmacy Counter 2", instruction="right"),),
    )
    scene = scene_from_polygon(t_junction(), sign_xy=(2.9, 0.0), sign_forward=(1.0, 0.0), cues=T_CUES, extra_signs=(other,))
    assert ground(scene, "Pharmacy", R).matched.sign_id == 1
    assert ground(scene, "Pharmacy Counter 2", R).matched.sign_id == 2


def test_lift_pixel_and_choose_option() -> None:
    k = Intrinsics(fx=100.0, fy=100.0, cx=79.5, cy=59.5, width=160, height=120)
    pose = level_camera_pose(0.0, 0.0, 1.5, 0.0)
    depth = np.zeros((60, 80), np.float32)  # half-resolution, sparse: one valid pixel
    depth[40, 40] = 3.0
    frame = Frame(index=0, timestamp=0.0, rgb=np.zeros((120, 160, 3), np.uint8), intrinsics=k, world_from_camera=pose, depth=depth)
    p = lift_pixel(frame, (81.0, 81.0))
    assert p[0] == pytest.approx(3.0, abs=1e-6)  # 3 m ahead along world +x
    letter, dists = choose_option(np.array([3.0, 0.2, 0.0]), {"A": p, "B": np.array([0.0, 5.0, 0.0])})
    assert letter == "A" and dists["B"] > dists["A"]
    from signscene.errors import DataError

    with pytest.raises(DataError, match="no valid depth"):
        lift_pixel(frame, (2.0, 2.0))
