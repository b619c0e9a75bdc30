"""Data of the active SignScene state machine: its states, backends and leg results.

:class:`ActiveConfig` (the parameters) lives in :mod:`.config` and is re-exported here.

The bottom of :mod:`signscene.robot`'s state machine: the context
(:mod:`.context`), the state handlers (:mod:`.search`, :mod:`.servo`, :mod:`.read`,
:mod:`.explore`) and the driver (:mod:`.active`) all import it, and it imports none of them.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from signscene.fuse import FusionConfig
from signscene.map.scene import SceneSign, SignScene
from signscene.pipeline import Pipeline
from signscene.reason.ground import Grounding
from signscene.robot.config import ActiveConfig
from signscene.types import Frame

__all__ = ["State", "Step", "ActiveConfig", "Perception", "LegResult", "LegState", "LIVE_FUSION"]

LIVE_FUSION = FusionConfig(sign_min_observations=1, path_stride=2)
"""A live robot verifies a sign by approaching it, so one detection is enough to act on; the
floor is fused from every second depth pixel of its 640-pixel frames (a 10 cm voxel map needs no more)."""


class State(enum.StrEnum):
    """States of the active SignScene state machine (``BACKTRACK``: the navigation loop's, between legs).

    ``ARRIVE``: a sign read names the goal on a "you are here" line; the robot walks up to it and stops.
    """

    SEARCH = "search"
    APPROACH = "approach"
    PARSE = "parse"
    EXPLORE = "explore"
    GROUND = "ground"
    GO = "go"
    ARRIVE = "arrive"
    BACKTRACK = "backtrack"
    DONE = "done"
    FAILED = "failed"


class Step(NamedTuple):
    """What a state handler returns: the next state and why (logged as a transition)."""

    state: State
    reason: str


@dataclass(slots=True, kw_only=True)
class Perception:
    """The per-frame backends (any objects with the perception protocols' methods)."""

    signs: Any
    paths: Any
    structures: Any | None = None


@dataclass(slots=True, kw_only=True)
class LegResult:
    """How one leg ended (``last_state``: the state it ended from; ``arrived``: the robot read
    that it is at the goal and stopped, see :attr:`State.ARRIVE`)."""

    state: State
    reason: str
    last_state: State | None = None
    grounding: Grounding | None = None
    scene: SignScene | None = None
    heading_rad: float | None = None
    origin_xy: np.ndarray | None = None
    arrived: bool = False


@dataclass(slots=True)
class LegState:
    """The working state of one leg: its local map and what the states found so far."""

    pipeline: Pipeline
    """The leg's local map: perception and fusion of every frame the leg perceives."""
    target: SceneSign | None = None
    read_frames: list[Frame] = field(default_factory=list)
    parsed: SceneSign | None = None
    advances: int = 0
    advance_xy: list[np.ndarray] = field(default_factory=list)
    """Where each search advance ended (odometry), to tell when the robot is pinned."""
    grounding: Grounding | None = None
    scene: SignScene | None = None
    origin: np.ndarray | None = None
    hub: np.ndarray | None = None
    arrival: SceneSign | None = None
    """The sign whose "you are here" line names the goal (set by PARSE, walked to by ARRIVE)."""

