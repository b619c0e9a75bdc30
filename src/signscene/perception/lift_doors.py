"""Lift doors from depth and appearance: door-sized, centre-opening leaves in a wall, no learned weights.

A lift's landing doors stand only a few centimetres proud of their wall, inside the range noise
of a phone's LiDAR beyond a few metres, so depth alone cannot find them; what depth does give is
the wall and its scale. :class:`LiftDoorFinder` therefore

1. finds the frame's walls: depth points on vertical surfaces (normal within 15 degrees of
   horizontal), grouped by a Hough vote over their horizontal normal and offset;
2. rectifies each wall into a metric *facade* image (``cell_m`` per pixel, along the wall by
   height above the floor), sampling the RGB where the depth confirms the wall is what the
   camera sees there (not a person or a pillar in front of it);
3. looks in each facade for what a lift's landing door is: two vertical edges 0.8-1.4 m apart
   (``door_width_m``) running from the floor to a door head 1.9-2.4 m up (``head_m``), joined
   by a horizontal edge at that head, with a third vertical edge, the meeting line of the two
   centre-opening leaves, near their middle; and the side edges end at the head (a wall
   panel's joints, or a corner, run on up the wall).

Adjacent doors of one wall (a lift bank) become one detection. A single-leaf door, a glass
door or a door seen from more than ``max_range_m`` away is not reported. Nothing here reads
annotations or simulator state.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from signscene.errors import ConfigError
from signscene.geometry import invert
from signscene.perception.base import seen_pixels
from signscene.perception.depth_geometry import DepthCloud
from signscene.types import Frame

__all__ = ["LiftDoor", "LiftDoorFinder"]


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class LiftDoor:
    """One lift door (or a bank of adjacent doors) found on a wall.

    Attributes:
        corners_world: (4, 3) the door opening's corners, world frame: bottom-left,
            bottom-right, top-right, top-left as seen from the camera.
        width_m: the opening's width along the wall (all doors of a bank together).
        head_m: height of the door head above the floor.
        doors: number of doors.
        score: evidence in [0, 1] (edge continuity of sides, head and meeting line).
    """

    corners_world: np.ndarray
    width_m: float
    head_m: float
    doors: int
    score: float


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class _Wall:
    normal: np.ndarray  # (2,) unit horizontal normal, toward the camera
    along: np.ndarray  # (2,) unit direction along the wall
    offset: float  # normal . xy of the wall's points
    s_range: tuple[float, float]  # extent of its points along ``along``


class LiftDoorFinder:
    """Lift doors in one frame (see the module docstring).

    Args:
        cell_m: facade pixel size, metres.
        door_width_m: (narrowest, widest) door opening of one lift, metres.
        head_m: (lowest, highest) door head above the floor, metres.
        max_range_m: walls farther than this from the camera are not searched (edges of a
            door's frame and leaves blur together).
        min_wall_points: a wall needs at least this many vertical depth points.
        edge_contrast: an edge is a grey-level step of at least this (0-255) between the
            facade pixels either side of it.
        min_side_cover: a door side's edge runs along at least this fraction of the door height.
        min_seam_cover: ... the leaves' meeting line along at least this fraction.
        min_head_cover: ... the head along at least this fraction of the door width.
        max_above_cover: a side edge that goes on above the head over more than this fraction
            of the next 0.25 m is a joint or corner of the wall, not a door side.
        max_walls: at most this many walls (the best supported) are searched per frame.
    """

    def __init__(
        self,
        *,
        cell_m: float = 0.02,
        door_width_m: tuple[float, float] = (0.8, 1.4),
        head_m: tuple[float, float] = (1.9, 2.4),
        max_range_m: float = 12.0,
        min_wall_points: int = 150,
        edge_contrast: float = 10.0,
        min_side_cover: float = 0.6,
        min_seam_cover: float = 0.5,
        min_head_cover: float = 0.6,
        max_above_cover: float = 0.35,
        max_walls: int = 4,
    ) -> None:
        if not 0 < door_width_m[0] < door_width_m[1]:
            raise ConfigError(f"door_width_m must be (narrowest, widest), got {door_width_m}")
        if not 0 < head_m[0] < head_m[1]:
            raise ConfigError(f"head_m must be (lowest, highest), got {head_m}")
        for option, value in (("cell_m", cell_m), ("max_range_m", max_range_m), ("edge_contrast", edge_contrast)):
            if not value > 0:
                raise ConfigError(f"{option} must be positive, got {value}")
        for option, value in (("min_side_cover", min_side_cover), ("min_seam_cover", min_seam_cover),
                              ("min_head_cover", min_head_cover), ("max_above_cover", max_above_cover)):
            if not 0 <= value <= 1:
                raise ConfigError(f"{option} must be in [0, 1], got {value}")
        self.cell_m = float(cell_m)
        self.door_width_m = (float(door_width_m[0]), float(door_width_m[1]))
        self.head_m = (float(head_m[0]), float(head_m[1]))
        self.max_range_m = float(max_range_m)
        self.min_wall_points = int(min_wall_points)
        self.edge_contrast = float(edge_contrast)
        self.min_side_cover = float(min_side_cover)
        self.min_seam_cover = float(min_seam_cover)
        self.min_head_cover = float(min_head_cover)
        self.max_above_cover = float(max_above_cover)
        self.max_walls = int(max_walls)

    def find(self, frame: Frame, cloud: DepthCloud, floor_m: float) -> list[LiftDoor]:
        """The lift doors seen in ``frame``, whose depth ``cloud`` has its floor at world z ``floor_m``."""
        walls = self._walls(cloud, floor_m)
        if not walls:
            return []
        gray = cv2.cvtColor(np.ascontiguousarray(frame.rgb), cv2.COLOR_RGB2GRAY).astype(np.float32)
        out = []
        for wall in walls:
            out.extend(self._doors(frame, gray, wall, floor_m))
        return out

    # --- walls ----------------------------------------------------------------------------

    def _walls(self, cloud: DepthCloud, floor_m: float) -> list[_Wall]:
        p = cloud.points
        du = np.zeros_like(p)
        dv = np.zeros_like(p)
        du[:, 1:-1] = p[:, 2:] - p[:, :-2]
        dv[1:-1] = p[2:] - p[:-2]
        n = np.empty_like(p)
        n[..., 0] = du[..., 1] * dv[..., 2] - du[..., 2] * dv[..., 1]
        n[..., 1] = du[..., 2] * dv[..., 0] - du[..., 0] * dv[..., 2]
        n[..., 2] = du[..., 0] * dv[..., 1] - du[..., 1] * dv[..., 0]
        length = np.sqrt(n[..., 0] ** 2 + n[..., 1] ** 2 + n[..., 2] ** 2)
        height = p[..., 2] - floor_m
        with np.errstate(invalid="ignore", divide="ignore"):
            nz = np.abs(n[..., 2]) / length
        pick = cloud.valid & (length > 1e-9) & (nz < np.sin(np.radians(15.0))) & (cloud.range_m <= self.max_range_m)
        pick &= (height > 0.2) & (height < 2.3)
        if int(pick.sum()) < self.min_wall_points:
            return []
        xy = p[pick][:, :2].astype(np.float64)
        nh = n[pick][:, :2].astype(np.float64)
        nh /= np.maximum(np.linalg.norm(nh, axis=1, keepdims=True), 1e-12)
        # Oriented toward the camera.
        flip = np.einsum("ij,ij->i", nh, cloud.camera[None, :2] - xy) < 0
        nh[flip] *= -1
        angle = np.arctan2(nh[:, 1], nh[:, 0])
        offset = np.einsum("ij,ij->i", nh, xy)
        a_bins, r_bin = 90, 0.1
        ai = np.floor((angle + np.pi) / (2 * np.pi) * a_bins).astype(np.int64) % a_bins
        r0 = float(offset.min())
        ri = np.floor((offset - r0) / r_bin).astype(np.int64)
        r_bins = int(ri.max()) + 1
        votes = np.bincount(ai * r_bins + ri, minlength=a_bins * r_bins).reshape(a_bins, r_bins).astype(np.float32)
        # Peaks: local maxima (angle wraps around) with enough support.
        padded = np.concatenate([votes[-1:], votes, votes[:1]], axis=0)
        local_max = cv2.dilate(padded, np.ones((3, 3), np.uint8))[1:-1]
        peaks = np.argwhere((votes >= local_max) & (votes >= self.min_wall_points / 3))
        peaks = sorted(peaks.tolist(), key=lambda ar: -votes[ar[0], ar[1]])
        walls: list[_Wall] = []
        for a, r in peaks:
            centre_angle = (a + 0.5) / a_bins * 2 * np.pi - np.pi
            centre_offset = r0 + (r + 0.5) * r_bin
            d_angle = np.abs((angle - centre_angle + np.pi) % (2 * np.pi) - np.pi)
            member = (d_angle < np.radians(8.0)) & (np.abs(offset - centre_offset) < 1.5 * r_bin)
            if int(member.sum()) < self.min_wall_points:
                continue
            pts = xy[member]
            mean = pts.mean(axis=0)
            _, vectors = np.linalg.eigh((pts - mean).T @ (pts - mean))
            along = vectors[:, 1]
            normal = np.array([-along[1], along[0]])
            if normal @ (cloud.camera[:2] - mean) < 0:
                normal = -normal
            wall_offset = float(normal @ mean)
            if any(abs(w.offset - wall_offset) < 0.2 and w.normal @ normal > np.cos(np.radians(10.0)) for w in walls):
                continue
            s = pts @ along
            walls.append(_Wall(normal=normal, along=along, offset=wall_offset,
                               s_range=(float(np.percentile(s, 1)), float(np.percentile(s, 99)))))
            if len(walls) >= self.max_walls:
                break
        return walls

    # --- doors on one wall ----------------------------------------------------------------

    def _facade(self, frame: Frame, gray: np.ndarray, wall: _Wall, floor_m: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(image, valid, s values): the wall's grey levels by (height row, along column)."""
        c = self.cell_m
        s = np.arange(wall.s_range[0], wall.s_range[1], c)
        z = np.arange(0.0, self.head_m[1] + 0.4, c)
        base = wall.offset * wall.normal
        ss, zz = np.meshgrid(s, z)
        world = np.stack([base[0] + ss * wall.along[0], base[1] + ss * wall.along[1], floor_m + zz], axis=-1)
        u, v, valid = seen_pixels(frame, world, slack_m=0.1)
        image = cv2.remap(gray, u.astype(np.float32), v.astype(np.float32), cv2.INTER_LINEAR,
                          borderMode=cv2.BORDER_REPLICATE)
        return image, valid, s

    def _doors(self, frame: Frame, gray: np.ndarray, wall: _Wall, floor_m: float) -> list[LiftDoor]:
        c = self.cell_m
        if (wall.s_range[1] - wall.s_range[0]) / c < int(self.door_width_m[0] / c) + 4:
            return []  # narrower than a door (a wall seen edge-on, a pillar): no facade to read
        image, valid, s = self._facade(frame, gray, wall, floor_m)
        vertical = _edges(image, valid, self.edge_contrast)  # across columns: vertical edges and lines
        horizontal = _edges(image.T, valid.T, self.edge_contrast).T
        # A slightly misfitted plane shifts an edge by a pixel.
        vertical = cv2.dilate(vertical.astype(np.uint8), np.ones((1, 3), np.uint8)).astype(bool)
        horizontal = cv2.dilate(horizontal.astype(np.uint8), np.ones((3, 1), np.uint8)).astype(bool)

        def row(metres: float) -> int:
            return int(round(metres / c))

        side_rows = slice(row(0.15), row(self.head_m[0] - 0.05))
        seen = valid[side_rows].mean(axis=0)
        # (An edge dilated from a seen neighbour may lie on an unseen pixel: at most 1.)
        side = np.where(seen > 0.5, np.minimum(vertical[side_rows].sum(axis=0) / np.maximum(valid[side_rows].sum(axis=0), 1), 1.0), 0.0)
        edges = [j for j in range(1, len(side) - 1)
                 if side[j] >= self.min_side_cover and side[j] >= side[j - 1] and side[j] >= side[j + 1]]
        found: list[tuple[float, int, int, int]] = []  # (score, left col, right col, head row)
        w_lo, w_hi = int(round(self.door_width_m[0] / c)), int(round(self.door_width_m[1] / c))
        h_lo, h_hi = row(self.head_m[0]), row(self.head_m[1])
        for i, j0 in enumerate(edges):
            for j1 in edges[i + 1:]:
                if j1 - j0 < w_lo:
                    continue
                if j1 - j0 > w_hi:
                    break
                inside = valid[row(0.15):h_lo, j0:j1 + 1]
                if inside.mean() < 0.7:
                    continue
                head_cover = horizontal[h_lo:h_hi + 1, j0:j1 + 1].mean(axis=1)
                head = int(np.argmax(head_cover))
                if head_cover[head] < self.min_head_cover:
                    continue
                head_row = h_lo + head
                mid, reach = (j0 + j1) // 2, max(1, int(round(0.08 / c)))
                seam = float(side[mid - reach:mid + reach + 1].max())
                if seam < self.min_seam_cover:
                    continue
                above = slice(head_row + row(0.12), head_row + row(0.37))
                above_cover = [float(vertical[above, j].mean()) if valid[above, j].mean() > 0.5 else 0.0 for j in (j0, j1)]
                if max(above_cover) > self.max_above_cover:
                    continue
                score = float(np.mean([side[j0], side[j1], seam, head_cover[head]]))
                found.append((score, j0, j1, head_row))
        # The best door of each overlapping group (a frame's and its leaves' edges pair several ways).
        doors: list[tuple[float, int, int, int]] = []
        for cand in sorted(found, key=lambda f: (-f[0], f[1])):
            if all(cand[2] < d[1] or cand[1] > d[2] for d in doors):
                doors.append(cand)
        doors.sort(key=lambda d: d[1])
        # Adjacent doors (a bank) within 0.8 m of each other become one.
        banks: list[list[tuple[float, int, int, int]]] = []
        for d in doors:
            if banks and d[1] - banks[-1][-1][2] <= int(round(0.8 / c)):
                banks[-1].append(d)
            else:
                banks.append([d])
        out = []
        for bank in banks:
            s0, s1 = float(s[bank[0][1]]), float(s[bank[-1][2]])
            head = float(np.mean([d[3] for d in bank])) * c
            base = wall.offset * wall.normal
            corners = [(s0, 0.0), (s1, 0.0), (s1, head), (s0, head)]
            pts = np.array([[base[0] + a * wall.along[0], base[1] + a * wall.along[1], floor_m + h] for a, h in corners])
            out.append(LiftDoor(corners_world=pts, width_m=round(s1 - s0, 4), head_m=round(head, 4), doors=len(bank),
                                score=round(float(np.mean([d[0] for d in bank])), 4)))
        return out

    @staticmethod
    def mask(frame: Frame, door: LiftDoor) -> np.ndarray:
        """(H, W) bool at the RGB resolution: the door opening as the camera sees it."""
        k = frame.intrinsics
        camera_from_world = invert(np.asarray(frame.world_from_camera, dtype=np.float64))
        cam = door.corners_world @ camera_from_world[:3, :3].T + camera_from_world[:3, 3]
        out = np.zeros((k.height, k.width), np.uint8)
        if np.any(cam[:, 2] <= 0.1):
            return out.astype(bool)
        uv = np.stack([k.fx * cam[:, 0] / cam[:, 2] + k.cx, k.fy * cam[:, 1] / cam[:, 2] + k.cy], axis=1)
        cv2.fillConvexPoly(out, np.round(uv).astype(np.int32), 1)
        return out.astype(bool)



def _edges(image: np.ndarray, valid: np.ndarray, contrast: float) -> np.ndarray:
    """(rows, cols) bool: a grey-level step across a pixel, or a thin line on it, along each row.

    Steps and lines are measured between the pixels 1 and 2 either side (a line one or two
    pixels wide, like the meeting line of two door leaves, has no step across it).
    """
    out = np.zeros(image.shape, bool)
    for d in (1, 2):
        before, at, after = image[:, : -2 * d], image[:, d:-d], image[:, 2 * d :]
        strength = np.maximum(np.abs(after - before), np.abs(2.0 * at - before - after))
        out[:, d:-d] |= (strength >= contrast) & valid[:, : -2 * d] & valid[:, 2 * d :]
    return out
