"""Each provider against a real HTTP server on 127.0.0.1 speaking its wire format."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from pydantic import BaseModel, Field

from signscene.errors import BackendError, VLMResponseError
from signscene.vlm import (
    VLM,
    ChoiceOutput,
    FailureKind,
    JsonOutput,
    ReplayMissError,
    RetryPolicy,
    VLMCache,
    VLMCallError,
    VLMRequest,
    assistant,
    create_vlm,
    user,
)
from vlm_fakes import (  # noqa: F401 (offline, server, sign_image, sleeps: fixtures)
    FakeServer,
    Recorded,
    Reply,
    SleepRecorder,
    WireView,
    anthropic_reply,
    anthropic_tool_reply,
    error_reply,
    gemini_reply,
    openai_reply,
    view_anthropic,
    view_gemini,
    view_openai,
    offline,
    server,
    sign_image,
    sleeps,
)

SECRET = "sk-test-DO-NOT-LEAK-4f1c9b"


@dataclass(frozen=True)
class Wire:
    """How to talk to one provider's fake server."""

    name: str
    key_env: str
    spec: Callable[[str], str]
    text_reply: Callable[[str], Reply]
    structured_reply: Callable[[str, Any], Reply]
    """(schema name, data) -> the reply a structured-output call gets."""
    view: Callable[[Recorded], WireView]
    key_header: Callable[[dict[str, str]], str]


def _openai_structured(name: str, data: Any) -> Reply:
    import json

    return openai_reply(json.dumps(data))


def _gemini_structured(name: str, data: Any) -> Reply:
    import json

    return gemini_reply(json.dumps(data))


WIRES = [
    Wire(
        "openai",
        "OPENAI_API_KEY",
        lambda url: f"openai:qwen2.5-vl@{url}/v1",
        openai_reply,
        _openai_structured,
        view_openai,
        lambda h: h["authorization"].removeprefix("Bearer "),
    ),
    Wire(
        "gemini",
        "GEMINI_API_KEY",
        lambda url: f"gemini:gemini-2.5-pro@{url}",
        gemini_reply,
        _gemini_structured,
        view_gemini,
        lambda h: h["x-goog-api-key"],
    ),
    Wire(
        "anthropic",
        "ANTHROPIC_API_KEY",
        lambda url: f"anthropic:claude-sonnet-4-5@{url}",
        anthropic_reply,
        anthropic_tool_reply,
        view_anthropic,
        lambda h: h.get("x-api-key") or h["authorization"].removeprefix("Bearer "),
    ),
]


@pytest.fixture(params=WIRES, ids=[w.name for w in WIRES])
def wire(request: pytest.FixtureRequest) -> Wire:
    return request.param  # type: ignore[no-any-return]


def make_vlm(wire: Wire, server: FakeServer, tmp_path: Path, sleeps: SleepRecorder, **options: Any) -> VLM:
    options.setdefault("cache_path", tmp_path / "vlm.sqlite")
    options.setdefault("retry", RetryPolicy(seed=0))
    return create_vlm(wire.spec(server.url), sleep=sleeps, **options)


def ground_request(image: np.ndarray, **options: Any) -> VLMRequest:
    return VLMRequest.from_parts(
        "Select a letter in a circle that is closest to Toilets. Return the answer as [A].",
        image,
        purpose="ground",
        prompt_version="ground-test-1",
        output=ChoiceOutput(allowed=("A", "B", "C", "Escalator 1")),
        **options,
    )


class ParsedSign(BaseModel):
    forward: list[str] = Field(default_factory=list)
    left: list[str] = Field(default_factory=list)
    locational: list[str] = Field(default_factory=list)


# ------------------------------------------------------------------------------------- smoke


def test_grounding_request_and_reply(wire: Wire, server: FakeServer, tmp_path: Path, sleeps: SleepRecorder, sign_image: np.ndarray) -> None:
    server.push(wire.structured_reply("answer", {"answer": "B"}))
    vlm = make_vlm(wire, server, tmp_path, sleeps)
    reply = vlm.generate(ground_request(sign_image, system="You are a careful navigator."))

    assert reply.parsed == "B"
    assert (reply.provider, reply.cached, reply.attempts) == (wire.name, False, 1)
    assert reply.usage.input_tokens == 17 and reply.usage.output_tokens == 4
    assert reply.latency_s > 0

    (req,) = server.requests
    view = wire.view(req)
    assert view.model == vlm.model
    assert view.roles == ["user"]
    assert view.system == "You are a careful navigator."
    assert "closest to Toilets" in view.texts[0]
    (mime, image), = view.images
    assert mime == "image/png"
    assert image.shape == (768, 1024, 3)  # long side bounded to 1024 px
    assert view.schema is not None
    assert view.schema["properties"]["answer"]["enum"] == ["A", "B", "C", "Escalator 1"]


def test_free_text_answer_in_paper_format(wire: Wire, server: FakeServer, tmp_path: Path, sleeps: SleepRecorder, sign_image: np.ndarray) -> None:
    server.push(wire.text_reply("The subgoal is nearest the escalator, so: [escalator 1]"))
    vlm = make_vlm(wire, server, tmp_path, sleeps, structured_output=False)
    reply = vlm.generate(ground_request(sign_image))
    assert reply.parsed == "Escalator 1"
    assert wire.view(server.requests[0]).schema is None


def test_parse_json_with_schema(wire: Wire, server: FakeServer, tmp_path: Path, sleeps: SleepRecorder, sign_image: np.ndarray) -> None:
    server.push(wire.structured_reply("sign", {"forward": ["Gate 3"], "left": ["Toilets", "Lift"]}))
    vlm = make_vlm(wire, server, tmp_path, sleeps)
    request = VLMRequest.from_parts(
        sign_image, "Break down the directions sign.", purpose="parse", prompt_version="parse-test-1",
        output=JsonOutput(schema=ParsedSign, name="sign"),
    )
    reply = vlm.generate(request)
    assert isinstance(reply.parsed, ParsedSign)
    assert reply.parsed.left == ["Toilets", "Lift"]
    view = wire.view(server.requests[0])
    assert set(view.schema["properties"]) == {"forward", "left", "locational"}
    assert view.texts == ["Break down the directions sign."]


def test_paper_single_quoted_dict_reply(wire: Wire, server: FakeServer, tmp_path: Path, sleeps: SleepRecorder, sign_image: np.ndarray) -> None:
    server.push(wire.text_reply("```python\n{'forward': ['Gate 3'], 'locational': ['Level 2']}\n```"))
    vlm = make_vlm(wire, server, tmp_path, sleeps, structured_output=False)
    request = VLMRequest.from_parts(sign_image, "parse", purpose="parse", prompt_version="p1", output=JsonOutput(schema=ParsedSign))
    assert vlm.generate(request).parsed.locational == ["Level 2"]


def test_multi_turn_in_context_parsing(wire: Wire, server: FakeServer, tmp_path: Path, sleeps: SleepRecorder, sign_image: np.ndarray) -> None:
    server.push(wire.text_reply("{'forward': ['Exit']}"))
    vlm = make_vlm(wire, server, tmp_path, sleeps, structured_output=False)
    dictionary = np.full((64, 256, 3), 200, np.uint8)
    request = VLMRequest(
        messages=(
            user(dictionary, "The symbols in the image are associated to their semantic meaning through their index."),
            assistant("Understood."),
            user(sign_image, "Break down the directions sign you see in the image."),
        ),
        purpose="parse",
        prompt_version="parse-icl-1",
        output=JsonOutput(schema=ParsedSign),
    )
    assert vlm.generate(request).parsed.forward == ["Exit"]
    view = wire.view(server.requests[0])
    assert view.roles == ["user", "assistant", "user"]
    assert [im.shape for _, im in view.images] == [(64, 256, 3), (768, 1024, 3)]
    assert view.texts[1] == "Understood."


# ---------------------------------------------------------------------------------- failures


def test_malformed_body_is_a_recorded_failure(wire: Wire, server: FakeServer, tmp_path: Path, sleeps: SleepRecorder, sign_image: np.ndarray) -> None:
    server.push(Reply(status=200, body=b'{"choices": [ {not json'))
    vlm = make_vlm(wire, server, tmp_path, sleeps)
    with pytest.raises(VLMCallError) as info:
        vlm.generate(ground_request(sign_image))
    assert info.value.kind is FailureKind.PROTOCOL
    assert info.value.attempts == 1 and len(server.requests) == 1  # not retried
    assert sleeps.delays == []


def test_malformed_json_content(wire: Wire, server: FakeServer, tmp_path: Path, sleeps: SleepRecorder, sign_image: np.ndarray) -> None:
    server.push(wire.text_reply("{'forward': ['Gate 3'"))
    vlm = make_vlm(wire, server, tmp_path, sleeps, structured_output=False)
    request = VLMRequest.from_parts(sign_image, "parse", purpose="parse", prompt_version="p1", output=JsonOutput(schema=ParsedSign))
    with pytest.raises(VLMResponseError) as info:
        vlm.generate(request)
    assert info.value.field_path == "$"


def test_answer_outside_allowed_letters(wire: Wire, server: FakeServer, tmp_path: Path, sleeps: SleepRecorder, sign_image: np.ndarray) -> None:
    server.push(wire.text_reply("[D]"))
    vlm = make_vlm(wire, server, tmp_path, sleeps, structured_output=False)
    with pytest.raises(VLMResponseError) as info:
        vlm.generate(ground_request(sign_image))
    assert info.value.field_path == "answer"
    assert "[D]" in str(info.value)
    assert len(server.requests) == 1  # a bad answer is not a transport failure: no retry


def test_429_then_success(wire: Wire, server: FakeServer, tmp_path: Path, sleeps: SleepRecorder, sign_image: np.ndarray) -> None:
    server.push(error_reply(429, "slow down"), wire.text_reply("[A]"))
    vlm = make_vlm(wire, server, tmp_path, sleeps, structured_output=False)
    reply = vlm.generate(ground_request(sign_image))
    assert (reply.parsed, reply.attempts) == ("A", 2)
    assert len(server.requests) == 2
    assert len(sleeps.delays) == 1 and 1.0 <= sleeps.delays[0] < 1.5  # base 1 s, jitter 50 %


def test_500_twice_fails_after_two_attempts(wire: Wire, server: FakeServer, tmp_path: Path, sleeps: SleepRecorder, sign_image: np.ndarray) -> None:
    server.push(error_reply(500), error_reply(500), wire.text_reply("[A]"))
    vlm = make_vlm(wire, server, tmp_path, sleeps)
    with pytest.raises(VLMCallError) as info:
        vlm.generate(ground_request(sign_image))
    error = info.value
    assert (error.status, error.attempts, error.kind) == (500, 2, FailureKind.STATUS)
    assert "after 2 attempts" in str(error) and wire.name in str(error)
    assert len(server.requests) == 2
    assert len(vlm.cache) == 0  # failures are not cached


def test_400_is_not_retried(wire: Wire, server: FakeServer, tmp_path: Path, sleeps: SleepRecorder, sign_image: np.ndarray) -> None:
    server.push(error_reply(400, "bad request"), wire.text_reply("[A]"))
    vlm = make_vlm(wire, server, tmp_path, sleeps)
    with pytest.raises(VLMCallError) as info:
        vlm.generate(ground_request(sign_image))
    assert (info.value.status, info.value.attempts) == (400, 1)
    assert len(server.requests) == 1


def test_hang_past_the_timeout(wire: Wire, server: FakeServer, tmp_path: Path, sleeps: SleepRecorder, sign_image: np.ndarray) -> None:
    server.push(Reply.hang(5.0), Reply.hang(5.0))
    vlm = make_vlm(wire, server, tmp_path, sleeps)
    start = time.perf_counter()
    with pytest.raises(VLMCallError) as info:
        vlm.generate(ground_request(sign_image, timeout_s=0.4))
    elapsed = time.perf_counter() - start
    assert info.value.kind is FailureKind.TIMEOUT and info.value.attempts == 2
    assert "0.4 s" in str(info.value)
    assert 0.7 < elapsed < 3.0
    assert len(server.requests) == 2


def test_timeout_then_success(wire: Wire, server: FakeServer, tmp_path: Path, sleeps: SleepRecorder, sign_image: np.ndarray) -> None:
    server.push(Reply.hang(5.0), wire.text_reply("[C]"))
    vlm = make_vlm(wire, server, tmp_path, sleeps, structured_output=False, ground_timeout_s=0.3)
    reply = vlm.generate(ground_request(sign_image))
    assert (reply.parsed, reply.attempts) == ("C", 2)


def test_connection_refused_is_retried(wire: Wire, tmp_path: Path, sleeps: SleepRecorder, sign_image: np.ndarray) -> None:
    with FakeServer() as closed:
        url = closed.url
    vlm = create_vlm(wire.spec(url), no_cache=True, sleep=sleeps)
    with pytest.raises(VLMCallError) as info:
        vlm.generate(ground_request(sign_image, timeout_s=2.0))
    assert info.value.kind is FailureKind.CONNECTION and info.value.attempts == 2
    assert len(sleeps.delays) == 1


# ------------------------------------------------------------------------------ cache, replay


def test_cache_hit_sends_no_request(wire: Wire, server: FakeServer, tmp_path: Path, sleeps: SleepRecorder, sign_image: np.ndarray) -> None:
    server.push(wire.text_reply("[B]"))
    vlm = make_vlm(wire, server, tmp_path, sleeps, structured_output=False)
    first = vlm.generate(ground_request(sign_image))
    assert len(server.requests) == 1
    second = vlm.generate(ground_request(sign_image.copy()))
    assert len(server.requests) == 1  # unchanged
    assert (second.cached, second.attempts, second.parsed) == (True, 0, "B")
    assert second.latency_s == pytest.approx(first.latency_s)
    assert second.usage == first.usage

    # A fresh client on the same file (another process, a later run) hits too.
    again = make_vlm(wire, server, tmp_path, sleeps, structured_output=False)
    assert again.generate(ground_request(sign_image)).cached
    assert len(server.requests) == 1

    # Anything that changes the reply misses: another image, prompt version or candidate set.
    server.push(wire.text_reply("[A]"), wire.text_reply("[A]"))
    other = sign_image.copy()
    other[0, 0] = 1
    assert not vlm.generate(ground_request(other)).cached
    bumped = VLMRequest(
        messages=ground_request(sign_image).messages, purpose="ground", prompt_version="ground-test-2",
        output=ChoiceOutput(allowed=("A", "B", "C", "Escalator 1")),
    )
    assert not vlm.generate(bumped).cached
    assert len(server.requests) == 3


def test_no_cache(wire: Wire, server: FakeServer, tmp_path: Path, sleeps: SleepRecorder, sign_image: np.ndarray) -> None:
    server.push(wire.text_reply("[B]"), wire.text_reply("[B]"))
    vlm = make_vlm(wire, server, tmp_path, sleeps, structured_output=False, cache_path=None, no_cache=True)
    assert vlm.cache is None
    vlm.generate(ground_request(sign_image))
    assert not vlm.generate(ground_request(sign_image)).cached
    assert len(server.requests) == 2


def test_replay(wire: Wire, server: FakeServer, tmp_path: Path, sleeps: SleepRecorder, sign_image: np.ndarray) -> None:
    replaying = make_vlm(wire, server, tmp_path, sleeps, structured_output=False, replay=True)
    with pytest.raises(ReplayMissError) as info:
        replaying.generate(ground_request(sign_image))
    message = str(info.value)
    assert wire.name in message and replaying.model in message and "without --replay" in message
    assert server.requests == []

    server.push(wire.text_reply("[C]"))
    make_vlm(wire, server, tmp_path, sleeps, structured_output=False).generate(ground_request(sign_image))
    reply = replaying.generate(ground_request(sign_image))
    assert (reply.cached, reply.parsed) == (True, "C")
    assert len(server.requests) == 1


# ------------------------------------------------------------------------------------ secrets


def test_key_is_sent_but_never_kept_in_sight(
    wire: Wire, server: FakeServer, tmp_path: Path, sleeps: SleepRecorder, sign_image: np.ndarray, monkeypatch: pytest.MonkeyPatch,
    caplog: pytest.LogCaptureFixture,
) -> None:
    monkeypatch.setenv(wire.key_env, SECRET)
    caplog.set_level("DEBUG")
    # The server echoes the key in its error message: it must be scrubbed from ours.
    server.push(wire.text_reply("[A]"), error_reply(401, f"invalid key {SECRET}"))
    vlm = make_vlm(wire, server, tmp_path, sleeps, structured_output=False)
    reply = vlm.generate(ground_request(sign_image))
    assert wire.key_header(server.requests[0].headers) == SECRET

    with pytest.raises(VLMCallError) as info:
        vlm.generate(ground_request(sign_image, temperature=0.5))
    exposed = [repr(vlm), str(vlm), vlm.spec, repr(vars(vlm)), repr(reply), str(reply.to_record()), str(info.value), repr(info.value)]
    exposed += [repr(row) for row in vlm.cache.rows()]
    exposed.append(caplog.text)
    for text in exposed:
        assert SECRET not in text
    assert SECRET not in (tmp_path / "vlm.sqlite").read_bytes().decode("latin-1")


def test_hosted_model_without_key(wire: Wire) -> None:
    spec = wire.spec("http://unused").split("@")[0]
    with pytest.raises(BackendError) as info:
        create_vlm(spec, no_cache=True)
    assert wire.key_env in str(info.value)


def test_local_server_runs_without_key(wire: Wire, server: FakeServer, tmp_path: Path, sleeps: SleepRecorder, sign_image: np.ndarray) -> None:
    server.push(wire.text_reply("[A]"))
    vlm = make_vlm(wire, server, tmp_path, sleeps, structured_output=False)
    assert vlm.generate(ground_request(sign_image)).parsed == "A"
    assert wire.key_header(server.requests[0].headers) == "not-needed"


def test_cache_file_is_shared_by_providers_without_collisions(server: FakeServer, tmp_path: Path, sleeps: SleepRecorder, sign_image: np.ndarray) -> None:
    cache_path = tmp_path / "shared.sqlite"
    answers = {"openai": "A", "gemini": "B", "anthropic": "C"}
    for w in WIRES:
        server.push(w.text_reply(f"[{answers[w.name]}]"))
        vlm = make_vlm(w, server, tmp_path, sleeps, structured_output=False, cache_path=cache_path)
        assert vlm.generate(ground_request(sign_image)).parsed == answers[w.name]
    for w in WIRES:
        vlm = make_vlm(w, server, tmp_path, sleeps, structured_output=False, cache_path=cache_path)
        reply = vlm.generate(ground_request(sign_image))
        assert reply.cached and reply.parsed == answers[w.name]
    assert len(VLMCache(cache_path)) == 3


def _wire_parameters(name: str, body: dict[str, Any]) -> dict[str, Any]:
    if name == "openai":
        return {k: body.get(k) for k in ("temperature", "max_tokens", "max_completion_tokens", "reasoning_effort")}
    if name == "gemini":
        config = body.get("generationConfig", {})
        return {"temperature": config.get("temperature"), "max_tokens": config.get("maxOutputTokens"), "thinking": config.get("thinkingConfig")}
    return {k: body.get(k) for k in ("temperature", "max_tokens")}


@pytest.mark.parametrize("provider_options", [{}, {"extra": True}], ids=["defaults", "options"])
def test_generation_parameters_on_the_wire(
    wire: Wire, provider_options: dict[str, Any], server: FakeServer, tmp_path: Path, sleeps: SleepRecorder, sign_image: np.ndarray
) -> None:
    extra = {
        "openai": {"reasoning_effort": "low", "max_tokens_param": "max_completion_tokens"},
        "gemini": {"thinking_budget": 128},
        "anthropic": {"default_max_tokens": 99},
    }[wire.name] if provider_options else {}
    server.push(wire.text_reply("[A]"), wire.text_reply("[A]"))
    vlm = make_vlm(wire, server, tmp_path, sleeps, structured_output=False, **extra)
    vlm.generate(ground_request(sign_image))
    vlm.generate(ground_request(sign_image, temperature=0.2, max_tokens=64))
    plain, tuned = (_wire_parameters(wire.name, r.json) for r in server.requests)
    if wire.name == "openai":
        assert plain == {"temperature": None, "max_tokens": None, "max_completion_tokens": None, "reasoning_effort": extra.get("reasoning_effort")}
        field = extra.get("max_tokens_param", "max_tokens")  # a non-OpenAI server defaults to max_tokens
        assert tuned["temperature"] == 0.2 and tuned[field] == 64
    elif wire.name == "gemini":
        assert plain["temperature"] is None and plain["max_tokens"] is None
        assert tuned["temperature"] == 0.2 and tuned["max_tokens"] == 64
        thinking = plain["thinking"] or {}
        assert thinking.get("thinkingBudget", thinking.get("thinking_budget")) == extra.get("thinking_budget")
    else:
        assert plain == {"temperature": None, "max_tokens": extra.get("default_max_tokens", 2048)}
        assert tuned == {"temperature": 0.2, "max_tokens": 64}
