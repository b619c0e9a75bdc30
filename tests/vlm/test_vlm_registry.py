"""Spec strings, the provider registry, missing extras and keys, CLI options."""

from __future__ import annotations

import argparse
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from signscene.cli.common import add_vlm_arguments, vlm_from_args
from signscene.errors import BackendError, ConfigError
from signscene.vlm import (
    ScriptedVLM,
    VLMSpec,
    create_vlm,
    known_providers,
    parse_spec,
    register_provider,
    unregister_provider,
)
from signscene.vlm.anthropic_vlm import AnthropicVLM
from signscene.vlm.gemini_vlm import GeminiVLM
from signscene.vlm.openai_vlm import OpenAIVLM
from vlm_fakes import offline  # noqa: F401 (autouse fixture: no keys, no network beyond 127.0.0.1)


@pytest.mark.parametrize(
    "spec,expected",
    [
        ("openai:gpt-5", VLMSpec(provider="openai", model="gpt-5")),
        ("gemini:gemini-2.5-pro", VLMSpec(provider="gemini", model="gemini-2.5-pro")),
        ("anthropic:claude-sonnet-4-5", VLMSpec(provider="anthropic", model="claude-sonnet-4-5")),
        ("openai:qwen2.5-vl@http://127.0.0.1:8000/v1", VLMSpec(provider="openai", model="qwen2.5-vl", base_url="http://127.0.0.1:8000/v1")),
        ("openai:qwen2.5vl:7b@http://localhost:11434/v1", VLMSpec(provider="openai", model="qwen2.5vl:7b", base_url="http://localhost:11434/v1")),
        ("anthropic:claude@2024", VLMSpec(provider="anthropic", model="claude@2024")),
        ("scripted:", VLMSpec(provider="scripted", model="")),
        ("  openai:gpt-5  ", VLMSpec(provider="openai", model="gpt-5")),
    ],
)
def test_parse_spec(spec: str, expected: VLMSpec) -> None:
    assert parse_spec(spec) == expected
    if expected.model:
        assert parse_spec(str(expected)) == expected


@pytest.mark.parametrize("spec", ["gpt-5", "OpenAI:gpt-5", "openai:", ":gpt-5", ""])
def test_bad_specs(spec: str) -> None:
    with pytest.raises(ConfigError, match="provider:model"if spec in ("gpt-5", "OpenAI:gpt-5", ":gpt-5", "") else "names no model"):
        parse_spec(spec)


def test_unknown_provider_lists_the_known_ones() -> None:
    with pytest.raises(BackendError) as info:
        create_vlm("mistral:pixtral", no_cache=True)
    for name in ("anthropic", "gemini", "openai", "scripted"):
        assert name in str(info.value)


def test_spec_from_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    with pytest.raises(ConfigError, match="SIGNSCENE_VLM"):
        create_vlm()
    monkeypatch.setenv("SIGNSCENE_VLM", "openai:qwen@http://127.0.0.1:9/v1")
    vlm = create_vlm(no_cache=True)
    assert isinstance(vlm, OpenAIVLM) and vlm.model == "qwen" and vlm.base_url == "http://127.0.0.1:9/v1"


def test_providers_and_specs(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("OPENAI_API_KEY", "k1")
    monkeypatch.setenv("GOOGLE_API_KEY", "k2")
    monkeypatch.setenv("ANTHROPIC_API_KEY", "k3")
    made = {spec: create_vlm(spec, no_cache=True) for spec in ("openai:gpt-5", "gemini:gemini-2.5-pro", "anthropic:claude-sonnet-4-5")}
    assert [type(v) for v in made.values()] == [OpenAIVLM, GeminiVLM, AnthropicVLM]
    for spec, vlm in made.items():
        assert vlm.spec == spec
    assert made["openai:gpt-5"].base_url == "https://api.openai.com/v1"
    local = create_vlm("openai:qwen2.5-vl@http://127.0.0.1:8000/v1/", no_cache=True)
    assert local.spec == "openai:qwen2.5-vl@http://127.0.0.1:8000/v1"


def test_missing_key_names_the_variable() -> None:
    with pytest.raises(BackendError, match="OPENAI_API_KEY"):
        create_vlm("openai:gpt-5", no_cache=True)
    with pytest.raises(BackendError, match="GEMINI_API_KEY or GOOGLE_API_KEY"):
        create_vlm("gemini:gemini-2.5-pro", no_cache=True)
    with pytest.raises(BackendError, match="ANTHROPIC_API_KEY"):
        create_vlm("anthropic:claude-sonnet-4-5", no_cache=True)
    # A non-local server needs a key too; another variable may be named.
    with pytest.raises(BackendError, match="OPENROUTER_API_KEY"):
        create_vlm("openai:qwen@https://openrouter.example/api/v1", no_cache=True, api_key_env="OPENROUTER_API_KEY")


def test_base_url_credentials_are_redacted() -> None:
    vlm = create_vlm("openai:m@http://user:hunter2@127.0.0.1:8000/v1", no_cache=True)
    assert "hunter2" not in repr(vlm) and "hunter2" not in vlm.spec


def test_options_are_checked(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="unknown option.*colour"):
        create_vlm("scripted:x", answers=["a"], colour="red")
    with pytest.raises(ConfigError, match="contradict"):
        create_vlm("scripted:x", answers=["a"], no_cache=True, replay=True)
    vlm = create_vlm("openai:m@http://127.0.0.1:1/v1", cache_path=tmp_path / "c.sqlite", image_max_side_px=512, reasoning_effort="low")
    assert vlm.cache is not None and vlm.cache.path == tmp_path / "c.sqlite"


@pytest.fixture
def canned() -> Iterator[str]:
    register_provider("canned", ScriptedVLM)
    yield "canned"
    unregister_provider("canned")


def test_register_a_provider_per_test(canned: str) -> None:
    assert canned in known_providers()
    vlm = create_vlm(f"{canned}:m", answers=["[A]"], no_cache=True)
    assert isinstance(vlm, ScriptedVLM)
    with pytest.raises(ConfigError, match="already registered"):
        register_provider(canned, ScriptedVLM)
    with pytest.raises(ConfigError):
        unregister_provider("openai")


@pytest.mark.parametrize("spec,module", [("openai:gpt-5", "openai"), ("gemini:g", "google.genai"), ("anthropic:c", "anthropic")])
def test_missing_extra_names_the_install_command(spec: str, module: str, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, module, None)  # makes `import module` raise ImportError
    with pytest.raises(BackendError, match=r"pip install 'signscene\[vlm\]'"):
        create_vlm(spec, no_cache=True)


def test_importing_the_package_imports_no_vendor_library() -> None:
    code = "import sys, signscene.vlm; print([m for m in ('openai', 'anthropic', 'google.genai') if m in sys.modules])"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_cli_options(tmp_path: Path) -> None:
    parser = argparse.ArgumentParser()
    add_vlm_arguments(parser)
    args = parser.parse_args(["--vlm", "scripted:demo", "--cache-path", str(tmp_path / "c.sqlite"), "--replay"])
    vlm = vlm_from_args(args, answers=["[A]"])
    assert vlm.spec == "scripted:demo" and vlm.cache is not None
    with pytest.raises(SystemExit):
        parser.parse_args(["--no-cache", "--replay"])


def test_replay_needs_no_key_and_no_client_library(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from signscene.vlm import ChoiceOutput, RawReply, ReplayMissError, VLMRequest

    cache_path = tmp_path / "c.sqlite"
    request = VLMRequest.from_parts("Which?", purpose="ground", prompt_version="g1", output=ChoiceOutput(allowed=("A", "B")))
    monkeypatch.setenv("OPENAI_API_KEY", "sk-recording")
    recorder = create_vlm("openai:gpt-5", cache_path=cache_path)
    monkeypatch.setattr(recorder, "_generate", lambda call: RawReply(text="[B]", input_tokens=3, output_tokens=1))
    recorder.generate(request)  # the "live" run fills the cache

    monkeypatch.delenv("OPENAI_API_KEY")
    monkeypatch.setitem(sys.modules, "openai", None)
    replaying = create_vlm("openai:gpt-5", cache_path=cache_path, replay=True)
    reply = replaying.generate(request)
    assert (reply.parsed, reply.cached, reply.usage.input_tokens) == ("B", True, 3)
    other = VLMRequest.from_parts("Other?", purpose="ground", prompt_version="g1", output=ChoiceOutput(allowed=("A", "B")))
    with pytest.raises(ReplayMissError, match="openai:gpt-5"):
        replaying.generate(other)
    for spec in ("gemini:gemini-2.5-pro", "anthropic:claude-sonnet-4-5"):
        monkeypatch.setitem(sys.modules, spec.split(":")[0] if spec.startswith("anthropic") else "google.genai", None)
        with pytest.raises(ReplayMissError):
            create_vlm(spec, cache_path=cache_path, replay=True).generate(request)


def test_the_network_guard_is_on() -> None:
    import socket

    with pytest.raises(OSError, match="only connect to 127.0.0.1"):
        socket.create_connection(("192.0.2.1", 443), timeout=0.1)
    with pytest.raises(OSError, match="only connect to 127.0.0.1"):
        socket.getaddrinfo("api.openai.com", 443)
