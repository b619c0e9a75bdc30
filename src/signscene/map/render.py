"""The sign-centric 2D abstract map M_2D (paper section 3.1, "SignScene rendering").

The 3D map is moved into the chosen sign's frame and projected top-down: path voxels become
an occupancy grid, cleaned and turned into a simplified polygon; one candidate point is
sampled per convex protrusion of that polygon and lettered A, B, C...; structures become
labelled oriented rectangles; the sign is marked. Up in the image is the sign's +x (the
reader's forward), left is +y. The output is a picture and a vector layer, so that any answer
converts back to a 3D point.

Protrusions: seen from the junction hub (the widest free point near the sign), the polygon's
boundary distance rises into each branch and falls at the deep concavities between branches.
The boundary is split at those concavities (minima of the radial profile whose depth exceeds
``min_protrusion_m``) and each segment contributes its outermost point, pulled slightly
inside the polygon so it lies on the path.
"""

from __future__ import annotations

import math
import string
from dataclasses import dataclass, fields

import cv2
import numpy as np
from PIL import Image, ImageDraw, ImageFont

from signscene.errors import ConfigError, DataError
from signscene.geometry import invert, transform_points
from signscene.map.scene import SceneStructure, SignScene
from signscene.map.topdown import Candidate, MapFrame, StructureBox, TopDownMap

__all__ = [
    "MapFrame", "Candidate", "StructureBox", "TopDownMap", "RenderConfig", "render_sign_map", "extract_candidates",
]


@dataclass(frozen=True, slots=True, kw_only=True)
class RenderConfig:
    """The options of :func:`render_sign_map`, with its defaults (``render_sign_map(scene, sign_id,
    **config.options())``).

    Attributes:
        size_px: square image size, pixels (more than twice ``margin_px``).
        max_radius_m: map content farther than this from the sign is ignored.
        close_m: morphological closing that bridges gaps between path voxels.
        simplify_m: polygon simplification tolerance.
        min_region_fraction: path regions smaller than this fraction (0..1) of the largest are dropped.
        min_protrusion_m: least depth of a concavity that separates two protrusions.
        inset_m: candidates are placed this far inside the boundary.
        hub_search_m: the hub is the widest free point within this distance of the sign.
        margin_px: pixels kept free at the image border.

    Raises:
        ConfigError: a value of the wrong type or out of range; the message names the field.
    """

    size_px: int = 640
    max_radius_m: float = 25.0
    close_m: float = 0.35
    simplify_m: float = 0.25
    min_region_fraction: float = 0.2
    min_protrusion_m: float = 1.5
    inset_m: float = 0.6
    hub_search_m: float = 5.0
    margin_px: int = 40

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            integral = f.name in ("size_px", "margin_px")
            number = isinstance(value, int) if integral else isinstance(value, (int, float)) and math.isfinite(value)
            if not number or isinstance(value, bool):
                raise ConfigError(f"RenderConfig.{f.name} must be {'an integer' if integral else 'a finite number'}, got {value!r}")
            positive = f.name in ("size_px", "max_radius_m")
            if value < 0 or (positive and value == 0):
                raise ConfigError(f"RenderConfig.{f.name} must be {'positive' if positive else 'at least 0'}, got {value!r}")
        if self.min_region_fraction > 1:
            raise ConfigError(f"RenderConfig.min_region_fraction must be in [0, 1], got {self.min_region_fraction!r}")
        if self.size_px <= 2 * self.margin_px:
            raise ConfigError(
                f"RenderConfig.size_px ({self.size_px}) must be more than twice margin_px ({self.margin_px}), "
                "or nothing is left to draw in"
            )

    def options(self) -> dict[str, float]:
        """The keyword options of :func:`render_sign_map`."""
        return {f.name: getattr(self, f.name) for f in fields(self)}


def _clean_grid(grid: np.ndarray, cell_m: float, *, close_m: float, min_region_fraction: float) -> np.ndarray:
    k_close = max(1, int(round(close_m / cell_m))) | 1
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k_close, k_close))
    g = cv2.morphologyEx(grid.astype(np.uint8), cv2.MORPH_CLOSE, kernel)
    g = cv2.morphologyEx(g, cv2.MORPH_OPEN, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (3, 3)))
    n, labels, stats, _ = cv2.connectedComponentsWithStats(g, connectivity=8)
    if n <= 1:
        return np.zeros_like(grid, dtype=bool)
    areas = stats[1:, cv2.CC_STAT_AREA]
    keep = 1 + np.nonzero(areas >= min_region_fraction * areas.max())[0]
    out = np.isin(labels, keep)
    # Fill holes (pillars, people) so the contour is the outer boundary only.
    inv = (~out).astype(np.uint8)
    n2, lab2, _, _ = cv2.connectedComponentsWithStats(inv, connectivity=4)
    border = set(np.unique(np.concatenate([lab2[0], lab2[-1], lab2[:, 0], lab2[:, -1]])).tolist())
    holes = ~np.isin(lab2, list(border)) & (inv > 0)
    return out | holes


def extract_candidates(
    polygon_xy: np.ndarray,
    hub_xy: np.ndarray,
    *,
    min_protrusion_m: float,
    inset_m: float,
    end_tolerance_m: float = 0.75,
) -> list[np.ndarray]:
    """Outermost points of the polygon's protrusions, seen from ``hub_xy``.

    Args:
        polygon_xy: (N, 2) closed polygon (last point not repeated), metres.
        hub_xy: (2,) the junction hub inside the polygon.
        min_protrusion_m: a concavity must be this much deeper than both neighbouring
            peaks to split two protrusions.
        inset_m: candidates are moved this far from the boundary toward the hub.
        end_tolerance_m: boundary points this close (radially) to a peak form its end edge,
            whose middle is the candidate.

    Returns:
        One (2,) point per protrusion, in boundary order.
    """
    if len(polygon_xy) < 3:
        return []
    # Resample the boundary densely so the radial profile sees every edge, not just vertices.
    pts = []
    closed = np.vstack([polygon_xy, polygon_xy[:1]])
    for a, b in zip(closed[:-1], closed[1:], strict=True):
        n = max(1, int(np.ceil(np.linalg.norm(b - a) / 0.1)))
        pts.append(a + (b - a) * (np.arange(n)[:, None] / n))
    boundary = np.vstack(pts)
    r = np.linalg.norm(boundary - hub_xy, axis=1)
    n = len(r)
    start = int(np.argmin(r))
    order = (np.arange(n) + start) % n
    rr = r[order]
    # Walk the profile: a peak is confirmed once r falls min_protrusion_m below it, and the
    # next peak may only start after r rose min_protrusion_m above the concavity between.
    peaks: list[int] = []
    best_i, best_r = None, -np.inf
    valley = rr[0]
    rising = True
    for i in range(1, n + 1):
        v = rr[i % n]
        if rising:
            if v > best_r:
                best_i, best_r = i % n, v
            if best_r - v >= min_protrusion_m and best_r - valley >= min_protrusion_m:
                peaks.append(int(best_i))  # type: ignore[arg-type]
                rising, valley = False, v
        else:
            if v < valley:
                valley = v
            if v - valley >= min_protrusion_m:
                rising, best_i, best_r = True, i % n, v
    if rising and best_i is not None and best_r - valley >= min_protrusion_m and best_r - rr[0] >= min_protrusion_m:
        peaks.append(int(best_i))
    out = []
    for p in peaks:
        # The outermost stretch of the segment (within end_tolerance_m of its peak) is the
        # path's end edge: take its middle, not a corner of it.
        lo_i = hi_i = p
        while lo_i - 1 > p - n and rr[(lo_i - 1) % n] >= rr[p] - end_tolerance_m:
            lo_i -= 1
        while hi_i + 1 < p + n and rr[(hi_i + 1) % n] >= rr[p] - end_tolerance_m:
            hi_i += 1
        q = boundary[order[np.arange(lo_i, hi_i + 1) % n]].mean(axis=0)
        d = hub_xy - q
        dist = float(np.linalg.norm(d))
        out.append(q + d / dist * min(inset_m, 0.5 * dist) if dist > 0 else q)
    return out


def _hub(grid: np.ndarray, origin_cell: np.ndarray, cell_m: float, search_m: float) -> tuple[np.ndarray, float]:
    dist = cv2.distanceTransform(grid.astype(np.uint8), cv2.DIST_L2, 5)
    rows, cols = np.indices(grid.shape)
    near = (rows - origin_cell[1]) ** 2 + (cols - origin_cell[0]) ** 2 <= (search_m / cell_m) ** 2
    score = np.where(near & grid, dist, -1.0)
    if score.max() < 0:
        score = np.where(grid, dist - 1e-3 * np.hypot(rows - origin_cell[1], cols - origin_cell[0]), -1.0)
    r, c = np.unravel_index(int(np.argmax(score)), grid.shape)
    return np.array([c, r], dtype=np.float64), float(dist[r, c]) * cell_m


def _font(size: int) -> ImageFont.FreeTypeFont:
    from signscene.assets.fonts import font_path

    return ImageFont.truetype(str(font_path(bold=True)), size)


def render_sign_map(
    scene: SignScene,
    sign_id: int,
    *,
    size_px: int = 640,
    max_radius_m: float = 25.0,
    close_m: float = 0.35,
    simplify_m: float = 0.25,
    min_region_fraction: float = 0.2,
    min_protrusion_m: float = 1.5,
    inset_m: float = 0.6,
    hub_search_m: float = 5.0,
    margin_px: int = 40,
) -> TopDownMap:
    """Render M_2D for sign ``sign_id``.

    Args:
        scene: the SignScene.
        sign_id: which sign to centre on.
        size_px: square image size.
        max_radius_m: ignore map content farther than this from the sign.
        close_m: morphological closing that bridges gaps between path voxels.
        simplify_m: polygon simplification tolerance.
        min_region_fraction: path regions smaller than this fraction of the largest are dropped.
        min_protrusion_m: least depth of a concavity that separates two protrusions (it is
            raised to 0.6 x the inscribed radius at the hub, so corners of plazas do not count).
        inset_m: candidates are placed this far inside the boundary.
        hub_search_m: the hub is the widest free point within this distance of the sign.
        margin_px: keep this many pixels free at the image border.

    Raises:
        DataError: the sign does not exist or the map has no path voxels.
    """
    sign = scene.sign(sign_id)
    if len(scene.paths) == 0:
        raise DataError("the SignScene has no path voxels; nothing to render", field="paths")
    sign_from_world = invert(sign.world_from_sign)
    cell = scene.paths.voxel_m
    centers = scene.paths.centers
    local = transform_points(sign_from_world, centers)
    keep = np.linalg.norm(local[:, :2], axis=1) <= max_radius_m
    local, centers = local[keep], centers[keep]
    if not len(local):
        raise DataError(f"no path voxels within {max_radius_m} m of sign {sign_id}", field="paths")
    floor_z = float(np.median(centers[:, 2]))

    # Occupancy grid in sign-frame cells, origin at the grid's min corner.
    lo = np.floor(local[:, :2].min(axis=0) / cell) - 4
    hi = np.ceil(local[:, :2].max(axis=0) / cell) + 4
    lo = np.minimum(lo, -4)
    hi = np.maximum(hi, 4)
    shape = (int(hi[1] - lo[1]) + 1, int(hi[0] - lo[0]) + 1)  # rows: y, cols: x
    grid = np.zeros(shape, dtype=bool)
    cells = (np.floor(local[:, :2] / cell) - lo).astype(int)
    grid[cells[:, 1], cells[:, 0]] = True
    grid = _clean_grid(grid, cell, close_m=close_m, min_region_fraction=min_region_fraction)

    def cell_to_xy(c: np.ndarray) -> np.ndarray:
        return (np.asarray(c, dtype=np.float64) + lo + 0.5) * cell

    contours, _ = cv2.findContours(grid.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    polygons = []
    for cnt in sorted(contours, key=cv2.contourArea, reverse=True):
        approx = cv2.approxPolyDP(cnt, max(simplify_m / cell, 1.0), True)[:, 0, :]
        if len(approx) >= 3:
            polygons.append(cell_to_xy(approx))
    if not polygons:
        raise DataError("the path region is too small to form a polygon", field="paths")
    origin_cell = (-lo).astype(np.float64)
    hub_cell, hub_radius_m = _hub(grid, origin_cell, cell, hub_search_m)
    hub = cell_to_xy(hub_cell)
    # The corners of an open area stick out by (sqrt(2) - 1) of its inscribed radius; a path
    # leaving it sticks out much farther. Requiring 0.6 radii keeps corners out.
    depth_m = max(min_protrusion_m, 0.6 * hub_radius_m)
    points = extract_candidates(polygons[0], hub, min_protrusion_m=depth_m, inset_m=inset_m)
    for poly in polygons[1:]:
        # A separate region (e.g. a path across a road) is a candidate of its own.
        centroid = poly.mean(axis=0)
        far = poly[int(np.argmax(np.linalg.norm(poly - centroid, axis=1)))]
        points.append(centroid + 0.5 * (far - centroid))
    # Stable lettering: by bearing from the sign, counter-clockwise from straight behind.
    points.sort(key=lambda p: (-np.arctan2(p[1], p[0]) % (2 * np.pi), float(np.hypot(*p))))
    letters = string.ascii_uppercase
    if len(points) > len(letters):
        points = points[: len(letters)]

    structures_local: list[tuple[SceneStructure, np.ndarray, np.ndarray]] = []
    for st in scene.structures:
        corners = np.column_stack([st.corners_xy(), np.full(4, st.center[2])])
        corners_local = transform_points(sign_from_world, corners)[:, :2]
        center_local = transform_points(sign_from_world, st.center[None])[0, :2]
        if np.linalg.norm(center_local) <= max_radius_m:
            structures_local.append((st, corners_local, center_local))

    # Scale so that everything fits with the sign at the centre.
    extent = [np.abs(p).max() for p in polygons] + [np.abs(c).max() for _, c, _ in structures_local] + [1.0]
    half = (size_px - 1) / 2 - margin_px
    frame = MapFrame(width=size_px, height=size_px, metres_per_px=float(max(extent)) / half)

    def world_of(xy: np.ndarray, z: float) -> tuple[float, float, float]:
        p = transform_points(sign.world_from_sign, np.array([[xy[0], xy[1], z - sign.world_from_sign[2, 3]]]))[0]
        return (round(float(p[0]), 6), round(float(p[1]), 6), round(float(p[2]), 6))

    candidates = tuple(
        Candidate(
            label=letters[i],
            xy_sign=(round(float(p[0]), 6), round(float(p[1]), 6)),
            world=world_of(p, floor_z),
            pixel=tuple(float(v) for v in frame.to_pixel(p)[0]),  # type: ignore[arg-type]
        )
        for i, p in enumerate(points)
    )
    boxes = tuple(
        StructureBox(
            label=st.label,
            cls=st.cls.value,
            corners_sign=tuple((float(a), float(b)) for a, b in corners),
            center_sign=(float(center[0]), float(center[1])),
            world=(float(st.center[0]), float(st.center[1]), float(st.center[2])),
            score=float(st.score),
            level_change=int(st.level_change),
        )
        for st, corners, center in structures_local
    )
    image = _draw(frame, polygons, candidates, boxes)
    return TopDownMap(
        sign_id=sign_id,
        world_from_sign=sign.world_from_sign.copy(),
        frame=frame,
        image=image,
        candidates=candidates,
        structures=boxes,
        polygon_sign=polygons[0],
        floor_z=floor_z,
    )


def _draw(frame: MapFrame, polygons: list[np.ndarray], candidates: tuple[Candidate, ...], boxes: tuple[StructureBox, ...]) -> np.ndarray:
    im = Image.new("RGB", (frame.width, frame.height), (255, 255, 255))
    draw = ImageDraw.Draw(im)
    for poly in polygons:
        draw.polygon([tuple(p) for p in frame.to_pixel(poly)], fill=(205, 222, 240), outline=(70, 100, 150))
    label_font = _font(max(12, frame.width // 45))
    for box in boxes:
        px = [tuple(p) for p in frame.to_pixel(np.array(box.corners_sign))]
        draw.polygon(px, fill=(255, 236, 200), outline=(200, 110, 0), width=3)
        c = frame.to_pixel(np.array(box.center_sign))[0]
        draw.text((c[0], c[1]), box.label, fill=(120, 60, 0), font=label_font, anchor="mm", stroke_width=2, stroke_fill=(255, 255, 255))
    # The sign: a red marker with a short arrow along its forward (+x, image up).
    s = frame.to_pixel(np.zeros((1, 2)))[0]
    r = max(5, frame.width // 80)
    draw.rectangle([s[0] - 2 * r, s[1] - r / 2, s[0] + 2 * r, s[1] + r / 2], fill=(210, 30, 30))
    draw.polygon([(s[0], s[1] - 3 * r), (s[0] - r, s[1] - 1.5 * r), (s[0] + r, s[1] - 1.5 * r)], fill=(210, 30, 30))
    letter_font = _font(max(14, frame.width // 32))
    cr = max(12, frame.width // 40)
    for c in candidates:
        x, y = c.pixel
        draw.ellipse([x - cr, y - cr, x + cr, y + cr], fill=(255, 255, 255), outline=(20, 20, 20), width=3)
        draw.text((x, y), c.label, fill=(20, 20, 20), font=letter_font, anchor="mm")
    return np.asarray(im, dtype=np.uint8).copy()
