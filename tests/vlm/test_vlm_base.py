"""The shared call path (retries, timeouts, validation, request checks) through the scripted VLM."""

from __future__ import annotations

import random
from pathlib import Path

import numpy as np
import pytest

from signscene.errors import BackendError, ConfigError, DataError, VLMResponseError
from signscene.vlm import (
    DEFAULT_TIMEOUTS_S,
    ChoiceOutput,
    FailureKind,
    JsonOutput,
    Purpose,
    RetryPolicy,
    ScriptedVLM,
    VLMCache,
    VLMCallError,
    VLMRequest,
    assistant,
    create_vlm,
    user,
)
from vlm_fakes import SleepRecorder, offline, sleeps  # noqa: F401 (fixtures)


def _ground(**options: object) -> VLMRequest:
    return VLMRequest.from_parts(
        "Which letter?", np.zeros((32, 48, 3), np.uint8), purpose="ground", prompt_version="g1",
        output=ChoiceOutput(allowed=("A", "B")), **options,
    )


def _transient(status: int | None = None, kind: FailureKind = FailureKind.STATUS) -> VLMCallError:
    return VLMCallError("scripted failure", provider="scripted", model="s", kind=kind, status=status)


# ------------------------------------------------------------------------------------- smoke


def test_scripted_answers_in_order() -> None:
    vlm = ScriptedVLM(answers=["[A]", "B"])
    assert [vlm.generate(_ground()).parsed for _ in range(2)] == ["A", "B"]
    with pytest.raises(BackendError, match="ran out of answers"):
        vlm.generate(_ground())


def test_scripted_function_sees_the_prepared_call() -> None:
    vlm = ScriptedVLM(answers=lambda call: "[B]" if "letter" in call.prompt_text() else "[A]")
    reply = vlm.generate(_ground())
    assert reply.parsed == "B"
    (call,) = vlm.calls
    assert call.messages[0].parts[1].width == 48  # encoded image
    assert call.output_schema is not None and call.output_schema["properties"]["answer"]["enum"] == ["A", "B"]


def test_free_text_request_has_no_parsed_value() -> None:
    vlm = ScriptedVLM(answers=["anything at all"])
    reply = vlm.generate(VLMRequest.from_parts("hello", purpose="parse", prompt_version="p"))
    assert reply.parsed is None and reply.text == "anything at all"
    assert reply.to_record()["text"] == "anything at all"


def test_timeout_defaults_come_from_purpose() -> None:
    vlm = ScriptedVLM(answers=["[A]", "{}", "[A]"])
    vlm.generate(_ground())
    vlm.generate(VLMRequest.from_parts("x", purpose="parse", prompt_version="p", output=JsonOutput(schema={"type": "object"})))
    vlm.generate(_ground(timeout_s=1.5))
    assert [c.timeout_s for c in vlm.calls] == [60.0, 10.0, 1.5]
    assert DEFAULT_TIMEOUTS_S == {Purpose.PARSE: 10.0, Purpose.GROUND: 60.0}


# ------------------------------------------------------------------------------------ retries


def test_retry_on_transient_then_success(sleeps: SleepRecorder) -> None:
    vlm = ScriptedVLM(answers=[_transient(503), "[A]"], sleep=sleeps, retry=RetryPolicy(seed=3))
    reply = vlm.generate(_ground())
    assert (reply.parsed, reply.attempts) == ("A", 2)
    expected = 1.0 * (1 + 0.5 * random.Random(3).random())
    assert sleeps.delays == [pytest.approx(expected)]


@pytest.mark.parametrize("kind,status", [(FailureKind.TIMEOUT, None), (FailureKind.CONNECTION, None), (FailureKind.STATUS, 429), (FailureKind.STATUS, 502)])
def test_retryable_failures(kind: FailureKind, status: int | None, sleeps: SleepRecorder) -> None:
    vlm = ScriptedVLM(answers=[_transient(status, kind), _transient(status, kind), "[A]"], sleep=sleeps)
    with pytest.raises(VLMCallError) as info:
        vlm.generate(_ground())
    assert info.value.attempts == 2 and len(vlm.calls) == 2 and len(sleeps.delays) == 1


@pytest.mark.parametrize("kind,status", [(FailureKind.STATUS, 400), (FailureKind.STATUS, 401), (FailureKind.STATUS, 404), (FailureKind.STATUS, 408), (FailureKind.PROTOCOL, 200)])
def test_other_failures_are_not_retried(kind: FailureKind, status: int, sleeps: SleepRecorder) -> None:
    vlm = ScriptedVLM(answers=[_transient(status, kind), "[A]"], sleep=sleeps)
    with pytest.raises(VLMCallError) as info:
        vlm.generate(_ground())
    assert info.value.attempts == 1 and len(vlm.calls) == 1 and sleeps.delays == []


def test_a_bad_answer_is_not_retried(sleeps: SleepRecorder) -> None:
    vlm = ScriptedVLM(answers=["[Z]", "[A]"], sleep=sleeps)
    with pytest.raises(VLMResponseError):
        vlm.generate(_ground())
    assert len(vlm.calls) == 1


def test_backoff_is_exponential_capped_and_seeded() -> None:
    policy = RetryPolicy(max_attempts=5, base_delay_s=1.0, max_delay_s=3.0, jitter=0.0)
    rng = random.Random(0)
    assert [policy.delay_s(n, rng) for n in (1, 2, 3, 4)] == [1.0, 2.0, 3.0, 3.0]
    jittered = RetryPolicy(jitter=0.5, seed=11)
    a = [jittered.delay_s(1, random.Random(11)) for _ in range(3)]
    assert len(set(a)) == 1 and 1.0 <= a[0] < 1.5


def test_retry_policy_checks() -> None:
    with pytest.raises(ConfigError):
        RetryPolicy(max_attempts=0)
    with pytest.raises(ConfigError):
        RetryPolicy(base_delay_s=-1)


# ------------------------------------------------------------------------------------ requests


def test_request_checks() -> None:
    image = np.zeros((4, 4, 3), np.uint8)
    with pytest.raises(ConfigError, match="start and end with a user"):
        VLMRequest(messages=(user("a"), assistant("b")), purpose="parse", prompt_version="p")
    with pytest.raises(ConfigError, match="alternate"):
        VLMRequest(messages=(user("a"), user("b")), purpose="parse", prompt_version="p")
    with pytest.raises(ConfigError, match="purpose"):
        VLMRequest.from_parts("a", purpose="chat", prompt_version="p")
    with pytest.raises(ConfigError, match="prompt_version"):
        VLMRequest.from_parts("a", purpose="parse", prompt_version=" ")
    with pytest.raises(ConfigError, match="timeout_s"):
        VLMRequest.from_parts("a", purpose="parse", prompt_version="p", timeout_s=0)
    with pytest.raises(DataError, match="uint8"):
        user(image.astype(np.float32))
    with pytest.raises(ConfigError):
        user(3)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="differ only in case"):
        ChoiceOutput(allowed=("a", "A"))
    with pytest.raises(ConfigError):
        ChoiceOutput(allowed=())
    with pytest.raises(ConfigError):
        JsonOutput(schema={"type": "object"}, name="has space")


def test_images_are_encoded_with_the_vlm_options() -> None:
    vlm = ScriptedVLM(answers=["[A]"], image_max_side_px=32, image_format="jpeg", jpeg_quality=80)
    vlm.generate(_ground())
    image = vlm.calls[0].messages[0].parts[1]
    assert (image.width, image.height, image.mime_type) == (32, 21, "image/jpeg")


def test_structured_output_off_sends_no_schema() -> None:
    vlm = ScriptedVLM(answers=["[B]"], structured_output=False)
    assert vlm.generate(_ground()).parsed == "B"
    assert vlm.calls[0].output_schema is None


def test_caps_are_configurable() -> None:
    vlm = ScriptedVLM(answers=['{"left": ["a", "b", "c"]}'], max_list_items=2)
    with pytest.raises(VLMResponseError) as info:
        vlm.generate(VLMRequest.from_parts("x", purpose="parse", prompt_version="p", output=JsonOutput(schema={"type": "object"})))
    assert info.value.field_path == "left"


def test_scripted_cache_only_when_asked(tmp_path: Path) -> None:
    assert create_vlm("scripted:", answers=["[A]"]).cache is None
    vlm = create_vlm("scripted:", answers=["[A]"], cache_path=tmp_path / "c.sqlite")
    assert isinstance(vlm.cache, VLMCache)
    first, second = vlm.generate(_ground()), vlm.generate(_ground())
    assert (first.cached, second.cached, len(vlm.calls)) == (False, True, 1)


def test_bad_vlm_options_fail_at_creation() -> None:
    with pytest.raises(ConfigError):
        ScriptedVLM(answers=["x"], image_format="gif")
    with pytest.raises(ConfigError):
        ScriptedVLM(answers=["x"], parse_timeout_s=0)
    with pytest.raises(ConfigError, match="replay mode needs a cache"):
        ScriptedVLM(answers=["x"], replay=True)
    with pytest.raises(ConfigError, match="needs answers"):
        ScriptedVLM()
