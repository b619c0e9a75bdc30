"""Active perception and sign-following navigation on a mobile robot.

Sits above the pipeline (perception, fusion, sign reading, reasoning); nothing in the
pipeline imports it. Bottom to top: :mod:`.base` is the robot interface, :mod:`.motion` and
:mod:`.frontier` its moves and exploration candidates on the fused floor; :mod:`.config`
the parameters (plain data), :mod:`.states` the state machine's states, :mod:`.record` the typed episode record,
:mod:`.context` the context every state handler takes; the handlers are
:mod:`.search` (SEARCH), :mod:`.servo` (APPROACH), :mod:`.read` (PARSE), :mod:`.explore`
(EXPLORE) and :mod:`.decide` (GROUND, GO, ARRIVE); :mod:`.active` runs a leg through them;
:mod:`.navigate` is the sign-following loop and :mod:`.backtrack` its returns to a junction.
The simulated robot is :class:`signscene.sim.nav.robot.SimRobot`.

The names below are imported on first use, so reading :mod:`.config` does not import the pipeline.
"""

from typing import TYPE_CHECKING

from signscene.lazy import lazy_attributes

if TYPE_CHECKING:
    from signscene.robot.active import ActiveSignScene, LegResult, Perception, State, Step, run_leg
    from signscene.robot.base import AimableCamera, Motion, Pose2D, Robot, drive_to, turn_to
    from signscene.robot.config import ActiveConfig, NavigateConfig
    from signscene.robot.navigate import EpisodeResult, navigate
    from signscene.robot.record import EpisodeRecord, Transition

# Imported on first use: the state machine pulls in the whole pipeline, and code that reads only
# the parameters (signscene.robot.config, e.g. for the CLI's navigate flags) must not pay for it.
_LAZY = {
    **dict.fromkeys(["ActiveSignScene", "LegResult", "Perception", "State", "Step", "run_leg"], "signscene.robot.active"),
    **dict.fromkeys(["AimableCamera", "Motion", "Pose2D", "Robot", "drive_to", "turn_to"], "signscene.robot.base"),
    **dict.fromkeys(["ActiveConfig", "NavigateConfig"], "signscene.robot.config"),
    **dict.fromkeys(["EpisodeResult", "navigate"], "signscene.robot.navigate"),
    **dict.fromkeys(["EpisodeRecord", "Transition"], "signscene.robot.record"),
}

__all__ = [
    "ActiveConfig", "ActiveSignScene", "LegResult", "Perception", "State", "Step", "run_leg",
    "AimableCamera", "Motion", "Pose2D", "Robot", "drive_to", "turn_to",
    "EpisodeRecord", "Transition",
    "EpisodeResult", "NavigateConfig", "navigate",
]


__getattr__ = lazy_attributes(__name__, _LAZY)
