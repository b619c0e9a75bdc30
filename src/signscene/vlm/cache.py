"""On-disk response cache for VLM calls (sqlite, safe across threads and processes).

A row maps the SHA-256 of everything that determines a reply (provider, model, base-URL
host, prompt version, output schema or allowed answers, the messages with image bytes
hashed, generation parameters) to the reply text, token usage and the latency of the call
that produced it. Keys and secrets never enter the cache: they are not part of the request
identity, and the rows hold only the reply.

The database uses WAL journaling and one connection per thread (and per process, after a
fork), so parallel workers may share one file.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import sqlite3
import threading
import time
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from signscene.errors import BackendError

__all__ = [
    "CACHE_ENV",
    "CachedReply",
    "ReplayMissError",
    "VLMCache",
    "cache_key",
    "default_cache_path",
]

log = logging.getLogger(__name__)

CACHE_ENV = "SIGNSCENE_CACHE"
"""Environment variable overriding the cache file path."""

KEY_FORMAT = 1
"""Bumped when the key's content changes, so old rows are never mistaken for new ones."""

_SCHEMA = """
CREATE TABLE IF NOT EXISTS replies (
    key TEXT PRIMARY KEY,
    provider TEXT NOT NULL,
    model TEXT NOT NULL,
    host TEXT NOT NULL,
    prompt_version TEXT NOT NULL,
    text TEXT NOT NULL,
    input_tokens INTEGER,
    output_tokens INTEGER,
    latency_s REAL NOT NULL,
    created_at REAL NOT NULL
)
"""


class ReplayMissError(BackendError):
    """Replay mode found no cached reply for a request."""


@dataclass(frozen=True, slots=True, kw_only=True)
class CachedReply:
    """What the cache stores for one request.

    Attributes:
        text: The model's reply text, exactly as received.
        input_tokens: Prompt tokens reported by the provider, or None.
        output_tokens: Completion tokens reported by the provider, or None.
        latency_s: Wall time of the call that produced the reply, seconds.
    """

    text: str
    input_tokens: int | None
    output_tokens: int | None
    latency_s: float


def default_cache_path() -> Path:
    """``$SIGNSCENE_CACHE``, else ``$XDG_CACHE_HOME/signscene/vlm.sqlite``, else ``~/.cache/signscene/vlm.sqlite``."""
    if os.environ.get(CACHE_ENV):
        return Path(os.environ[CACHE_ENV]).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or str(Path("~/.cache").expanduser())
    return Path(base) / "signscene" / "vlm.sqlite"


def cache_key(identity: Mapping[str, Any]) -> str:
    """SHA-256 hex of a request identity, canonically JSON-encoded (sorted keys, no spaces)."""
    payload = json.dumps({"key_format": KEY_FORMAT, **identity}, sort_keys=True, separators=(",", ":"), ensure_ascii=True)
    return hashlib.sha256(payload.encode("ascii")).hexdigest()


class VLMCache:
    """The sqlite reply cache.

    Args:
        path: Database file; created with its folder if missing. Default:
            :func:`default_cache_path`.

    Example:
        >>> import tempfile
        >>> cache = VLMCache(Path(tempfile.mkdtemp()) / "vlm.sqlite")
        >>> cache.put("k", CachedReply(text="[A]", input_tokens=5, output_tokens=1, latency_s=0.2),
        ...           provider="openai", model="gpt-5", host="api.openai.com", prompt_version="ground-v1")
        >>> cache.get("k").text
        '[A]'
    """

    def __init__(self, path: str | Path | None = None) -> None:
        self._path = Path(path).expanduser() if path is not None else default_cache_path()
        self._local = threading.local()
        self._lock = threading.Lock()
        self._connections: list[sqlite3.Connection] = []

    @property
    def path(self) -> Path:
        return self._path

    def __repr__(self) -> str:
        return f"VLMCache({str(self._path)!r})"

    def _connect(self) -> sqlite3.Connection:
        pid = os.getpid()
        conn = getattr(self._local, "conn", None)
        if conn is not None and getattr(self._local, "pid", None) == pid:
            return conn
        try:
            self._path.parent.mkdir(parents=True, exist_ok=True)
            with self._lock:  # one thread of this process at a time sets up a connection
                conn = self._open()
        except (sqlite3.Error, OSError) as exc:
            raise BackendError(
                f"cannot open the VLM cache {self._path} ({exc}); pass another cache_path, set {CACHE_ENV}, "
                "or delete the file if it is corrupt"
            ) from exc
        self._local.conn = conn
        self._local.pid = pid
        with self._lock:
            self._connections.append(conn)
        return conn

    def _open(self) -> sqlite3.Connection:
        """A new connection in WAL mode with the schema. Switching a file to WAL while another
        process does the same answers "database is locked" at once, not after the busy
        timeout, so that is retried for up to 30 s."""
        deadline = time.monotonic() + 30.0
        while True:
            conn = sqlite3.connect(self._path, timeout=30.0, isolation_level=None, check_same_thread=False)
            try:
                conn.execute("PRAGMA journal_mode=WAL")
                conn.execute("PRAGMA synchronous=NORMAL")
                conn.execute(_SCHEMA)
                return conn
            except sqlite3.Error as exc:
                conn.close()
                locked = isinstance(exc, sqlite3.OperationalError) and "locked" in str(exc)
                if not locked or time.monotonic() > deadline:
                    raise
                time.sleep(0.05)

    def get(self, key: str) -> CachedReply | None:
        """The cached reply for ``key``, or None."""
        try:
            row = self._connect().execute(
                "SELECT text, input_tokens, output_tokens, latency_s FROM replies WHERE key = ?", (key,)
            ).fetchone()
        except sqlite3.Error as exc:
            raise BackendError(f"cannot read the VLM cache {self._path}: {exc}") from exc
        if row is None:
            return None
        return CachedReply(text=row[0], input_tokens=row[1], output_tokens=row[2], latency_s=float(row[3]))

    def put(self, key: str, reply: CachedReply, *, provider: str, model: str, host: str, prompt_version: str) -> None:
        """Store (or replace) the reply for ``key``; the other fields are for people reading the file."""
        try:
            self._connect().execute(
                "INSERT OR REPLACE INTO replies VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                (
                    key,
                    provider,
                    model,
                    host,
                    prompt_version,
                    reply.text,
                    reply.input_tokens,
                    reply.output_tokens,
                    reply.latency_s,
                    time.time(),
                ),
            )
        except sqlite3.Error as exc:
            raise BackendError(f"cannot write the VLM cache {self._path}: {exc}") from exc

    def rows(self) -> Iterator[dict[str, Any]]:
        """Every row as a dict (for audits and tests), oldest first."""
        cursor = self._connect().execute("SELECT * FROM replies ORDER BY created_at")
        names = [d[0] for d in cursor.description]
        for row in cursor:
            yield dict(zip(names, row, strict=True))

    def __len__(self) -> int:
        return int(self._connect().execute("SELECT COUNT(*) FROM replies").fetchone()[0])

    def close(self) -> None:
        """Close every connection this object opened (in any thread)."""
        with self._lock:
            connections, self._connections = self._connections, []
        for conn in connections:
            conn.close()
        self._local = threading.local()
