"""The simulated dataset: determinism, layout, and ground truth that agrees with the world."""

from __future__ import annotations

import dataclasses
import hashlib
from pathlib import Path

import numpy as np
import pytest

from signscene.bench.queries import collect_queries
from signscene.geometry import invert, transform_points
from signscene.io import open_dataset, open_scenario, read_task
from signscene.io.annotations import read_annotations
from signscene.reason.ground import lift_pixel
from signscene.sim.dataset import DatasetConfig, simulate_dataset
from signscene.sim.record import RecordConfig, option_points
from signscene.sim.world import World

CONFIG = DatasetConfig(seed=3, env_types=("mall_a",), scenarios_per_env=3, tasks_per_env=1,
                       record=RecordConfig(width=320, height=240, frames=14, query_walk_frames=3))


@pytest.fixture(scope="module")
def dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("sim") / "data"
    simulate_dataset(root, CONFIG, jobs=1)
    return root


def _digest(root: Path) -> str:
    h = hashlib.sha256()
    for p in sorted(root.rglob("*")):
        if p.is_file():
            h.update(str(p.relative_to(root)).encode())
            h.update(p.read_bytes())
    return h.hexdigest()


def test_reader_reads_what_the_simulator_wrote(dataset: Path) -> None:
    ds = open_dataset(dataset)
    assert [e.name for e in ds.environments] == ["E1"] and list(ds.environments[0].scenarios) == [1, 2, 3]
    sc = open_scenario(dataset / "E1" / "S1", strict=True)
    assert len(sc) == 14 and sc.depth_size == (256, 192) and sc.intrinsics.width == 320
    assert sc.query is not None and 2 <= len(sc.query.options) <= 4
    f = sc[5]
    assert f.depth is not None and f.confidence is not None and f.rgb.shape == (240, 320, 3)
    assert sc.imu is not None and len(sc.imu.timestamps) > 100


def test_same_seed_same_bytes_whatever_jobs(dataset: Path, tmp_path: Path) -> None:
    simulate_dataset(tmp_path / "again", CONFIG, jobs=2)
    assert _digest(tmp_path / "again") == _digest(dataset)


def test_option_of_each_query_lies_on_the_branch_the_sign_names(dataset: Path) -> None:
    for n in (1, 2, 3):
        root = dataset / "E1" / f"S{n}"
        sc = open_scenario(root)
        ann = read_annotations(root)
        world = World.from_json_dict(ann.world)
        points = option_points(world, depth_m=CONFIG.record.option_depth_m)
        assert ann.queries, f"S{n} has no queries"
        for q in ann.queries:
            row = next(r for s in world.signs for r in s.rows if r.location == q.destination)
            assert row.branch_id == q.branch_id and row.instruction.value == q.instruction
            option = sc.query.option(q.answer)
            lifted = lift_pixel(sc.frame_by_id(option.frame_id), option.point_uv)
            # The lifted option (noisy low-resolution depth, drifted pose) lands near its branch's
            # option point, nearer than to any other branch's.
            dists = {b: float(np.linalg.norm(lifted[:2] - p[:2])) for b, p in points.items()}
            limit = 2.0  # a floor point 4-8 m away seen in 256x192 depth at a grazing angle
            assert min(dists, key=dists.get) == q.branch_id and dists[q.branch_id] < limit, (n, q.destination, dists)


def test_sign_pose_matches_its_pixels(dataset: Path) -> None:
    root = dataset / "E1" / "S1"
    sc = open_scenario(root)
    ann = read_annotations(root)
    world = World.from_json_dict(ann.world)
    sign_ids = [i for i, v in ann.instances.items() if v["kind"] == "sign" and v["object_id"] == 0]
    best = max(range(len(sc)), key=lambda i: int(np.isin(ann.mask(int(sc.frame_ids[i])), sign_ids).sum()))
    mask = np.isin(ann.mask(int(sc.frame_ids[best])), sign_ids)
    ys, xs = np.nonzero(mask)
    centre = world.signs[0].centre
    # True pose (no drift in the first frames) projected: inside the sign's pixels' bounding box.
    from signscene.sim.trajectory import handheld_trajectory  # noqa: F401  (documents where poses come from)

    cam = transform_points(invert(sc.world_from_camera[best]), centre[None])[0]
    u = sc.intrinsics.fx * cam[0] / cam[2] + sc.intrinsics.cx
    v = sc.intrinsics.fy * cam[1] / cam[2] + sc.intrinsics.cy
    assert xs.min() - 10 <= u <= xs.max() + 10 and ys.min() - 10 <= v <= ys.max() + 10


def test_task_graph_follows_the_query_answers(dataset: Path) -> None:
    task = read_task(dataset / "E1" / "T1")
    assert (task.start_id, task.end_id) == (1, 3)
    assert task.ground_truth[-1] == "done" and len(task.ground_truth) == 3
    node = task.start_id
    for letter in task.ground_truth[:-1]:
        node = task.action_target(node, letter)
    assert node == task.end_id
    ann_end = read_annotations(dataset / "E1" / "S3")
    world_end = World.from_json_dict(ann_end.world)
    assert any(r.location == task.destination and r.instruction.value == "locational" for r in world_end.signs[0].rows)
    wrong = [l for l in open_scenario(dataset / "E1" / "S1").query.letters if l != task.ground_truth[0]]
    assert all(task.action_target(1, l) == 666 for l in wrong)


def test_bench_queries_from_annotations_and_tasks(dataset: Path) -> None:
    queries = collect_queries(open_dataset(dataset))
    keys = {q.key for q in queries}
    assert len(keys) == len(queries) and len(queries) >= 3
    task = read_task(dataset / "E1" / "T1")
    first = next(q for q in queries if q.scenario == "S1" and q.destination == task.destination)
    assert first.answer == task.ground_truth[0]


def test_queries_ask_only_for_places_on_signs_the_recording_reads(dataset: Path) -> None:
    # The paper's queries target locations on visible signs; here: a sign whose face the frames
    # show within 60 degrees of head-on, in at least two frames.
    from signscene.sim.instances import InstanceKind, decode_instance

    for n in (1, 2, 3):
        root = dataset / "E1" / f"S{n}"
        sc = open_scenario(root)
        ann = read_annotations(root)
        world = World.from_json_dict(ann.world)
        seen: dict[int, int] = {}
        for i in range(len(sc)):
            eye = sc.world_from_camera[i][:3, 3]  # drifted, close to the true pose
            for iid in np.unique(ann.mask(int(sc.frame_ids[i]))).tolist():
                ref = decode_instance(int(iid)) if iid else None
                if ref is None or ref.kind is not InstanceKind.SIGN:
                    continue
                board = world.signs[ref.object_id]
                to_eye = eye - board.centre
                if board.face_normal @ to_eye >= np.cos(np.deg2rad(65.0)) * np.linalg.norm(to_eye):
                    seen[board.id] = seen.get(board.id, 0) + 1
        for q in ann.queries:
            assert seen.get(q.sign_id, 0) >= 2, (n, q.destination, q.sign_id, seen)


def test_recording_at_a_frame_rate_writes_jpeg_frames_at_that_rate(tmp_path: Path) -> None:
    from signscene.sim.generate import generate_world
    from signscene.sim.record import record_scenario

    world = generate_world("campus", 5)
    config = RecordConfig(width=96, height=72, fps=10.0, seconds=0.5, image_format="jpg")
    recorded = record_scenario(world, tmp_path / "S1", seed=5, config=config)
    scenario = open_scenario(tmp_path / "S1")
    assert recorded.frames == len(scenario) == 6  # 0.0, 0.1, ..., 0.5 s
    np.testing.assert_allclose(np.diff(scenario.timestamps), 0.1, atol=1e-6)
    assert sorted(p.suffix for p in (tmp_path / "S1" / "images").iterdir()) == [".jpg"] * 6
    assert scenario[0].rgb.shape == (72, 96, 3)


def test_a_task_whose_destination_lost_its_option_is_left_out_and_listed(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The planner picks a task's destination among the branches its query view shows; when a
    recorded query lacks it, that task is not written and ``failures`` says why, and the rest
    of the dataset is kept (it used to raise after every scenario had been rendered)."""
    import signscene.sim.dataset as ds

    record = ds._record_one

    def losing(args):  # noqa: ANN001, ANN202
        number, branches, letters = record(args)
        return number, branches, {}  # this scenario's query names no destination

    monkeypatch.setattr(ds, "_record_one", losing)
    config = dataclasses.replace(CONFIG, record=RecordConfig(width=160, height=120, frames=6, query_walk_frames=2))
    meta = simulate_dataset(tmp_path / "d", config, jobs=1)
    (failure,) = meta["failures"]
    assert failure["task"] == "T1" and "is no option of the query in S" in failure["error"]
    assert not list((tmp_path / "d").glob("E*/T*")) and len(list((tmp_path / "d").glob("E*/S*"))) == 3
