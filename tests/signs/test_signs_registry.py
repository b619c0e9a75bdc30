"""The sign parser registry: names, unknown-name errors, a canned parser registered per test."""

from __future__ import annotations

import doctest
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest

from signscene.errors import ConfigError
from signscene.signs import registry
from signscene.signs.base import ParseResult
from signscene.signs.registry import (
    PARSERS,
    ParserSpec,
    parser_names,
    register_parser,
    unregister_parser,
)
from signscene.signs.understand import make_parser


class CannedParser:
    name = "canned"

    def __init__(self, **received: Any) -> None:
        self.received = received

    def parse(self, image: np.ndarray) -> ParseResult:
        raise NotImplementedError


@pytest.fixture
def canned() -> Iterator[ParserSpec]:
    spec = ParserSpec(name="canned", factory=CannedParser, description="a test's canned parser")
    register_parser(spec)
    yield spec
    unregister_parser("canned")


def test_smoke_doctests() -> None:
    assert doctest.testmod(registry).failed == 0


def test_builtin_names_keep_the_cli_order() -> None:
    assert PARSERS == ("offline", "vlm", "agrawal", "reasonnav")
    assert parser_names() == list(PARSERS)


def test_exception_unknown_name_lists_the_known_ones(canned: ParserSpec) -> None:
    with pytest.raises(ConfigError, match="unknown parser 'sideways'; choose one of offline, vlm, agrawal, reasonnav, canned"):
        make_parser("sideways")
    with pytest.raises(ConfigError, match="already registered"):
        register_parser(canned)
    with pytest.raises(ConfigError, match="built-in"):
        unregister_parser("offline")


def test_registered_parser_gets_the_vlm_arguments(canned: ParserSpec) -> None:
    parser = make_parser("canned", vlm_spec="scripted:test", vlm_options={"replay": True})
    assert isinstance(parser, CannedParser)
    assert parser.received == {"vlm_spec": "scripted:test", "vlm_options": {"replay": True}, "prompts": "canned"}


def test_unregistered_parser_is_unknown_again(canned: ParserSpec) -> None:
    unregister_parser("canned")
    with pytest.raises(ConfigError, match="unknown parser 'canned'"):
        make_parser("canned")
    register_parser(canned)
