"""The reader on scenarios in the forms the app and the authors' release publish them."""

from __future__ import annotations

import logging
import random
import zipfile
from pathlib import Path

import numpy as np
import pytest

from published import decode_in_order, write_published
from scenes import make_frames, write_scenario
from signscene.errors import DataError
from signscene.io import Query, QueryOption, open_scenario
from signscene.io.images import write_rgb
from signscene.io.signgapore.intrinsics import fit_intrinsics
from signscene.reason.ground import lift_pixel

QUERY = Query(options=(QueryOption(letter="A", point_uv=(10.0, 40.0), frame_id=1),
                       QueryOption(letter="B", point_uv=(50.5, 30.0), frame_id=4)))


@pytest.fixture(scope="module")
def plain(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_scenario(tmp_path_factory.mktemp("plain") / "E1" / "S1", make_frames(6), query=QUERY)


def _same_frames(a: Path, b: Path) -> None:
    sa, sb = open_scenario(a), open_scenario(b)
    assert sa.frame_ids.tolist() == sb.frame_ids.tolist() and sa.intrinsics == sb.intrinsics
    assert sa.query == sb.query and sa.depth_size == sb.depth_size
    np.testing.assert_array_equal(sa.imu.accel, sb.imu.accel)
    for fa, fb in zip(sa.frames(), sb.frames(), strict=True):
        assert (fa.index, fa.timestamp, fa.intrinsics) == (fb.index, fb.timestamp, fb.intrinsics)
        np.testing.assert_array_equal(fa.rgb, fb.rgb)
        np.testing.assert_array_equal(fa.depth, fb.depth)
        np.testing.assert_array_equal(fa.confidence, fb.confidence)
        np.testing.assert_allclose(fa.world_from_camera, fb.world_from_camera, atol=1e-12)


@pytest.mark.parametrize("columns", [9, 15])
def test_published_form_reads_as_the_plain_layout(plain: Path, tmp_path: Path, columns: int) -> None:
    copy = write_published(plain, tmp_path / "E1" / "S1", odometry_columns=columns)
    before = sorted(p.name for p in copy.iterdir())
    assert "images" not in before and "depth" not in before and "depth.zip" in before
    assert (copy / "odometry.csv").read_text().splitlines()[1].split(", ")[1] == "000000"
    assert (copy / "imu.csv").read_text().startswith("timestamp, a_x, a_y, a_z, alpha_x")
    _same_frames(plain, copy)
    assert sorted(p.name for p in copy.iterdir()) == before  # read in place: nothing unpacked


def test_per_frame_intrinsics_without_camera_matrix(plain: Path, tmp_path: Path) -> None:
    copy = write_published(plain, tmp_path / "S1", video="images", odometry_columns=15)
    (copy / "camera_matrix.csv").unlink()
    lines = (copy / "odometry.csv").read_text().splitlines()
    cells = lines[3].split(", ")
    cells[9] = "51.0"  # frame 2 has its own focal length
    lines[3] = ", ".join(cells)
    (copy / "odometry.csv").write_text("\n".join(lines) + "\n")
    sc = open_scenario(copy)
    assert sc.intrinsics.fx == 50.0 and sc[2].intrinsics.fx == 51.0 and sc[1].intrinsics == sc.intrinsics


def test_video_frames_are_exact_in_any_order(plain: Path, tmp_path: Path) -> None:
    copy = write_published(plain, tmp_path / "S1", video="mp4v")
    reference = tmp_path / "reference"  # what one decode from the start gives, as PNG
    reference.mkdir()
    for i, rgb in enumerate(decode_in_order(copy / "rgb.mp4")):
        write_rgb(reference / f"{i:06d}.png", rgb)
    sc = open_scenario(copy)
    sc._video.cache_frames = 1  # type: ignore[union-attr]  # make every backward read restart the decoder
    order = [5, 0, 3, 3, 1, 4, 2, 0, 5]
    random.Random(0).shuffle(order)
    from signscene.io.images import read_rgb

    for i in order:
        np.testing.assert_array_equal(sc[i].rgb, read_rgb(reference / f"{i:06d}.png"), err_msg=f"frame {i}")
    assert sc._video.restarts > 0  # type: ignore[union-attr]


@pytest.mark.parametrize("extra, frames, dropped, unused", [(-1, 5, [(5, "beyond the video's last frame")], 0), (1, 6, [], 1)])
def test_video_one_frame_more_or_fewer_is_aligned(
    plain: Path, tmp_path: Path, caplog: pytest.LogCaptureFixture, extra: int, frames: int, dropped: list, unused: int
) -> None:
    copy = write_published(plain, tmp_path / "S1", video_frames=extra)
    with caplog.at_level(logging.WARNING):
        sc = open_scenario(copy)
    assert len(sc) == frames and list(sc.dropped_frames) == dropped and sc.unused_video_frames == unused
    assert "pose(s) without a picture" in caplog.text or "video frame(s) after the last pose" in caplog.text
    np.testing.assert_array_equal(sc[frames - 1].rgb, open_scenario(plain)[frames - 1].rgb)


def test_video_two_frames_short_is_an_error(plain: Path, tmp_path: Path) -> None:
    copy = write_published(plain, tmp_path / "S1", video_frames=-2)
    with pytest.raises(DataError, match="video has 4 frames but odometry.csv has 6 poses") as info:
        open_scenario(copy)
    assert info.value.path == copy / "rgb.mp4"


def _drop_member(archive: Path, name: str) -> None:
    with zipfile.ZipFile(archive) as zf:
        members = {i.filename: zf.read(i) for i in zf.infolist() if i.filename != name}
    with zipfile.ZipFile(archive, "w") as zf:
        for member, data in members.items():
            zf.writestr(member, data)


def test_missing_depth_and_confidence_files_are_kept_and_counted(
    plain: Path, tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    copy = write_published(plain, tmp_path / "E1" / "S1")
    _drop_member(copy / "depth.zip", "depth/000002.png")
    _drop_member(copy / "confidence.zip", "000003.png")
    with caplog.at_level(logging.WARNING):
        sc = open_scenario(copy)
    assert len(sc) == 6 and sc.missing_depth == (2,) and sc.missing_confidence == (3,)
    assert "1 frame(s) without a depth file kept without depth" in caplog.text
    assert sc[2].depth is None and sc[2].confidence is None and sc[3].depth is not None and sc[3].confidence is None
    with pytest.raises(DataError, match="no depth"):
        lift_pixel(sc[2], (10.0, 40.0))


def test_depth_npy_in_zip_and_corrupt_member(plain: Path, tmp_path: Path) -> None:
    from signscene.io.images import read_depth

    copy = write_published(plain, tmp_path / "S1", video="images")
    with zipfile.ZipFile(copy / "depth.zip", "w") as zf:
        for p in sorted((plain / "depth").iterdir()):
            raw = np.rint(read_depth(p) * 1000).astype(np.uint16)
            with zf.open(f"{p.stem}.npy", "w") as f:
                np.save(f, raw)
        zf.writestr("depth/000001.npy", b"garbage")
    with pytest.raises(DataError, match="two files for frame 1"):
        open_scenario(copy)
    _drop_member(copy / "depth.zip", "000001.npy")
    sc = open_scenario(copy, check_gravity=False)
    np.testing.assert_array_equal(sc[4].depth, open_scenario(plain)[4].depth)
    with pytest.raises(DataError, match="cannot read depth array") as info:
        sc[1]
    assert info.value.path == copy / "depth.zip" / "depth" / "000001.npy"


def test_empty_depth_folder_means_no_depth(plain: Path, tmp_path: Path) -> None:
    copy = write_published(plain, tmp_path / "S1", video="images")
    (copy / "depth.zip").unlink()
    (copy / "confidence.zip").unlink()
    (copy / "depth").mkdir()  # the app's "no depth" mode leaves depth/ empty
    sc = open_scenario(copy)
    assert not sc.has_depth and sc[0].depth is None


def test_camera_matrix_of_the_full_resolution_is_scaled(plain: Path, tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    copy = write_published(plain, tmp_path / "S1", video="images")
    k = np.loadtxt(plain / "camera_matrix.csv", delimiter=",")
    full = k.copy()
    full[:2, :2] *= 4
    full[:2, 2] = (k[:2, 2] + 0.5) * 4 - 0.5  # the same camera at 256x192
    (copy / "camera_matrix.csv").write_text("\n".join(",".join(repr(float(v)) for v in row) for row in full) + "\n")
    with caplog.at_level(logging.WARNING):
        sc = open_scenario(copy)
    assert sc.intrinsics == open_scenario(plain).intrinsics and sc.intrinsics_scale == 0.25
    assert sc.intrinsics_source_size == (256, 192) and "belongs to 256x192; scaled by 0.25" in caplog.text


def test_fit_intrinsics_cases() -> None:
    iphone = np.array([[1440.0, 0.0, 959.5], [0.0, 1440.0, 719.5], [0.0, 0.0, 1.0]])
    same = fit_intrinsics(iphone, width=1920, height=1440)
    assert not same.scaled and same.intrinsics.cx == 959.5
    quarter = fit_intrinsics(iphone, width=480, height=360)
    assert quarter.scale == 0.25 and quarter.intrinsics.fx == 360.0 and quarter.intrinsics.cy == pytest.approx(179.5)
    with pytest.raises(DataError, match="turned by 90 degrees"):
        fit_intrinsics(iphone, width=1440, height=1920)
    with pytest.raises(DataError, match="fits no uniformly rescaled resolution") as info:
        fit_intrinsics(iphone, width=1920, height=480, path="camera_matrix.csv")
    assert info.value.path == Path("camera_matrix.csv")


def test_lift_pixel_uses_confident_depth_by_default(plain: Path) -> None:
    frame = open_scenario(plain)[1]
    confidence = frame.confidence.copy()
    confidence[:] = 0  # every depth pixel untrusted
    from dataclasses import replace

    doubtful = replace(frame, confidence=confidence)
    with pytest.raises(DataError, match="confidence >= 1"):
        lift_pixel(doubtful, (10.0, 40.0))
    np.testing.assert_allclose(lift_pixel(doubtful, (10.0, 40.0), min_confidence=0), lift_pixel(frame, (10.0, 40.0)))
    confidence[:] = 1
    with pytest.raises(DataError, match="confidence >= 2"):
        lift_pixel(replace(frame, confidence=confidence), (10.0, 40.0), min_confidence=2)


def test_info_says_what_the_reader_adapted(plain: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from signscene.cli import main
    from signscene.io.summary import summarize

    copy = write_published(plain, tmp_path / "E1" / "S1", video_frames=-1)
    _drop_member(copy / "depth.zip", "depth/000002.png")
    (s,) = summarize(copy).scenarios
    assert (s.rgb_source, s.depth_source, s.dropped_frames, s.missing_depth, s.frames) == ("rgb.mp4", "depth.zip", 1, 1, 5)
    assert main(["info", str(copy)]) == 0
    assert "(rgb from rgb.mp4; depth from depth.zip; 1 pose(s) without picture dropped; 1 frame(s) without depth)" in (
        capsys.readouterr().out
    )
    (plain_summary,) = summarize(plain).scenarios
    assert plain_summary.notes == []


# --- recordings held on the side -------------------------------------------------------------

def test_turning_keeps_every_pixel_on_its_ray() -> None:
    from signscene.geometry import invert, project_points, transform_points
    from signscene.io.signgapore.upright import turn_image, turn_intrinsics, turn_point, turn_pose
    from scenes import level_camera_pose
    from signscene.types import Intrinsics

    k = Intrinsics(fx=50.0, fy=55.0, cx=30.0, cy=20.0, width=64, height=48)
    pose = level_camera_pose(1.0, 2.0, 1.5, 0.4)
    world = transform_points(pose, np.random.default_rng(0).uniform([-2, -2, 2], [2, 2, 6], size=(20, 3)))
    uv, _ = project_points(transform_points(invert(pose), world), k)
    image = np.arange(48 * 64).reshape(48, 64)
    for turns in range(4):
        kt, pt = turn_intrinsics(k, turns), turn_pose(pose, turns)
        uvt, _ = project_points(transform_points(invert(pt), world), kt)
        expected = np.array([turn_point(tuple(p), 64, 48, turns) for p in uv])
        np.testing.assert_allclose(uvt, expected, atol=1e-9)
        turned = turn_image(image, turns)
        assert turned.shape == ((48, 64) if turns % 2 == 0 else (64, 48))
        u, v = turn_point((5.0, 7.0), 64, 48, turns)
        assert turned[int(v), int(u)] == image[7, 5]


@pytest.mark.parametrize("turns", [1, 3])
def test_sideways_recording_reads_upright(plain: Path, tmp_path: Path, turns: int) -> None:
    from published import write_sideways

    sideways = write_sideways(plain, tmp_path / "sideways" / "S1", turns=turns)
    assert open_scenario(sideways, upright=False, check_gravity=False)[0].rgb.shape == (64, 48, 3)
    copy = write_published(sideways, tmp_path / "E1" / "S1")  # and in the published form
    sc = open_scenario(copy, strict=True)  # the gravity check passes on the upright view
    assert sc.turns == (4 - turns) % 4 and sc.check_gravity().ok
    a = open_scenario(plain)
    assert sc.intrinsics == a.intrinsics and sc.query == a.query and sc.depth_size == a.depth_size
    for fa, fb in zip(a.frames(), sc.frames(), strict=True):
        np.testing.assert_array_equal(fa.rgb, fb.rgb)
        np.testing.assert_array_equal(fa.depth, fb.depth)
        np.testing.assert_array_equal(fa.confidence, fb.confidence)
        np.testing.assert_allclose(fa.world_from_camera, fb.world_from_camera, atol=1e-9)
    for option in a.query.options:
        np.testing.assert_allclose(lift_pixel(sc.frame_by_id(option.frame_id), option.point_uv),
                                   lift_pixel(a.frame_by_id(option.frame_id), option.point_uv), atol=1e-9)


def test_info_says_when_it_turned_the_frames(plain: Path, tmp_path: Path) -> None:
    from published import write_sideways
    from signscene.io.summary import summarize

    (s,) = summarize(write_sideways(plain, tmp_path / "E1" / "S1")).scenarios
    assert s.turned_deg == 90 and s.rgb_size == (64, 48) and "held on its side: turned 90 deg upright" in s.notes
