"""The reasoner registry: names, unknown-name errors, a reasoner registered by a test and
created through the same paths as the built-ins (``make_reasoner``, ``ReasonerConfig``)."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from signscene.errors import ConfigError
from signscene.instructions import Instruction
from signscene.reason.factory import ReasonerConfig, make_reasoner
from signscene.reason.geometric import GeometricReasoner
from signscene.reason.ground import Decision
from signscene.reason.registry import (
    REASONERS,
    ReasonerSpec,
    reasoner_names,
    register_reasoner,
    unregister_reasoner,
)


class FirstCandidate:
    """Always the alphabetically first candidate: a stand-in a plugin could register."""

    name = "first"

    def decide(self, topdown, *, location: str, instruction: Instruction, cues=()) -> Decision:  # noqa: ANN001
        labels = sorted(c.label for c in topdown.candidates)
        return Decision(answer=labels[0] if labels else None, reason="first candidate")


@pytest.fixture
def first() -> Iterator[ReasonerSpec]:
    spec = ReasonerSpec(name="first", factory=lambda **_: FirstCandidate(), description="the first candidate")
    register_reasoner(spec)
    yield spec
    unregister_reasoner("first")


def test_builtins_and_unknown_names() -> None:
    assert REASONERS == ("geometric", "vlm") and reasoner_names()[:2] == ["geometric", "vlm"]
    assert isinstance(make_reasoner("geometric"), GeometricReasoner)
    with pytest.raises(ConfigError, match="unknown reasoner 'coin'; choose one of geometric, vlm"):
        make_reasoner("coin")
    with pytest.raises(ConfigError, match="cannot unregister the built-in reasoner 'vlm'"):
        unregister_reasoner("vlm")


def test_a_registered_reasoner_is_made_by_name_everywhere(first: ReasonerSpec) -> None:
    assert reasoner_names() == ["geometric", "vlm", "first"]
    assert isinstance(make_reasoner("first"), FirstCandidate)
    assert isinstance(ReasonerConfig(name="first").create(), FirstCandidate)
    with pytest.raises(ConfigError, match="already registered"):
        register_reasoner(first)


def test_unregistered_reasoner_is_unknown_again(first: ReasonerSpec) -> None:
    unregister_reasoner("first")
    with pytest.raises(ConfigError, match="unknown reasoner 'first'"):
        make_reasoner("first")
    register_reasoner(first)  # the fixture removes it again
