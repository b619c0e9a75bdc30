"""Stairs told from escalators by the RGB along an incline, where the depth is too noisy to see steps.

Beyond a few metres a phone's LiDAR smooths a flight's 0.15-0.18 m risers away, so the depth
cannot say whether an incline is stairs or an escalator; the RGB still can. A flight's risers
and treads face the camera at different angles and shade differently, and its nosings are
edges across it, so the grey level sampled up the incline's fitted plane repeats with the
stair's going (0.22-0.36 m by building codes). An escalator's band has its cleats along the
direction of travel and its steps at least 0.38 m deep (EN 115), so nothing repeats at a
stair's going. :func:`image_step_ratio` measures how much more the grey level repeats at a
stair's going than at other periods.

Nothing here reads annotations or simulator state.
"""

from __future__ import annotations

from collections.abc import Callable

import cv2
import numpy as np

from signscene.perception.base import seen_pixels
from signscene.types import Frame

__all__ = ["image_step_ratio"]


def image_step_ratio(
    frame: Frame, *, centre_xy: np.ndarray, uphill_xy: np.ndarray, run_m: float, half_width_m: float,
    height_at: Callable[[np.ndarray], np.ndarray], goings_m: np.ndarray, step_m: float = 0.01, lines: int = 5,
) -> float | None:
    """How strongly the grey level up an incline repeats with a stair's going, against other periods.

    Args:
        frame: the frame (its RGB, intrinsics, pose and depth for occlusion).
        centre_xy: (2,) world xy of the incline's middle.
        uphill_xy: (2,) unit uphill direction, world frame.
        run_m: horizontal length sampled along ``uphill_xy`` (centred on ``centre_xy``).
        half_width_m: lines are sampled across the incline within this of its middle.
        height_at: callable mapping (N, 2) world xy to (N,) world z of the incline's fitted surface.
        goings_m: (P,) candidate stair goings, metres.
        step_m: sample spacing along the incline, metres.
        lines: number of sample lines across the incline (averaged: nosings run across it).

    Returns:
        The largest Fourier amplitude at a going in ``goings_m`` over the median amplitude at
        periods from 0.05 m to half the run (1 means nothing special repeats there), or None
        when too little of the incline is seen unoccluded in the image, or its grey level is
        uniform.
    """
    s = np.arange(-run_m / 2, run_m / 2, step_m)
    if len(s) < 40:
        return None
    across = np.array([-uphill_xy[1], uphill_xy[0]])
    gray = cv2.cvtColor(np.ascontiguousarray(frame.rgb), cv2.COLOR_RGB2GRAY).astype(np.float32)
    signals = []
    for t in np.linspace(-half_width_m, half_width_m, lines):
        xy = centre_xy[None, :] + s[:, None] * uphill_xy[None, :] + t * across[None, :]
        world = np.c_[xy, height_at(xy)]
        u, v, ok = seen_pixels(frame, world, slack_m=0.25)
        if ok.mean() < 0.8:
            continue
        line = cv2.remap(gray, u.astype(np.float32)[None, :], v.astype(np.float32)[None, :], cv2.INTER_LINEAR)[0]
        line = np.interp(s, s[ok], line[ok])
        signals.append(line - np.polyval(np.polyfit(s, line, 2), s))
    if len(signals) < max(2, lines // 2):
        return None
    signal = np.mean(signals, axis=0)
    if float(np.std(signal)) < 0.5:
        return None  # a uniform surface (or no image): the RGB says nothing
    periods = np.arange(0.05, run_m / 2, 0.01)
    if len(periods) < 10:
        return None
    amplitude = np.abs(np.exp((2j * np.pi / periods)[:, None] * s[None, :]) @ signal) * 2.0 / len(s)
    at_goings = np.abs(np.exp((2j * np.pi / goings_m)[:, None] * s[None, :]) @ signal) * 2.0 / len(s)
    floor = float(np.median(amplitude))
    return float(at_goings.max() / max(floor, 1e-6))
