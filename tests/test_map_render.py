"""The sign-centric 2D map: candidates at protrusions, boxes, the pixel mapping, bounds."""

from __future__ import annotations

import inspect

import numpy as np
import pytest

from mapbuild import corridor, plaza, scene_from_polygon, structure, t_junction, y_junction
from signscene.errors import ConfigError, DataError
from signscene.map.render import MapFrame, RenderConfig, extract_candidates, render_sign_map


def _bearings(topdown) -> list[float]:  # type: ignore[no-untyped-def]
    return sorted(round(np.degrees(c.bearing_rad)) for c in topdown.candidates)


def test_map_frame_axes_and_round_trip() -> None:
    f = MapFrame(width=101, height=101, metres_per_px=0.1)
    np.testing.assert_allclose(f.to_pixel(np.array([[1.0, 0.0]])), [[50, 40]])  # forward is up
    np.testing.assert_allclose(f.to_pixel(np.array([[0.0, 1.0]])), [[40, 50]])  # left is left
    xy = np.array([[1.3, -2.7], [0.0, 0.0]])
    np.testing.assert_allclose(f.to_sign(f.to_pixel(xy)), xy)


def test_t_junction_has_three_candidates() -> None:
    scene = scene_from_polygon(t_junction(), sign_xy=(2.9, 0.0), sign_forward=(1.0, 0.0))
    m = render_sign_map(scene, 1)
    assert len(m.candidates) == 3
    labels = {round(np.degrees(c.bearing_rad) / 90) * 90 % 360: c.label for c in m.candidates}
    assert set(labels) == {90, 270, 180}  # left, right, back
    for c in m.candidates:
        x, y = c.pixel
        assert 0 <= x < 640 and 0 <= y < 640
    # Lettering is stable: counter-clockwise from behind -> right arm, ... deterministic order.
    assert [c.label for c in m.candidates] == ["A", "B", "C"]
    assert render_sign_map(scene, 1).candidates == m.candidates


def test_candidates_lift_to_world_floor() -> None:
    scene = scene_from_polygon(t_junction(), sign_xy=(2.9, 0.0), sign_forward=(1.0, 0.0))
    m = render_sign_map(scene, 1)
    for c in m.candidates:
        assert c.world[2] == pytest.approx(0.05)
        assert np.hypot(c.world[0] - 2.9 - c.xy_sign[0], c.world[1] - c.xy_sign[1]) < 1e-6


def test_rotated_sign_rotates_the_map() -> None:
    # The same T junction with the sign reading along world +y: candidates keep their sign-frame bearings.
    poly = t_junction()
    from shapely import affinity

    rotated = affinity.rotate(poly, 90, origin=(0, 0))
    a = render_sign_map(scene_from_polygon(poly, sign_xy=(2.9, 0.0), sign_forward=(1.0, 0.0)), 1)
    b = render_sign_map(scene_from_polygon(rotated, sign_xy=(0.0, 2.9), sign_forward=(0.0, 1.0)), 1)
    np.testing.assert_allclose(
        [c.bearing_rad for c in a.candidates], [c.bearing_rad for c in b.candidates], atol=np.radians(4)
    )


def test_y_junction_35_degrees() -> None:
    scene = scene_from_polygon(y_junction(35.0), sign_xy=(-2.0, 0.0), sign_forward=(1.0, 0.0))
    m = render_sign_map(scene, 1)
    b = _bearings(m)
    assert len(b) == 3
    fwd = sorted(x for x in b if abs(x) < 90)
    assert len(fwd) == 2 and fwd[0] < -5 and fwd[1] > 5 and 20 < fwd[1] - fwd[0] < 50


def test_plaza_four_exits() -> None:
    area, exits = plaza()
    m = render_sign_map(scene_from_polygon(area, sign_xy=(0.0, 0.0), sign_forward=(1.0, 0.0)), 1)
    assert len(m.candidates) == 4
    got = sorted(np.degrees(c.bearing_rad) % 360 for c in m.candidates)
    want = sorted(b % 360 for b in exits.values())
    np.testing.assert_allclose(got, want, atol=3)


def test_structure_boxes_are_labelled_and_inside() -> None:
    scene = scene_from_polygon(
        corridor((-8, 0), (10, 0), 3.0), sign_xy=(0.0, 1.5), sign_forward=(1.0, 0.0),
        structures=(structure("escalator", (2.0, 5.0), (4.0, 1.2), 0.0),),
    )
    m = render_sign_map(scene, 1)
    assert [s.label for s in m.structures] == ["escalator 1"]
    assert m.structures[0].center_sign == pytest.approx((2.0, 3.5), abs=1e-6)
    px = m.frame.to_pixel(np.array(m.structures[0].corners_sign))
    assert (px >= 0).all() and (px < 640).all()
    assert m.position_of("escalator 1") == pytest.approx((2.0, 5.0, 1.0))
    # Orange box pixels exist where the escalator is drawn (left of the sign = image left).
    cx, cy = m.frame.to_pixel(np.array([m.structures[0].center_sign]))[0]
    assert cx < 320 and cy < 320


def test_render_has_polygon_letters_and_sign() -> None:
    scene = scene_from_polygon(t_junction(), sign_xy=(2.9, 0.0), sign_forward=(1.0, 0.0))
    m = render_sign_map(scene, 1)
    img = m.image
    assert img.shape == (640, 640, 3) and img.dtype == np.uint8
    assert (np.all(img == [205, 222, 240], axis=-1)).sum() > 10000  # the shaded polygon
    sx, sy = (int(round(v)) for v in m.frame.to_pixel(np.zeros((1, 2)))[0])
    assert tuple(img[sy, sx]) == (210, 30, 30)  # the sign marker at the centre


def test_extract_candidates_on_a_cross() -> None:
    cross = np.array([[1, 1], [5, 1], [5, -1], [1, -1], [1, -5], [-1, -5], [-1, -1], [-5, -1], [-5, 1], [-1, 1], [-1, 5], [1, 5]], float)
    pts = extract_candidates(cross, np.zeros(2), min_protrusion_m=1.5, inset_m=0.5)
    assert len(pts) == 4
    dirs = sorted(round(np.degrees(np.arctan2(p[1], p[0]))) % 360 for p in pts)
    # The four arm ends (each arm's outermost points are its corners; any lies within 12 degrees of the axis).
    assert all(min(abs(d - a), 360 - abs(d - a)) < 15 for d, a in zip(dirs, [0, 90, 180, 270], strict=True))


def test_render_errors() -> None:
    scene = scene_from_polygon(t_junction(), sign_xy=(2.9, 0.0), sign_forward=(1.0, 0.0))
    with pytest.raises(KeyError):
        render_sign_map(scene, 7)
    from signscene.map.scene import PathVoxels, SignScene

    empty = SignScene(signs=scene.signs, structures=(), paths=PathVoxels(voxel_m=0.1, keys=np.zeros((0, 3), np.int32), hits=np.zeros(0, np.int32)))
    with pytest.raises(DataError, match="no path voxels"):
        render_sign_map(empty, 1)


def test_render_config_has_render_sign_maps_options_and_defaults() -> None:
    params = inspect.signature(render_sign_map).parameters
    defaults = {name: p.default for name, p in params.items() if p.kind is inspect.Parameter.KEYWORD_ONLY}
    assert RenderConfig().options() == defaults
    scene = scene_from_polygon(t_junction(), sign_xy=(2.9, 0.0), sign_forward=(1.0, 0.0))
    assert render_sign_map(scene, 1, **RenderConfig(size_px=320, margin_px=20).options()).image.shape == (320, 320, 3)


@pytest.mark.parametrize(
    ("options", "field"),
    [({"size_px": -640}, "size_px"), ({"size_px": 64.5}, "size_px"), ({"max_radius_m": 0.0}, "max_radius_m"),
     ({"inset_m": float("nan")}, "inset_m"), ({"min_region_fraction": 1.5}, "min_region_fraction"),
     ({"margin_px": 400}, "size_px"), ({"close_m": True}, "close_m")],
)
def test_render_config_rejects_a_bad_value_naming_the_field(options: dict[str, float], field: str) -> None:
    with pytest.raises(ConfigError, match=f"RenderConfig.{field}"):
        RenderConfig(**options)
