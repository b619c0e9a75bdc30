"""Shared, cached worlds and renderers for the simulator tests (built once per session)."""

from __future__ import annotations

import functools

import numpy as np

from signscene.sim.envs import EnvType
from signscene.sim.generate import generate_world
from signscene.sim.render import Renderer
from signscene.sim.world import World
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
