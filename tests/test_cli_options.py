"""Command-line options derived from config dataclasses (signscene.cli.options)."""

from __future__ import annotations

import argparse
from dataclasses import dataclass

import pytest

from signscene.bench.config import BenchConfig
from signscene.cli import build_parser
from signscene.cli.options import add_config_option, config_default, config_help
from signscene.fuse.keyframes import KeyframeConfig
from signscene.pipeline.config import BuildConfig
from signscene.reason.factory import ReasonerConfig


@dataclass(frozen=True, slots=True, kw_only=True)
class _Toy:
    """A toy config.

    Attributes:
        name: the detector (:mod:`~signscene.perception.registry` lists them,
            ``"none"`` for none).
        radius_m: how far, in metres (5 % more than needed).
        fast: cut corners.
        careful: check twice.
    """

    name: str | None = "ocr"
    radius_m: float = 1.5
    fast: bool = False
    careful: bool = True


def _derived() -> dict[tuple[str, str], argparse.Action]:
    parser = build_parser(lazy=False)
    commands = next(a for a in parser._actions if a.dest == "command")
    return {
        (command, action.option_strings[0]): action
        for command, sub in commands.choices.items()  # type: ignore[union-attr]
        for action in sub._actions
        if getattr(action, "config_field", None) is not None
    }


def test_every_derived_flag_defaults_to_its_field_and_has_help() -> None:
    derived = _derived()
    for action in derived.values():
        cls, name = action.config_field  # type: ignore[attr-defined]
        assert action.default == config_default(cls, name), action.option_strings
        assert action.help and action.help.strip(), action.option_strings
    flags = {command: {flag for c, flag in derived if c == command} for command in ("build", "bench", "ground", "navigate")}
    assert flags["build"] == {"--signs", "--structures", "--paths", "--depth", "--masks", "--stride", "--no-keyframes"}
    assert flags["bench"] == flags["build"] | {"--method", "--seed", "--parser", "--reasoner", "--threshold", "--min-confidence"}
    assert flags["ground"] == {"--reasoner", "--threshold"}
    assert flags["navigate"] == {"--goal", "--seed", "--env", "--hops", "--signs", "--paths", "--structures"}


def test_derived_flags_parse_into_the_configs_defaults() -> None:
    parser = build_parser()
    args = parser.parse_args(["bench", "data", "--out", "runs"])
    assert (args.signs, args.structures, args.paths, args.depth, args.masks, args.stride) == ("ocr", "geometric", "seeded",
                                                                                             None, None, 1)
    assert args.keyframes is True and args.reasoner == "geometric" and args.threshold == 90.0
    assert (args.method, args.seed, args.parser, args.min_confidence) == ("signscene", 0, "offline", 1)
    changed = parser.parse_args(["bench", "data", "--out", "runs", "--no-keyframes", "--threshold", "80", "--stride", "2",
                                 "--min-confidence", "0", "--reasoner", "vlm"])
    assert changed.keyframes is False and changed.threshold == 80.0 and changed.stride == 2 and changed.min_confidence == 0
    assert changed.reasoner == "vlm"
    with pytest.raises(SystemExit):
        parser.parse_args(["bench", "data", "--out", "runs", "--reasoner", "oracle"])  # choices kept
    assert (BenchConfig().method, BuildConfig().stride, KeyframeConfig().enabled, ReasonerConfig().threshold) == (
        "signscene", 1, True, 90.0)


def test_help_comes_from_the_attributes_section() -> None:
    assert config_help(_Toy) == {
        "name": "the detector (registry lists them, 'none' for none).",
        "radius_m": "how far, in metres (5 % more than needed).",
        "fast": "cut corners.",
        "careful": "check twice.",
    }
    parser = argparse.ArgumentParser()
    name = add_config_option(parser, _Toy, "name")
    radius = add_config_option(parser, _Toy, "radius_m")
    add_config_option(parser, _Toy, "fast")
    add_config_option(parser, _Toy, "careful", "--no-careful")
    assert name.help == "the detector (registry lists them, 'none' for none) (default: ocr)"
    assert radius.option_strings == ["--radius-m"] and radius.help.endswith("(default: 1.5)")
    assert "5 %" in parser.format_help()  # a literal percent sign survives argparse's formatting
    args = parser.parse_args(["--radius-m", "2", "--fast", "--no-careful"])
    assert (args.name, args.radius_m, args.fast, args.careful) == ("ocr", 2.0, True, False)
    assert parser.parse_args([]).careful is True


def test_flags_that_cannot_be_derived_are_refused() -> None:
    parser = argparse.ArgumentParser()
    with pytest.raises(TypeError, match="--no-NAME"):
        add_config_option(parser, _Toy, "careful")
    with pytest.raises(TypeError, match="no field 'speed'"):
        add_config_option(parser, _Toy, "speed")
    with pytest.raises(TypeError, match="type="):
        add_config_option(parser, BenchConfig, "oracle")  # a tuple needs its own parser
