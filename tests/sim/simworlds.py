"""Shared, cached worlds and renderers for the simulator tests (built once per session)."""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from signscene.sim.envs import EnvType
from signscene.sim.generate import generate_world
from signscene.sim.render import Renderer
from signscene.sim.world import BranchKind, World
from signscene.types import Intrinsics

SEEDS = (0, 1, 2, 3)
VGA = Intrinsics(fx=525.0, fy=525.0, cx=319.5, cy=239.5, width=640, height=480)
SMALL = Intrinsics(fx=262.5, fy=262.5, cx=159.5, cy=119.5, width=320, height=240)


@functools.cache
def world(env: str, seed: int) -> World:
    return generate_world(env, seed)


@functools.cache
def renderer(env: str, seed: int) -> Renderer:
    return Renderer(world(env, seed))


def all_worlds() -> list[World]:
    return [world(env.value, seed) for env in EnvType for seed in SEEDS]


def camera_facing(point: np.ndarray, normal: np.ndarray, distance: float) -> np.ndarray:
    """world_from_camera (OpenCV axes) at ``distance`` along ``normal`` looking back at ``point``."""
    from signscene.sim.render import look_at

    return look_at(point + normal * distance, point)


def answers_moved(w: World) -> World:
    """The same junction with every path branch's destinations (and the rows naming them) moved
    to the next path branch: what is the answer changes, nothing a camera sees does."""
    paths = [b.id for b in w.branches if b.kind is BranchKind.PATH]
    move = {b: paths[(k + 1) % len(paths)] for k, b in enumerate(paths)}
    dest = {move[b]: w.branches[b].destinations for b in paths}
    branches = tuple(dataclasses.replace(b, destinations=dest.get(b.id, b.destinations)) for b in w.branches)
    signs = tuple(dataclasses.replace(s, rows=tuple(dataclasses.replace(r, branch_id=move.get(r.branch_id, r.branch_id))
                                                    for r in s.rows)) for s in w.signs)
    return dataclasses.replace(w, branches=branches, signs=signs)
