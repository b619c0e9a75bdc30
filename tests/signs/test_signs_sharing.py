"""Hand-built cases for the layout's spacing and rule tests (signs.sharing)."""

from __future__ import annotations

import numpy as np

from signscene.signs.sharing import RuleFinder, longest_run, name_step, rule_between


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
    # A board whose light falls off from left to right (30 Lab units across), with noise.
    rng = np.random.default_rng(0)
    lab = np.zeros((40, 100, 3), np.float32)
    lab[..., 0] = np.linspace(210, 180, 100)[None, :]
    lab[..., 1:] = 128
    lab += rng.normal(0, 1.5, lab.shape).astype(np.float32)
    rules = RuleFinder(lab=lab, threshold=7.0)
    upper, lower = (10.0, 0.0, 90.0, 10.0), (10.0, 20.0, 90.0, 30.0)
    assert not rules.between(upper, lower)  # uneven light is no rule
    feet = lab.copy()
    for x in range(10, 90, 13):  # the feet of bold capitals: 60 % of the row, in pieces
        feet[11, x : x + 8, 0] -= 80
    assert not RuleFinder(lab=feet, threshold=7.0).between(upper, lower)
    faint = lab.copy()
    faint[15, 12:88, 0] -= 12  # a thin, faint grey rule across the column
    assert RuleFinder(lab=faint, threshold=7.0).between(upper, lower)
    assert rule_between(RuleFinder(lab=faint, threshold=7.0), upper, lower)
    assert not rule_between(None, upper, lower)


def test_a_blurred_thin_rule_is_found_and_noise_is_not() -> None:
    import cv2

    from signscene.signs.layout import rule_threshold

    # Dark grey ink on a light board (contrast 84), a 1 px rule 34 units darker, blurred as a
    # handheld photo blurs it (sigma 1.5 px): its peak is left at about 9 units, below a
    # threshold of 12 % of the contrast (10.1).
    rng = np.random.default_rng(1)
    board = np.full((40, 100), 205.0, np.float32)
    ruled = board.copy()
    ruled[20, 12:88] -= 34
    threshold = rule_threshold(84.0)
    assert threshold < 0.12 * 84.0
    upper, lower = (10.0, 0.0, 90.0, 8.0), (10.0, 32.0, 90.0, 40.0)
    for image, has_rule in ((board, False), (ruled, True)):
        lab = np.zeros((40, 100, 3), np.float32)
        lab[..., 0] = cv2.GaussianBlur(image, (0, 0), 1.5)
        lab[..., 1:] = 128
        lab += rng.normal(0, 1.0, lab.shape).astype(np.float32)
        assert RuleFinder(lab=lab, threshold=threshold).between(upper, lower) is has_rule
