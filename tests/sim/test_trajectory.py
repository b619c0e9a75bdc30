"""The hand-held recording path: valid poses, stays on the floor, sees what it must."""

from __future__ import annotations

import numpy as np
import pytest
from shapely.geometry import Point

from simworlds import SMALL, renderer, world
from signscene.errors import ConfigError
from signscene.sim.envs import EnvType
from signscene.sim.instances import InstanceKind, encode_instance
from signscene.sim.trajectory import Phase, handheld_trajectory
from signscene.sim.world import BranchKind

ENVS = [e.value for e in EnvType]


def _path(env: str, seed: int):
    return handheld_trajectory(world(env, seed), rng=np.random.default_rng(seed))


def test_trajectory_is_deterministic_and_continuous() -> None:
    a, b = _path("mrt", 1), _path("mrt", 1)
    t = a.frame_times(60)
    assert np.array_equal(a.poses_at(t), b.poses_at(t))
    dense = a.poses_at(np.arange(0.0, a.duration_s, 0.05))
    step = np.linalg.norm(np.diff(dense[:, :3, 3], axis=0), axis=1)
    assert step.max() < 0.1  # <= 2 m/s at 20 Hz
    with pytest.raises(ConfigError):
        a.frame_times(1)


@pytest.mark.parametrize("env", ENVS)
def test_poses_are_upright_on_the_floor_and_clear_of_obstacles(env: str) -> None:
    for seed in (0, 1):
        w = world(env, seed)
        path = _path(env, seed)
        assert 40.0 < path.duration_s < 200.0
        poses = path.poses_at(np.arange(0.0, path.duration_s, 0.25))
        r = poses[:, :3, :3]
        np.testing.assert_allclose(np.einsum("nji,njk->nik", r, r), np.broadcast_to(np.eye(3), r.shape), atol=1e-9)
        assert (np.linalg.det(r) > 0).all()
        assert (r[:, 2, 1] < -0.85).all()  # camera y (down) points mostly down
        assert ((poses[:, 2, 3] > 1.35) & (poses[:, 2, 3] < 1.65)).all()
        floor = w.floor.buffer(0.05) if not w.outdoor else w.floor.buffer(6.0)
        for x, y in poses[:, :2, 3]:
            p = Point(x, y)
            assert floor.contains(p)
            assert not any(prop.box.footprint().contains(p) for prop in w.props)
            assert not any(s.box.footprint().contains(p) for s in w.structures)


@pytest.mark.parametrize("env", ["hospital_a", "mall_c", "campus"])
def test_path_reads_the_sign_head_on_and_visits_every_branch(env: str) -> None:
    w = world(env, 0)
    path = _path(env, 0)
    times = path.frame_times(60)
    poses = path.poses_at(times)
    phases = path.phases_at(times)
    sign = w.signs[0]
    reads = [p for p, ph in zip(poses, phases, strict=True) if ph is Phase.READ]
    assert reads
    pose = reads[0]
    forward = pose[:3, 2]
    assert forward[:2] @ -sign.face_normal[:2] / np.linalg.norm(forward[:2]) > np.cos(np.radians(12))
    assert forward[2] < np.sin(np.radians(25))
    out = renderer(env, 0).render(SMALL, pose)
    assert (out.instance_ids == encode_instance(InstanceKind.SIGN, sign.id)).mean() > 0.03
    assert {Phase.APPROACH, Phase.OBLIQUE, Phase.SCAN, Phase.EXPLORE} <= set(phases)
    dense = path.poses_at(np.arange(0.0, path.duration_s, 0.25))[:, :2, 3]
    for branch in w.branches:
        if branch.id == sign.reader_branch_id:
            continue
        gap = np.linalg.norm(dense - np.asarray(branch.entry_point[:2]), axis=1).min()
        assert gap < (2.0 if branch.kind is BranchKind.STRUCTURE else 3.0)
