"""Four options per query (realistic and hard), as in the paper, and narrow forks.

Where a realistic query frame sees fewer than four branches, extra places that are no branch
fill the query up; they are never an answer, never on a branch, apart from the other options,
and real floor points the benchmark lifts from the query frame's depth like the others.
"""

from __future__ import annotations

import functools
import json
import math
from pathlib import Path

import numpy as np
import pytest
from shapely.geometry import Point

from signscene.bench.config import BenchConfig
from signscene.bench.run import run_benchmark
from signscene.io import DEAD_END, open_scenario, read_task
from signscene.io.annotations import read_annotations
from signscene.reason.ground import lift_pixel
from signscene.sim.dataset import DatasetConfig, simulate_dataset
from signscene.sim.difficulty import preset
from signscene.sim.envs import EnvType, Topology, env_spec
from signscene.sim.generate import generate_world
from signscene.sim.layout import ArmPlan, _close_pair, plan_arms
from signscene.sim.queries import (
    EXTRA_MIN_ANGLE_DEG,
    EXTRA_MIN_GAP_M,
    EXTRA_RELAXED,
    _corridors,
    extra_places,
    option_points,
)
from signscene.sim.record import RecordConfig, RecordedScenario, record_scenario
from signscene.sim.stats import _separation, difficulty_statistics
from signscene.sim.world import BranchKind, World
from simworlds import answers_moved

CONFIG = RecordConfig(width=160, height=120, frames=8, query_walk_frames=3)
CASES = (("hospital_a", 1), ("outdoors", 1), ("hospital_b", 1))
"""Realistic worlds whose query frames see two, three and four branches at this size."""


@functools.cache
def realistic(env: str, seed: int) -> World:
    return generate_world(env, seed, difficulty="realistic")


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> dict[tuple[str, int], RecordedScenario]:
    root = tmp_path_factory.mktemp("four")
    return {(env, seed): record_scenario(realistic(env, seed), root / f"{env}{seed}", seed=1, config=CONFIG,
                                         difficulty="realistic") for env, seed in CASES}


def test_every_realistic_query_has_four_options_and_extras_are_never_the_answer(
        recorded: dict[tuple[str, int], RecordedScenario]) -> None:
    extras = 0
    for (env, seed), rec in recorded.items():
        query = open_scenario(rec.path).query
        assert query is not None and list(query.letters) == ["A", "B", "C", "D"], (env, seed)
        assert list(rec.option_branches) == list(query.letters)
        us = [query.option(letter).point_uv[0] for letter in query.letters]
        assert us == sorted(us)  # letters left to right in the image
        assert rec.queries
        for q in rec.queries:
            assert rec.option_branches[q.answer] == q.branch_id >= 0
        extras += sum(b < 0 for b in rec.option_branches.values())
    assert extras >= 3  # (two, one and none at these worlds)


def _check_extras(env: str, seed: int, rec: RecordedScenario) -> tuple[float, float]:
    """Every option's lifted point lands on it; extra places are off every branch, at least
    ``EXTRA_MIN_GAP_M`` from each branch's point and the relaxed floor from each other, seen
    at least the relaxed floor's angle apart. Returns the least (gap, angle) among the options."""
    least_angle, least_gap = EXTRA_RELAXED[-1]
    gaps, angles = [np.inf], [np.inf]
    w = realistic(env, seed)
    points = option_points(w, depth_m=CONFIG.option_depth_m)
    places = extra_places(w, points)
    at = {letter: points[b] if b >= 0 else places[b] for letter, b in rec.option_branches.items()}
    corridors = _corridors(w)
    sc = open_scenario(rec.path)
    effects = json.loads((rec.path / "annotations" / "effects.json").read_text())
    eye = np.asarray(effects["frames"][rec.query_frame]["world_from_camera"])[:3, 3]
    for letter, b in rec.option_branches.items():
        p = at[letter]
        # Lifted from the written depth (256x192, noisy) and drifted pose, like the benchmark
        # does: it lands on its own point, nearer than to any other option.
        option = sc.query.option(letter)
        lifted = lift_pixel(sc.frame_by_id(option.frame_id), option.point_uv)
        dists = {other: float(np.linalg.norm(lifted[:2] - q[:2])) for other, q in at.items()}
        assert min(dists, key=dists.get) == letter and dists[letter] < 2.0, (env, seed, letter, dists)
        if b >= 0:
            continue
        assert not corridors.contains(Point(*p[:2])), "an extra place lies in a branch's corridor"
        assert all(w.branches[bid].kind is BranchKind.STRUCTURE or
                   np.linalg.norm(p[:2] - points[bid][:2]) >= EXTRA_MIN_GAP_M for bid in points)
        for other, q in at.items():
            if other == letter:
                continue
            gap = float(np.linalg.norm(p[:2] - q[:2]))
            assert gap >= (EXTRA_MIN_GAP_M if rec.option_branches[other] >= 0 else least_gap)
            r1, r2 = (p - eye) / np.linalg.norm(p - eye), (q - eye) / np.linalg.norm(q - eye)
            angle = math.degrees(math.acos(np.clip(r1 @ r2, -1, 1)))
            assert angle >= least_angle - 1e-6
            gaps.append(gap)
            angles.append(angle)
    return min(gaps), min(angles)


def test_extra_options_are_real_floor_points_off_every_branch_and_apart(
        recorded: dict[tuple[str, int], RecordedScenario]) -> None:
    for (env, seed), rec in recorded.items():
        _check_extras(env, seed, rec)


def test_a_narrow_plaza_gets_its_four_options_closer_together(tmp_path: Path) -> None:
    """This world's query frame sees its free floor only narrowly: with the preferred spacing
    (15 degrees, 2 m) the query had three options; the relaxed spacing gives four, still apart."""
    rec = record_scenario(realistic("hospital_b", 8), tmp_path / "s", seed=1,
                          config=RecordConfig(width=320, height=240, frames=8, query_walk_frames=3), difficulty="realistic")
    assert list(rec.option_branches) == ["A", "B", "C", "D"]
    assert sum(b < 0 for b in rec.option_branches.values()) >= 1
    gap, angle = _check_extras("hospital_b", 8, rec)
    assert gap < EXTRA_MIN_GAP_M or angle < EXTRA_MIN_ANGLE_DEG  # the relaxed spacing was needed


def test_extra_options_never_depend_on_the_answer(tmp_path: Path,
                                                  recorded: dict[tuple[str, int], RecordedScenario]) -> None:
    env, seed = CASES[0]
    w = realistic(env, seed)
    moved = answers_moved(w)
    points = option_points(w, depth_m=0.0)
    assert {k: v.tolist() for k, v in extra_places(moved, points).items()} == \
        {k: v.tolist() for k, v in extra_places(w, points).items()}
    again = record_scenario(moved, tmp_path / "moved", seed=1, config=CONFIG, difficulty="realistic")
    before = recorded[(env, seed)]
    assert [q.answer for q in again.queries] != [q.answer for q in before.queries] or \
        [q.branch_id for q in again.queries] != [q.branch_id for q in before.queries]
    # The same options at the same pixels, whichever branch the answers are on.
    assert (again.path / "VQA" / "query.json").read_bytes() == (before.path / "VQA" / "query.json").read_bytes()
    assert again.option_branches == before.option_branches


def test_easy_queries_keep_one_option_per_visible_branch(tmp_path: Path) -> None:
    assert not preset("easy").four_options and preset("easy").close_pair_probability == 0
    assert preset("realistic").four_options and preset("hard").four_options
    rec = record_scenario(generate_world("hospital_a", 1), tmp_path / "easy", seed=1, config=CONFIG)
    assert rec.option_branches and all(b >= 0 for b in rec.option_branches.values())
    assert 2 <= len(rec.option_branches) <= 4
    truths = read_annotations(rec.path).queries
    assert all(rec.option_branches[q.answer] == q.branch_id for q in truths)


def test_close_pair_turns_one_arm_next_to_its_neighbour() -> None:
    arms = [ArmPlan(rel_angle_rad=math.pi, width_m=3.0, first_leg_m=9.0, is_arrival=True),
            ArmPlan(rel_angle_rad=math.radians(80), width_m=3.0, first_leg_m=8.0),
            ArmPlan(rel_angle_rad=math.radians(-70), width_m=3.0, first_leg_m=8.0),
            ArmPlan(rel_angle_rad=math.radians(5), width_m=3.0, first_leg_m=8.0)]
    for s in range(20):
        out = _close_pair(arms, np.random.default_rng(s), (30.0, 36.0))
        changed = [k for k in range(4) if out[k] != arms[k]]
        assert len(changed) == 1 and changed[0] != 0
        angles = np.array([a.rel_angle_rad for a in out])
        gaps = np.degrees(np.abs((angles[:, None] - angles[None] + np.pi) % (2 * np.pi) - np.pi))
        k = changed[0]
        assert 30.0 <= min(gaps[k, j] for j in range(4) if j != k) <= 36.0
    # At probability 0 nothing is drawn: the generator is where it would be without the option.
    a, b = np.random.default_rng(3), np.random.default_rng(3)
    spec = env_spec("mall_a")
    plan_arms(spec, Topology.Y, a, ceiling_m=3.5, spread=0.6)
    plan_arms(spec, Topology.Y, b, ceiling_m=3.5, spread=0.6, close_pair_probability=0.0)
    assert a.random() == b.random()


def test_realistic_junctions_have_narrow_forks_boards_still_see_25_degrees() -> None:
    mins = []
    for env in EnvType:
        for seed in range(6):
            w = realistic(env.value, seed)
            seps = [s for sign in w.signs if (s := _separation(w, sign)) is not None]
            mins.append(min(seps))
    assert min(mins) >= 25.0 - 1e-6
    assert sum(25.0 <= m <= 30.0 for m in mins) >= 5, sorted(mins)[:8]


def test_realistic_dataset_tasks_and_bench_read_the_extra_options(tmp_path: Path) -> None:
    root = tmp_path / "data"
    simulate_dataset(root, DatasetConfig(seed=5, env_types=("hospital_b",), scenarios_per_env=3, tasks_per_env=1,
                                         difficulty="realistic", record=CONFIG))
    stats = difficulty_statistics(root)
    assert stats["options_per_query"] == {"min": 4, "mean": 4.0} and stats["queries_with_4_options"] == 1.0
    task = read_task(root / "E1" / "T1")
    for node, letter in zip((1, 2), task.ground_truth[:-1], strict=True):
        letters = open_scenario(root / "E1" / f"S{node}").query.letters
        assert len(letters) == 4 and letter in letters
        # Every other option, an extra place included, leads to the dead end.
        assert all(task.action_target(node, other) == DEAD_END for other in letters if other != letter)
    summary = run_benchmark(root, tmp_path / "bench", BenchConfig(method="random"), jobs=1)
    records = [json.loads(line) for line in (tmp_path / "bench" / "queries.jsonl").read_text().splitlines()]
    assert records and all(r["options"] == 4 for r in records)
    assert summary["queries"]["chance"] == pytest.approx(0.25)
