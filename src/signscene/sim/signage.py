"""Putting signs up: where boards hang, and which rows they carry.

What each row says about its branch (the arrow or structure symbol, and the limits that keep
each row naming exactly one branch) is :mod:`signscene.sim.sign_rules`. A board is only put up
if every pair of path branches it could refer to is far enough apart in bearing and no two rows
share a directional symbol.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from shapely.geometry import LineString, Point, Polygon

from signscene.geometry import world_from_sign_frame, yaw_rotation
from signscene.instructions import Instruction, InstructionKind, meaning
from signscene.sim.envs import EnvSpec, Mount, Topology
from signscene.sim.layout import Arm, Layout
from signscene.sim.sign_rules import (
    ROW_ORDER,
    ArrowRules,
    instruction_for_branch,
    names_one_branch,
    schematic_arrow,
    well_separated,
)
from signscene.sim.signs import board_size
from signscene.sim.world import Branch, BranchKind, SignBoard, SignRow, Structure

__all__ = ["place_signs"]

_MAX_WIDTH_M = {Mount.WALL: 2.6, Mount.HANGING: 2.6, Mount.TOTEM: 1.6}
_THICKNESS_M = {Mount.WALL: 0.04, Mount.HANGING: 0.06, Mount.TOTEM: 0.08}


@dataclass(frozen=True, slots=True, kw_only=True)
class _Draw:
    """The random choices of one placement attempt, drawn once so a re-fit repeats them."""

    mount: Mount
    along: float
    side: float
    yaw: float
    height: float
    include_back: bool
    names_per_branch: tuple[int, ...]
    plain_seed: int


def _rotate(v: np.ndarray, angle: float) -> np.ndarray:
    return yaw_rotation(angle)[:2, :2] @ v


def _wall_frame(layout: Layout, arm: Arm, d: _Draw, width: float, height: float,
                ceiling: float) -> tuple[np.ndarray, np.ndarray] | None:
    start = arm.direction * (arm.start_m + 3.0)
    ray = -arm.direction
    segs = layout.wall_segments
    if len(segs) == 0:
        return None
    a, b = segs[:, 0], segs[:, 1]
    e = b - a
    denom = ray[0] * e[:, 1] - ray[1] * e[:, 0]
    w = a - start
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (w[:, 0] * e[:, 1] - w[:, 1] * e[:, 0]) / denom
        s = (w[:, 0] * ray[1] - w[:, 1] * ray[0]) / denom
    ok = (np.abs(denom) > 1e-9) & (t > 0.1) & (s >= 0) & (s <= 1)
    if not ok.any():
        return None
    k = int(np.argmin(np.where(ok, t, np.inf)))
    length = float(np.linalg.norm(e[k]))
    tangent = e[k] / length
    normal = np.array([-tangent[1], tangent[0]])
    hit = start + ray * t[k]
    if normal @ -ray < math.cos(math.radians(25)) or np.linalg.norm(hit) > layout.hub_radius_m + 2.0:
        return None
    lo, hi = width / 2 + 0.15, length - width / 2 - 0.15
    if lo > hi:
        return None
    along = float(np.clip((hit - a[k]) @ tangent + d.along * 0.5, lo, hi))
    z = float(np.clip(1.6 + 0.6 * d.height, 1.0 + height / 2, ceiling - 0.2 - height / 2))
    if z < 1.0 + height / 2 - 1e-9:
        return None
    xy = a[k] + tangent * along + normal * (_THICKNESS_M[Mount.WALL] / 2 + 0.01)
    return np.array([xy[0], xy[1], z]), np.array([normal[0], normal[1], 0.0])


def _free_frame(layout: Layout, arm: Arm, d: _Draw, width: float, height: float,
                ceiling: float, outdoor: bool, plaza: bool) -> tuple[np.ndarray, np.ndarray] | None:
    u = arm.direction
    n = np.array([-u[1], u[0]])
    w = arm.plan.width_m
    if d.mount is Mount.HANGING:
        along = -layout.hub_radius_m * (0.25 + 0.3 * d.side ** 2) if plaza else -0.3 + 1.8 * d.along
        xy = u * (arm.start_m + along) if not plaza else u * (layout.hub_radius_m + along)
        top = ceiling - 0.3 - 0.4 * d.height
        z = min(top - height / 2, 3.1)
        if z - height / 2 < 2.1 or (not plaza and width > w - 0.4):
            return None
        normal = _rotate(u, math.radians(5.0) * d.yaw)
    else:
        side = 1.0 if d.side >= 0 else -1.0
        z = max(1.35, 0.75 + height / 2)
        if plaza and not outdoor:
            xy = u * (layout.hub_radius_m * (0.45 + 0.3 * d.along)) + n * side * (1.0 + abs(d.side))
        elif outdoor:
            xy = u * (arm.start_m + 0.5 + 1.5 * d.along) + n * side * (w / 2 + 0.7)
        else:
            xy = u * (arm.start_m + 1.5 * d.along) + n * side * (w / 2 - 0.5)
        normal = _rotate(u, -side * math.radians(5.0 + 10.0 * abs(d.yaw)))
    return np.array([xy[0], xy[1], z]), np.array([normal[0], normal[1], 0.0])


def _board_polygon(centre: np.ndarray, normal: np.ndarray, width: float, thickness: float) -> Polygon:
    n = normal[:2] / np.linalg.norm(normal[:2])
    t = np.array([-n[1], n[0]])
    c = centre[:2]
    return Polygon([c + t * width / 2, c - t * width / 2, c - t * width / 2 - n * thickness,
                    c + t * width / 2 - n * thickness])


def _view_line(centre: np.ndarray, normal: np.ndarray) -> LineString:
    """The 2D segment a reader stands on, from the board out to 4 m in front of it."""
    return LineString([centre[:2], centre[:2] + normal[:2] * 4.0])


def _frame_ok(centre: np.ndarray, normal: np.ndarray, width: float, mount: Mount,
              layout: Layout, structures: Sequence[Structure], signs: Sequence[SignBoard],
              outdoor: bool) -> bool:
    """The board fits, is clear of structures and other boards, and can be read from 2-4 m."""
    board = _board_polygon(centre, normal, width, _THICKNESS_M[mount])
    if not outdoor and not layout.region.buffer(0.02).contains(board):
        return False
    if not outdoor and mount is not Mount.WALL and \
            board.buffer(0.25).difference(layout.region).area > 1e-6:
        return False
    view = _view_line(centre, normal)
    for s in structures:
        footprint = s.box.footprint().buffer(0.3)
        if footprint.intersects(board) or footprint.intersects(view):
            return False
    for other in signs:
        if np.linalg.norm(other.centre - centre) < 1.5:
            return False
        other_board = _board_polygon(other.centre, other.face_normal, other.width_m, other.thickness_m)
        if other_board.intersects(view) or board.intersects(_view_line(other.centre, other.face_normal)):
            return False
    if outdoor:
        return True
    standing = layout.region.buffer(-0.25)
    return all(standing.contains(Point(*(centre[:2] + normal[:2] * r))) for r in (2.0, 3.0, 4.0))


def _rows(branches: Sequence[Branch], structures: Sequence[Structure], frame: np.ndarray,
          reader_branch: int, d: _Draw, header: Sequence[str], complete: bool,
          rules: ArrowRules) -> list[SignRow] | None:
    """The board's rows, or ``None`` if it would be ambiguous (or, when ``complete``, miss a
    branch other than the reader's own)."""
    if not well_separated(branches, frame, rules.min_separation_rad):
        return None
    rng = np.random.default_rng(d.plain_seed)
    rows: list[SignRow] = [SignRow(location=h, instruction=Instruction.LOCATIONAL, branch_id=None)
                           for h in header]
    used: dict[Instruction, int] = {}
    body: list[SignRow] = []
    for br, count in zip(branches, d.names_per_branch, strict=True):
        if br.id == reader_branch and not d.include_back:
            continue
        structure = structures[br.structure_id] if br.structure_id is not None else None
        instr = instruction_for_branch(br, frame, structure=structure, rng=rng,
                                       tolerance_rad=rules.arrow_tolerance_rad)
        if instr is None:
            if complete and br.id != reader_branch:
                return None
            continue
        if rules.schematic_probability > 0 and rng.random() < rules.schematic_probability:
            instr = schematic_arrow(instr, br, branches, frame, rules)
        if rules.unambiguous_margin_rad > 0 and not names_one_branch(instr, br, branches, frame, 0.0):
            return None  # with branches this close, the nearest arrow may sit nearer another branch
        if instr is Instruction.BACKWARDS and rng.random() < 0.2:
            instr = Instruction.U_TURN
        if meaning(instr).kind is not InstructionKind.STRUCTURE:
            if instr in used:
                return None
            used[instr] = br.id
        body += [SignRow(location=name, instruction=instr, branch_id=br.id)
                 for name in br.destinations[:count]]
    directional = [r for r in body if r.instruction in ROW_ORDER]
    if len({r.branch_id for r in body}) < 2 or not directional:
        return None
    body.sort(key=lambda r: ROW_ORDER.get(r.instruction, len(ROW_ORDER)))
    return rows + body


def _trim(rows: list[SignRow], mount: Mount, row_height: float, family: str) -> list[SignRow] | None:
    """Drop the longest destination rows until the board fits its mount (one row per branch kept)."""
    rows = list(rows)
    while True:
        width, _ = board_size(rows, row_height_m=row_height, family=family)
        body = [r for r in rows if r.branch_id is not None]
        if width <= _MAX_WIDTH_M[mount] and len(body) <= 7:
            return rows
        counts: dict[int, int] = {}
        for r in body:
            counts[r.branch_id or 0] = counts.get(r.branch_id or 0, 0) + 1
        removable = [r for r in body if counts[r.branch_id or 0] > 1]
        if not removable:
            return None
        rows.remove(max(removable, key=lambda r: len(r.location)))


def _draw(rng: np.random.Generator, spec: EnvSpec, n_branches: int, primary: bool,
          mounts: Sequence[Mount]) -> _Draw:
    weights = np.array([dict(spec.mounts).get(m, 0.0) for m in mounts]) + 1e-9
    mount = mounts[int(rng.choice(len(mounts), p=weights / weights.sum()))]
    top = 3 if primary else 2
    return _Draw(mount=mount, along=float(rng.uniform(0, 1)), side=float(rng.uniform(-1, 1)),
                 yaw=float(rng.uniform(-1, 1)), height=float(rng.uniform(0, 1)),
                 include_back=bool(rng.random() < 0.35),
                 names_per_branch=tuple(int(rng.integers(1, top + 1)) for _ in range(n_branches)),
                 plain_seed=int(rng.integers(2**31)))


def place_signs(layout: Layout, branches: Sequence[Branch], structures: Sequence[Structure],
                spec: EnvSpec, topology: Topology, *, ceiling_m: float, count: int,
                header: Sequence[str], rng: np.random.Generator,
                rules: ArrowRules = ArrowRules()) -> list[SignBoard]:
    """Put up to ``count`` boards, the first read by the arriving recording.

    ``rules`` sets how closely arrows follow branches (see :class:`ArrowRules`). Returns an
    empty list if the first board cannot be placed (the caller retries).
    """
    style = spec.look.sign
    mounts = [Mount.TOTEM] if spec.outdoor else [m for m, _ in spec.mounts]
    path_arms = [(i, br) for i, br in enumerate(branches) if br.kind is BranchKind.PATH]
    readers = [path_arms[0]] + [path_arms[int(k) + 1] for k in rng.permutation(len(path_arms) - 1)]
    signs: list[SignBoard] = []
    plaza = topology is Topology.PLAZA
    for reader_index, reader in readers:
        if len(signs) >= count:
            break
        arm = layout.arms[reader_index]
        for _ in range(12):
            d = _draw(rng, spec, len(branches), primary=not signs, mounts=mounts)
            if d.mount is Mount.WALL and plaza:
                continue
            row_height = style.row_height_m * (0.85 if d.mount is Mount.TOTEM else 1.0)
            board = _fit(layout, arm, reader.id, d, branches, structures, signs, header,
                         row_height, ceiling_m, spec.outdoor, plaza, style.family, rules)
            if board is not None:
                rows, centre, normal, width, height = board
                signs.append(SignBoard(
                    id=len(signs), mount=d.mount,
                    world_from_sign=world_from_sign_frame(centre, normal), width_m=width,
                    height_m=height, thickness_m=_THICKNESS_M[d.mount], rows=tuple(rows),
                    reader_branch_id=reader.id, symbol_layout=style.symbol_layout))
                break
        if not signs:
            return []
    return signs


def _fit(layout: Layout, arm: Arm, reader_id: int, d: _Draw, branches: Sequence[Branch],
         structures: Sequence[Structure], signs: Sequence[SignBoard], header: Sequence[str],
         row_height: float, ceiling: float, outdoor: bool, plaza: bool, family: str,
         rules: ArrowRules) -> tuple[list[SignRow], np.ndarray, np.ndarray, float, float] | None:
    """Place a board, choose its rows, size it, re-place it at its size and check nothing moved."""
    width, height = 1.6, 1.0
    rows: list[SignRow] | None = None
    for _ in range(3):
        if d.mount is Mount.WALL:
            placed = _wall_frame(layout, arm, d, width, height, ceiling)
        else:
            placed = _free_frame(layout, arm, d, width, height, ceiling, outdoor, plaza)
        if placed is None:
            return None
        centre, normal = placed
        frame = world_from_sign_frame(centre, normal)
        new_rows = _rows(branches, structures, frame, reader_id, d, header, complete=not signs,
                         rules=rules)
        if new_rows is None:
            return None
        new_rows = _trim(new_rows, d.mount, row_height, family)
        if new_rows is None:
            return None
        if new_rows == rows:
            if not _frame_ok(centre, normal, width, d.mount, layout, structures, signs, outdoor):
                return None
            return rows, centre, normal, width, height
        rows = new_rows
        width, height = board_size(rows, row_height_m=row_height, family=family)
    return None

