"""The parameters of fusion: :class:`FusionConfig`."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["FusionConfig"]


@dataclass(frozen=True, slots=True, kw_only=True)
class FusionConfig:
    """Fusion parameters.

    Attributes:
        sign_merge_radius_m: detections closer than this to a sign instance may join it.
        sign_merge_angle_deg: ... and whose normal is within this angle of the instance's.
        sign_min_points: fewer valid depth points on a board and the detection is skipped.
        sign_max_view_angle_deg: observations more oblique than this are skipped (grazing).
        sign_min_observations: signs the sign detector found in fewer frames are left out of
            the built scene and counted in ``skipped["sign_too_few_observations"]`` (one-off
            detector false positives; a real sign passed by is seen in several frames).
            Tracked observations (predicted between keyframes) do not count here.
        track_min_depth_agreement: a board predicted into a frame between keyframes is
            observed only if at least this fraction of the depth inside it lies on its
            plane (people and pillars in front of it are occlusions, not observations).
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
    track_min_depth_agreement: float = 0.6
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
