"""Configuration of a simulated sign-following episode: :class:`EpisodeConfig`, :class:`SimRobotConfig`
and the ``--oracle`` stages (:data:`ORACLE_STAGES`, :func:`parse_oracle`).

Plain data, kept out of :mod:`.episode` (which runs an episode) and :mod:`.robot` (the simulated
robot) so that reading a configuration (the CLI's ``navigate`` flags) imports neither the
simulator nor the pipeline; both modules re-export what they used to define.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from signscene.robot.config import NavigateConfig
from signscene.truth import parse_stages

__all__ = ["EpisodeConfig", "ORACLE_STAGES", "SimRobotConfig", "parse_oracle"]

ORACLE_STAGES = ("signs", "paths", "structures", "arrival")
"""What an episode can take from the simulator instead of perceiving or deciding it."""


@dataclass(frozen=True, slots=True, kw_only=True)
class SimRobotConfig:
    """The simulated robot.

    Attributes:
        radius_m: Footprint radius (collision disc).
        camera_height_m: Camera height above the floor.
        width: Default image width, pixels.
        height: Default image height, pixels.
        hfov_deg: Horizontal field of view.
        sim_dt_s: Integration step.
        max_v_m_s: Speed limit.
        max_w_rad_s: Turn rate limit.
        sigma_d_m: Odometry distance noise, metres per square-root metre.
        sigma_yaw_rad: Odometry heading noise per square-root radian turned.
        sigma_yaw_per_m: Odometry heading noise per square-root metre driven.
        max_tilt_rad: Camera tilt limit (either way).
    """

    radius_m: float = 0.3
    camera_height_m: float = 1.3
    width: int = 320
    height: int = 240
    hfov_deg: float = 66.0
    sim_dt_s: float = 0.05
    max_v_m_s: float = 1.0
    max_w_rad_s: float = 1.2
    sigma_d_m: float = 0.02
    sigma_yaw_rad: float = 0.01
    sigma_yaw_per_m: float = 0.005
    max_tilt_rad: float = 0.8


def parse_oracle(text: str | None) -> tuple[str, ...]:
    """``"arrival,signs"`` as stages in :data:`ORACLE_STAGES` order; ``""``/None: none.

    >>> parse_oracle("arrival, signs")
    ('signs', 'arrival')
    """
    return parse_stages(text, ORACLE_STAGES)


@dataclass(frozen=True, slots=True, kw_only=True)
class EpisodeConfig:
    """One episode.

    Attributes:
        env: Environment type.
        seed: World and noise seed.
        hops: Signs between the start and the destination.
        goal: Destination text given to the robot (None: the world's destination name).
        signs: Sign detector (a ``signs`` registry backend); reading is always the parser's.
        paths: Path segmenter (a ``paths`` registry backend). ``seeded`` by default: on the
            robot's views it finds the simulator's floor far more precisely than
            ``geometric`` (which also takes lawns and floor beyond the walkways; README).
        structures: Structure detector (a ``structures`` registry backend).
        oracle: Stages taken from the simulator instead (:data:`ORACLE_STAGES`); a stage
            named here overrides its backend above.
        vlm: VLM spec for parsing and reasoning; None: offline parser, geometric reasoner.
        vlm_options: ``create_vlm`` options (cache, replay).
        robot: Robot parameters.
        navigate: Budgets.
    """

    env: str = "mall_a"
    seed: int = 0
    hops: int = 3
    goal: str | None = None
    signs: str = "ocr"
    paths: str = "seeded"
    structures: str = "geometric"
    oracle: tuple[str, ...] = ()
    vlm: str | None = None
    vlm_options: dict[str, Any] | None = None
    robot: SimRobotConfig = SimRobotConfig()
    navigate: NavigateConfig = NavigateConfig()
