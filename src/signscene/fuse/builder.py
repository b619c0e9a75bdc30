"""The stateful fusion stage: :class:`SceneBuilder` accumulates frames and builds the SignScene."""

from __future__ import annotations

import logging
import zlib
from collections import Counter
from dataclasses import asdict, replace

import cv2
import numpy as np
from scipy.optimize import linear_sum_assignment
from scipy.spatial import cKDTree

from signscene.errors import DataError
from signscene.fuse.config import FusionConfig
from signscene.fuse.extent import hidden_sides
from signscene.fuse.fitting import fit_plane_ransac, oriented_box_gravity
from signscene.fuse.predict import predict_boards, view_box
from signscene.fuse.tracks import SignObservation, SignTrack, StructureTrack, merge_duplicate_signs, merge_structure_fragments
from signscene.fuse.voxels import VoxelCounter, unpack_keys
from signscene.geometry import backproject_depth, transform_points, world_from_sign_frame
from signscene.instructions import StructureClass
from signscene.map.scene import PathVoxels, SceneSign, SceneStructure, SignScene, SignView
from signscene.types import Detection, Frame, Intrinsics

__all__ = ["SceneBuilder"]

log = logging.getLogger(__name__)

_BIG = 1e9


_EXTENT_PERCENTILE = 2.0
"""Board extents are taken between these percentiles of its points (robust to stray points)."""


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
        self._signs: list[SignTrack] = []
        self._structures: list[StructureTrack] = []
        self._paths = VoxelCounter(self.config.path_voxel_m)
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
        tracked_signs: list[Detection] = (),  # type: ignore[assignment]
    ) -> None:
        """Fuse one frame's observations.

        Args:
            frame: the frame (pose, intrinsics, and depth if ``depth`` is not given).
            signs: sign detections with masks (or boxes) at the RGB resolution.
            structures: structure detections, label = structure class.
            path_mask: (H, W) bool traversable pixels at the RGB resolution.
            depth: (H, W) float32 metres at the RGB resolution from a depth estimator; when
                None, the frame's own (possibly lower-resolution) depth is used.
            tracked_signs: boards predicted from the pose (:meth:`predict_signs`) instead of
                detected; they add views (and counts) but neither confirm nor move a sign.
        """
        self.frames += 1
        depth_m, k = self._depth_for(frame, depth)
        if depth_m is None:
            self.skipped["frame_no_depth"] += 1
            return
        scale = (depth_m.shape[1] / frame.intrinsics.width, depth_m.shape[0] / frame.intrinsics.height)
        observations = [o for o in (self._sign_observation(frame, d, depth_m, k, scale) for d in signs) if o is not None]
        for det in tracked_signs:
            obs = self._sign_observation(frame, det, depth_m, k, scale)
            if obs is not None:
                obs.tracked = True
                observations.append(obs)
        self._associate_signs(observations)
        for det in sorted(structures, key=lambda d: (d.label, d.box_xyxy)):
            self._add_structure(frame, det, depth_m, k, scale)
        if path_mask is not None:
            self._add_paths(frame, path_mask, depth_m, k)

    def view_frame_ids(self) -> set[int]:
        """Recording numbers of the frames among some sign's best views so far (what parsing
        reads; a stream can drop every other frame)."""
        return {view.frame_index for track in self._signs for view, _ in track.views}

    def predict_signs(self, frame: Frame, depth: np.ndarray | None = None) -> list[Detection]:
        """The fused boards that ``frame`` sees, projected from its pose (no detector call).

        A board is predicted when the sign detector has confirmed it
        (``sign_min_observations``), its face is toward the camera within
        ``sign_max_view_angle_deg`` and ``max_depth_m`` (where a detected board would be
        observed too), its whole rectangle projects inside the image, and at least
        ``track_min_depth_agreement`` of the valid depth inside it lies on its plane (within
        3 % of the depth, at least 0.1 m): a person or a pillar in front of it hides it.
        Each prediction is a :class:`~signscene.types.Detection` with backend
        ``"tracked"`` and the projected rectangle as its mask and box
        (:func:`~signscene.fuse.predict.predict_boards`); pass them to :meth:`add` as
        ``tracked_signs``.
        """
        cfg = self.config
        depth_m, k_depth = self._depth_for(frame, depth)
        if depth_m is None:
            return []
        return predict_boards(
            self._signs, frame, depth_m, k_depth, min_observations=cfg.sign_min_observations, max_depth_m=cfg.max_depth_m,
            max_view_angle_deg=cfg.sign_max_view_angle_deg, min_points=cfg.sign_min_points,
            min_depth_agreement=cfg.track_min_depth_agreement,
        )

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
    ) -> SignObservation | None:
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
        # Where the mask stops at a pillar, a person or the image border, not at the board's edge.
        hidden = hidden_sides(mask, depth, k, np.linalg.inv(world_from_sign) @ frame.world_from_camera, lo, hi)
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
        return SignObservation(
            center=center_w, normal=normal_w, size=size, view=view, crop=crop, text=det.text, truncated=truncated,
            hidden=hidden, world_from_camera=frame.world_from_camera, intrinsics=frame.intrinsics,
        )

    def _associate_signs(self, observations: list[SignObservation]) -> None:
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
                track = SignTrack(id=len(self._signs) + 1, count=0, center=obs.center, normal=obs.normal, size=obs.size)
                track.absorb(obs, cfg.max_views, keep)
                self._signs.append(track)

    @staticmethod
    def _board_view(track: SignTrack, view: SignView) -> SignView:
        """The view with the fused board's box where its own box is not the whole board's."""
        camera = track.reproject.get((view.frame_index, view.box_xyxy))
        if camera is None:
            return view
        world_from_camera, k, hidden = camera
        box = view_box(view.box_xyxy, hidden, track.center, track.normal, track.size, world_from_camera, k)
        return replace(view, box_xyxy=box)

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
            best = StructureTrack(
                id=self._next_structure_id[cls], cls=cls, voxels=VoxelCounter(cfg.structure_voxel_m), scores=[]
            )
            self._structures.append(best)
        best.voxels.add(world)
        best.scores.append(float(det.score))
        if det.level_change:
            best.levels[det.level_change] += 1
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

    def build(self) -> SignScene:
        """The SignScene of everything added so far (the builder can keep going)."""
        cfg = self.config
        signs = []
        skipped = Counter(self.skipped)
        tracks = []
        for t in merge_duplicate_signs(
            self._signs, merge_radius_m=cfg.sign_merge_radius_m, merge_angle_deg=cfg.sign_merge_angle_deg,
            max_views=cfg.max_views,
        ):
            if t.detected >= cfg.sign_min_observations:
                tracks.append(t)
            else:
                skipped["sign_too_few_observations"] += 1
        for new_id, t in enumerate(tracks, start=1):
            views = tuple(self._board_view(t, v) for v, _ in t.views)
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
        fused = merge_structure_fragments(self._structures, voxel_m=cfg.structure_voxel_m)
        for t in sorted(fused, key=lambda s: (s.cls.value, s.id)):
            pts = t.points()
            if len(pts) < 3:
                continue
            center, size, yaw = oriented_box_gravity(pts)
            structures.append(
                SceneStructure(
                    id=t.id, cls=t.cls, center=center, size=size, yaw=yaw,
                    score=float(np.mean(t.scores)), observations=len(t.scores), points=pts,
                    level_change=t.level_change(),
                )
            )
        keep = self._paths.supported(cfg.path_min_hits)
        paths = PathVoxels(
            voxel_m=cfg.path_voxel_m,
            keys=unpack_keys(self._paths.packed[keep]).astype(np.int32),
            hits=self._paths.hits[keep].astype(np.int32),
        )
        provenance = {
            "frames": self.frames,
            "backends": dict(self.backends),
            "fusion": asdict(cfg),
            "skipped": dict(sorted(skipped.items())),
        }
        return SignScene(signs=tuple(signs), structures=tuple(structures), paths=paths, provenance=provenance)
