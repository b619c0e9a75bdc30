"""Hand-built cases for the layout's spacing and rule tests (signs.sharing)."""

from __future__ import annotations

import numpy as np

from signscene.signs.sharing import longest_run, name_step, rule_between


def test_name_step_finds_the_names_among_wrapped_lines_despite_jitter() -> None:
    # Four wrapped steps near 24 px and four name steps near 31 px (a ratio of 1.3 at
    # most between neighbours: the boxes' centres jitter with the letters).
    steps = [21.0, 23.5, 24.0, 24.0, 30.5, 31.0, 32.0, 32.0]
    assert name_step(steps, 35.0) == 31.5


def test_name_step_of_one_list_is_its_median() -> None:
    assert name_step([47.0, 48.0, 49.0, 50.0], 60.0) == 48.5
    assert name_step([], 60.0) == 60.0


def test_name_step_uses_the_steps_across_rules_only_for_touching_lines() -> None:
    # One wrapped name on a ruled board: its lines touch (step below 1.1 text heights).
    assert name_step([30.0], 48.0, ruled=[48.0, 49.0, 47.0], text_h=34.0) == 48.0
    # Two names of a group, spaced as a list: the wider steps across rules do not count.
    assert name_step([48.0], 70.0, ruled=[70.0, 71.0], text_h=34.0) == 48.0


def test_longest_run() -> None:
    rows = np.array([[1, 1, 0, 1, 1, 1, 0], [0, 1, 1, 1, 1, 0, 0]], bool)
    assert longest_run(rows) == 4
    assert longest_run(np.zeros((3, 5), bool)) == 0


def test_a_rule_is_unbroken_and_letter_feet_are_not() -> None:
    mask = np.zeros((40, 100), bool)
    upper, lower = (10.0, 0.0, 90.0, 10.0), (10.0, 20.0, 90.0, 30.0)
    # The feet of bold capitals: 60 % of the row inked, in pieces 8 px wide.
    for x in range(10, 90, 13):
        mask[11, x : x + 8] = True
    assert not rule_between(mask, upper, lower)
    mask[15, 12:88] = True  # a thin rule across the column
    assert rule_between(mask, upper, lower)
    assert not rule_between(None, upper, lower)
