"""Difficulty presets of SignScene-Sim: how close the simulator's worlds come to the real one.

``easy`` is the simulator as it was first built (branches at least 35 degrees apart, arrows
within 17.5 degrees of their branch, no people, glare, blur or distractor boards); its worlds and
recordings are byte-identical to those made before presets existed. ``realistic`` and ``hard``
add what real junctions and hand-held recordings have (GitHub issue 19):

* branch separations down to 25 degrees (a drawn layout has a narrow fork, one path turned to
  30-36 degrees from its neighbour at the hub, with chance 0.5, 0.7 in ``hard``) and schematic
  arrows up to 30 degrees off their branch's bearing, each row still naming exactly one branch;
* distractor boards (posters, ads and screens with text and arrows that are not navigational
  signs) and pillars that partly hide sign boards;
* people who walk between the camera and the signs;
* a recording that walks into only one or two branches (none or one in ``hard``), chosen
  without looking at the answer;
* motion blur from the camera's motion during a longer exposure, exposure changes, and glare
  on some sign faces;
* four options per query, as in the paper: where the query frame sees fewer branches, extra
  places on the open floor that are no branch (never an answer) fill it up.

>>> preset("realistic").min_separation_deg
25.0
>>> preset("easy").people
(0, 0)
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

from signscene.errors import ConfigError

__all__ = ["Difficulty", "DifficultyPreset", "preset", "PRESETS"]


class Difficulty(enum.StrEnum):
    """Named presets, easiest first."""

    EASY = "easy"
    REALISTIC = "realistic"
    HARD = "hard"


@dataclass(frozen=True, slots=True, kw_only=True)
class DifficultyPreset:
    """What a difficulty changes; every probability is per object (sign, frame) and in [0, 1].

    Attributes:
        difficulty: Its name.
        min_separation_deg: Smallest bearing gap, seen from a board, between two path branches
            it may point to.
        arrow_tolerance_deg: Largest gap between a branch's bearing and its arrow's.
        schematic_probability: Chance that a row's arrow is replaced by the neighbouring arrow
            (45 degrees on) when that one is still within ``arrow_tolerance_deg`` and still
            nearer to its branch than to any other (a schematic sign).
        unambiguous_margin_deg: A schematic arrow must be this much nearer its branch than any
            other path branch the board could refer to.
        arm_spread: Layouts: how far apart (0) or close together (1) arms may be drawn; 0 keeps
            the easy layouts.
        distractor_boards: (min, max) ads, posters and screens with text and arrows per world.
        occluder_probability: Chance that a pillar stands partly in front of each sign board.
        people: (min, max) people walking between the camera and the signs per recording.
        exposure_s: (min, max) exposure time of a frame; the camera's motion over it blurs it.
        long_exposure_probability: Chance a frame is exposed at the long end (dim light).
        exposure_change_probability: Chance a frame's exposure gain is off (auto-exposure lag).
        glare_probability: Chance each sign face is glossy and reflects a light.
        branches_entered: (min, max) branches the recording walks into (the others it only
            looks along), chosen without the answer; ``None``: all of them.
        close_pair_probability: Chance that a junction has one path branch turned close to its
            nearest neighbour, ``close_pair_hub_deg`` apart seen from the hub centre (a narrow
            fork). Boards stand off the centre and see the pair narrower or wider; a board
            still names only branches ``min_separation_deg`` apart as it sees them (layouts
            where no board can are drawn again).
        close_pair_hub_deg: (min, max) of that gap at the hub centre, degrees, drawn uniformly.
        four_options: Fill every query up to its four options (the paper's) with extra places
            that are no branch where the query frame sees fewer branches
            (:func:`signscene.sim.queries.query_options`); ``False``: one option per visible
            branch, two to four.
    """

    difficulty: Difficulty
    min_separation_deg: float
    arrow_tolerance_deg: float
    schematic_probability: float
    unambiguous_margin_deg: float
    arm_spread: float
    distractor_boards: tuple[int, int]
    occluder_probability: float
    people: tuple[int, int]
    exposure_s: tuple[float, float]
    long_exposure_probability: float
    exposure_change_probability: float
    glare_probability: float
    branches_entered: tuple[int, int] | None = None
    close_pair_probability: float = 0.0
    close_pair_hub_deg: tuple[float, float] = (30.0, 36.0)
    four_options: bool = False

    @property
    def has_effects(self) -> bool:
        """Whether recordings get people, blur, exposure changes or glare."""
        return self.difficulty is not Difficulty.EASY


PRESETS: dict[Difficulty, DifficultyPreset] = {
    Difficulty.EASY: DifficultyPreset(
        difficulty=Difficulty.EASY, min_separation_deg=35.0, arrow_tolerance_deg=17.5,
        schematic_probability=0.0, unambiguous_margin_deg=0.0, arm_spread=0.0,
        distractor_boards=(0, 0), occluder_probability=0.0, people=(0, 0),
        exposure_s=(0.0, 0.0), long_exposure_probability=0.0, exposure_change_probability=0.0,
        glare_probability=0.0),
    Difficulty.REALISTIC: DifficultyPreset(
        difficulty=Difficulty.REALISTIC, min_separation_deg=25.0, arrow_tolerance_deg=30.0,
        schematic_probability=0.35, unambiguous_margin_deg=12.0, arm_spread=0.6,
        distractor_boards=(1, 3), occluder_probability=0.35, people=(1, 3),
        exposure_s=(1 / 120, 1 / 20), long_exposure_probability=0.35,
        exposure_change_probability=0.2, glare_probability=0.3, branches_entered=(1, 2),
        close_pair_probability=0.5, four_options=True),
    Difficulty.HARD: DifficultyPreset(
        difficulty=Difficulty.HARD, min_separation_deg=25.0, arrow_tolerance_deg=30.0,
        schematic_probability=0.6, unambiguous_margin_deg=10.0, arm_spread=1.0,
        distractor_boards=(2, 5), occluder_probability=0.6, people=(2, 5),
        exposure_s=(1 / 100, 1 / 12), long_exposure_probability=0.5,
        exposure_change_probability=0.35, glare_probability=0.5, branches_entered=(0, 1),
        close_pair_probability=0.7, four_options=True),
}
"""Every preset by name."""


def preset(difficulty: Difficulty | str) -> DifficultyPreset:
    """The preset of a difficulty name.

    Raises:
        ConfigError: the name is not one of :class:`Difficulty`.
    """
    try:
        return PRESETS[Difficulty(difficulty)]
    except ValueError as exc:
        known = ", ".join(d.value for d in Difficulty)
        raise ConfigError(f"unknown difficulty {difficulty!r}; known: {known}") from exc
