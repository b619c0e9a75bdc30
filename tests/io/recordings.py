"""Writers of Record3D files and TUM RGB-D folders for the reader tests, and a small rendered sign scene."""

from __future__ import annotations

import functools
import io
import json
import zipfile
from pathlib import Path
from typing import Any

import lzfse
import numpy as np
from PIL import Image

from signscene.geometry import OPENGL_FROM_OPENCV, ZUP_FROM_YUP, invert, quaternion_from_pose
from signscene.types import Frame, Intrinsics

SIGN_K = Intrinsics(fx=262.5, fy=262.5, cx=159.5, cy=119.5, width=320, height=240)
SIGN_DEPTH_SIZE = (160, 120)


@functools.cache
def sign_views() -> tuple[tuple[Frame, ...], np.ndarray]:
    """Four rendered views (320x240 rgb, 160x120 depth) walking up to a hanging sign of a simulated hospital.

    Returns the frames (z-up world, OpenCV camera) and the sign's true centre (world, m).
    """
    from signscene.sim.generate import generate_world
    from signscene.sim.render import Renderer, look_at

    world = generate_world("hospital_b", 2)
    renderer = Renderer(world)
    sign = min(world.signs, key=lambda s: s.world_from_sign[2, 3])
    centre, forward = sign.world_from_sign[:3, 3], sign.world_from_sign[:3, 0]
    right = np.cross(forward, [0.0, 0.0, 1.0])
    frames = []
    for i in range(4):
        eye = centre - (3.0 - 0.2 * i) * forward - (0.3 * i - 0.45) * right
        eye[2] = 1.5
        target = centre.copy()
        target[2] = 1.9  # look slightly up: the sign in view, the floor at the bottom of the images
        pose = look_at(eye, target)
        rgb = renderer.render(SIGN_K, pose, rng=np.random.default_rng(i)).rgb
        depth = renderer.render(SIGN_K.scaled(*SIGN_DEPTH_SIZE), pose).depth.astype(np.float32)
        conf = np.where(depth > 0, 2, 0).astype(np.uint8)
        frames.append(Frame(index=i, timestamp=10.0 + i / 30.0, rgb=rgb, intrinsics=SIGN_K, world_from_camera=pose,
                            depth=depth, confidence=conf))
    return tuple(frames), centre.copy()


def arkit_pose(world_from_camera: np.ndarray) -> list[float]:
    """Record3D's ``[qx, qy, qz, qw, px, py, pz]`` (y-up world, ARKit camera) of one of our poses."""
    arkit = invert(ZUP_FROM_YUP) @ world_from_camera @ OPENGL_FROM_OPENCV
    t, q = quaternion_from_pose(arkit)
    return [*q.tolist(), *t.tolist()]


def record3d_members(frames: list[Frame] | tuple[Frame, ...], *, quality: int = 95, **metadata: Any) -> dict[str, bytes]:
    """The members of a ``.r3d`` of ``frames`` (all with depth of one size); ``metadata`` overrides keys (None drops one)."""
    k = frames[0].intrinsics
    dh, dw = frames[0].depth.shape  # type: ignore[union-attr]
    meta: dict[str, Any] = {
        "w": k.width, "h": k.height, "dw": dw, "dh": dh, "fps": 30,
        "K": k.matrix.T.reshape(-1).tolist(),  # column-major
        "frameTimestamps": [f.timestamp for f in frames],
        "poses": [arkit_pose(f.world_from_camera) for f in frames],
        "initPose": [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0],
        "cameraType": 1,
    }
    for key, value in metadata.items():
        if value is None:
            meta.pop(key, None)
        else:
            meta[key] = value
    members = {"metadata": json.dumps(meta).encode()}
    for i, f in enumerate(frames):
        buf = io.BytesIO()
        Image.fromarray(f.rgb).save(buf, format="JPEG", quality=quality)
        members[f"rgbd/{i}.jpg"] = buf.getvalue()
        depth = np.where(f.depth > 0, f.depth, np.nan).astype("<f4")  # type: ignore[operator]
        members[f"rgbd/{i}.depth"] = lzfse.compress(depth.tobytes())
        if f.confidence is not None:
            members[f"rgbd/{i}.conf"] = lzfse.compress(f.confidence.tobytes())
    return members


def write_record3d(path: Path, members: dict[str, bytes], *, zipped: bool = True) -> Path:
    """Write ``members`` as a ``.r3d`` zip (deflated, as the app does) or as its unzipped folder."""
    path.parent.mkdir(parents=True, exist_ok=True)
    if zipped:
        with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as z:
            for name, data in members.items():
                z.writestr(name, data)
    else:
        for name, data in members.items():
            (path / name).parent.mkdir(parents=True, exist_ok=True)
            (path / name).write_bytes(data)
    return path


def write_tum(root: Path, frames: list[Frame] | tuple[Frame, ...], *, file_from_world: np.ndarray | None = None,
              calibration: bool = True, depth_offset_s: float = 0.005, pose_rate: int = 3) -> Path:
    """Write a TUM RGB-D folder of ``frames``.

    Args:
        file_from_world: (4, 4) the file world's axes from ours (default identity: z up).
        calibration: write calibration.txt (else pass intrinsics to the reader).
        depth_offset_s: depth stamps lag the rgb stamps by this (the association has to pair them).
        pose_rate: trajectory samples between consecutive frames: poses at the frames' stamps, plus
            ``pose_rate - 1`` in between (interpolated linearly in position, kept in rotation), so the
            reader interpolates back exactly at the rgb stamps.
    """
    file_from_world = np.eye(4) if file_from_world is None else file_from_world
    (root / "rgb").mkdir(parents=True, exist_ok=True)
    (root / "depth").mkdir(exist_ok=True)
    rgb_lines = ["# color images", "# timestamp filename"]
    depth_lines = ["# depth maps", "# timestamp filename"]
    traj = ["# ground truth trajectory", "# timestamp tx ty tz qx qy qz qw"]
    for i, f in enumerate(frames):
        t = f.timestamp
        Image.fromarray(f.rgb).save(root / "rgb" / f"{t:.6f}.png")
        rgb_lines.append(f"{t:.6f} rgb/{t:.6f}.png")
        units = np.rint(f.depth.astype(np.float64) * 5000.0)  # type: ignore[union-attr]
        units = np.where(units <= 65535, units, 0).astype(np.uint16)  # beyond 13.1 m: no depth, as the format can hold
        Image.fromarray(units).save(root / "depth" / f"{t + depth_offset_s:.6f}.png")
        depth_lines.append(f"{t + depth_offset_s:.6f} depth/{t + depth_offset_s:.6f}.png")
        pose = file_from_world @ f.world_from_camera
        position, q = quaternion_from_pose(pose)
        traj.append(f"{t:.6f} " + " ".join(f"{v:.9f}" for v in (*position, *q)))
        if i + 1 < len(frames):
            nxt = (file_from_world @ frames[i + 1].world_from_camera)[:3, 3]
            for j in range(1, pose_rate):
                a = j / pose_rate
                tj = t + a * (frames[i + 1].timestamp - t)
                traj.append(f"{tj:.6f} " + " ".join(f"{v:.9f}" for v in (*((1 - a) * position + a * nxt), *q)))
    (root / "rgb.txt").write_text("\n".join(rgb_lines) + "\n")
    (root / "depth.txt").write_text("\n".join(depth_lines) + "\n")
    (root / "groundtruth.txt").write_text("\n".join(traj) + "\n")
    if calibration:
        k = frames[0].intrinsics
        (root / "calibration.txt").write_text(f"{k.fx} {k.fy} {k.cx} {k.cy}\n")
    return root


def build_sign_positions(recording: Path, out: Path, *extra: str) -> np.ndarray:
    """``signscene build RECORDING`` (offline detectors, no parser, no structures): the signs' centres (K, 3).

    OCR runs on one onnxruntime thread: the same detections, and less CPU on the suite's shared cores.
    Every frame is a keyframe: the four views are closer together than keyframes would be, and
    the test is of the readers' geometry, not of keyframe selection.
    """
    from signscene.cli import main
    from signscene.map.scene import SignScene

    assert main(["-q", "build", str(recording), "--out", str(out), "--parser", "none", "--structures", "none",
                 "--backend-option", "signs.num_threads=1", "--no-keyframes", *extra]) == 0
    return np.array([s.position for s in SignScene.load(out).signs]).reshape(-1, 3)


_ORIGINAL: dict[str, np.ndarray] = {}


def original_sign_positions(tmp: Path) -> np.ndarray:
    """The signs ``build`` finds in :func:`sign_views` written as a Stray scenario (built once per process)."""
    if "signs" not in _ORIGINAL:
        from scenes import write_scenario

        frames, _ = sign_views()
        scenario = write_scenario(tmp / "E1" / "S1", list(frames), imu=False)
        _ORIGINAL["signs"] = build_sign_positions(scenario, tmp / "original.signscene")
    return _ORIGINAL["signs"]
