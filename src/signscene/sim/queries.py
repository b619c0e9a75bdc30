"""Where a simulated recording's query is asked, and what it asks.

One option point per branch of the junction (:func:`option_points`: a floor point a few
metres into a path, or the foot of a structure); the view near the hub that sees the most of
them (:func:`query_view`), and which of them a frame sees unoccluded with valid depth
(:func:`visible_options`); the signs a frame reads (:func:`readable_signs`: face seen within
``READABLE_MAX_ANGLE_DEG`` of head-on, large enough); and the query's lettered options and
truths (:func:`make_query`), whose destinations come only from signs the recording reads.
:func:`~signscene.sim.record.record_scenario` and the navigation recorder
(:mod:`signscene.sim.nav.record`) share them.
"""

from __future__ import annotations

import string

import numpy as np
from shapely.geometry import LineString, Point

from signscene.geometry import invert, project_points, transform_points
from signscene.io.annotations import QueryTruth
from signscene.sim.instances import InstanceKind, decode_instance
from signscene.sim.render import Renderer
from signscene.sim.trajectory import look_along
from signscene.sim.world import BranchKind, World
from signscene.types import Intrinsics

__all__ = [
    "QUERY_VIEW_HEIGHT_M", "READABLE_MAX_ANGLE_DEG", "READABLE_MIN_AREA", "READABLE_MIN_FRAMES",
    "option_points", "visible_options", "query_view", "readable_signs", "make_query",
]

QUERY_VIEW_HEIGHT_M = 1.5
"""Camera height of the query view searched by :func:`query_view`, metres."""
READABLE_MAX_ANGLE_DEG = 60.0
"""A sign's face counts as read in a frame seen within this angle of head-on ..."""
READABLE_MIN_AREA = 0.004
"""... covering at least this fraction of the image (about 1200 pixels at 640x480) ..."""
READABLE_MIN_FRAMES = 2
"""... in at least this many frames. Queries ask only for places on signs read so."""


def option_points(world: World, *, depth_m: float) -> dict[int, np.ndarray]:
    """One 3D floor point per branch: ``depth_m`` past a path's entry, or a structure's foot."""
    points = {}
    for b in world.branches:
        if b.kind is BranchKind.STRUCTURE:
            points[b.id] = np.array(b.entry_point, dtype=np.float64)
            continue
        line = LineString(b.centreline_xy)
        s = min(line.project(Point(b.entry_point[:2])) + depth_m, line.length)
        at = line.interpolate(s)
        xy = (at.x, at.y)
        points[b.id] = np.array([xy[0], xy[1], 0.0])
    return points


def visible_options(
    depth: np.ndarray, pose: np.ndarray, k: Intrinsics, points: dict[int, np.ndarray], margin: float = 0.04
) -> dict[int, tuple[float, float]]:
    """Image points of the option points seen unoccluded, ``margin`` (fraction of the width) from the border."""
    margin = margin * k.width
    out = {}
    for bid, p in points.items():
        cam = transform_points(invert(pose), p[None])
        uv, front = project_points(cam, k)
        u, v = uv[0]
        if not front[0] or not (margin <= u <= k.width - 1 - margin and margin <= v <= k.height - 1 - margin):
            continue
        ui, vi = int(round(u)), int(round(v))
        d = float(depth[vi, ui])
        if d <= 0 or abs(d - cam[0, 2]) > 0.15 * cam[0, 2]:
            continue  # occluded, or no valid depth there
        out[bid] = (round(float(u), 2), round(float(v), 2))
    return out


def query_view(world: World, renderer: Renderer, k: Intrinsics, points: dict[int, np.ndarray], height_m: float) -> np.ndarray:
    """The pose near the junction hub that sees the most option points (then the widest spread).

    Searched on low-resolution renders: positions on rings around the hub, headings toward
    the option points' centroid and around it, the camera pitched slightly down.
    """
    small = k.scaled(max(16, k.width // 4), max(16, k.height // 4))
    hub = np.zeros(2)
    target = np.mean([p[:2] for p in points.values()], axis=0)
    free = world.walkable.buffer(-0.5)
    best_key: tuple[int, float] | None = None
    best_pose = None
    for r in (0.0, 2.0, 4.0, 6.0, 8.0, 10.0):
        for a in np.linspace(0, 2 * np.pi, 8, endpoint=False) if r else [0.0]:
            xy = hub + r * np.array([np.cos(a), np.sin(a)])
            if free.is_empty or not free.contains(Point(*xy)):
                continue
            toward = float(np.arctan2(*(target - xy)[::-1])) if np.linalg.norm(target - xy) > 0.5 else float(a + np.pi)
            for dyaw in np.radians([-45, -20, 0, 20, 45, 180]):
                pose = look_along(np.array([xy[0], xy[1], height_m]), toward + dyaw, np.radians(-14), 0.0)
                res = renderer.render(small, pose)
                vis = visible_options(res.depth, pose, small, points)
                key = (len(vis), float(np.ptp([u for u, _ in vis.values()])) if vis else 0.0)
                if best_key is None or key > best_key:
                    best_key, best_pose = key, pose
    assert best_pose is not None, "the hub itself is always a candidate position"
    return best_pose


def readable_signs(world: World, ids: np.ndarray, world_from_camera: np.ndarray, image_area: int) -> list[int]:
    """Signs whose face this frame sees well enough to read (see ``READABLE_*``)."""
    out = []
    eye = world_from_camera[:3, 3]
    cos_max = np.cos(np.deg2rad(READABLE_MAX_ANGLE_DEG))
    values, counts = np.unique(ids, return_counts=True)
    for iid, count in zip(values.tolist(), counts.tolist(), strict=True):
        if not iid or count < READABLE_MIN_AREA * image_area:
            continue
        ref = decode_instance(int(iid))
        if ref.kind is not InstanceKind.SIGN or ref.object_id is None:
            continue
        board = world.signs[ref.object_id]
        to_eye = eye - board.centre
        if board.face_normal @ to_eye >= cos_max * np.linalg.norm(to_eye):
            out.append(ref.object_id)
    return out


def make_query(
    world: World, best: tuple[int, int, dict[int, tuple[float, float]]] | None, max_options: int,
    readable: set[int] | None = None,
) -> tuple[list[QueryTruth], dict[str, int], int | None]:
    """The query's options and truths; destinations only from ``readable`` signs (None: all).

    The paper's queries target a location on one of the *visible* signs: a sign the recording
    passes only from behind or far away cannot be read, by any method, from its frames.
    """
    if best is None or len(best[2]) < 2:
        return [], {}, None
    frame, _, visible = best
    # Keep the branches that signs send people to first, then the others, up to max_options.
    named = {r.branch_id for s in world.signs for r in s.rows if r.branch_id is not None}
    chosen = sorted(visible, key=lambda b: (b not in named, b))[:max_options]
    chosen.sort(key=lambda b: visible[b][0])  # letters left to right in the image
    option_branches = {string.ascii_uppercase[i]: b for i, b in enumerate(chosen)}
    letter_of = {b: l for l, b in option_branches.items()}
    queries = []
    seen: set[str] = set()
    for sign in world.signs:
        if readable is not None and sign.id not in readable:
            continue
        for row in sign.rows:
            if row.branch_id is None or row.branch_id not in letter_of or row.location in seen:
                continue
            seen.add(row.location)
            queries.append(QueryTruth(destination=row.location, answer=letter_of[row.branch_id], sign_id=sign.id,
                                      instruction=row.instruction.value, branch_id=row.branch_id))
    return queries, option_branches, frame
