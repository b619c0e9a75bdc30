"""The sqlite reply cache: keys, rows, concurrency."""

from __future__ import annotations

import multiprocessing
import sqlite3
import threading
from pathlib import Path

import numpy as np
import pytest

from signscene.errors import BackendError
from signscene.vlm import CachedReply, ChoiceOutput, ScriptedVLM, VLMCache, VLMRequest, default_cache_path
from signscene.vlm.cache import cache_key
from vlm_fakes import offline  # noqa: F401 (autouse fixture: no keys, no network beyond 127.0.0.1)


def _reply(text: str = "[A]") -> CachedReply:
    return CachedReply(text=text, input_tokens=10, output_tokens=2, latency_s=0.25)


def _put(cache: VLMCache, key: str, text: str = "[A]") -> None:
    cache.put(key, _reply(text), provider="openai", model="gpt-5", host="api.openai.com", prompt_version="g1")


def test_round_trip_and_rows(tmp_path: Path) -> None:
    cache = VLMCache(tmp_path / "sub" / "vlm.sqlite")
    assert cache.get("missing") is None
    _put(cache, "k1")
    assert cache.get("k1") == _reply()
    _put(cache, "k1", "[B]")  # replace
    assert cache.get("k1").text == "[B]" and len(cache) == 1
    (row,) = cache.rows()
    assert set(row) == {"key", "provider", "model", "host", "prompt_version", "text", "input_tokens", "output_tokens", "latency_s", "created_at"}
    with sqlite3.connect(cache.path) as conn:
        assert conn.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    cache.close()


def test_key_is_canonical() -> None:
    assert cache_key({"a": 1, "b": [1, 2]}) == cache_key({"b": [1, 2], "a": 1})
    assert cache_key({"a": 1}) != cache_key({"a": 2})
    assert len(cache_key({})) == 64


def test_default_path(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.delenv("SIGNSCENE_CACHE", raising=False)
    monkeypatch.delenv("XDG_CACHE_HOME", raising=False)
    assert default_cache_path() == Path("~/.cache/signscene/vlm.sqlite").expanduser()
    monkeypatch.setenv("SIGNSCENE_CACHE", str(tmp_path / "x.sqlite"))
    assert default_cache_path() == tmp_path / "x.sqlite"


def test_identity_ignores_timeouts_but_not_parameters(tmp_path: Path) -> None:
    cache = VLMCache(tmp_path / "c.sqlite")
    vlm = ScriptedVLM(answers=["[A]"] * 10, cache=cache)
    image = np.zeros((32, 32, 3), np.uint8)

    def request(**options: object) -> VLMRequest:
        return VLMRequest.from_parts("q", image, purpose="ground", prompt_version="g1", output=ChoiceOutput(allowed=("A", "B")), **options)

    vlm.generate(request())
    assert vlm.generate(request(timeout_s=5.0)).cached
    assert not vlm.generate(request(temperature=0.0)).cached
    assert not vlm.generate(request(max_tokens=50)).cached
    other_size = ScriptedVLM(answers=["[A]"], cache=cache, image_max_side_px=16)
    assert not other_size.generate(request()).cached


def test_threads_share_one_file(tmp_path: Path) -> None:
    cache = VLMCache(tmp_path / "c.sqlite")
    errors: list[BaseException] = []

    def work(worker: int) -> None:
        try:
            for i in range(50):
                _put(cache, f"{worker}-{i}", f"[{worker}]")
                assert cache.get(f"{worker}-{i}").text == f"[{worker}]"
        except BaseException as exc:  # collected and re-raised in the main thread
            errors.append(exc)

    threads = [threading.Thread(target=work, args=(w,)) for w in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []
    assert len(cache) == 400
    cache.close()


def _process_worker(path: str, worker: int) -> None:
    cache = VLMCache(path)
    for i in range(30):
        _put(cache, f"p{worker}-{i}")


def test_processes_share_one_file(tmp_path: Path) -> None:
    path = tmp_path / "c.sqlite"
    VLMCache(path).get("init")
    ctx = multiprocessing.get_context("spawn")
    procs = [ctx.Process(target=_process_worker, args=(str(path), w)) for w in range(3)]
    for p in procs:
        p.start()
    for p in procs:
        p.join(timeout=60)
    assert [p.exitcode for p in procs] == [0, 0, 0]
    assert len(VLMCache(path)) == 90


def test_unusable_file_is_a_clear_error(tmp_path: Path) -> None:
    bad = tmp_path / "not-a-db.sqlite"
    bad.write_bytes(b"this is not sqlite" * 100)
    with pytest.raises(BackendError, match="cache"):
        VLMCache(bad).get("k")
