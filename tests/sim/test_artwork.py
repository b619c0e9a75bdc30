"""Held-out simulator artwork: every symbol draws, arrows point the right way, determinism."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import ndimage

from signscene.errors import ConfigError, DataError
from signscene.instructions import Instruction, InstructionKind, meaning
from signscene.sim.artwork import PICTOGRAM_STYLES, SYMBOL_STYLES, default_pictogram, draw_sim_symbol

_ARROWS = [i for i in Instruction if meaning(i).kind is InstructionKind.ARROW and i is not Instruction.U_TURN]
_COMPOUNDS = [i for i in Instruction if meaning(i).kind is InstructionKind.COMPOUND]
_CONTAINED = ("disc", "panel")


def _ink(style: str, instr: Instruction, size: int = 96) -> np.ndarray:
    """The arrow's own pixels: the ink, or for disc/panel styles the hole cut in them."""
    alpha = draw_sim_symbol(instr, size, style=style)[..., 3].astype(np.float64)
    if style not in _CONTAINED:
        return alpha > 127
    # The hole: transparent regions not connected to the border.
    labels, _ = ndimage.label(alpha < 128)
    outside = set(np.unique(np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]])))
    return (labels > 0) & ~np.isin(labels, list(outside))


def _frame(mask: np.ndarray, direction: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Coordinates of mask pixels along ``direction`` (image x right, y down) and across it."""
    ys, xs = np.nonzero(mask)
    pts = np.stack([xs, ys], axis=1).astype(np.float64)
    normal = np.array([-direction[1], direction[0]])
    return pts @ direction, pts @ normal


def _end_spread(along: np.ndarray, across: np.ndarray, *, front: bool, frac: float = 0.3) -> float:
    lo, hi = along.min(), along.max()
    cut = hi - frac * (hi - lo) if front else lo + frac * (hi - lo)
    sel = along >= cut if front else along <= cut
    return float(np.ptp(across[sel]))


def _image_direction(bearing_rad: float) -> np.ndarray:
    return np.array([-math.sin(bearing_rad), -math.cos(bearing_rad)])


@pytest.mark.parametrize("style", SYMBOL_STYLES)
@pytest.mark.parametrize("pictogram", [None, *PICTOGRAM_STYLES])
def test_smoke_every_instruction_and_style_draws(style: str, pictogram: str | None) -> None:
    for instr in Instruction:
        img = draw_sim_symbol(instr, 40, style=style, color=(10, 20, 30), pictogram=pictogram)
        assert img.shape == (40, 40, 4) and img.dtype == np.uint8
        assert (img[..., :3] == (10, 20, 30)).all()
        alpha = img[..., 3]
        coverage = float((alpha > 127).mean())
        assert alpha.max() == 255 and 0.04 < coverage < 0.9, (instr, coverage)
        if style not in _CONTAINED:
            assert alpha[0, 0] == alpha[0, -1] == alpha[-1, 0] == alpha[-1, -1] == 0


def test_cardinality_styles() -> None:
    assert len(SYMBOL_STYLES) >= 6 and len(set(SYMBOL_STYLES)) == len(SYMBOL_STYLES)
    assert len(PICTOGRAM_STYLES) >= 3
    assert {default_pictogram(s) for s in SYMBOL_STYLES} == set(PICTOGRAM_STYLES)


@pytest.mark.parametrize("style", SYMBOL_STYLES)
@pytest.mark.parametrize("instr", _ARROWS)
def test_numerical_arrow_head_lies_along_its_bearing(style: str, instr: Instruction) -> None:
    bearing = meaning(instr).bearing_rad
    assert bearing is not None
    along, across = _frame(_ink(style, instr), _image_direction(bearing))
    head, tail = _end_spread(along, across, front=True), _end_spread(along, across, front=False)
    assert head > 1.3 * tail, (head, tail)
    # The arrow is longer along its bearing than across it.
    assert np.ptp(along) > np.ptp(across)


@pytest.mark.parametrize("style", SYMBOL_STYLES)
@pytest.mark.parametrize("instr", _COMPOUNDS)
def test_numerical_compound_runs_first_leg_then_head_along_second(style: str, instr: Instruction) -> None:
    m = meaning(instr)
    assert m.first_leg_rad is not None and m.second_leg_rad is not None
    mask = _ink(style, instr)
    d1, d2 = _image_direction(m.first_leg_rad), _image_direction(m.second_leg_rad)
    along2, across2 = _frame(mask, d2)
    along1, across1 = _frame(mask, -d1)
    head = _end_spread(along2, across2, front=True, frac=0.35)
    tail = _end_spread(along1, across1, front=True, frac=0.12)
    assert head > 1.3 * tail, (head, tail)
    # The head's end is where the second leg leads, the tail's where the first leg starts.
    ys, xs = np.nonzero(mask)
    centre = np.array([xs.mean(), ys.mean()])
    tip = np.stack([xs, ys], axis=1)[np.argmax(along2)]
    assert (tip - centre) @ d2 > 0 and (tip - centre) @ d1 > -0.25 * mask.shape[0]


@pytest.mark.parametrize("style", SYMBOL_STYLES)
def test_numerical_u_turn_comes_back_down_on_the_right(style: str) -> None:
    mask = _ink(style, Instruction.U_TURN)
    ys, _ = np.nonzero(mask)
    band = mask.copy()
    band[: int(ys.min() + 0.7 * np.ptp(ys))] = False
    labels, count = ndimage.label(band)
    assert count == 2  # the leg going up and the head coming down
    parts = [np.nonzero(labels == k)[1] for k in (1, 2)]
    left, right = sorted(parts, key=lambda xs: xs.mean())
    assert np.ptp(right) > 1.3 * np.ptp(left), (np.ptp(right), np.ptp(left))


@pytest.mark.parametrize("pictogram", PICTOGRAM_STYLES)
@pytest.mark.parametrize("up,down", [(Instruction.UP_STAIRS, Instruction.DOWN_STAIRS),
                                     (Instruction.UP_ESCALATOR, Instruction.DOWN_ESCALATOR)])
def test_numerical_down_pictogram_is_the_up_one_mirrored(pictogram: str, up: Instruction,
                                                          down: Instruction) -> None:
    a = draw_sim_symbol(up, 64, style="chevron_line", pictogram=pictogram)[..., 3] / 255.0
    b = draw_sim_symbol(down, 64, style="chevron_line", pictogram=pictogram)[..., 3] / 255.0
    mirrored_overlap = float((a[:, ::-1] * b).sum())
    assert mirrored_overlap > 1.2 * float((a * b).sum())
    assert not np.array_equal(a, b)


@pytest.mark.parametrize("pictogram", PICTOGRAM_STYLES)
def test_numerical_all_symbols_of_a_family_differ(pictogram: str) -> None:
    drawn = [draw_sim_symbol(i, 32, style="panel", pictogram=pictogram)[..., 3].tobytes()
             for i in Instruction]
    assert len(set(drawn)) == len(drawn)


def test_determinism_and_fresh_arrays() -> None:
    a = draw_sim_symbol(Instruction.LIFT, 48, style="rounded")
    b = draw_sim_symbol("lift", 48, style="rounded")
    assert np.array_equal(a, b) and a is not b
    a[...] = 0
    assert draw_sim_symbol(Instruction.LIFT, 48, style="rounded")[..., 3].max() == 255


def test_exception_bad_arguments() -> None:
    with pytest.raises(ConfigError, match="chevron_line"):
        draw_sim_symbol(Instruction.LEFT, 32, style="plain")
    with pytest.raises(ConfigError, match="iso"):
        draw_sim_symbol(Instruction.LIFT, 32, style="disc", pictogram="cartoon")
    with pytest.raises(ConfigError):
        draw_sim_symbol(Instruction.LEFT, 4, style="disc")
    with pytest.raises(ConfigError):
        draw_sim_symbol(Instruction.LEFT, 32, style="disc", color=(0, 0, 300))
    with pytest.raises(DataError):
        draw_sim_symbol("sideways", 32, style="disc")
