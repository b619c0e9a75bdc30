"""Renderer: geometry (depth, instance ids) against analytic values, texture orientation."""

from __future__ import annotations

import json

import numpy as np
import pytest
from PIL import Image

from simworlds import SMALL, VGA, camera_facing, renderer, world
from signscene.errors import DataError
from signscene.geometry import invert, project_points, transform_points
from signscene.sim.envs import EnvType
from signscene.sim.instances import InstanceKind, decode_instance, encode_instance
from signscene.sim.render import RenderResult, Renderer, look_at
from signscene.sim.signs import render_sign_texture
from signscene.sim.world import World

ENVS = [e.value for e in EnvType]


def test_look_at_gives_opencv_axes() -> None:
    pose = look_at(np.array([0.0, 0.0, 1.5]), np.array([5.0, 0.0, 1.5]))
    np.testing.assert_allclose(pose[:3, 2], [1, 0, 0], atol=1e-12)  # z forward
    np.testing.assert_allclose(pose[:3, 1], [0, 0, -1], atol=1e-12)  # y down
    np.testing.assert_allclose(pose[:3, 0], [0, -1, 0], atol=1e-12)  # x right
    with pytest.raises(DataError):
        look_at(np.zeros(3), np.array([0.0, 0.0, 2.0]))


@pytest.mark.parametrize("env", ENVS)
def test_sign_seen_head_on_from_3m(env: str) -> None:
    w = world(env, 0)
    r = renderer(env, 0)
    for sign in w.signs:
        out = r.render(SMALL, camera_facing(sign.centre, sign.face_normal, 3.0))
        u, v = round(SMALL.cx), round(SMALL.cy)
        assert out.instance_ids[v, u] == encode_instance(InstanceKind.SIGN, sign.id)
        assert out.depth[v, u] == pytest.approx(3.0 - sign.thickness_m / 2, abs=0.01)
        # The board's projected outline matches the mask's bounding box.
        hw, hh = sign.width_m / 2, sign.height_m / 2
        corners_sign = np.array([[-sign.thickness_m / 2, sy * hw, sz * hh] for sy in (-1, 1) for sz in (-1, 1)])
        corners_cam = transform_points(invert(out.world_from_camera) @ sign.world_from_sign, corners_sign)
        uv, _ = project_points(corners_cam, SMALL)
        vs, us = np.nonzero(out.mask(InstanceKind.SIGN, sign.id))
        assert abs(us.min() - uv[:, 0].min()) < 2.0 and abs(us.max() - uv[:, 0].max()) < 2.0
        assert abs(vs.min() - uv[:, 1].min()) < 2.0 and abs(vs.max() - uv[:, 1].max()) < 2.0


def _correlation(a: np.ndarray, b: np.ndarray) -> float:
    a = a.astype(np.float64).ravel() - a.mean()
    b = b.astype(np.float64).ravel() - b.mean()
    return float(a @ b / (np.linalg.norm(a) * np.linalg.norm(b) + 1e-9))


@pytest.mark.parametrize("env", ["mall_b", "outdoors", "airport"])
def test_sign_text_is_not_mirrored_or_upside_down(env: str) -> None:
    w = world(env, 1)
    sign = w.signs[0]
    out = renderer(env, 1).render(VGA, camera_facing(sign.centre, sign.face_normal, 2.5))
    vs, us = np.nonzero(out.mask(InstanceKind.SIGN, sign.id))
    crop = out.rgb[vs.min():vs.max() + 1, us.min():us.max() + 1].mean(axis=2)
    texture = render_sign_texture(sign, w.look.sign).mean(axis=2).astype(np.uint8)
    resized = np.asarray(Image.fromarray(texture).resize(crop.shape[::-1], Image.BILINEAR))
    straight = _correlation(crop, resized)
    assert straight > 0.8
    assert straight > _correlation(crop, resized[:, ::-1]) + 0.2
    assert straight > _correlation(crop, resized[::-1]) + 0.2


@pytest.mark.parametrize("env", ["hospital_a", "mall_a", "campus", "mrt"])
def test_floor_depth_matches_the_plane(env: str) -> None:
    w = world(env, 2)
    arrival = w.branches[w.arrival_branch_id]
    out_dir = np.asarray(arrival.centreline_xy[1]) / np.linalg.norm(arrival.centreline_xy[1])
    eye_xy = np.asarray(arrival.entry_point[:2]) + out_dir * 4.0
    height = 1.5
    eye = np.array([*eye_xy, height])
    pose = look_at(eye, np.array([0.0, 0.0, height]))
    out = renderer(env, 2).render(SMALL, pose)
    rows = np.arange(SMALL.height - 20, SMALL.height)
    expected = height / ((rows - SMALL.cy) / SMALL.fy)
    centre = int(SMALL.cx)
    np.testing.assert_allclose(out.depth[rows, centre], expected, rtol=1e-4)
    assert (out.instance_ids[rows, centre] == encode_instance(InstanceKind.WALKABLE)).all()
    assert out.path_mask[rows, centre].all()


def test_outdoor_sky_is_empty_and_blue() -> None:
    w = world("outdoors", 0)
    pose = look_at(np.array([0.0, 0.0, 1.5]), np.array([1.0, 0.0, 60.0]))
    out = renderer("outdoors", 0).render(SMALL, pose)
    top = out.instance_ids[:10]
    assert (top == 0).all() and (out.depth[:10] == 0).all()
    sky = out.rgb[:10].reshape(-1, 3).mean(axis=0)
    assert sky[2] > sky[0] + 40
    assert w.outdoor


def test_every_rendered_id_decodes_and_depth_is_valid() -> None:
    for env in ("mall_c", "hospital_b", "outdoors"):
        w = world(env, 0)
        sign = w.signs[0]
        out = renderer(env, 0).render(SMALL, camera_facing(sign.centre, sign.face_normal, 5.0))
        assert out.rgb.shape == (240, 320, 3) and out.rgb.dtype == np.uint8
        assert out.depth.dtype == np.float32 and out.instance_ids.dtype == np.int32
        for instance_id in np.unique(out.instance_ids):
            ref = decode_instance(int(instance_id))
            assert (out.depth[out.instance_ids == instance_id] > 0).all() == (ref.kind is not InstanceKind.NONE)
        assert isinstance(out, RenderResult)


def test_rendering_is_deterministic_across_renderers() -> None:
    w = world("mrt", 3)
    sign = w.signs[0]
    pose = camera_facing(sign.centre, sign.face_normal, 4.0)
    a = Renderer(w).render(SMALL, pose, rng=np.random.default_rng(5))
    b = Renderer(w).render(SMALL, pose, rng=np.random.default_rng(5))
    c = renderer("mrt", 3).render(SMALL, pose, rng=np.random.default_rng(6))
    assert a.rgb.tobytes() == b.rgb.tobytes() and a.depth.tobytes() == b.depth.tobytes()
    assert np.array_equal(a.instance_ids, b.instance_ids)
    assert a.rgb.tobytes() != c.rgb.tobytes()
    clean = renderer("mrt", 3).render(SMALL, pose)
    noise = a.rgb.astype(float) - clean.rgb.astype(float)
    assert 1.0 < noise.std() < 3.0


def test_bad_pose_is_a_data_error() -> None:
    r = renderer("campus", 0)
    with pytest.raises(DataError):
        r.render(SMALL, np.eye(3))
    with pytest.raises(DataError):
        r.render(SMALL, np.diag([2.0, 1.0, 1.0, 1.0]))


def test_instance_scheme_round_trips() -> None:
    for kind, object_id in ((InstanceKind.WALL, 5), (InstanceKind.STRUCTURE, 0), (InstanceKind.SIGN, 2),
                            (InstanceKind.PROP, 17), (InstanceKind.SIGN_MOUNT, 1)):
        ref = decode_instance(encode_instance(kind, object_id))
        assert ref.kind is kind and ref.object_id == object_id
    assert decode_instance(0).kind is InstanceKind.NONE
    with pytest.raises(DataError):
        decode_instance(99)
    with pytest.raises(DataError):
        encode_instance(InstanceKind.SIGN, 1000)


def test_a_world_rebuilt_from_json_renders_identically() -> None:
    w = world("airport", 1)
    again = World.from_json_dict(json.loads(json.dumps(w.to_json_dict())))
    sign = w.signs[0]
    pose = camera_facing(sign.centre, sign.face_normal, 3.0)
    a = renderer("airport", 1).render(SMALL, pose)
    b = Renderer(again).render(SMALL, pose)
    assert a.rgb.tobytes() == b.rgb.tobytes() and np.array_equal(a.instance_ids, b.instance_ids)
