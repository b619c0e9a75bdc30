"""Where a simulated recording's query is asked, and what it asks.

One option point per branch of the junction (:func:`option_points`: a floor point a few
metres into a path, or the foot of a structure); the view near the hub that sees the most of
them (:func:`query_view`), and which of them a frame sees unoccluded with valid depth
(:func:`visible_options`); the signs a frame reads (:func:`readable_signs`: face seen within
``READABLE_MAX_ANGLE_DEG`` of head-on, large enough); and the query's lettered options and
truths (:func:`make_query`), whose destinations come only from signs the recording reads.
:func:`~signscene.sim.record.record_scenario` and the navigation recorder
(:mod:`signscene.sim.nav.record`) share them.

The paper's queries always have four options. Where a frame sees fewer branches,
:func:`query_options` fills the query up with *extra places* (:func:`extra_places`): floor
points of the junction's open floor (the hub, a plaza; outdoors also the lawn beside the
paths) that lie in no branch's corridor, at least ``EXTRA_MIN_GAP_M`` from every branch's
option point. A place is added when it is that far from every option already taken and seen at
least ``EXTRA_MIN_ANGLE_DEG`` away from each of them; among those, the one seen furthest from
its nearest option. Where that leaves a query short of four, closer places are allowed, down
to 7 degrees and 1.25 m apart (:data:`EXTRA_RELAXED`). The rule is geometric, from the world and the frame alone: it never looks
at which branch a query's answer is, and an extra place is never an answer. Option ids are a
branch id (``>= 0``) or, for an extra place, a negative id (its key in :func:`extra_places`).
"""

from __future__ import annotations

import math
import string
from collections.abc import Sequence

import numpy as np
from shapely.geometry import LineString, Point, Polygon
from shapely.ops import substring, unary_union

from signscene.geometry import invert, project_points, transform_points
from signscene.io.annotations import QueryTruth
from signscene.sim.instances import InstanceKind, decode_instance
from signscene.sim.render import Renderer
from signscene.sim.trajectory import look_along
from signscene.sim.world import BranchKind, World
from signscene.types import Intrinsics

__all__ = [
    "QUERY_VIEW_HEIGHT_M", "READABLE_MAX_ANGLE_DEG", "READABLE_MIN_AREA", "READABLE_MIN_FRAMES",
    "EXTRA_MIN_GAP_M", "EXTRA_MIN_ANGLE_DEG", "EXTRA_RELAXED", "EXTRA_GRID_M",
    "option_points", "extra_places", "visible_options", "branch_choice", "query_options", "query_view",
    "readable_signs", "make_query",
]

QUERY_VIEW_HEIGHT_M = 1.5
"""Camera height of the query view searched by :func:`query_view`, metres."""
READABLE_MAX_ANGLE_DEG = 60.0
"""A sign's face counts as read in a frame seen within this angle of head-on ..."""
READABLE_MIN_AREA = 0.004
"""... covering at least this fraction of the image (about 1200 pixels at 640x480) ..."""
READABLE_MIN_FRAMES = 2
"""... in at least this many frames. Queries ask only for places on signs read so."""
EXTRA_MIN_GAP_M = 2.0
"""An extra place lies at least this far (floor distance) from every other option."""
EXTRA_MIN_ANGLE_DEG = 15.0
"""... and is seen at least this far (angle between the viewing rays) from each of them."""
EXTRA_RELAXED = ((EXTRA_MIN_ANGLE_DEG, EXTRA_MIN_GAP_M), (10.0, 1.5), (7.0, 1.25))
"""(angle, gap) tried in turn until a query has its four options: a junction whose free floor
is seen only narrowly (a short plaza between two walls) gets places closer together rather
than fewer options. The first pair is (``EXTRA_MIN_ANGLE_DEG``, ``EXTRA_MIN_GAP_M``); the
last is the least any two options are apart (7 degrees is about 75 px at 640 px, 60 degrees
of view)."""
EXTRA_GRID_M = 0.75
"""Spacing of the floor grid that extra places are taken from."""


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


def _corridors(world: World) -> Polygon:
    """Floor that counts as one of the branches: each path's strip from 1 m before its entry on
    (0.25 m wider each side; outdoors, where the lawn beside a path is open, 1 m), each
    structure's footprint grown by 1 m and its foot's surroundings."""
    margin = 1.0 if world.outdoor else 0.25
    parts = []
    for b in world.branches:
        if b.kind is BranchKind.STRUCTURE:
            foot = Point(b.entry_point[:2]).buffer(max(1.5, b.width_m / 2))
            parts.append(foot if b.structure_id is None else
                         foot.union(world.structures[b.structure_id].box.footprint().buffer(1.0)))
            continue
        line = LineString(b.centreline_xy)
        start = max(0.0, line.project(Point(b.entry_point[:2])) - 1.0)
        parts.append(substring(line, start, line.length).buffer(b.width_m / 2 + margin, cap_style="flat"))
    return unary_union(parts)


def extra_places(world: World, points: dict[int, np.ndarray]) -> dict[int, np.ndarray]:
    """Candidate extra options: 3D floor points of the junction's open floor that are no branch.

    Points of an ``EXTRA_GRID_M`` grid around the hub, out to 3 m past the furthest option point
    in ``points`` (the branch option points), that stand on the walkable floor at least 0.6 m
    from its edge (outdoors: on the lawn or paving within 3 m of the paths), outside every
    branch's corridor and half a metre clear of every prop, and at least ``EXTRA_MIN_GAP_M`` from
    every point of ``points``. Keys are ``-1, -2, ...`` in grid order (rows of x, then y); values (3,) world.
    Deterministic in the world; nothing about the answers is used.
    """
    if not points:
        return {}
    reach = max(float(np.hypot(p[0], p[1])) for p in points.values()) + 3.0
    ground = world.floor.buffer(3.0) if world.outdoor else world.walkable.buffer(-0.6)
    blocked = _corridors(world)
    if world.props:
        blocked = blocked.union(unary_union([p.box.footprint().buffer(0.5) for p in world.props]))
    taken = np.array([p[:2] for p in points.values()])
    n = int(reach // EXTRA_GRID_M)
    out: dict[int, np.ndarray] = {}
    for i in range(-n, n + 1):
        for j in range(-n, n + 1):
            xy = np.array([i * EXTRA_GRID_M, j * EXTRA_GRID_M])
            if np.hypot(*xy) > reach or np.linalg.norm(taken - xy, axis=1).min() < EXTRA_MIN_GAP_M:
                continue
            at = Point(*xy)
            if ground.contains(at) and not blocked.contains(at):
                out[-1 - len(out)] = np.array([xy[0], xy[1], 0.0])
    return out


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


def branch_choice(world: World, visible: dict[int, tuple[float, float]], max_options: int) -> list[int]:
    """The visible branches a query letters: those the signs send people to first, then the
    others (lowest id first), at most ``max_options``; extra places (negative ids) are left out."""
    named = {r.branch_id for s in world.signs for r in s.rows if r.branch_id is not None}
    return sorted((b for b in visible if b >= 0), key=lambda b: (b not in named, b))[:max_options]


def _extra_choice(eye: np.ndarray, taken: Sequence[np.ndarray], places: dict[int, np.ndarray],
                  candidates: Sequence[int], count: int) -> list[int]:
    """Up to ``count`` of ``candidates`` (keys of ``places``) added to the options at ``taken``,
    seen from ``eye`` (see the module docstring for the rule), with the first of
    :data:`EXTRA_RELAXED` that gives ``count`` (else the one that gives the most)."""
    best: list[int] = []
    for angle_deg, gap_m in EXTRA_RELAXED:
        chosen = _extra_choice_at(eye, taken, places, candidates, count, angle_deg=angle_deg, gap_m=gap_m)
        if len(chosen) > len(best):
            best = chosen
        if len(best) >= count:
            break
    return best


def _extra_choice_at(eye: np.ndarray, taken: Sequence[np.ndarray], places: dict[int, np.ndarray],
                     candidates: Sequence[int], count: int, *, angle_deg: float, gap_m: float) -> list[int]:
    """:func:`_extra_choice` for one (angle, gap)."""
    def ray(p: np.ndarray) -> np.ndarray:
        d = p - eye
        return d / np.linalg.norm(d)

    rays = [ray(p) for p in taken]
    at = [np.asarray(p) for p in taken]
    min_angle = math.radians(angle_deg)
    chosen: list[int] = []
    while len(chosen) < count:
        best, best_angle = None, -1.0
        for c in candidates:
            p = places[c]
            if c in chosen or any(np.linalg.norm(p[:2] - q[:2]) < gap_m for q in at):
                continue
            r = ray(p)
            angle = min((math.acos(float(np.clip(r @ q, -1.0, 1.0))) for q in rays), default=math.pi)
            if angle >= min_angle and angle > best_angle:
                best, best_angle = c, angle
        if best is None:
            break
        chosen.append(best)
        rays.append(ray(places[best]))
        at.append(places[best])
    return chosen


def query_options(
    world: World, depth: np.ndarray, pose: np.ndarray, k: Intrinsics, points: dict[int, np.ndarray],
    places: dict[int, np.ndarray] | None, max_options: int,
) -> dict[int, tuple[float, float]]:
    """The options a frame can show: its visible branches (:func:`visible_options`) and, with
    ``places`` (:func:`extra_places`), extra places filling the query up to ``max_options``.

    Returns option id -> image point (the branches all visible ones, as :func:`make_query`
    chooses among them; the extra places those chosen for :func:`branch_choice`'s branches).
    """
    visible = visible_options(depth, pose, k, points)
    if not places:
        return visible
    branches = branch_choice(world, visible, max_options)
    seen = visible_options(depth, pose, k, places)
    extra = _extra_choice(pose[:3, 3], [points[b] for b in branches], places, list(seen),
                          max_options - len(branches))
    return {**visible, **{e: seen[e] for e in extra}}


def query_view(world: World, renderer: Renderer, k: Intrinsics, points: dict[int, np.ndarray], height_m: float,
               *, places: dict[int, np.ndarray] | None = None, max_options: int = 4) -> np.ndarray:
    """The pose near the junction hub that sees the most option points (then the widest spread).

    Searched on low-resolution renders: positions on rings around the hub, headings toward
    the option points' centroid and around it, the camera pitched slightly down. With
    ``places`` (:func:`extra_places`), the pose whose query has the most options
    (:func:`query_options`, at most ``max_options``) wins, then the most branches among them,
    then the branches' widest spread.
    """
    small = k.scaled(max(16, k.width // 4), max(16, k.height // 4))
    hub = np.zeros(2)
    target = np.mean([p[:2] for p in points.values()], axis=0)
    free = world.walkable.buffer(-0.5)
    best_key: tuple[float, ...] | None = None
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
                spread = float(np.ptp([u for u, _ in vis.values()])) if vis else 0.0
                key: tuple[float, ...] = (len(vis), spread)
                if places:
                    options = query_options(world, res.depth, pose, small, points, places, max_options)
                    key = (min(len(options), max_options), min(len(vis), max_options), spread)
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

    ``best`` is (frame, unused, option id -> image point) of the query frame, its extra places
    (negative ids, :func:`query_options`) included; the options are :func:`branch_choice`'s
    branches and then the extra places, up to ``max_options``; a frame that shows fewer than
    two branches gets no query. Returns the truths, letter ->
    option id (left to right in the image), and the frame.

    The paper's queries target a location on one of the *visible* signs: a sign the recording
    passes only from behind or far away cannot be read, by any method, from its frames.
    """
    if best is None or sum(b >= 0 for b in best[2]) < 2:
        return [], {}, None
    frame, _, visible = best
    chosen = branch_choice(world, visible, max_options)
    chosen += sorted((e for e in visible if e < 0), reverse=True)[: max_options - len(chosen)]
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
