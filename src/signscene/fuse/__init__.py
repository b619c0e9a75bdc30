"""Fusion of per-frame observations into the SignScene (paper section 3.3).

This is the only stateful stage. Feed frames with their detections to a
:class:`SceneBuilder` and call :meth:`SceneBuilder.build`:

* **signs**: 3D points from mask + depth, a robust plane fit for the normal (oriented toward
  the camera), the board's extent in its plane; detections are associated with sign
  instances per frame by the Hungarian algorithm on centroid distance and normal angle, and
  fused with count-weighted running means; the board's extent side by side, each side from
  the views whose mask reached it rather than stopping at a pillar, a person or the image
  border (:mod:`~signscene.fuse.extent`). Views within ``tau_dist_m`` and ``tau_angle_deg``
  are kept, ranked by how frontal and how large the board is; a view that did not show the
  whole board gets the fused board's box on its hidden sides.
* **structures**: 3D segments matched to map objects per frame (Hungarian, gated by the
  distance to the object's fused points, same class only); fused voxelised points; a
  gravity-aligned oriented box (yaw from the top-down minimum-area rectangle); confidence is
  the mean detection score.
* **paths**: path pixels with depth into a voxel grid with hit counts; memory is bounded by
  the number of voxels, not the number of frames. Voxels without enough hits in their
  neighbourhood are dropped as outliers.

Per-detection and per-frame problems (no depth, empty mask, too few points, grazing view)
are counted in ``provenance["skipped"]``, never raised.

Modules: :mod:`~signscene.fuse.config` (:class:`FusionConfig`), :mod:`~signscene.fuse.fitting`
(board plane, gravity-aligned box), :mod:`~signscene.fuse.voxels` (sparse voxel hit counts),
:mod:`~signscene.fuse.tracks` (sign and structure tracks, merging duplicates and fragments),
:mod:`~signscene.fuse.extent` (a board's hidden sides and its extent from the sides seen),
:mod:`~signscene.fuse.keyframes` (:class:`KeyframeConfig`: which frames of a stream get the full
perception pass; the others track the fused boards), :mod:`~signscene.fuse.predict` (the fused
boards a frame between keyframes sees, projected from its pose) and :mod:`~signscene.fuse.builder`
(:class:`SceneBuilder`).
"""

from typing import TYPE_CHECKING

from signscene.fuse.config import FusionConfig
from signscene.fuse.keyframes import KeyframeConfig, KeyframeSelector
from signscene.lazy import lazy_attributes

if TYPE_CHECKING:
    from signscene.fuse.builder import SceneBuilder
    from signscene.fuse.fitting import fit_plane_ransac, oriented_box_gravity

# Imported on first use: the builder pulls in scipy and the map, and the configs above are read
# by code (the CLI's flags among it) that never fuses.
_LAZY = {
    "SceneBuilder": "signscene.fuse.builder",
    "fit_plane_ransac": "signscene.fuse.fitting",
    "oriented_box_gravity": "signscene.fuse.fitting",
}

__all__ = ["FusionConfig", "KeyframeConfig", "KeyframeSelector", "SceneBuilder", "fit_plane_ransac", "oriented_box_gravity"]


__getattr__ = lazy_attributes(__name__, _LAZY)
