"""Per-frame observations and the sign and structure tracks they build, with the merging of
duplicate sign tracks and of structure fragments when the scene is built."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.spatial import cKDTree

from signscene.fuse.extent import NO_SIDE_HIDDEN, SignExtent, fused_extent
from signscene.fuse.fitting import oriented_box_gravity
from signscene.fuse.voxels import VoxelCounter
from signscene.instructions import StructureClass
from signscene.map.scene import SignView
from signscene.types import Intrinsics

ViewKey = tuple[int, tuple[float, float, float, float]]
"""A kept view's frame index and detection box."""


@dataclass(slots=True, kw_only=True)
class SignObservation:
    center: np.ndarray
    normal: np.ndarray
    size: np.ndarray
    view: SignView
    crop: np.ndarray
    text: str
    truncated: bool
    tracked: bool = False
    """Predicted from the track's pose, not found by the detector (keyframe tracking)."""
    hidden: tuple[bool, bool, bool, bool] = NO_SIDE_HIDDEN
    """Sides of the mask that stop at an occluder or the image border, not at the board's
    edge (:func:`~signscene.fuse.extent.hidden_sides`)."""
    world_from_camera: np.ndarray | None = None
    intrinsics: Intrinsics | None = None
    """The frame's camera, to project the fused board into the view (:attr:`SignTrack.reproject`)."""


@dataclass(slots=True, kw_only=True)
class SignTrack:
    id: int
    count: int
    center: np.ndarray
    normal: np.ndarray
    size: np.ndarray
    full_count: int = 0
    detected: int = 0
    """Observations the sign detector made (``count`` less the tracked ones)."""
    views: list[tuple[SignView, np.ndarray]] = field(default_factory=list)
    texts: Counter[str] = field(default_factory=Counter)
    extents: list[SignExtent] = field(default_factory=list)
    """The edges of the observations that make its geometry; ``size`` and the centre's place
    in the board plane come from them (:func:`~signscene.fuse.extent.fused_extent`)."""
    reproject: dict[ViewKey, tuple[np.ndarray, Intrinsics, tuple[bool, bool, bool, bool]]] = field(default_factory=dict)
    """Kept views whose box is not the whole board's (a predicted view, a mask with a hidden
    side): their camera and hidden sides, so the built scene gives them the fused board's box
    (:func:`~signscene.fuse.predict.view_box`)."""

    def absorb(self, obs: SignObservation, max_views: int, keep_view: bool) -> None:
        # A board cut by the image border biases centre and size: such observations only
        # count, unless the track has seen nothing better yet. A tracked board's mask is the
        # track's own prediction: its extent would only echo the track's size and pull its
        # centre, so it adds a view (and a count), not geometry.
        self.count += 1
        if not obs.tracked:
            self.detected += 1
            self._update_geometry(obs)
        keep_view = keep_view and not obs.truncated
        if obs.text:
            self.texts[obs.text] += 1
        if keep_view:
            self.views.append((obs.view, obs.crop))
            self.views.sort(key=lambda vc: (-vc[0].rank_score, vc[0].frame_index))
            del self.views[max_views:]
            if (obs.tracked or any(obs.hidden)) and obs.world_from_camera is not None and obs.intrinsics is not None:
                sides = (True, True, True, True) if obs.tracked else obs.hidden
                self.reproject[(obs.view.frame_index, obs.view.box_xyxy)] = (obs.world_from_camera, obs.intrinsics, sides)
            self.prune_reproject()

    def prune_reproject(self) -> None:
        """Forget the cameras of views no longer kept."""
        kept = {(v.frame_index, v.box_xyxy) for v, _ in self.views}
        for key in [key for key in self.reproject if key not in kept]:
            del self.reproject[key]

    def _update_geometry(self, obs: SignObservation) -> None:
        if not obs.truncated or self.full_count == 0:
            if not obs.truncated and self.full_count == 0:
                self.center, self.normal, self.size = obs.center, obs.normal, obs.size
                self.extents = []
            else:
                n_geom = self.full_count if not obs.truncated else self.detected - 1
                w = 1.0 / (n_geom + 1)
                self.center = self.center + (obs.center - self.center) * w
                normal = self.normal + (obs.normal - self.normal) * w
                self.normal = normal / np.linalg.norm(normal)
                self.size = self.size + (obs.size - self.size) * w
            if not obs.truncated:
                self.full_count += 1
            self.extents.append(SignExtent.of(obs.center, obs.normal, obs.size, obs.hidden))
            self.fit_extent()

    def fit_extent(self) -> None:
        """Size and in-plane centre from the observations' edges: a side hidden behind a pillar
        in one view counts only where another view saw it, so the board is not shrunk to its
        visible part (the running means above would average the hidden views in)."""
        fused = fused_extent(self.center, self.normal, self.extents)
        if fused is not None:
            self.center, self.size = fused


@dataclass(slots=True, kw_only=True)
class StructureTrack:
    id: int
    cls: StructureClass
    voxels: VoxelCounter
    scores: list[float]
    levels: Counter[int] = field(default_factory=Counter)
    tree: cKDTree | None = None

    def level_change(self) -> int:
        """Majority of the observations' level changes (+1 up, -1 down); 0 when unknown or tied."""
        up, down = self.levels[1], self.levels[-1]
        return 0 if up == down else (1 if up > down else -1)

    def points(self) -> np.ndarray:
        return self.voxels.centers()



def merge_duplicate_signs(
    tracks: list[SignTrack], *, merge_radius_m: float, merge_angle_deg: float, max_views: int
) -> list[SignTrack]:
    """Sign tracks with duplicates joined, in id order (copies; the given tracks are unchanged).

    A track within ``merge_radius_m`` and ``merge_angle_deg`` of one seen more often is folded
    into (a copy of) that one, so building again after more frames starts from the tracks
    as they were.
    """
    merged: list[SignTrack] = []
    for t in sorted(tracks, key=lambda t: -t.count):
        for m in merged:
            angle = float(np.degrees(np.arccos(np.clip(t.normal @ m.normal, -1.0, 1.0))))
            if np.linalg.norm(t.center - m.center) <= merge_radius_m and angle <= merge_angle_deg:
                total = m.count + t.count
                m.center = (m.center * m.count + t.center * t.count) / total
                nrm = m.normal * m.count + t.normal * t.count
                m.normal = nrm / np.linalg.norm(nrm)
                m.size = (m.size * m.count + t.size * t.count) / total
                m.count = total
                m.full_count += t.full_count
                m.detected += t.detected
                m.texts.update(t.texts)
                m.extents = m.extents + t.extents
                m.fit_extent()
                m.views = sorted(m.views + t.views, key=lambda vc: (-vc[0].rank_score, vc[0].frame_index))[:max_views]
                m.reproject = {**m.reproject, **t.reproject}
                m.prune_reproject()
                break
        else:
            merged.append(replace(t, views=list(t.views), texts=Counter(t.texts), extents=list(t.extents), reproject=dict(t.reproject)))
    return sorted(merged, key=lambda t: t.id)


def merge_structure_fragments(structures: list[StructureTrack], *, voxel_m: float) -> list[StructureTrack]:
    """Tracks with fragments of one structure joined (copies; the given tracks are unchanged).

    A structure first seen in part (the foot of an escalator, one lift door) can start a
    track that later views, gated on the other track's points, never join. Two tracks of
    one class are one structure when their points touch (within two voxels) and their
    union is no wider than the wider of them (plus a voxel): pieces along its length. Two
    escalators side by side touch too, but their union is twice as wide, so they stay two.
    ``voxel_m`` is the voxel size of the structures' points.
    """
    touch_m = 2.0 * voxel_m
    merged: list[StructureTrack] = []
    for t in sorted(structures, key=lambda s: (-len(s.scores), s.cls.value, s.id)):
        pts = t.points()
        for m in merged:
            if m.cls is not t.cls or len(pts) < 3:
                continue
            mine = m.points()
            if len(mine) < 3 or cKDTree(mine).query(pts, k=1)[0].min() > touch_m:
                continue
            width = max(oriented_box_gravity(mine)[1][1], oriented_box_gravity(pts)[1][1])
            if oriented_box_gravity(np.vstack([mine, pts]))[1][1] > width + voxel_m:
                continue
            m.voxels.merge(t.voxels)
            m.scores = m.scores + t.scores
            m.levels = m.levels + t.levels
            break
        else:
            copy = VoxelCounter(t.voxels.voxel_m)
            copy.merge(t.voxels)
            merged.append(StructureTrack(id=t.id, cls=t.cls, voxels=copy, scores=list(t.scores), levels=Counter(t.levels)))
    return merged
