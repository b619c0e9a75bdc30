"""Parameters of the active SignScene robot: :class:`ActiveConfig` (one leg's state machine) and
:class:`NavigateConfig` (an episode's budgets).

Plain data, kept out of the state machine's modules so that code which only reads them (the
CLI's ``navigate`` flags, :class:`~signscene.sim.nav.config.EpisodeConfig`) does not import the
pipeline. :mod:`.states` and :mod:`.navigate` re-export them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from signscene.map.render import RenderConfig

__all__ = ["ActiveConfig", "NavigateConfig"]


@dataclass(frozen=True, slots=True, kw_only=True)
class ActiveConfig:
    """Parameters of the state machine.

    Attributes:
        scan_steps: Headings per turn-in-place scan.
        advance_m: How far one search advance drives.
        max_advances: Search advances per leg before giving up.
        read_distance_m: Preferred horizontal distance to a board when reading it.
        max_read_tilt_deg: Steepest camera tilt wanted for reading (farther back for high boards).
        search_width: Width of the frames perceived while searching and exploring (height is
            3/4 of it). A text-based sign detector needs about 8 pixels of text height, which
            a 320-pixel frame gives only within 3 m of a board.
        read_width: Width of reading frames (height is 3/4 of it).
        servo_iterations: Approach-and-re-estimate rounds.
        max_explore_visits: Frontier candidates visited at most.
        threshold: Goal-to-location match threshold (0..100).
        render: How the map around the matched sign is drawn for the reasoner.
        seen_radius_m: A detected sign this close to one already read is the same sign.
        max_sign_losses: A sign lost from the viewpoint this many times is not approached
            again (a false detection, or a board hidden from every place the robot reached;
            once may be an obstacle in the way, which the next approach plans around).
        arrow_tolerance_deg: Exploration goes on while the chosen candidate is farther than
            this from the matched arrow's direction.
        ambiguity_deg: ... and while the runner-up candidate's bearing error is within this
            of the chosen one's (the map cannot yet tell two branches apart).
        max_replans: Routes planned around bumped obstacles per motion before it gives up.
        arrive_by_reading: A "you are here" line naming the goal ends the episode there (the
            robot's own arrival); False leaves arrival to the caller's ``done`` (an oracle).
        arrive_distance_m: Where the robot stops in front of the board that names its goal.
        goal_tolerance_m: How close GO and ARRIVE drive to the subgoal or the stopping spot.
        read_views: Aligned views a sign is read from at most.
        behind_m: A sign farther than this behind the robot (along the search heading) is
            for those coming the other way, and not approached.
        min_reach_m: The open floor must reach at least this far for a search advance; less
            is a dead end.
        advance_reach: A search advance drives at most this many times ``advance_m`` (a
            detour around an obstacle must not carry the robot far past unseen floor).
        min_advance_m: An advance that moved less than this is stuck (the fused floor too
            thin to plan in, or the robot pinned): it then drives straight on, else
            sideways, else back.
        unstick_m: How far that drive goes sideways or back (straight on: ``advance_m``).
        unstuck_m: The first of those drives that moves at least this far frees the robot.
        bump_turn_deg: After an advance that bumped, the next one heads this much further left.
        stuck_advances: The last this many search advances ...
        stuck_m: ... moving less than this in all (end to end) pin the robot: a dead end.
        hub_min_m: EXPLORE scans again from the junction's hub when it is farther than this.
        visit_spacing_m: Frontier candidates this close to one visited are not visited.
        visit_fraction: A visit drives this fraction of the way from the hub to the candidate.
        min_visit_scan_steps: Headings of the scan after a visit, at least (else half of ``scan_steps``).
        short_factor: APPROACH plans again when it stopped farther than this many times
            ``read_distance_m`` from the board (an obstacle in the way).
        wide_factor: A board missed from the viewpoint is looked for within this many times
            ``seen_radius_m`` of its estimate, ...
        same_facing_deg: ... facing within this of the estimate's normal.
        min_tilt_distance_m: Tilt towards a board is computed from at least this horizontal distance.
        camera_height_m: Camera height above the floor when the robot does not state it
            (its ``config.camera_height_m``).
    """

    scan_steps: int = 8
    advance_m: float = 3.0
    max_advances: int = 15
    read_distance_m: float = 2.8
    max_read_tilt_deg: float = 30.0
    search_width: int = 640
    read_width: int = 640
    servo_iterations: int = 3
    max_explore_visits: int = 3
    threshold: float = 90.0
    render: RenderConfig = field(default_factory=RenderConfig)
    seen_radius_m: float = 1.5
    max_sign_losses: int = 2
    arrow_tolerance_deg: float = 25.0
    ambiguity_deg: float = 10.0
    max_replans: int = 4
    arrive_by_reading: bool = True
    arrive_distance_m: float = 1.0
    goal_tolerance_m: float = 0.3
    read_views: int = 3
    behind_m: float = 1.0
    min_reach_m: float = 1.0
    advance_reach: float = 2.0
    min_advance_m: float = 0.3
    unstick_m: float = 1.5
    unstuck_m: float = 0.5
    bump_turn_deg: float = 30.0
    stuck_advances: int = 3
    stuck_m: float = 2.0
    hub_min_m: float = 1.0
    visit_spacing_m: float = 2.0
    visit_fraction: float = 0.6
    min_visit_scan_steps: int = 4
    short_factor: float = 2.0
    wide_factor: float = 2.0
    same_facing_deg: float = 35.0
    min_tilt_distance_m: float = 0.5
    camera_height_m: float = 1.3


@dataclass(frozen=True, slots=True, kw_only=True)
class NavigateConfig:
    """Budgets of one episode.

    Attributes:
        max_legs: Legs run at most (a leg after a backtrack counts).
        max_backtracks: Returns to a junction at most.
        max_time_s: Robot-clock budget.
        trail_step_m: The way back is the odometry positions passed, one kept every this many metres.
        active: Parameters of each leg.
    """

    max_legs: int = 8
    max_backtracks: int = 4
    max_time_s: float = 1200.0
    trail_step_m: float = 0.5
    active: ActiveConfig = field(default_factory=ActiveConfig)
