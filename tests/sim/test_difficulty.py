"""Difficulty presets: easy is the old simulator, realistic adds closer branches, schematic arrows,
distractor boards, pillars, people, blur, exposure changes and glare; and the statistics of them."""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import math
from pathlib import Path

import cv2
import numpy as np
import pytest
from matplotlib.path import Path as PixelPath

from signscene.cli import main
from signscene.errors import ConfigError
from signscene.instructions import InstructionKind, meaning
from signscene.sim import camera_effects
from signscene.sim.dataset import DatasetConfig, simulate_dataset
from signscene.sim.difficulty import preset
from signscene.sim.distractors import DISTRACTOR_KINDS, names_in
from signscene.sim.envs import EnvType, PropKind
from signscene.sim.generate import generate_world
from signscene.sim.instances import InstanceKind, encode_instance
from signscene.sim.people import Person, render_people
from signscene.sim.record import RecordConfig, _glare_light
from signscene.sim.render import Renderer, look_at
from signscene.sim.stats import BLUR_MIN_PX, MIN_VIEW_AREA, OCCLUDED_BELOW, _entered, difficulty_statistics
from signscene.sim.trajectory import _poses, handheld_trajectory, look_along
from signscene.sim.world import BranchKind, World
from simworlds import SMALL, answers_moved, renderer, world

EASY_DIGEST = "ab9319aa7cf72581f83b7fa4bb8640c5fd8e7eaf283211ac5ba195c59b9db5a7"
"""Of three easy worlds, as the simulator made them before presets existed, floats rounded to 1e-6.

Rounded because numpy's SIMD kernels (sin, cos, exp) differ in the last bits between CPUs
(AVX2 and AVX-512 machines gave two unrounded digests of the same code); the same machine
still gives the same bytes.
"""


def _rounded(value: object) -> object:
    if isinstance(value, float):
        return round(value, 6) + 0.0  # + 0.0: -0.0 and 0.0 alike
    if isinstance(value, dict):
        return {k: _rounded(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_rounded(v) for v in value]
    return value


@functools.cache
def realistic(env: str, seed: int) -> World:
    return generate_world(env, seed, difficulty="realistic")


def _realistic_sample() -> list[World]:
    return [realistic(env.value, seed) for env in EnvType for seed in (0,)]


def test_unknown_difficulty_is_refused() -> None:
    with pytest.raises(ConfigError, match="known: easy, realistic, hard"):
        preset("brutal")
    with pytest.raises(ConfigError):
        DatasetConfig(difficulty="brutal")


def test_easy_worlds_are_the_old_worlds_byte_for_byte() -> None:
    h = hashlib.sha256()
    for env, seed in (("mrt", 0), ("outdoors", 1), ("mall_a", 2)):
        h.update(json.dumps(_rounded(generate_world(env, seed, difficulty="easy").to_json_dict())).encode())
    assert h.hexdigest() == EASY_DIGEST


def test_batched_poses_equal_single_poses_bit_for_bit() -> None:
    rng = np.random.default_rng(4)
    eye = rng.uniform(-9, 9, (300, 3))
    yaw, pitch, roll = rng.uniform(-4, 4, 300), rng.uniform(-0.4, 0.4, 300), rng.uniform(-0.03, 0.03, 300)
    single = np.stack([look_along(eye[i], yaw[i], pitch[i], roll[i]) for i in range(300)])
    assert np.array_equal(_poses(eye, yaw, pitch, roll), single)


def _bearing(world_from_sign: np.ndarray, point: tuple[float, ...]) -> float:
    p = np.linalg.inv(world_from_sign) @ np.array([point[0], point[1], point[2], 1.0])
    return math.atan2(p[1], p[0])


def _gap(a: float, b: float) -> float:
    return abs((a - b + math.pi) % (2 * math.pi) - math.pi)


def test_realistic_arrows_are_schematic_but_name_one_branch() -> None:
    errors = []
    for w in _realistic_sample():
        for sign in w.signs:
            paths = [b for b in w.branches if b.kind is BranchKind.PATH]
            exits = {b.id: _bearing(sign.world_from_sign, b.exit_point) for b in paths}
            assert min(_gap(exits[a.id], exits[b.id]) for a in paths for b in paths if a.id < b.id) \
                >= math.radians(25.0) - 1e-9
            for row in sign.rows:
                m = meaning(row.instruction)
                if m.kind is not InstructionKind.ARROW or w.branches[row.branch_id].turn_point is not None:
                    continue
                error = _gap(exits[row.branch_id], m.bearing_rad)
                errors.append(math.degrees(error))
                assert error <= math.radians(30.0) + 1e-9
                # A reader matching the arrow to the junction's paths finds this branch nearest.
                others = [_gap(exits[b], m.bearing_rad) for b in exits if b != row.branch_id]
                assert all(o > error for o in others), (w.env, w.seed, row)
    assert max(errors) > 22.5, "no arrow is further off than the nearest of the eight would be"
    assert max(errors) <= 30.0


def test_distractor_boards_never_carry_a_place_name() -> None:
    boards = 0
    for w in _realistic_sample():
        places = [r.location for s in w.signs for r in s.rows] + [d for b in w.branches for d in b.destinations]
        for p in w.props:
            if p.kind in DISTRACTOR_KINDS:
                boards += 1
                assert p.label and not names_in(p.label, places), (w.env, w.seed, p.label)
    assert boards >= len(_realistic_sample())


@functools.cache
def _cluttered() -> tuple[World, Renderer]:
    """A realistic world with distractor boards and a pillar in front of a sign, and its renderer."""
    w = realistic("mall_b", 1)
    return w, Renderer(w)


def _occluder(w: World) -> tuple[int, int]:
    """(pillar prop id, sign id) of a pillar standing within 2 m in front of a sign."""
    for p in w.props:
        for sign in w.signs:
            ahead = (np.asarray(p.box.centre[:2]) - sign.centre[:2]) @ sign.face_normal[:2]
            if p.kind is PropKind.PILLAR and 0.5 < ahead < 2.0 and \
                    np.linalg.norm(np.asarray(p.box.centre[:2]) - sign.centre[:2]) < 2.5:
                return p.id, sign.id
    raise AssertionError("no occluding pillar in this world")


def test_distractor_board_shows_text_and_is_not_a_sign() -> None:
    w, r = _cluttered()
    ad = next(p for p in w.props if p.kind in DISTRACTOR_KINDS)
    centre = np.asarray(ad.box.centre)
    facing = np.array([-math.sin(ad.box.yaw_rad), math.cos(ad.box.yaw_rad), 0.0])
    res = r.render(SMALL, look_at(centre + facing * 2.0, centre))
    mask = res.instance_ids == encode_instance(InstanceKind.PROP, ad.id)
    assert mask.mean() > 0.2 and not res.mask(InstanceKind.SIGN)[mask].any()
    grey = res.rgb[mask].mean(axis=1)
    low, high = np.percentile(grey, [5, 95])
    assert high - low > 40  # dark text and an arrow on a light board, or light on dark


def test_pillar_hides_part_of_a_sign() -> None:
    w, r = _cluttered()
    pillar_id, sign_id = _occluder(w)
    sign = w.signs[sign_id]
    eye = sign.centre + sign.face_normal * 3.0
    eye[2] = 1.5
    pose = look_at(eye, sign.centre)
    hidden = r.render(SMALL, pose)
    clear = Renderer(dataclasses.replace(w, props=tuple(p for p in w.props if p.id != pillar_id))).render(SMALL, pose)
    sid = encode_instance(InstanceKind.SIGN, sign.id)
    before, after = clear.instance_ids == sid, hidden.instance_ids == sid
    lost = before & ~after
    assert lost.sum() > 0.05 * before.sum() and after.sum() > 0.3 * before.sum()
    assert (hidden.instance_ids[lost] == encode_instance(InstanceKind.PROP, pillar_id)).mean() > 0.9


def test_person_between_camera_and_sign_occludes_it_in_the_masks() -> None:
    w = world("mall_b", 1)
    sign = w.signs[0]
    eye = sign.centre + sign.face_normal * 3.5
    eye[2] = 1.5
    base = renderer("mall_b", 1).render(SMALL, look_at(eye, sign.centre))
    low = sign.centre - np.array([0.0, 0.0, sign.height_m / 2])
    mid = eye[:2] + (low[:2] - eye[:2]) * 0.3
    across = np.array([-sign.face_normal[1], sign.face_normal[0]])
    person = Person(id=0, start_xy=tuple(mid - across * 0.5), end_xy=tuple(mid + across * 0.5), start_time_s=0.0,
                    speed_m_s=1.0, height_m=1.9, shirt_rgb=(200, 30, 30), trousers_rgb=(20, 20, 90),
                    skin_rgb=(196, 150, 110))
    res = render_people([person], 0.5, base)
    sid = encode_instance(InstanceKind.SIGN, sign.id)
    taken = (base.instance_ids == sid) & (res.instance_ids == encode_instance(InstanceKind.PERSON, 0))
    assert taken.sum() > 20
    assert (res.depth[taken] < base.depth[taken]).all() and (res.rgb[taken] != base.rgb[taken]).any()
    assert not (render_people([person], 2.0, base).instance_ids == 5000).any()  # gone after the walk


def test_motion_flow_and_blur() -> None:
    k = SMALL
    depth = np.full((k.height, k.width), 5.0, np.float32)
    start = look_at(np.zeros(3), np.array([1.0, 0.0, 0.0]))
    turned = look_at(np.zeros(3), np.array([1.0, -math.tan(0.02), 0.0]))  # turned right by 0.02 rad
    flow = camera_effects.motion_flow(depth, k, start, turned)
    # Turning right moves the scene left, by f * tan(0.02) at the centre, more towards the edges.
    assert -1.3 * k.fx * math.tan(0.02) < flow[0] < -k.fx * math.tan(0.02) and abs(flow[1]) < 0.2
    stripes = np.zeros((k.height, k.width, 3), np.uint8)
    stripes[:, ::8] = 255
    blurred = camera_effects.motion_blur(stripes, np.array([6.0, 0.0]))
    assert np.abs(np.diff(blurred.astype(float), axis=1)).mean() < 0.5 * np.abs(np.diff(stripes.astype(float), axis=1)).mean()
    assert (camera_effects.motion_blur(stripes, np.array([0.4, 0.3])) == stripes).all()


def test_exposure_gain_brightens_and_saturates() -> None:
    img = np.array([[[10, 100, 200]]], np.uint8)
    assert (camera_effects.exposure(img, 1.0) == img).all()
    assert camera_effects.exposure(img, 1.5).tolist() == [[[15, 150, 255]]]


def test_glare_appears_only_at_the_mirror_angle() -> None:
    w = world("mrt", 0)
    sign = w.signs[0]
    eye = sign.centre + sign.face_normal * 3.0
    pose = look_at(eye, sign.centre)
    res = renderer("mrt", 0).render(SMALL, pose)
    mask = res.mask(InstanceKind.SIGN, sign.id)
    mirror_light = sign.centre + sign.face_normal * 3.0 + np.array([0.0, 0.0, 0.4])
    lit, n = camera_effects.glare(res.rgb, res.depth, mask, SMALL, pose, face_normal=sign.face_normal,
                                  light=mirror_light)
    assert n > 0.05 * mask.sum() and lit[mask].astype(int).sum() > res.rgb[mask].astype(int).sum()
    assert (lit[~mask] == res.rgb[~mask]).all()
    behind = sign.centre - sign.face_normal * 3.0
    _, none = camera_effects.glare(res.rgb, res.depth, mask, SMALL, pose, face_normal=sign.face_normal, light=behind)
    assert none == 0
    # A recording's glare light is placed where one of its frames that faces the board sees it.
    light = _glare_light(sign, pose[None], SMALL, np.random.default_rng(0))
    assert light is not None
    assert camera_effects.glare(res.rgb, res.depth, mask, SMALL, pose, face_normal=sign.face_normal, light=light)[1] > 0
    assert _glare_light(sign, look_at(eye, eye + sign.face_normal)[None], SMALL, np.random.default_rng(0)) is None


# A tiny realistic dataset: one environment, one scenario, few small frames (with a person,
# distractor boards, blurred frames and queries at this seed).
SIM_ARGS = ["--env", "hospital_a", "--scenarios-per-env", "1", "--tasks-per-env", "0", "--size", "128x96",
            "--frames", "10", "--seed", "6"]
TINY = DatasetConfig(seed=6, env_types=("hospital_a",), scenarios_per_env=1, tasks_per_env=0, difficulty="realistic",
                     record=RecordConfig(width=128, height=96, frames=10))


@pytest.fixture(scope="module")
def tiny(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("difficulty") / "data"
    assert main(["-q", "sim", "--out", str(root), *SIM_ARGS, "--jobs", "1"]) == 0  # the CLI default is realistic
    return root


def _digest(root: Path) -> str:
    h = hashlib.sha256()
    for p in sorted(root.rglob("*")):
        if p.is_file():
            h.update(str(p.relative_to(root)).encode())
            h.update(p.read_bytes())
    return h.hexdigest()


def test_realistic_dataset_same_bytes_whatever_jobs(tiny: Path, tmp_path: Path) -> None:
    simulate_dataset(tmp_path / "again", TINY, jobs=2)
    assert json.loads((tiny / "sim.json").read_text())["config"]["difficulty"] == "realistic"
    assert _digest(tmp_path / "again") == _digest(tiny)


def test_distractor_boards_never_carry_a_query_destination(tiny: Path) -> None:
    ann = json.loads((tiny / "E1" / "S1" / "annotations" / "instances.json").read_text())
    w = World.from_json_dict(ann["world"])
    labels = [p.label for p in w.props if p.kind in DISTRACTOR_KINDS]
    assert labels and ann["queries"]
    assert not [q["destination"] for q in ann["queries"] for label in labels if names_in(label, [q["destination"]])]


def test_info_json_statistics_match_a_count_by_hand(tiny: Path, capsys: pytest.CaptureFixture[str]) -> None:
    capsys.readouterr()
    assert main(["info", str(tiny), "--json"]) == 0
    got = json.loads(capsys.readouterr().out)["difficulty"]
    assert got == difficulty_statistics(tiny)
    scenario = tiny / "E1" / "S1"
    ann = json.loads((scenario / "annotations" / "instances.json").read_text())
    effects = json.loads((scenario / "annotations" / "effects.json").read_text())
    w = World.from_json_dict(ann["world"])
    seen = list(ann["instances"].values())
    assert got["preset"] == "realistic" and got["scenarios"] == 1 and got["queries"] == len(ann["queries"])
    assert got["people_per_scenario"] == sum(v["kind"] == "person" for v in seen) >= 1
    ads = {p.id for p in w.props if p.kind in (PropKind.AD_BOARD, PropKind.SCREEN)}
    assert got["distractor_boards_per_scenario"] == sum(v["kind"] == "prop" and v["object_id"] in ads for v in seen) >= 1
    options = len(json.loads((scenario / "VQA" / "query.json").read_text())["answers"])
    assert got["options_per_query"] == {"min": options, "mean": options} and options == 4
    assert got["queries_with_4_options"] == 1.0
    blurred = [f["motion_blur_px"] >= BLUR_MIN_PX for f in effects["frames"]]
    assert got["motion_blur_fraction"] == pytest.approx(sum(blurred) / len(blurred), abs=1e-4) and any(blurred)
    # Separations and arrow errors, from the world JSON with plain numpy.
    seps, errs = [], []
    for sign in w.signs:
        paths = [b for b in w.branches if b.kind is BranchKind.PATH]
        bearings = [[_bearing(sign.world_from_sign, b.exit_point)] +
                    ([_bearing(sign.world_from_sign, b.turn_point)] if b.turn_point else []) for b in paths]
        seps.append(min(min(_gap(x, y) for x in bearings[i] for y in bearings[j])
                        for i in range(len(paths)) for j in range(i + 1, len(paths))))
        for bid, instr in {(r.branch_id, r.instruction) for r in sign.rows if r.branch_id is not None}:
            m = meaning(instr)
            if m.kind is InstructionKind.ARROW and w.branches[bid].kind is BranchKind.PATH:
                errs.append(_gap(_bearing(sign.world_from_sign, w.branches[bid].exit_point), m.bearing_rad))
    assert got["branch_separation_deg"]["min"] == pytest.approx(math.degrees(min(seps)), abs=1e-3)
    assert got["arrow_error_deg"]["max"] == pytest.approx(math.degrees(max(errs)), abs=1e-3)
    # Occluded views: project each facing board's face with the true poses, count mask pixels.
    k = np.loadtxt(scenario / "camera_matrix.csv", delimiter=",")
    views = occluded = 0
    for f in effects["frames"]:
        pose = np.asarray(f["world_from_camera"])
        ids = cv2.imread(str(scenario / "annotations" / "masks" / f"{f['index']:06d}.png"), cv2.IMREAD_UNCHANGED)
        h, wd = ids.shape
        for sign in w.signs:
            if sign.face_normal @ (pose[:3, 3] - sign.centre) <= 0:
                continue
            corners = [sign.world_from_sign @ np.array([-sign.thickness_m / 2, sy * sign.width_m / 2, sz * sign.height_m / 2, 1])
                       for sy, sz in ((1, 1), (-1, 1), (-1, -1), (1, -1))]
            cam = np.array([np.linalg.inv(pose) @ c for c in corners])[:, :3]
            if (cam[:, 2] <= 0.1).any():
                continue
            uv = (k @ cam.T).T
            uv = uv[:, :2] / uv[:, 2:]
            grid = np.stack(np.meshgrid(np.arange(wd), np.arange(h)), axis=-1).reshape(-1, 2)
            area = int(PixelPath(uv).contains_points(grid).sum())
            if area < MIN_VIEW_AREA * wd * h:
                continue
            views += 1
            occluded += int((ids == 2000 + sign.id).sum()) < OCCLUDED_BELOW * area
    assert views > 0
    assert got["occluded_sign_view_fraction"] == pytest.approx(occluded / views, abs=1.01 / views)


def test_branches_entered_never_depend_on_the_answer() -> None:
    counts = set()
    for env, seed in (("mall_b", 1), ("outdoors", 0), ("hospital_b", 2)):
        w = realistic(env, seed)
        moved = answers_moved(w)
        assert [r.branch_id for r in moved.signs[0].rows] != [r.branch_id for r in w.signs[0].rows]
        for s in (0, 1, 2):
            a = handheld_trajectory(w, rng=np.random.default_rng(s), branches_entered=(1, 2))
            b = handheld_trajectory(moved, rng=np.random.default_rng(s), branches_entered=(1, 2))
            assert a.keyframes == b.keyframes
            entered, _ = _entered(w, a.poses_at(a.frame_times(300))[:, :3, 3])
            assert entered <= 2  # (a chosen branch may be too narrow to walk into)
            counts.add(entered)
    assert max(counts) >= 1
    full = handheld_trajectory(w, rng=np.random.default_rng(0))  # easy: into every branch
    assert _entered(w, full.poses_at(full.frame_times(300))[:, :3, 3]) == (4, 4)
