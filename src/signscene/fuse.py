"""Fusion of per-frame observations into the SignScene (paper section 3.3).

This is the only stateful stage. Feed frames with their detections to a
:class:`SceneBuilder` and call :meth:`SceneBuilder.build`:

* **signs**: 3D points from mask + depth, a robust plane fit for the normal (oriented toward
  the camera), the board's extent in its plane; detections are associated with sign
  instances per frame by the Hungarian algorithm on centroid distance and normal angle, and
  fused with count-weighted running means. Views within ``tau_dist_m`` and ``tau_angle_deg``
  are kept, ranked by how frontal and how large the board is.
* **structures**: 3D segments matched to map objects per frame (Hungarian, gated by the
  distance to the object's fused points, same class only); fused voxelised points; a
  gravity-aligned oriented box (yaw from the top-down minimum-area rectangle); confidence is
  the mean detection score.
* **paths**: path pixels with depth into a voxel grid with hit counts; memory is bounded by
  the number of voxels, not the number of frames. Voxels without enough hits in their
  neighbourhood are dropped as outliers.

Per-detection and per-frame problems (no depth, empty mask, too few points, grazing view)
are counted in ``provenance["skipped"]``, never raised.
"""

from __future__ import annotations

import logging
import zlib
from collections import Counter
from dataclasses import asdict, dataclass, field

import cv2
import numpy as np
from scipy.optimize import linear_sum_assignment
from scipy.spatial import cKDTree

from signscene.errors import DataError
from signscene.geometry import backproject_depth, transform_points, world_from_sign_frame
from signscene.instructions import StructureClass
from signscene.scene import PathVoxels, SceneSign, SceneStructure, SignScene, SignView
from signscene.types import Detection, Frame, Intrinsics

__all__ = ["FusionConfig", "SceneBuilder", "fit_plane_ransac", "oriented_box_gravity"]

log = logging.getLogger(__name__)

_BIG = 1e9
_OFFSET = 1 << 20


_EXTENT_PERCENTILE = 2.0
"""Board extents are taken between these percentiles of its points (robust to stray points)."""


@dataclass(frozen=True, slots=True, kw_only=True)
class FusionConfig:
    """Fusion parameters.

    Attributes:
        sign_merge_radius_m: detections closer than this to a sign instance may join it.
        sign_merge_angle_deg: ... and whose normal is within this angle of the instance's.
        sign_min_points: fewer valid depth points on a board and the detection is skipped.
        sign_max_view_angle_deg: observations more oblique than this are skipped (grazing).
        sign_min_observations: signs fused from fewer observations are left out of the built
            scene and counted in ``skipped["sign_too_few_observations"]`` (one-off detector
            false positives; a real sign passed by is seen in several frames).
        tau_dist_m: the paper's tau_dist: views farther than this are not used for parsing.
        tau_angle_deg: the paper's tau_angle: views more oblique than this are not used.
        max_views: views kept per sign for parsing.
        max_crops: RGB crops kept per sign (of its best views).
        plane_inlier_m: RANSAC inlier distance for the board plane.
        structure_gate_m: a structure detection joins an object if its centroid lies within
            this distance of the object's fused points.
        structure_min_points: fewer points and the structure detection is skipped.
        structure_voxel_m: voxel size of a structure's fused points.
        path_voxel_m: voxel size of the path map.
        path_min_hits: voxels whose 3x3x3 neighbourhood (the voxel included) was hit fewer
            times are dropped as outliers; sparsely sampled far ground, hit once per voxel but
            next to other hits, stays.
        path_stride: use every n-th depth pixel (row and column) for paths.
        max_depth_m: depth beyond this is ignored.
        seed: seed of every random choice (RANSAC).
    """

    sign_merge_radius_m: float = 1.0
    sign_merge_angle_deg: float = 35.0
    sign_min_points: int = 20
    sign_max_view_angle_deg: float = 80.0
    sign_min_observations: int = 2
    tau_dist_m: float = 6.0
    tau_angle_deg: float = 45.0
    max_views: int = 8
    max_crops: int = 3
    plane_inlier_m: float = 0.03
    structure_gate_m: float = 0.75
    structure_min_points: int = 20
    structure_voxel_m: float = 0.1
    path_voxel_m: float = 0.1
    path_min_hits: int = 2
    path_stride: int = 1
    max_depth_m: float = 10.0
    seed: int = 0


def fit_plane_ransac(
    points: np.ndarray, *, inlier_m: float, rng: np.random.Generator, iterations: int = 64
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Robust plane through (N, 3) points: RANSAC on triples, then least squares on inliers.

    Returns:
        centroid: (3,) mean of the inliers.
        normal: (3,) unit normal (sign arbitrary).
        inliers: (N,) bool.
    """
    n = len(points)
    if n < 3:
        raise DataError(f"plane fit needs at least 3 points, got {n}")
    best = np.ones(n, dtype=bool)
    best_count = -1
    if n > 3:
        idx = rng.integers(0, n, size=(iterations, 3))
        a, b, c = points[idx[:, 0]], points[idx[:, 1]], points[idx[:, 2]]
        normals = np.cross(b - a, c - a)
        norms = np.linalg.norm(normals, axis=1)
        ok = norms > 1e-9
        normals = normals[ok] / norms[ok, None]
        offsets = np.einsum("ij,ij->i", normals, a[ok])
        for nrm, off in zip(normals, offsets, strict=True):
            inl = np.abs(points @ nrm - off) < inlier_m
            count = int(inl.sum())
            if count > best_count:
                best, best_count = inl, count
    if best.sum() < 3:
        best = np.ones(n, dtype=bool)
    inl_pts = points[best]
    centroid = inl_pts.mean(axis=0)
    _, _, vt = np.linalg.svd(inl_pts - centroid, full_matrices=False)
    normal = vt[2] / np.linalg.norm(vt[2])
    return centroid, normal, best


def oriented_box_gravity(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Gravity-aligned oriented box of (N, 3) world points.

    Yaw from the minimum-area rectangle of the top-down footprint; z extent from the 1st to
    99th height percentile. The box's x axis is its longer side; yaw in (-pi/2, pi/2].

    Returns:
        center (3,), size (3,) along the box's x, y and world z, yaw (radians).
    """
    if len(points) < 3:
        raise DataError(f"oriented box needs at least 3 points, got {len(points)}")
    (cx, cy), (w, h), angle_deg = cv2.minAreaRect(points[:, :2].astype(np.float32))
    yaw = np.deg2rad(angle_deg)
    if h > w:
        w, h = h, w
        yaw += np.pi / 2
    yaw = float(np.arctan2(np.sin(2 * yaw), np.cos(2 * yaw)) / 2)  # the box is symmetric under pi
    if yaw <= -np.pi / 2 + 1e-12:
        yaw += np.pi
    z0, z1 = np.percentile(points[:, 2], [1, 99])
    return np.array([cx, cy, (z0 + z1) / 2]), np.array([w, h, z1 - z0]), yaw


def _pack(keys: np.ndarray) -> np.ndarray:
    k = keys.astype(np.int64) + _OFFSET
    return (k[:, 0] << 42) | (k[:, 1] << 21) | k[:, 2]


def _unpack(packed: np.ndarray) -> np.ndarray:
    mask = (1 << 21) - 1
    return np.stack([(packed >> 42) & mask, (packed >> 21) & mask, packed & mask], axis=1).astype(np.int64) - _OFFSET


class _VoxelCounter:
    """Sparse voxel hit counts: sorted packed keys with their hits (memory ~ number of voxels).

    A frame's points are reduced to their unique voxels first and then merged into the sorted
    keys by binary search, so a frame costs O(n log V) plus one O(V) copy when it brings new
    voxels, not a sort of the whole map.
    """

    def __init__(self, voxel_m: float) -> None:
        self.voxel_m = voxel_m
        self.packed = np.zeros(0, dtype=np.int64)
        self.hits = np.zeros(0, dtype=np.int64)

    def add(self, points: np.ndarray) -> None:
        if not len(points):
            return
        keys, counts = np.unique(_pack(np.floor(points / self.voxel_m).astype(np.int64)), return_counts=True)
        self._merge(keys, counts.astype(np.int64))

    def merge(self, other: _VoxelCounter) -> None:
        self._merge(other.packed, other.hits)

    def _merge(self, keys: np.ndarray, counts: np.ndarray) -> None:
        """Add ``counts`` to sorted unique ``keys``."""
        pos = np.searchsorted(self.packed, keys)
        known = pos < len(self.packed)
        known[known] = self.packed[pos[known]] == keys[known]
        self.hits[pos[known]] += counts[known]
        new = ~known
        if new.any():
            self.packed = np.insert(self.packed, pos[new], keys[new])
            self.hits = np.insert(self.hits, pos[new], counts[new])

    def supported(self, min_hits: int) -> np.ndarray:
        """(V,) bool: voxels whose 3x3x3 neighbourhood (itself included) holds >= ``min_hits`` hits.

        Far ground is sampled sparsely (one depth point per several voxels), so a per-voxel
        threshold would erase it; an isolated stray point still has no support.
        """
        keep = self.hits >= min_hits
        weak = np.nonzero(~keep)[0]
        if not len(weak):
            return keep
        keys = _unpack(self.packed[weak])
        total = np.zeros(len(weak), dtype=np.int64)
        for offset in np.stack(np.meshgrid([-1, 0, 1], [-1, 0, 1], [-1, 0, 1], indexing="ij"), -1).reshape(-1, 3):
            query = _pack(keys + offset)
            pos = np.minimum(np.searchsorted(self.packed, query), len(self.packed) - 1)
            hit = self.packed[pos] == query
            total[hit] += self.hits[pos[hit]]
        keep[weak] = total >= min_hits
        return keep

    def centers(self) -> np.ndarray:
        return (_unpack(self.packed).astype(np.float64) + 0.5) * self.voxel_m


@dataclass(slots=True, kw_only=True)
class _SignObs:
    center: np.ndarray
    normal: np.ndarray
    size: np.ndarray
    view: SignView
    crop: np.ndarray
    text: str
    truncated: bool


@dataclass(slots=True, kw_only=True)
class _SignTrack:
    id: int
    count: int
    center: np.ndarray
    normal: np.ndarray
    size: np.ndarray
    full_count: int = 0
    views: list[tuple[SignView, np.ndarray]] = field(default_factory=list)
    texts: Counter[str] = field(default_factory=Counter)

    def absorb(self, obs: _SignObs, max_views: int, keep_view: bool) -> None:
        # A board cut by the image border biases centre and size: such observations only
        # count, unless the track has seen nothing better yet.
        self.count += 1
        if not obs.truncated or self.full_count == 0:
            if not obs.truncated and self.full_count == 0:
                self.center, self.normal, self.size = obs.center, obs.normal, obs.size
            else:
                n_geom = self.full_count if not obs.truncated else self.count - 1
                w = 1.0 / (n_geom + 1)
                self.center = self.center + (obs.center - self.center) * w
                normal = self.normal + (obs.normal - self.normal) * w
                self.normal = normal / np.linalg.norm(normal)
                self.size = self.size + (obs.size - self.size) * w
            if not obs.truncated:
                self.full_count += 1
        keep_view = keep_view and not obs.truncated
        if obs.text:
            self.texts[obs.text] += 1
        if keep_view:
            self.views.append((obs.view, obs.crop))
            self.views.sort(key=lambda vc: (-vc[0].rank_score, vc[0].frame_index))
            del self.views[max_views:]


@dataclass(slots=True, kw_only=True)
class _StructureTrack:
    id: int
    cls: StructureClass
    voxels: _VoxelCounter
    scores: list[float]
    tree: cKDTree | None = None

    def points(self) -> np.ndarray:
        return self.voxels.centers()


class SceneBuilder:
    """Accumulates observations frame by frame; :meth:`build` returns the SignScene.

    Example:
        >>> builder = SceneBuilder(FusionConfig())  # doctest: +SKIP
        >>> for frame in scenario.frames():  # doctest: +SKIP
        ...     builder.add(frame, signs=sign_detector.detect_signs(frame), path_mask=...)
        >>> scene = builder.build()  # doctest: +SKIP
    """

    def __init__(self, config: FusionConfig | None = None, *, backends: dict[str, str] | None = None) -> None:
        self.config = config or FusionConfig()
        self.backends = dict(backends or {})
        self.skipped: Counter[str] = Counter()
        self.frames = 0
        self._signs: list[_SignTrack] = []
        self._structures: list[_StructureTrack] = []
        self._paths = _VoxelCounter(self.config.path_voxel_m)
        self._next_structure_id: Counter[StructureClass] = Counter()

    # --- per-frame entry point ------------------------------------------------------------

    def add(
        self,
        frame: Frame,
        *,
        signs: list[Detection] = (),  # type: ignore[assignment]
        structures: list[Detection] = (),  # type: ignore[assignment]
        path_mask: np.ndarray | None = None,
        depth: np.ndarray | None = None,
    ) -> None:
        """Fuse one frame's observations.

        Args:
            frame: the frame (pose, intrinsics, and depth if ``depth`` is not given).
            signs: sign detections with masks (or boxes) at the RGB resolution.
            structures: structure detections, label = structure class.
            path_mask: (H, W) bool traversable pixels at the RGB resolution.
            depth: (H, W) float32 metres at the RGB resolution from a depth estimator; when
                None, the frame's own (possibly lower-resolution) depth is used.
        """
        self.frames += 1
        depth_m, k = self._depth_for(frame, depth)
        if depth_m is None:
            self.skipped["frame_no_depth"] += 1
            return
        scale = (depth_m.shape[1] / frame.intrinsics.width, depth_m.shape[0] / frame.intrinsics.height)
        observations = [o for o in (self._sign_observation(frame, d, depth_m, k, scale) for d in signs) if o is not None]
        self._associate_signs(observations)
        for det in sorted(structures, key=lambda d: (d.label, d.box_xyxy)):
            self._add_structure(frame, det, depth_m, k, scale)
        if path_mask is not None:
            self._add_paths(frame, path_mask, depth_m, k)

    def _depth_for(self, frame: Frame, depth: np.ndarray | None) -> tuple[np.ndarray | None, Intrinsics]:
        if depth is not None:
            if depth.shape != (frame.intrinsics.height, frame.intrinsics.width):
                raise DataError(f"depth estimate must be at RGB resolution, got {depth.shape}", field="depth")
            d, k = depth, frame.intrinsics
        elif frame.depth is not None:
            d, k = frame.depth, frame.depth_intrinsics
        else:
            return None, frame.intrinsics
        d = np.where(np.isfinite(d) & (d > 0) & (d <= self.config.max_depth_m), d, 0.0).astype(np.float32)
        if not (d > 0).any():
            return None, k
        return d, k

    @staticmethod
    def _mask_at_depth(det: Detection, frame: Frame, shape: tuple[int, int]) -> np.ndarray:
        if det.mask is not None:
            if det.mask.shape != (frame.intrinsics.height, frame.intrinsics.width):
                raise DataError(f"detection mask must be at RGB resolution, got {det.mask.shape}", field="mask")
            full = det.mask
        else:
            full = np.zeros((frame.intrinsics.height, frame.intrinsics.width), dtype=bool)
            x0, y0, x1, y1 = (int(round(v)) for v in det.box_xyxy)
            full[max(y0, 0) : max(y1, 0), max(x0, 0) : max(x1, 0)] = True
        if full.shape == shape:
            return full
        return cv2.resize(full.astype(np.uint8), (shape[1], shape[0]), interpolation=cv2.INTER_NEAREST).astype(bool)

    def _rng_for(self, frame: Frame, det: Detection) -> np.random.Generator:
        # Seeded by the detection itself, so the result does not depend on detection order.
        key = zlib.crc32(np.asarray(det.box_xyxy, dtype=np.float64).tobytes())
        return np.random.default_rng([self.config.seed, frame.index, key])

    # --- signs ----------------------------------------------------------------------------

    def _sign_observation(
        self, frame: Frame, det: Detection, depth: np.ndarray, k: Intrinsics, scale: tuple[float, float]
    ) -> _SignObs | None:
        cfg = self.config
        mask = self._mask_at_depth(det, frame, depth.shape)
        if not mask.any():
            self.skipped["sign_empty_mask"] += 1
            return None
        points, _ = backproject_depth(depth, k, mask)
        if len(points) < cfg.sign_min_points:
            self.skipped["sign_few_points"] += 1
            return None
        _, normal_c, inliers = fit_plane_ransac(points, inlier_m=cfg.plane_inlier_m, rng=self._rng_for(frame, det))
        centroid_c = points[inliers].mean(axis=0)
        if normal_c @ -centroid_c < 0:
            normal_c = -normal_c
        cos_view = float(normal_c @ -centroid_c / np.linalg.norm(centroid_c))
        view_angle = float(np.degrees(np.arccos(np.clip(cos_view, -1.0, 1.0))))
        if view_angle > cfg.sign_max_view_angle_deg:
            self.skipped["sign_grazing_view"] += 1
            return None
        rotation = frame.world_from_camera[:3, :3]
        normal_w = rotation @ normal_c
        center_w = transform_points(frame.world_from_camera, centroid_c[None])[0]
        try:
            world_from_sign = world_from_sign_frame(center_w, normal_w)
        except DataError:
            self.skipped["sign_horizontal_plane"] += 1
            return None
        # Associate and average the horizontal normal the sign frame keeps: the plane of a thin
        # board (one line of text, a few depth rows) is free to roll about its long axis.
        normal_w = -world_from_sign[:3, 0]
        local = transform_points(np.linalg.inv(world_from_sign), transform_points(frame.world_from_camera, points[inliers]))
        lo = np.percentile(local[:, 1:], _EXTENT_PERCENTILE, axis=0)
        hi = np.percentile(local[:, 1:], 100 - _EXTENT_PERCENTILE, axis=0)
        mid = (lo + hi) / 2
        # The percentiles of points spread evenly over the board span (1 - 2p/100) of it, and
        # the points are depth pixel centres, half a pixel's footprint inside each edge.
        footprint = float(centroid_c[2]) / k.fx
        size = (hi - lo) / (1.0 - 2.0 * _EXTENT_PERCENTILE / 100.0) + footprint
        center_w = center_w + world_from_sign[:3, 1] * mid[0] + world_from_sign[:3, 2] * mid[1]
        distance = float(np.linalg.norm(centroid_c))
        x0, y0, x1, y1 = det.box_xyxy
        area = float(mask.sum()) / (scale[0] * scale[1])
        view = SignView(
            frame_index=frame.index,
            box_xyxy=det.box_xyxy,
            distance_m=round(distance, 6),
            view_angle_deg=round(view_angle, 6),
            area_px=round(area, 3),
            rank_score=round(cos_view * float(np.sqrt(area)), 6),
        )
        pad_x, pad_y = 0.1 * (x1 - x0), 0.1 * (y1 - y0)
        h, w = frame.rgb.shape[:2]
        crop = frame.rgb[
            max(int(y0 - pad_y), 0) : min(int(np.ceil(y1 + pad_y)), h), max(int(x0 - pad_x), 0) : min(int(np.ceil(x1 + pad_x)), w)
        ].copy()
        border = 2.0
        truncated = x0 <= border or y0 <= border or x1 >= w - border or y1 >= h - border
        return _SignObs(center=center_w, normal=normal_w, size=size, view=view, crop=crop, text=det.text, truncated=truncated)

    def _associate_signs(self, observations: list[_SignObs]) -> None:
        cfg = self.config
        observations.sort(key=lambda o: tuple(np.round(o.center, 6)))
        matched: dict[int, int] = {}
        if self._signs and observations:
            cost = np.full((len(observations), len(self._signs)), _BIG)
            for i, obs in enumerate(observations):
                for j, track in enumerate(self._signs):
                    dist = float(np.linalg.norm(obs.center - track.center))
                    angle = float(np.degrees(np.arccos(np.clip(obs.normal @ track.normal, -1.0, 1.0))))
                    if dist <= cfg.sign_merge_radius_m and angle <= cfg.sign_merge_angle_deg:
                        cost[i, j] = dist / cfg.sign_merge_radius_m + angle / cfg.sign_merge_angle_deg
            rows, cols = linear_sum_assignment(cost)
            matched = {int(r): int(c) for r, c in zip(rows, cols, strict=True) if cost[r, c] < _BIG}
        for i, obs in enumerate(observations):
            keep = obs.view.distance_m <= cfg.tau_dist_m and obs.view.view_angle_deg <= cfg.tau_angle_deg
            if i in matched:
                self._signs[matched[i]].absorb(obs, cfg.max_views, keep)
            else:
                track = _SignTrack(id=len(self._signs) + 1, count=0, center=obs.center, normal=obs.normal, size=obs.size)
                track.absorb(obs, cfg.max_views, keep)
                self._signs.append(track)

    # --- structures -----------------------------------------------------------------------

    def _add_structure(
        self, frame: Frame, det: Detection, depth: np.ndarray, k: Intrinsics, scale: tuple[float, float]
    ) -> None:
        cfg = self.config
        try:
            cls = StructureClass(det.label)
        except ValueError:
            self.skipped["structure_unknown_class"] += 1
            return
        mask = self._mask_at_depth(det, frame, depth.shape)
        points, _ = backproject_depth(depth, k, mask)
        if len(points) < cfg.structure_min_points:
            self.skipped["structure_few_points"] += 1
            return
        if det.mask is None:
            # A box holds background too: keep the depth layer around the median.
            z = points[:, 2]
            med = float(np.median(z))
            points = points[np.abs(z - med) < max(1.0, 0.25 * med)]
        world = transform_points(frame.world_from_camera, points)
        centroid = world.mean(axis=0)
        best, best_d = None, cfg.structure_gate_m
        for track in self._structures:
            if track.cls is not cls:
                continue
            if track.tree is None:
                track.tree = cKDTree(track.points())
            d, _ = track.tree.query(centroid)
            if d < best_d:
                best, best_d = track, float(d)
        if best is None:
            self._next_structure_id[cls] += 1
            best = _StructureTrack(
                id=self._next_structure_id[cls], cls=cls, voxels=_VoxelCounter(cfg.structure_voxel_m), scores=[]
            )
            self._structures.append(best)
        best.voxels.add(world)
        best.scores.append(float(det.score))
        best.tree = None

    # --- paths ----------------------------------------------------------------------------

    def _add_paths(self, frame: Frame, path_mask: np.ndarray, depth: np.ndarray, k: Intrinsics) -> None:
        if path_mask.shape != (frame.intrinsics.height, frame.intrinsics.width) or path_mask.dtype != np.bool_:
            raise DataError(f"path mask must be (H, W) bool at RGB resolution, got {path_mask.shape} {path_mask.dtype}", field="path_mask")
        if path_mask.shape != depth.shape:
            path_mask = cv2.resize(path_mask.astype(np.uint8), (depth.shape[1], depth.shape[0]), interpolation=cv2.INTER_NEAREST).astype(bool)
        points, _ = backproject_depth(depth, k, path_mask, stride=self.config.path_stride)
        if not len(points):
            self.skipped["path_no_points"] += 1
            return
        self._paths.add(transform_points(frame.world_from_camera, points))

    # --- result ---------------------------------------------------------------------------

    def _merge_duplicate_signs(self) -> list[_SignTrack]:
        cfg = self.config
        tracks = sorted(self._signs, key=lambda t: -t.count)
        merged: list[_SignTrack] = []
        for t in tracks:
            for m in merged:
                angle = float(np.degrees(np.arccos(np.clip(t.normal @ m.normal, -1.0, 1.0))))
                if np.linalg.norm(t.center - m.center) <= cfg.sign_merge_radius_m and angle <= cfg.sign_merge_angle_deg:
                    total = m.count + t.count
                    m.center = (m.center * m.count + t.center * t.count) / total
                    nrm = m.normal * m.count + t.normal * t.count
                    m.normal = nrm / np.linalg.norm(nrm)
                    m.size = (m.size * m.count + t.size * t.count) / total
                    m.count = total
                    m.full_count += t.full_count
                    m.texts.update(t.texts)
                    m.views = sorted(m.views + t.views, key=lambda vc: (-vc[0].rank_score, vc[0].frame_index))[: cfg.max_views]
                    break
            else:
                merged.append(t)
        return sorted(merged, key=lambda t: t.id)

    def _merge_structure_fragments(self) -> list[_StructureTrack]:
        """Tracks with fragments of one structure joined (copies; the builder is unchanged).

        A structure first seen in part (the foot of an escalator, one lift door) can start a
        track that later views, gated on the other track's points, never join. Two tracks of
        one class are one structure when their points touch (within two voxels) and their
        union is no wider than the wider of them (plus a voxel): pieces along its length. Two
        escalators side by side touch too, but their union is twice as wide, so they stay two.
        """
        cfg = self.config
        touch_m = 2.0 * cfg.structure_voxel_m
        merged: list[_StructureTrack] = []
        for t in sorted(self._structures, key=lambda s: (-len(s.scores), s.cls.value, s.id)):
            pts = t.points()
            for m in merged:
                if m.cls is not t.cls or len(pts) < 3:
                    continue
                mine = m.points()
                if len(mine) < 3 or cKDTree(mine).query(pts, k=1)[0].min() > touch_m:
                    continue
                width = max(oriented_box_gravity(mine)[1][1], oriented_box_gravity(pts)[1][1])
                if oriented_box_gravity(np.vstack([mine, pts]))[1][1] > width + cfg.structure_voxel_m:
                    continue
                m.voxels.merge(t.voxels)
                m.scores = m.scores + t.scores
                break
            else:
                copy = _VoxelCounter(t.voxels.voxel_m)
                copy.merge(t.voxels)
                merged.append(_StructureTrack(id=t.id, cls=t.cls, voxels=copy, scores=list(t.scores)))
        return merged

    def build(self) -> SignScene:
        """The SignScene of everything added so far (the builder can keep going)."""
        cfg = self.config
        signs = []
        skipped = Counter(self.skipped)
        tracks = []
        for t in self._merge_duplicate_signs():
            if t.count >= cfg.sign_min_observations:
                tracks.append(t)
            else:
                skipped["sign_too_few_observations"] += 1
        for new_id, t in enumerate(tracks, start=1):
            views = tuple(v for v, _ in t.views)
            crops = tuple(c for _, c in t.views[: cfg.max_crops])
            text = t.texts.most_common(1)[0][0] if t.texts else ""
            signs.append(
                SceneSign(
                    id=new_id,
                    world_from_sign=world_from_sign_frame(t.center, t.normal),
                    size_m=(float(t.size[0]), float(t.size[1])),
                    observations=t.count,
                    views=views,
                    crops=crops,
                    text=text,
                )
            )
        structures = []
        for t in sorted(self._merge_structure_fragments(), key=lambda s: (s.cls.value, s.id)):
            pts = t.points()
            if len(pts) < 3:
                continue
            center, size, yaw = oriented_box_gravity(pts)
            structures.append(
                SceneStructure(
                    id=t.id, cls=t.cls, center=center, size=size, yaw=yaw,
                    score=float(np.mean(t.scores)), observations=len(t.scores), points=pts,
                )
            )
        keep = self._paths.supported(cfg.path_min_hits)
        paths = PathVoxels(
            voxel_m=cfg.path_voxel_m,
            keys=_unpack(self._paths.packed[keep]).astype(np.int32),
            hits=self._paths.hits[keep].astype(np.int32),
        )
        provenance = {
            "frames": self.frames,
            "backends": dict(self.backends),
            "fusion": asdict(cfg),
            "skipped": dict(sorted(skipped.items())),
        }
        return SignScene(signs=tuple(signs), structures=tuple(structures), paths=paths, provenance=provenance)
