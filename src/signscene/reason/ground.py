"""Grounding: goal text -> matched sign cue -> rendered map -> decision -> 3D subgoal.

Also the benchmark's option choice (paper section 3.5): the query's lettered image points
are lifted to 3D with their frame's depth and pose, and the option nearest the subgoal is
the answer.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from signscene.errors import DataError, SignSceneError
from signscene.geometry import transform_points
from signscene.instructions import Instruction
from signscene.map.render import RenderConfig, TopDownMap, render_sign_map
from signscene.map.scene import SceneSign, SignScene
from signscene.reason.geometric import Decision
from signscene.reason.match import DEFAULT_MATCH_THRESHOLD, LocationMatch, best_match
from signscene.types import Cue, Failure, Frame

__all__ = ["Reasoner", "Grounding", "ground", "lift_pixel", "choose_option"]

log = logging.getLogger(__name__)


class Reasoner(Protocol):
    """Chooses a candidate letter or structure label on a rendered map."""

    name: str

    def decide(self, topdown: TopDownMap, *, location: str, instruction: Instruction, cues: tuple[Cue, ...] = ()) -> Decision: ...


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class Grounding:
    """The result of grounding one goal (the ``signscene ground --json`` object).

    Attributes:
        goal: the goal text.
        matched: the sign cue the goal matched, or None ("not on any sign").
        decision: the reasoner's decision, or None when nothing was matched.
        subgoal: (3,) world point, or None.
        heading_rad: yaw (about world z) from the sign toward the subgoal, or None.
        topdown: the rendered map used, or None.
        failures: what went wrong, stage by stage (the run goes on); ``frame`` is None.
        sign: the matched sign, or None.
    """

    goal: str
    matched: LocationMatch | None
    decision: Decision | None
    subgoal: np.ndarray | None
    heading_rad: float | None
    topdown: TopDownMap | None
    failures: tuple[Failure, ...] = field(default=())
    sign: SceneSign | None = None

    @property
    def answer(self) -> str | None:
        """The chosen candidate letter or structure label, or None."""
        return None if self.decision is None else self.decision.answer

    candidate = answer

    @property
    def map(self) -> np.ndarray | None:
        """The rendered sign-centric map (H, W, 3) uint8 RGB the reasoner saw, or None."""
        return None if self.topdown is None else self.topdown.image

    def to_json_dict(self) -> dict[str, object]:
        return {
            "goal": self.goal,
            "matched": None
            if self.matched is None
            else {"sign": self.matched.sign_id, "location": self.matched.location, "score": self.matched.score},
            "instruction": None if self.matched is None else self.matched.instruction.value,
            "answer": self.answer,
            "reason": None if self.decision is None else self.decision.reason,
            "tie": bool(self.decision and self.decision.tie),
            "subgoal": None if self.subgoal is None else [round(float(v), 4) for v in self.subgoal],
            "heading_rad": None if self.heading_rad is None else round(self.heading_rad, 5),
            "candidates": []
            if self.topdown is None
            else [{"label": c.label, "position": list(c.world)} for c in self.topdown.candidates]
            + [{"label": s.label, "position": list(s.world)} for s in self.topdown.structures],
            "raw_reply": None if self.decision is None else self.decision.raw_reply,
            "failures": [f.to_json_dict() for f in self.failures],
        }


def ground(
    scene: SignScene,
    goal: str,
    reasoner: Reasoner,
    *,
    threshold: float = DEFAULT_MATCH_THRESHOLD,
    render: RenderConfig | None = None,
) -> Grounding:
    """Ground ``goal`` in ``scene``: match, render around the matched sign, reason, lift to 3D.

    ``render`` sets how the map around the matched sign is drawn (default: ``RenderConfig()``).
    Never raises for a goal that cannot be grounded: the reason is in ``failures``.
    """
    match = best_match(scene, goal, threshold=threshold)
    if match is None:
        return Grounding(
            goal=goal, matched=None, decision=None, subgoal=None, heading_rad=None, topdown=None,
            failures=(Failure(stage="match", frame=None, message=f"{goal!r} is not on any sign (threshold {threshold:g})"),),
        )
    try:
        topdown = render_sign_map(scene, match.sign_id, **(render or RenderConfig()).options())
    except DataError as exc:
        return Grounding(
            goal=goal, matched=match, decision=None, subgoal=None, heading_rad=None, topdown=None,
            failures=(Failure(stage="render", frame=None, message=str(exc)),), sign=scene.sign(match.sign_id),
        )
    sign = scene.sign(match.sign_id)
    try:
        decision = reasoner.decide(topdown, location=match.location, instruction=match.instruction, cues=sign.cues)
    except SignSceneError as exc:
        return Grounding(
            goal=goal, matched=match, decision=None, subgoal=None, heading_rad=None, topdown=topdown,
            failures=(Failure(stage="reason", frame=None, message=str(exc)),), sign=sign,
        )
    failures: tuple[Failure, ...] = ()
    if decision.failure:
        failures = (Failure(stage="reason", frame=None, message=decision.reason),)
    subgoal = heading = None
    if decision.answer is not None:
        subgoal = np.array(topdown.position_of(decision.answer))
        d = subgoal[:2] - sign.position[:2]
        heading = float(np.arctan2(d[1], d[0]))
    return Grounding(
        goal=goal, matched=match, decision=decision, subgoal=subgoal, heading_rad=heading, topdown=topdown, failures=failures,
        sign=sign,
    )


def lift_pixel(
    frame: Frame,
    point_uv: tuple[float, float],
    *,
    window_px: int = 3,
    max_window_px: int = 12,
    min_confidence: int = 1,
) -> np.ndarray:
    """3D world point of an RGB pixel, from the frame's depth and pose.

    The depth at that pixel (scaled into the depth image, which may be smaller) is the median
    of the valid values in a small window, widened up to ``max_window_px`` for sparse depth.

    Args:
        frame: the frame the point is given in.
        point_uv: the RGB pixel (u, v).
        window_px: half-size of the first depth window.
        max_window_px: the widest half-size tried.
        min_confidence: depth pixels whose confidence (0..2, when the frame has it) is below
            this are not used; 0 uses every pixel with depth.

    Raises:
        DataError: no valid depth near the pixel.
    """
    if frame.depth is None:
        raise DataError(f"frame {frame.index} has no depth to lift a query point", field="depth")
    if not 0 <= min_confidence <= 2:
        raise DataError(f"min_confidence must be 0, 1 or 2, got {min_confidence}", field="min_confidence")
    trusted = frame.depth > 0
    if frame.confidence is not None and min_confidence > 0:
        trusted &= frame.confidence >= min_confidence
    k = frame.depth_intrinsics
    sx = k.width / frame.intrinsics.width
    sy = k.height / frame.intrinsics.height
    u = (point_uv[0] + 0.5) * sx - 0.5
    v = (point_uv[1] + 0.5) * sy - 0.5
    ui, vi = int(round(u)), int(round(v))
    w = window_px
    while w <= max_window_px:
        window = (slice(max(vi - w, 0), vi + w + 1), slice(max(ui - w, 0), ui + w + 1))
        patch = frame.depth[window]
        valid = patch[np.isfinite(patch) & trusted[window]]
        if len(valid):
            z = float(np.median(valid))
            p_cam = np.array([[(u - k.cx) / k.fx * z, (v - k.cy) / k.fy * z, z]])
            return transform_points(frame.world_from_camera, p_cam)[0]
        w *= 2
    raise DataError(
        f"no valid depth near pixel {point_uv} in frame {frame.index}"
        + (f" with confidence >= {min_confidence}" if frame.confidence is not None and min_confidence > 0 else ""),
        field="depth",
    )


def choose_option(subgoal: np.ndarray, options: dict[str, np.ndarray]) -> tuple[str, dict[str, float]]:
    """The option letter whose 3D point is nearest the subgoal (horizontal distance).

    Returns:
        the letter and every option's distance in metres.
    """
    if not options:
        raise DataError("no options to choose from")
    dists = {k: float(np.linalg.norm(np.asarray(p)[:2] - subgoal[:2])) for k, p in options.items()}
    letter = min(dists, key=lambda k: (dists[k], k))
    return letter, dists
