"""ROS 1 / ROS 2 bag input: bags written here with rosbags' writers, read back as frames."""

from __future__ import annotations

import json
import logging
import sys
from pathlib import Path

import numpy as np
import pytest

from rosbag_fixtures import DEPTH, INFO, OPTICAL, RGB, BagContent, content_from_frames, write_bag
from signscene.errors import BackendError, DataError
from signscene.geometry import se3, yaw_rotation
from signscene.io.rosbag import BASE_FROM_OPTICAL, convert_rosbag, is_rosbag, open_rosbag, open_sequence
from signscene.types import Intrinsics

K = Intrinsics(fx=30.0, fy=32.0, cx=15.5, cy=11.0, width=32, height=24)
BASE_FROM_CAMERA = se3(BASE_FROM_OPTICAL[:3, :3], [0.2, 0.0, 1.0])
STORES = [(1, "sqlite3"), (2, "sqlite3"), (2, "mcap")]


def _bag_path(tmp_path: Path, ros: int, name: str = "run") -> Path:
    return tmp_path / (f"{name}.bag" if ros == 1 else name)


def _odom_pose(i: int) -> np.ndarray:
    return se3(yaw_rotation(0.3 * i), [0.5 * i, -0.2 * i, 0.0])


def _content(n: int = 4, *, seed: int = 0, **options: object) -> BagContent:
    rng = np.random.default_rng(seed)
    stamps = [100.0 + 0.1 * i for i in range(n)]
    images = [(t, rng.integers(0, 256, (K.height, K.width, 3), dtype=np.uint8)) for t in stamps]
    # Depth i: (i + 1) m plus a millimetre ramp along x, so each message is recognisable.
    ramp = (np.arange(K.width) * 0.001)[None, :].repeat(K.height, 0)
    depths = [(t, (i + 1.0 + ramp).astype(np.float32)) for i, t in enumerate(stamps)]
    depths[0][1][0, 0] = 0.0
    odom = [(t, _odom_pose(i)) for i, t in enumerate(stamps)]
    content = BagContent(intrinsics=K, images=images, depths=depths, odom=odom, tf_static=[("base_link", OPTICAL, BASE_FROM_CAMERA)])
    for key, value in options.items():
        setattr(content, key, value)
    return content


@pytest.mark.parametrize(("ros", "storage"), STORES)
def test_reads_frames_of_ros1_and_ros2_bags(tmp_path: Path, ros: int, storage: str) -> None:
    content = _content()
    bag = write_bag(_bag_path(tmp_path, ros), content, ros=ros, storage=storage)
    assert is_rosbag(bag)
    with open_rosbag(bag) as seq:
        assert len(seq) == 4 and seq.frame_ids.tolist() == [0, 1, 2, 3] and not seq.skipped
        assert (seq.topics.rgb, seq.topics.depth, seq.topics.info, seq.topics.odom) == (RGB, DEPTH, INFO, "/odom")
        assert seq.intrinsics == K and seq.depth_size == (32, 24) and seq.has_depth and seq.annotations_dir is None
        assert seq.timestamps == pytest.approx([100.0, 100.1, 100.2, 100.3], abs=1e-9)
        for i, frame in enumerate(seq.frames()):
            assert np.array_equal(frame.rgb, content.images[i][1])
            assert frame.depth is not None and frame.depth.dtype == np.float32
            assert np.allclose(frame.depth, content.depths[i][1], atol=1e-6)
            # odometry base_link pose composed with the /tf_static extrinsic
            np.testing.assert_allclose(frame.world_from_camera, _odom_pose(i) @ BASE_FROM_CAMERA, atol=1e-9)
        assert seq.frame_by_id(2).index == 2
        assert seq.duration_s == pytest.approx(0.3, abs=1e-6)


@pytest.mark.parametrize("encoding", ["rgb8", "bgr8", "rgba8", "bgra8", "png"])
def test_rgb_encodings_decode_to_exact_rgb(tmp_path: Path, encoding: str) -> None:
    content = _content(2, rgb_encoding=encoding, pad_rows=0 if encoding == "png" else 3)
    # Distinct channels so a swapped channel order cannot pass.
    content.images[0][1][...] = [10, 120, 250]
    with open_rosbag(write_bag(tmp_path / "c.bag", content)) as seq:
        assert seq[0].rgb[5, 7].tolist() == [10, 120, 250]
        assert np.array_equal(seq[1].rgb, content.images[1][1])


def test_mono_and_jpeg_rgb(tmp_path: Path) -> None:
    with open_rosbag(write_bag(tmp_path / "m.bag", _content(1, rgb_encoding="mono8"))) as seq:
        rgb = seq[0].rgb
        red = _content(1).images[0][1][..., 0]
        assert np.array_equal(rgb[..., 0], red) and np.array_equal(rgb[..., 2], red)
    content = _content(1, rgb_encoding="jpeg")
    content.images[0][1][...] = [200, 40, 90]
    with open_rosbag(write_bag(tmp_path / "j.bag", content)) as seq:
        assert np.abs(seq[0].rgb.astype(int) - [200, 40, 90]).max() <= 4


@pytest.mark.parametrize(("encoding", "ros"), [("16UC1", 1), ("32FC1", 2), ("compressedDepth", 1), ("mono16", 2)])
def test_depth_encodings_give_metres(tmp_path: Path, encoding: str, ros: int) -> None:
    content = _content(2, depth_encoding=encoding)
    if encoding == "32FC1":
        content.depths[1][1][3, 4] = np.nan
    with open_rosbag(write_bag(_bag_path(tmp_path, ros), content, ros=ros)) as seq:
        d0, d1 = seq[0].depth, seq[1].depth
        assert d0 is not None and d1 is not None
        assert d0[0, 0] == 0.0 and d0[0, 5] == pytest.approx(1.005, abs=1e-6) and d1[2, 31] == pytest.approx(2.031, abs=1e-6)
        if encoding == "32FC1":
            assert d1[3, 4] == 0.0


def test_pose_is_interpolated_at_the_image_stamp(tmp_path: Path) -> None:
    content = _content(3)
    content.odom = [(99.9, se3(np.eye(3), [0.0, 0.0, 0.0])), (100.3, se3(yaw_rotation(np.pi / 2), [2.0, 0.0, 0.4]))]
    with open_rosbag(write_bag(tmp_path / "i.bag", content)) as seq:
        # rgb stamps 100.0, 100.1, 100.2 lie 1/4, 2/4, 3/4 of the way: slerp of a 90 deg yaw is linear in angle.
        for i, f in enumerate([0.25, 0.5, 0.75]):
            expected = se3(yaw_rotation(f * np.pi / 2), [2.0 * f, 0.0, 0.4 * f]) @ BASE_FROM_CAMERA
            np.testing.assert_allclose(seq.world_from_camera[i], expected, atol=1e-7)


def test_tf_chain_without_odometry(tmp_path: Path) -> None:
    content = _content(2, odom=None)
    camera_link_from_optical = se3(BASE_FROM_OPTICAL[:3, :3], [0.0, 0.05, 0.0])
    base_from_camera_link = se3(yaw_rotation(0.1), [0.3, 0.0, 1.2])
    odom_from_base = [se3(yaw_rotation(0.0), [0.0, 0.0, 0.0]), se3(yaw_rotation(0.4), [1.0, 0.0, 0.0])]
    content.tf = [(99.95, "odom", "base_link", odom_from_base[0]), (100.15, "odom", "base_link", odom_from_base[1])]
    map_from_odom = se3(yaw_rotation(1.0), [5.0, 6.0, 0.0])
    content.tf_static = [("map", "odom", map_from_odom), ("base_link", "camera_link", base_from_camera_link),
                         ("camera_link", OPTICAL, camera_link_from_optical)]
    bag = write_bag(tmp_path / "tf", content, ros=2)
    # stamp 100.0 is 1/4 of the way from 99.95 to 100.15; stamp 100.1 is 3/4
    expected = [se3(yaw_rotation(0.4 * f), [f, 0.0, 0.0]) @ base_from_camera_link @ camera_link_from_optical for f in (0.25, 0.75)]
    with open_rosbag(bag) as seq:
        assert seq.topics.odom is None and seq.topics.tf == ("/tf", "/tf_static")
        np.testing.assert_allclose(seq.world_from_camera, np.stack(expected), atol=1e-7)
    with open_rosbag(bag, world_frame="map") as seq:
        np.testing.assert_allclose(seq.world_from_camera[1], map_from_odom @ expected[1], atol=1e-7)


def test_nearest_depth_pairing_and_skips(tmp_path: Path) -> None:
    content = _content(5)
    # rgb at 100.0 .. 100.4; depth messages at +0.02, +0.13, +0.31, +0.39 s
    content.depths = [(100.02, np.full((24, 32), 1.0, np.float32)), (100.13, np.full((24, 32), 2.0, np.float32)),
                      (100.31, np.full((24, 32), 3.0, np.float32)), (100.39, np.full((24, 32), 4.0, np.float32))]
    content.odom = [(t, p) for t, p in content.odom if t > 100.05]  # no pose for rgb 0
    with open_rosbag(write_bag(tmp_path / "p.bag", content)) as seq:
        assert seq.frame_ids.tolist() == [1, 3, 4]
        assert [float(f.depth[0, 0]) for f in seq.frames()] == [2.0, 3.0, 4.0]
        assert [(s.index, s.reason) for s in seq.skipped] == [(0, "no_pose"), (2, "no_depth")]
        assert "0.070" in seq.skipped[1].detail and len(seq.skipped_poses) == 1
        with pytest.raises(DataError, match="no frame 2"):
            seq.frame_by_id(2)
    with open_rosbag(write_bag(tmp_path / "q.bag", content), max_dt=0.1) as seq:
        assert seq.frame_ids.tolist() == [1, 2, 3, 4]


def test_unsynchronised_streams_report_the_offset(tmp_path: Path) -> None:
    content = _content(3)
    content.depths = [(t - 3.2, d) for t, d in content.depths]
    with pytest.raises(DataError, match=r"depth stamps are 3\.20 s behind rgb.*--max-dt") as info:
        open_rosbag(write_bag(tmp_path / "u.bag", content))
    assert "u.bag" in str(info.value)
    content = _content(3)
    content.odom = [(t + 50.0, p) for t, p in content.odom]
    with pytest.raises(DataError, match=r"rgb stamps span \[100\.000, 100\.200\] s, pose stamps span \[150\.000, 150\.200\]"):
        open_rosbag(write_bag(tmp_path / "v.bag", content))


def test_auto_detects_driver_topics_and_lists_candidates(tmp_path: Path) -> None:
    content = _content(1, extra_images=["/camera/depth/image_rect_raw", "/camera/infra1/image_rect_raw", "/camera/color/image_rect"],
                       extra_infos=["/camera/depth/camera_info"])
    with open_rosbag(write_bag(tmp_path / "rs.bag", content)) as seq:
        assert (seq.topics.rgb, seq.topics.depth, seq.topics.info) == (RGB, DEPTH, INFO)
    kinect = _content(1, rgb_topic="/rgb/image_raw", depth_topic="/depth_to_rgb/image_raw", info_topic="/rgb/camera_info",
                      extra_images=["/depth/image_raw", "/ir/image_raw"], extra_infos=["/depth/camera_info"])
    with open_rosbag(write_bag(tmp_path / "k.bag", kinect)) as seq:
        assert (seq.topics.rgb, seq.topics.depth, seq.topics.info) == ("/rgb/image_raw", "/depth_to_rgb/image_raw", "/rgb/camera_info")
    two = _content(1, rgb_topic="/left/image_raw", extra_images=["/right/image_raw"])
    bag = write_bag(tmp_path / "two.bag", two)
    with pytest.raises(DataError, match=r"several rgb topics fit: /left/image_raw, /right/image_raw; .*--rgb-topic"):
        open_rosbag(bag)
    with open_rosbag(bag, rgb_topic="/right/image_raw") as seq:
        assert seq.topics.rgb == "/right/image_raw"
    with pytest.raises(DataError, match=r"rgb topic '/nope' is not in the bag; .*: /left/image_raw, /right/image_raw"):
        open_rosbag(bag, rgb_topic="/nope")
    with pytest.raises(DataError, match=r"has type sensor_msgs/msg/CameraInfo"):
        open_rosbag(bag, rgb_topic=INFO)


def test_missing_topics_list_what_the_bag_has(tmp_path: Path) -> None:
    content = _content(1, depth_topic="/camera/aligned/image_raw")
    with pytest.raises(DataError, match=r"no depth topic found.*/camera/aligned/image_raw \(sensor_msgs/msg/Image\).*--depth-topic"):
        open_rosbag(write_bag(tmp_path / "d.bag", content))
    content = _content(1, odom=None, tf_static=[])
    with pytest.raises(DataError, match="neither a nav_msgs/Odometry topic nor /tf"):
        open_rosbag(write_bag(tmp_path / "o.bag", content))


def test_unknown_encoding_names_topic_message_and_supported(tmp_path: Path) -> None:
    content = _content(1, rgb_encoding="yuv422")
    with pytest.raises(DataError, match=r"topic /camera/color/image_raw message 0: unsupported rgb encoding 'yuv422'; supported: rgb8, bgr8"):
        open_rosbag(write_bag(tmp_path / "e.bag", content))
    content = _content(1, depth_encoding="8UC1")
    with pytest.raises(DataError, match=r"message 0: unsupported depth encoding '8UC1'; supported: 16UC1"):
        open_rosbag(write_bag(tmp_path / "f.bag", content))


def test_missing_extrinsic_warns_or_raises_when_strict(tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    bag = write_bag(tmp_path / "x.bag", _content(2, tf_static=[]))
    with pytest.raises(DataError, match="does not link odometry frame 'base_link' to camera frame"):
        open_rosbag(bag, strict=True)
    with caplog.at_level(logging.WARNING), open_rosbag(bag) as seq:
        np.testing.assert_allclose(seq.world_from_camera[1], _odom_pose(1) @ BASE_FROM_OPTICAL, atol=1e-9)
    assert "BASE_FROM_OPTICAL" in caplog.text
    with open_rosbag(bag, base_from_camera=BASE_FROM_CAMERA) as seq:
        np.testing.assert_allclose(seq.world_from_camera[1], _odom_pose(1) @ BASE_FROM_CAMERA, atol=1e-9)


def test_bad_paths_are_clear_errors(tmp_path: Path) -> None:
    with pytest.raises(DataError, match="bag not found"):
        open_rosbag(tmp_path / "missing.bag")
    with pytest.raises(DataError, match="not a ROS bag"):
        open_rosbag(tmp_path)
    (tmp_path / "junk.bag").write_bytes(b"not a bag at all" * 10)
    with pytest.raises(DataError, match="cannot read the bag"):
        open_rosbag(tmp_path / "junk.bag")
    good = write_bag(tmp_path / "good.bag", _content(2))
    (tmp_path / "cut.bag").write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    with pytest.raises(DataError, match="cut.bag"):
        open_rosbag(tmp_path / "cut.bag")
    folder = write_bag(tmp_path / "r2", _content(2), ros=2)
    (folder / "metadata.yaml").write_text("rosbag2_bagfile_information: [", encoding="utf-8")
    with pytest.raises(DataError, match="cannot read the bag"):
        open_rosbag(folder)


def test_missing_rosbags_names_the_extra(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    bag = write_bag(tmp_path / "a.bag", _content(1))
    monkeypatch.setitem(sys.modules, "rosbags.highlevel", None)
    with pytest.raises(BackendError, match=r"pip install 'signscene\[io\]'"):
        open_rosbag(bag)


def test_convert_to_scenario_round_trips(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from signscene.cli import main
    from signscene.io import open_scenario

    content = _content(3)
    bag = write_bag(tmp_path / "run", content, ros=2, storage="mcap")
    out = tmp_path / "E1" / "S1"
    assert main(["convert", str(bag), "--out", str(out)]) == 0
    assert "wrote 3 frames" in capsys.readouterr().out
    scenario = open_scenario(out)
    assert len(scenario) == 3 and scenario.intrinsics == K
    with open_rosbag(bag) as seq:
        for a, b in zip(seq.frames(), scenario.frames(), strict=True):
            assert np.array_equal(a.rgb, b.rgb) and np.allclose(a.depth, b.depth, atol=5e-4)
            np.testing.assert_allclose(a.world_from_camera, b.world_from_camera, atol=1e-9)
            assert a.timestamp == pytest.approx(b.timestamp, abs=1e-9)
        with pytest.raises(DataError, match="not empty"):
            convert_rosbag(seq, out)
    assert main(["convert", str(tmp_path / "none.bag"), "--out", str(tmp_path / "o")]) == 1
    assert "bag not found" in capsys.readouterr().err


def test_open_sequence_dispatches_on_the_path(tmp_path: Path) -> None:
    from scenes import make_frames, write_scenario

    bag = write_bag(tmp_path / "a.bag", _content(2))
    with open_sequence(bag, max_dt=0.01) as seq:
        assert len(seq) == 2
    folder = write_scenario(tmp_path / "E1" / "S1", make_frames(2))
    assert not is_rosbag(folder) and len(open_sequence(folder)) == 2
    ros2 = write_bag(tmp_path / "r2", _content(1), ros=2)
    (ros2 / "metadata.yaml").unlink()
    with pytest.raises(DataError, match=r"looks like a ROS 2 bag \(r2.db3\) but has no metadata.yaml"):
        open_sequence(ros2)


@pytest.fixture(scope="module")
def sim_scenario(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from signscene.cli import main

    root = tmp_path_factory.mktemp("simbag") / "sim"
    assert main(["-q", "sim", "--out", str(root), "--env", "hospital_b", "--scenarios-per-env", "1", "--tasks-per-env", "0",
                 "--size", "320x240", "--frames", "16", "--jobs", "1", "--seed", "2"]) == 0
    return root / "E1" / "S1"


def test_build_from_a_bag_of_a_simulated_scenario(sim_scenario: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from signscene.cli import main
    from signscene.io import open_scenario
    from signscene.io.annotations import read_annotations
    from signscene.sim.world import World

    frames = list(open_scenario(sim_scenario).frames())
    bag = write_bag(tmp_path / "sim.bag", content_from_frames(frames, base_from_camera=BASE_FROM_CAMERA))
    with open_rosbag(bag) as seq:  # the bag's frames are the scenario's frames
        for a, b in zip(seq.frames(stride=5), frames[::5], strict=True):
            assert np.array_equal(a.rgb, b.rgb) and np.array_equal(a.depth, b.depth) and a.intrinsics == b.intrinsics
            np.testing.assert_allclose(a.world_from_camera, b.world_from_camera, atol=1e-9)
    capsys.readouterr()
    assert main(["-q", "build", str(bag), "--out", str(tmp_path / "bag.signscene"), "--parser", "none", "--json",
                 "--rgb-topic", RGB, "--depth-topic", DEPTH, "--info-topic", INFO, "--odom-topic", "/odom"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["frames"] == 16 and summary["path_voxels"] > 100 and summary["signs"]
    truth = World.from_json_dict(read_annotations(sim_scenario).world).signs[0].centre
    assert min(np.linalg.norm(np.array(s["position"]) - truth) for s in summary["signs"]) < 0.3
    assert (tmp_path / "bag.signscene").is_file()


def test_messages_sharing_a_bag_time_keep_their_order(tmp_path: Path) -> None:
    content = _content(3)
    content.images[1] = (content.images[0][0], content.images[1][1])  # same stamp, hence same receive time
    with open_rosbag(write_bag(tmp_path / "same.bag", content)) as seq:
        assert len(seq) == 3
        for i in (2, 1, 0, 1):  # out of order: each read may refill the window
            assert np.array_equal(seq[i].rgb, content.images[i][1])


def test_decoders_handle_big_endian_quantised_and_short_data() -> None:
    from types import SimpleNamespace

    import cv2

    from signscene.io.rosbag import COMPRESSED_IMAGE, IMAGE, decode_depth, decode_rgb

    mm = np.array([[1000, 2500], [0, 65535]], dtype=">u2")
    msg = SimpleNamespace(height=2, width=2, step=4, encoding="16UC1", is_bigendian=1, data=np.frombuffer(mm.tobytes(), np.uint8))
    np.testing.assert_allclose(decode_depth(msg, IMAGE, where="t"), [[1.0, 2.5], [0.0, 65.535]], atol=1e-6)
    # 32FC1 compressedDepth stores q = A / depth + B as uint16 PNG after a 12-byte header.
    a, b = 100.0, -10.0
    depth = np.array([[1.0, 2.0], [4.0, 0.0]])
    q = np.where(depth > 0, a / np.where(depth > 0, depth, 1) + b, 0).astype(np.uint16)
    header = np.array([1], "<i4").tobytes() + np.array([a, b], "<f4").tobytes()
    data = np.frombuffer(header + cv2.imencode(".png", q)[1].tobytes(), np.uint8)
    msg = SimpleNamespace(format="32FC1; compressedDepth png", data=data)
    np.testing.assert_allclose(decode_depth(msg, COMPRESSED_IMAGE, where="t"), depth, atol=1e-6)
    with pytest.raises(DataError, match=r"t: unsupported depth CompressedImage format 'jpeg'"):
        decode_depth(SimpleNamespace(format="jpeg", data=data), COMPRESSED_IMAGE, where="t")
    short = SimpleNamespace(height=2, width=2, step=6, encoding="rgb8", is_bigendian=0, data=np.zeros(11, np.uint8))
    with pytest.raises(DataError, match=r"needs 2 rows of step >= 6 bytes, got step 6 and 11 bytes"):
        decode_rgb(short, IMAGE, where="t")
    with pytest.raises(DataError, match="cannot decode"):
        decode_rgb(SimpleNamespace(format="png", data=np.arange(50, dtype=np.uint8)), COMPRESSED_IMAGE, where="t")


def test_pose_track_slerp_short_path_gaps_and_samples() -> None:
    from signscene.geometry import quaternion_from_rotation
    from signscene.io.rosbag import PoseTrack

    q90 = quaternion_from_rotation(yaw_rotation(np.pi / 2))
    # The second sample stores -q (the same rotation): slerp must still take the 45 deg short path.
    track = PoseTrack.from_samples("odom", "base", [(0.0, (0, 0, 0), (0, 0, 0, 1)), (1.0, (2, 0, 0), tuple(-q90)),
                                                    (5.0, (2, 4, 0), tuple(q90))])
    poses, valid = track.interpolate(np.array([-0.1, 0.0, 0.5, 1.0, 3.0, 5.0, 5.1]), max_gap_s=1.5)
    assert valid.tolist() == [False, True, True, True, False, True, False]
    np.testing.assert_allclose(poses[2], se3(yaw_rotation(np.pi / 4), [1.0, 0.0, 0.0]), atol=1e-12)
    np.testing.assert_allclose(poses[3], se3(yaw_rotation(np.pi / 2), [2.0, 0.0, 0.0]), atol=1e-12)
    np.testing.assert_allclose(poses[5], se3(yaw_rotation(np.pi / 2), [2.0, 4.0, 0.0]), atol=1e-12)
    with pytest.raises(DataError, match="zero or non-finite quaternion in odom -> base"):
        PoseTrack.from_samples("odom", "base", [(0.0, (0, 0, 0), (0, 0, 0, 0))])
