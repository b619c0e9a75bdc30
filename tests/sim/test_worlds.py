"""Procedural worlds: generation, determinism, JSON, and that every sign is right."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from shapely.geometry import Point, Polygon

from simworlds import SEEDS, all_worlds, world
from signscene.errors import ConfigError, DataError
from signscene.instructions import InstructionKind, meaning
from signscene.sim.envs import EnvType, Mount, Topology, env_spec
from signscene.sim.generate import generate_world
from signscene.sim.sign_rules import (
    ARROW_TOLERANCE_RAD,
    COMPOUND_TOLERANCE_RAD,
    MIN_SEPARATION_RAD,
    angle_diff,
    branch_bearings,
)
from signscene.sim.world import BranchKind, World


@pytest.mark.parametrize("env", [e.value for e in EnvType])
def test_every_environment_generates(env: str) -> None:
    for seed in SEEDS:
        w = world(env, seed)
        assert w.env.value == env and w.seed == seed
        assert w.outdoor == env_spec(env).outdoor
        assert len(w.signs) >= 1 and len(w.branches) >= 3
        assert isinstance(w.walkable, Polygon) and w.walkable.is_valid and w.walkable.area > 30
        assert isinstance(w.floor, Polygon) and w.floor.is_valid
        assert (len(w.walls) == 0) == w.outdoor
        assert w.branches[w.arrival_branch_id].kind is BranchKind.PATH


def test_unknown_environment_and_negative_seed_are_errors() -> None:
    with pytest.raises(ConfigError, match="expected one of: campus"):
        generate_world("spaceport", 0)
    with pytest.raises(ConfigError, match="non-negative"):
        generate_world("mrt", -1)


def test_same_seed_gives_byte_identical_json_and_json_round_trips() -> None:
    a = json.dumps(generate_world("hospital_b", 11).to_json_dict())
    b = json.dumps(generate_world("hospital_b", 11).to_json_dict())
    assert a == b
    assert a != json.dumps(generate_world("hospital_b", 12).to_json_dict())
    for w in all_worlds()[::3]:
        text = json.dumps(w.to_json_dict())
        again = World.from_json_dict(json.loads(text))
        assert json.dumps(again.to_json_dict()) == text


def test_bad_json_is_a_data_error() -> None:
    data = world("mrt", 0).to_json_dict()
    with pytest.raises(DataError, match="schema"):
        World.from_json_dict({**data, "schema": "nope"})
    broken = {**data}
    del broken["signs"]
    with pytest.raises(DataError, match="malformed"):
        World.from_json_dict(broken)


def test_destination_names_are_distinct_within_a_world() -> None:
    for w in all_worlds():
        names = [n for b in w.branches for n in b.destinations]
        assert len(names) == len(set(names))
        for s in w.signs:
            rows = [r.location for r in s.rows]
            assert len(rows) == len(set(rows))


def test_every_row_is_right_about_the_world() -> None:
    seen = set()
    for w in all_worlds():
        for sign in w.signs:
            for row in sign.rows:
                m = meaning(row.instruction)
                seen.add(m.kind)
                if m.kind is InstructionKind.LOCATIONAL:
                    assert row.branch_id is None
                    assert all(row.location not in b.destinations for b in w.branches)
                    continue
                branch = w.branch(row.branch_id)
                assert row.location in branch.destinations
                b = branch_bearings(branch, sign.world_from_sign)
                if m.kind is InstructionKind.ARROW:
                    assert branch.kind is BranchKind.PATH and branch.turn_point is None
                    assert angle_diff(b.exit_rad, m.bearing_rad) <= ARROW_TOLERANCE_RAD + 1e-9
                elif m.kind is InstructionKind.COMPOUND:
                    assert branch.turn_point is not None
                    assert angle_diff(b.first_leg_rad, m.first_leg_rad) <= COMPOUND_TOLERANCE_RAD + 1e-9
                    assert angle_diff(b.second_leg_rad, m.second_leg_rad) <= COMPOUND_TOLERANCE_RAD + 1e-9
                else:
                    structure = w.structures[branch.structure_id]
                    assert branch.kind is BranchKind.STRUCTURE
                    assert structure.structure_class is m.structure
                    if m.level_change is not None and m.level_change != 0:
                        assert structure.level_change == m.level_change
    assert seen == set(InstructionKind)


def test_each_sign_is_unambiguous() -> None:
    for w in all_worlds():
        for sign in w.signs:
            directional = {}
            for row in sign.rows:
                if meaning(row.instruction).kind in (InstructionKind.ARROW, InstructionKind.COMPOUND):
                    assert directional.setdefault(row.instruction, row.branch_id) == row.branch_id
            paths = [b for b in w.branches if b.kind is BranchKind.PATH]
            bearings = [branch_bearings(b, sign.world_from_sign).exit_rad for b in paths]
            gaps = [angle_diff(x, y) for i, x in enumerate(bearings) for y in bearings[i + 1:]]
            assert min(gaps) >= MIN_SEPARATION_RAD - 1e-9


def test_first_sign_lists_every_branch_but_the_readers() -> None:
    for w in all_worlds():
        sign = w.signs[0]
        assert sign.reader_branch_id == w.arrival_branch_id
        listed = {r.branch_id for r in sign.rows}
        assert {b.id for b in w.branches if b.id != w.arrival_branch_id} <= listed


def test_vocabulary_has_diagonals_compounds_structures_and_headers() -> None:
    instructions = {r.instruction.value for w in all_worlds() for s in w.signs for r in s.rows}
    assert {"forward-left", "forward-right", "left", "right", "locational"} <= instructions
    assert any(i.endswith("-then-forward") or i.startswith("forward-then") for i in instructions)
    assert {"up-escalator", "lift"} & instructions and "travelator" in instructions


def test_sign_frames_and_mounting() -> None:
    for w in all_worlds():
        for sign in w.signs:
            t = sign.world_from_sign
            np.testing.assert_allclose(t[:3, :3].T @ t[:3, :3], np.eye(3), atol=1e-9)
            assert np.linalg.det(t[:3, :3]) == pytest.approx(1.0)
            np.testing.assert_allclose(t[:3, 2], [0, 0, 1], atol=1e-12)
            np.testing.assert_allclose(sign.face_normal, -t[:3, 0])
            z = sign.centre[2]
            if sign.mount is Mount.WALL:
                assert 1.0 <= z - sign.height_m / 2 and z <= 2.4
            elif sign.mount is Mount.HANGING:
                assert 2.35 <= z <= 3.1 and z + sign.height_m / 2 < w.ceiling_height_m
            else:
                assert 1.3 <= z <= 1.9
            c = Point(*sign.centre[:2])
            if not w.outdoor:
                assert w.floor.buffer(0.1).contains(c)
                front = sign.centre[:2] + sign.face_normal[:2] * 3.0
                assert w.floor.contains(Point(*front))
            for s in w.structures:
                assert not s.box.contains(sign.centre[None], margin_m=0.2)[0]


def test_wall_signs_sit_on_a_wall_and_face_away_from_it() -> None:
    checked = 0
    for w in all_worlds():
        for sign in (s for s in w.signs if s.mount is Mount.WALL):
            back = sign.centre[:2] - sign.face_normal[:2] * 0.1
            assert not w.floor.contains(Point(*back))
            checked += 1
    assert checked > 3


def test_branch_angles_are_not_right_angles() -> None:
    for w in all_worlds():
        arrival = np.subtract(w.branches[w.arrival_branch_id].centreline_xy[1], (0.0, 0.0))
        for b in w.branches:
            if b.kind is not BranchKind.PATH or b.id == w.arrival_branch_id:
                continue
            leg = np.subtract(b.centreline_xy[1], b.centreline_xy[0])
            cross = arrival[0] * leg[1] - arrival[1] * leg[0]
            rel = math.degrees(math.atan2(cross, arrival @ leg))
            off = abs((rel + 45) % 90 - 45)
            assert off > 2.5, (w.env, w.seed, rel)


def test_topologies_are_mixed() -> None:
    topologies = {world(e.value, s).topology for e in EnvType for s in SEEDS}
    assert {Topology.T, Topology.Y, Topology.PLAZA} <= topologies
    indoor_corridor = {world("hospital_a", s).topology for s in range(8)}
    assert len(indoor_corridor) >= 2
