"""Our own writer of scenarios in the forms the Stray Scanner app and the authors' release publish them.

From a scenario in our plain layout (``images/``, ``depth/``, ``confidence/``) it writes a copy
with ``rgb.mp4`` and no ``images/``, ``depth.zip`` / ``confidence.zip`` and no folders, the app's
CSV spellings (``%06d`` frame numbers, ``a_x``/``alpha_x`` IMU columns) and optionally the
15-column ``odometry.csv`` with per-frame intrinsics. Import as ``published`` in tests.
"""

from __future__ import annotations

import csv
import shutil
import subprocess
import tempfile
import zipfile
from collections.abc import Mapping
from pathlib import Path

import cv2
import numpy as np

from signscene.io.images import read_rgb, write_video

APP_IMU_HEADER = "timestamp, a_x, a_y, a_z, alpha_x, alpha_y, alpha_z"
APP_ODOMETRY_15 = ("timestamp, frame, x, y, z, qx, qy, qz, qw, fx, fy, cx, cy, distortion_center_x, "
                   "distortion_center_y")


def write_lossless_video(path: Path, frames: list[np.ndarray], *, fps: float = 30.0) -> None:
    """RGB frames to an H.264 RGB ``rgb.mp4`` at quantiser 0 (decodes to the same pixels)."""
    import imageio_ffmpeg

    h, w = frames[0].shape[:2]
    command = [imageio_ffmpeg.get_ffmpeg_exe(), "-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgb24",
               "-s", f"{w}x{h}", "-r", str(fps), "-i", "-", "-c:v", "libx264rgb", "-qp", "0", "-pix_fmt", "rgb24", str(path)]
    subprocess.run(command, input=b"".join(np.ascontiguousarray(f).tobytes() for f in frames), check=True)


def decode_in_order(path: Path) -> list[np.ndarray]:
    """Every frame of a video, decoded once from the start (the reference a reader must match)."""
    cap = cv2.VideoCapture(str(path))
    frames = []
    while True:
        ok, bgr = cap.read()
        if not ok:
            break
        frames.append(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))
    cap.release()
    return frames


def _zip_folder(folder: Path, archive: Path, *, inner: bool) -> None:
    with zipfile.ZipFile(archive, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for p in sorted(folder.iterdir()):
            zf.write(p, f"{folder.name}/{p.name}" if inner else p.name)


def write_published(
    plain: Path,
    out: Path,
    *,
    video: str = "lossless",
    video_frames: int = 0,
    odometry_columns: int = 9,
) -> Path:
    """Copy the scenario ``plain`` to ``out`` in the published form.

    Args:
        plain: a scenario in our layout.
        out: the new scenario folder.
        video: ``"lossless"`` (H.264 RGB, exact), ``"mp4v"`` (lossy MPEG-4 part 2) or ``"images"``
            (keep ``images/``).
        video_frames: frames to add (+1: the last one repeated) or leave out (-1: the last) of
            the video, against the poses.
        odometry_columns: 9, or 15 (with ``fx, fy, cx, cy`` from ``camera_matrix.csv`` and empty
            distortion centres).
    """
    shutil.copytree(plain, out, ignore=shutil.ignore_patterns("images", "depth", "confidence", "odometry.csv", "imu.csv"))
    if video == "images":
        shutil.copytree(plain / "images", out / "images")
    else:
        frames = [read_rgb(p) for p in sorted((plain / "images").iterdir())]
        if video_frames > 0:
            frames += [frames[-1]] * video_frames
        elif video_frames < 0:
            frames = frames[:video_frames]
        if video == "lossless":
            write_lossless_video(out / "rgb.mp4", frames)
        else:
            write_video(out / "rgb.mp4", frames)
    for name, inner in (("depth", True), ("confidence", False)):
        if (plain / name).is_dir():
            _zip_folder(plain / name, out / f"{name}.zip", inner=inner)
    k = np.loadtxt(plain / "camera_matrix.csv", delimiter=",")
    rows = list(csv.reader((plain / "odometry.csv").read_text().splitlines()))
    lines = [APP_ODOMETRY_15 if odometry_columns == 15 else "timestamp, frame, x, y, z, qx, qy, qz, qw"]
    for row in rows[1:]:
        cells = [c.strip() for c in row]
        cells[1] = f"{int(cells[1]):06d}"
        if odometry_columns == 15:
            cells += [repr(float(k[0, 0])), repr(float(k[1, 1])), repr(float(k[0, 2])), repr(float(k[1, 2])), "", ""]
        lines.append(", ".join(cells))
    (out / "odometry.csv").write_text("\n".join(lines) + "\n")
    if (plain / "imu.csv").exists():
        imu = (plain / "imu.csv").read_text().splitlines()
        (out / "imu.csv").write_text("\n".join([APP_IMU_HEADER, *imu[1:]]) + "\n")
    return out


def write_published_dataset(
    plain_root: Path, out_root: Path, *, sideways: Mapping[str, int] | None = None, **options: object
) -> Path:
    """A whole dataset in the published form: every scenario through :func:`write_published`, tasks copied.

    Args:
        sideways: ``"E1/S2"`` -> quarter turns: those scenarios are first held on the side
            (:func:`write_sideways` with ``turns``), then written in the published form.
        options: passed to :func:`write_published`.
    """
    sideways = dict(sideways or {})
    for env in sorted(p for p in plain_root.iterdir() if p.is_dir()):
        for child in sorted(p for p in env.iterdir() if p.is_dir()):
            target = out_root / env.name / child.name
            turns = sideways.pop(f"{env.name}/{child.name}", None)
            if turns is not None:
                with tempfile.TemporaryDirectory() as tmp:
                    held = write_sideways(child, Path(tmp) / child.name, turns=turns)
                    write_published(held, target, **options)  # type: ignore[arg-type]
            elif child.name.startswith("S"):
                write_published(child, target, **options)  # type: ignore[arg-type]
            else:
                shutil.copytree(child, target)
    if sideways:
        raise ValueError(f"no such scenario to write sideways: {sorted(sideways)}")
    return out_root


def write_sideways(plain: Path, out: Path, *, turns: int = 3) -> Path:
    """``plain`` as a phone held on its side records it: every picture, depth and confidence image
    turned ``turns`` counter-clockwise quarter turns (3: the world appears turned clockwise), with
    the intrinsics, poses and query points of the turned sensor. ``imu.csv`` and ``annotations/``
    are copied as they are: the simulator's masks stay those of the upright frames the reader
    gives back (no published form carries annotations; the ``annotations`` backends of a
    benchmark on the copy then see the plain scenario's truth, frame for frame)."""
    from dataclasses import replace

    from signscene.io import Query, ScenarioWriter, open_scenario
    from signscene.io.signgapore.upright import turn_image, turn_intrinsics, turn_point, turn_pose

    sc = open_scenario(plain)
    k = turn_intrinsics(sc.intrinsics, turns)
    with ScenarioWriter(out, intrinsics=k) as writer:
        for f in sc.frames():
            writer.write_frame(replace(
                f, rgb=turn_image(f.rgb, turns), intrinsics=k, world_from_camera=turn_pose(f.world_from_camera, turns),
                depth=None if f.depth is None else turn_image(f.depth, turns),
                confidence=None if f.confidence is None else turn_image(f.confidence, turns),
            ))
        if sc.query is not None:
            w, h = sc.intrinsics.width, sc.intrinsics.height
            writer.write_query(Query(options=tuple(
                replace(o, point_uv=turn_point(o.point_uv, w, h, turns)) for o in sc.query.options)))
    if (plain / "imu.csv").exists():
        shutil.copy(plain / "imu.csv", out / "imu.csv")
    if (plain / "annotations").is_dir():
        shutil.copytree(plain / "annotations", out / "annotations")
    return out
