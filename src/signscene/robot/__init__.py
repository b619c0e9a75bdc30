"""Active perception and sign-following navigation on a mobile robot.

Sits above the pipeline (perception, fusion, sign reading, reasoning); nothing in the
pipeline imports it. :mod:`.base` is the robot interface, :mod:`.active` the active
SignScene state machine (its APPROACH in :mod:`.servo`, EXPLORE in :mod:`.explore`, its data
in :mod:`.states`), :mod:`.navigate` the sign-following loop, :mod:`.backtrack` its returns
to a junction, :mod:`.frontier` the exploration candidates. The simulated robot is :class:`signscene.sim.robot.SimRobot`.
"""

from signscene.robot.active import ActiveConfig, ActiveSignScene, LegResult, Perception, State
from signscene.robot.base import AimableCamera, Motion, Pose2D, Robot, drive_to, turn_to
from signscene.robot.navigate import EpisodeResult, NavigateConfig, navigate

__all__ = [
    "ActiveConfig", "ActiveSignScene", "LegResult", "Perception", "State",
    "AimableCamera", "Motion", "Pose2D", "Robot", "drive_to", "turn_to",
    "EpisodeResult", "NavigateConfig", "navigate",
]
