"""The APPROACH state of the active SignScene: servo to a head-on reading viewpoint.

A mixin of :class:`signscene.robot.active.ActiveSignScene`: it uses the agent's robot, leg
state and motion and perception helpers.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from signscene.fuse import SceneBuilder
from signscene.robot.base import turn_to, wrap_angle
from signscene.robot.states import LIVE_FUSION, State
from signscene.scene import SceneSign
from signscene.types import Frame

if TYPE_CHECKING:
    from signscene.robot.active import ActiveSignScene

__all__ = ["ServoMixin"]


class ServoMixin:
    """APPROACH: drive to the viewpoint facing a board head-on, re-estimating it on the way."""

    def _viewpoint(self: ActiveSignScene, sign: SceneSign) -> tuple[np.ndarray, float, float]:
        """Reading position, heading and camera tilt for a board (head-on, not too steep)."""
        cfg = self.config
        n = sign.normal[:2] / max(np.linalg.norm(sign.normal[:2]), 1e-9)
        cam_h = self._camera_height()
        rise = float(sign.position[2]) - cam_h
        dist = max(cfg.read_distance_m, rise / math.tan(math.radians(cfg.max_read_tilt_deg)))
        xy = sign.position[:2] + n * dist
        yaw = float(math.atan2(-n[1], -n[0]))
        return xy, yaw, float(math.atan2(rise, dist))

    def _look(self: ActiveSignScene, sign: SceneSign, radius_m: float) -> tuple[Frame, list[SceneSign]]:
        """Observe a reading frame; the signs detected in it alone within ``radius_m`` of ``sign``.

        The pose used for reading comes from the aligned view alone: earlier, distant or
        cut-off views would only blur it.
        """
        w = self.config.read_width
        frame = self.robot.observe(width=w, height=w * 3 // 4)
        det = self._perceive(frame)
        here = SceneBuilder(LIVE_FUSION)
        here.add(frame, signs=det)
        return frame, [s for s in here.build().signs if np.linalg.norm(s.position - sign.position) < radius_m]

    def _camera_height(self: ActiveSignScene) -> float:
        return float(getattr(getattr(self.robot, "config", None), "camera_height_m", 1.3))

    def approach(self: ActiveSignScene) -> tuple[State, str]:
        """Servo to the head-on viewpoint, re-estimating the sign from the new views."""
        leg = self._leg
        assert leg is not None and leg.target is not None
        sign = leg.target
        for it in range(self.config.servo_iterations):
            xy, yaw, tilt = self._viewpoint(sign)
            m = self._travel(xy, yaw)
            far = float(np.linalg.norm(sign.position[:2] - self.robot.pose().xy)) > 2.0 * self.config.read_distance_m
            if far and it + 1 < self.config.servo_iterations:
                continue  # stopped well short (an obstacle): plan again around it
            if not m.reached:
                # Short of the viewpoint: look at the board from where we are.
                turn_to(self.robot, self._heading_to(sign.position[:2]))
                flat = max(float(np.linalg.norm(sign.position[:2] - self.robot.pose().xy)), 0.5)
                tilt = float(math.atan2(float(sign.position[2]) - self._camera_height(), flat))
            self._aim(0.0, tilt)
            frame, near = self._look(sign, self.config.seen_radius_m)
            if not near and not leg.read_frames:
                # A board estimated from one far view can be a metre or two off, and the
                # viewpoint's camera then misses it: look straight at the estimate, wider.
                turn_to(self.robot, self._heading_to(sign.position[:2]))
                flat = max(float(np.linalg.norm(sign.position[:2] - self.robot.pose().xy)), 0.5)
                self._aim(0.0, float(math.atan2(float(sign.position[2]) - self._camera_height(), flat)))
                frame, near = self._look(sign, 2.0 * self.config.seen_radius_m)
                # Wider, so only a board facing the same way, and only one: not a neighbour.
                near = [s for s in near if float(s.normal[:2] @ sign.normal[:2]) >= math.cos(math.radians(35.0))]
                near = near if len(near) == 1 else []
                if near and it + 1 < self.config.servo_iterations:
                    sign = min(near, key=lambda s: float(np.linalg.norm(s.position - sign.position)))
                    continue  # plan the viewpoint again from the better estimate
            if not near and leg.read_frames:
                break  # an earlier round's view is still good for reading
            if not near:
                self._aim(0.0, 0.0)
                self.lost_positions.append(sign.position[:2])
                return State.SEARCH, f"sign lost from the viewpoint (round {it + 1}{', bumped' if m.bumped else ''})"
            sign = min(near, key=lambda s: float(np.linalg.norm(s.position - sign.position)))
            leg.read_frames.append(frame)
        leg.target = sign
        yaw_err = math.degrees(wrap_angle(self.robot.pose().yaw - math.atan2(-sign.normal[1], -sign.normal[0])))
        self.record.setdefault("alignments", []).append({"leg": self.legs, "yaw_error_deg": round(yaw_err, 3)})
        return State.PARSE, f"facing the sign head-on ({yaw_err:+.1f} deg from its estimated normal)"

