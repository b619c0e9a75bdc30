from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from signscene.errors import ConfigError, DataError
from signscene.perception import create
from signscene.perception.paths import GeometricPathSegmenter, SeededPathSegmenter, fit_ground_plane


def iou(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum() / max(1, (a | b).sum()))


def test_geometry_cannot_separate_path_from_grass_seeding_can(floor_scene: Callable) -> None:
    scene = floor_scene()
    geometric = GeometricPathSegmenter().segment_paths(scene.frame)
    seeded = SeededPathSegmenter().segment_paths(scene.frame)
    for mask in (geometric, seeded):
        assert mask.shape == scene.path.shape and mask.dtype == np.bool_
    # Geometry marks the whole floor, path and grass alike, and not the wall.
    assert iou(geometric, scene.floor) > 0.97
    assert 0.45 < iou(geometric, scene.path) < 0.55
    assert (geometric & scene.grass).sum() > 0.97 * scene.grass.sum()
    assert (geometric & scene.wall).sum() < 0.02 * scene.wall.sum()  # only the wall's foot, within the band
    # Seeded growth from the bottom keeps to the path it starts on.
    assert iou(seeded, scene.path) > 0.95
    assert (seeded & scene.grass).sum() < 0.01 * scene.grass.sum()


def test_a_seed_on_grass_grows_no_path_and_the_path_beside_it_is_kept(floor_scene: Callable) -> None:
    # The path runs 1.6 m to the camera's left: the seeds at the image bottom centre are on grass.
    scene = floor_scene(path_center_y=1.6, path_half_width=0.6)
    grass_seeded = SeededPathSegmenter(exclude_vegetation=False).segment_paths(scene.frame)
    assert (grass_seeded & scene.grass).sum() > 0.5 * scene.grass.sum()  # colour growth alone takes the lawn
    assert not SeededPathSegmenter().segment_paths(scene.frame).any()
    # Seeds that do land on the path grow it, and vegetation stops them at its edge.
    seeded = SeededPathSegmenter(seed_points=((0.02, 0.95),)).segment_paths(scene.frame)
    assert iou(seeded, scene.path) > 0.8 and (seeded & scene.grass).sum() < 0.01 * scene.grass.sum()


def test_ground_plane_is_the_floor(floor_scene: Callable) -> None:
    scene = floor_scene(roll_deg=4.0, camera_height=1.2)
    plane = GeometricPathSegmenter().ground_plane(scene.frame)
    assert plane is not None
    np.testing.assert_allclose(plane.normal, [0, 0, 1], atol=1e-3)
    assert abs(plane.offset) < 5e-3  # the floor is z = 0
    assert iou(GeometricPathSegmenter().segment_paths(scene.frame), scene.floor) > 0.97


def test_geometric_is_deterministic_for_a_seed(floor_scene: Callable) -> None:
    frame = floor_scene(seed=3).frame
    a = GeometricPathSegmenter(seed=7, iterations=20).segment_paths(frame)
    b = GeometricPathSegmenter(seed=7, iterations=20).segment_paths(frame)
    np.testing.assert_array_equal(a, b)


def test_normals_stop_growth_into_a_same_coloured_wall(floor_scene: Callable) -> None:
    scene = floor_scene(wall_rgb=(128, 128, 128), wall_x=5.0)
    with_normals = SeededPathSegmenter().segment_paths(scene.frame)
    colour_only = SeededPathSegmenter(use_depth=False).segment_paths(scene.frame)
    assert (with_normals & scene.wall).sum() < 0.05 * scene.wall.sum()
    assert (colour_only & scene.wall).sum() > 0.5 * scene.wall.sum()
    assert iou(with_normals, scene.path) > 0.9


def test_no_floor_in_view_gives_empty_mask(floor_scene: Callable) -> None:
    scene = floor_scene(pitch_deg=-30.0, wall_x=3.0)  # looking up at a wall
    assert not scene.floor.any()
    assert not GeometricPathSegmenter().segment_paths(scene.frame).any()


def test_full_resolution_depth(floor_scene: Callable) -> None:
    scene = floor_scene(depth_size=(640, 480))
    assert iou(GeometricPathSegmenter().segment_paths(scene.frame), scene.floor) > 0.98


@pytest.mark.parametrize(("name", "fix"), [("geometric", "depth"), ("seeded", "use_depth=False")])
def test_frame_without_depth_is_a_clear_error(floor_scene: Callable, name: str, fix: str) -> None:
    frame = floor_scene(depth_size=None).frame
    with pytest.raises(DataError, match=f"frame 3 has no depth, which the '{name}'.*{fix}"):
        create("paths", name).segment_paths(frame)


def test_seeded_colour_only_needs_no_depth(floor_scene: Callable) -> None:
    scene = floor_scene(depth_size=None)
    mask = create("paths", "seeded", use_depth=False).segment_paths(scene.frame)
    assert iou(mask, scene.path) > 0.9


def test_tiny_and_blank_images(make_image_frame: Callable) -> None:
    blank = make_image_frame(np.zeros((1, 1, 3), np.uint8), depth=np.zeros((1, 1), np.float32))
    assert GeometricPathSegmenter().segment_paths(blank).shape == (1, 1)
    assert SeededPathSegmenter().segment_paths(blank).shape == (1, 1)
    grey = make_image_frame(np.full((48, 64, 3), 90, np.uint8), depth=np.zeros((24, 32), np.float32))
    assert not GeometricPathSegmenter().segment_paths(grey).any()
    assert SeededPathSegmenter().segment_paths(grey).all()  # one uniform region, nothing to stop it


def test_fit_ground_plane_rejects_steep_planes() -> None:
    rng = np.random.default_rng(0)
    wall = np.stack([np.full(500, 2.0), rng.uniform(-1, 1, 500), rng.uniform(0, 2, 500)], axis=1)
    assert fit_ground_plane(wall, rng=rng) is None
    assert fit_ground_plane(wall[:2], rng=rng) is None


def test_bad_options() -> None:
    with pytest.raises(ConfigError):
        GeometricPathSegmenter(height_band_m=0)
    with pytest.raises(ConfigError):
        SeededPathSegmenter(seed_points=((1.5, 0.9),))
    with pytest.raises(ConfigError):
        SeededPathSegmenter(max_normal_deg=95)
