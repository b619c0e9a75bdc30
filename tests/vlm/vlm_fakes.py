"""Local HTTP servers that speak the providers' wire formats, and the fixtures of the VLM tests.

Each server binds 127.0.0.1 on a free port, answers from a script of responses, and
records every request it receives. Nothing here talks to the internet: the autouse
``offline`` fixture clears keys and proxies and refuses sockets beyond the loopback.

The test modules import the fixtures from here (there is no ``conftest.py`` in this folder:
several package-less ``conftest`` modules in one tree shadow each other in ``sys.modules``).
"""

from __future__ import annotations

import base64
import io
import json
import re
import socket
import threading
from collections import deque
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from PIL import Image


@dataclass
class Recorded:
    """One request the server received."""

    method: str
    path: str
    headers: dict[str, str]
    body: bytes

    @property
    def json(self) -> Any:
        return json.loads(self.body)


@dataclass
class Reply:
    """A scripted response."""

    status: int = 200
    body: bytes = b"{}"
    headers: dict[str, str] = field(default_factory=lambda: {"content-type": "application/json"})
    hang_s: float = 0.0
    """Wait this long (or until the server stops) before answering."""

    @classmethod
    def json(cls, payload: Any, status: int = 200) -> Reply:
        return cls(status=status, body=json.dumps(payload).encode())

    @classmethod
    def hang(cls, seconds: float, payload: Any | None = None) -> Reply:
        return cls(body=json.dumps(payload or {}).encode(), hang_s=seconds)


class FakeServer:
    """A scripted HTTP server on 127.0.0.1 (port chosen by the OS).

    Replies come from the script in order; once it is empty, from ``responder`` (a function
    of the request) when one is given.
    """

    def __init__(self, responder: Callable[[Recorded], Reply] | None = None) -> None:
        self.responder = responder
        self.requests: list[Recorded] = []
        self.script: deque[Reply] = deque()
        self.stopping = threading.Event()
        self._lock = threading.Lock()
        server = self

        class Handler(BaseHTTPRequestHandler):
            protocol_version = "HTTP/1.1"

            def do_POST(self) -> None:  # noqa: N802 (http.server's naming)
                length = int(self.headers.get("content-length", "0"))
                body = self.rfile.read(length)
                with server._lock:
                    req = Recorded("POST", self.path, {k.lower(): v for k, v in self.headers.items()}, body)
                    server.requests.append(req)
                    if server.script:
                        reply = server.script.popleft()
                    elif server.responder is not None:
                        reply = server.responder(req)
                    else:
                        reply = Reply.json({"error": "script exhausted"}, 599)
                if reply.hang_s:
                    server.stopping.wait(reply.hang_s)
                try:
                    self.send_response(reply.status)
                    for name, value in reply.headers.items():
                        self.send_header(name, value)
                    self.send_header("content-length", str(len(reply.body)))
                    self.end_headers()
                    self.wfile.write(reply.body)
                except (BrokenPipeError, ConnectionResetError):
                    pass  # the client gave up (a timeout test)

            def log_message(self, format: str, *args: Any) -> None:  # noqa: A002
                pass

        self._httpd = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self._httpd.daemon_threads = True
        self._thread = threading.Thread(target=self._httpd.serve_forever, kwargs={"poll_interval": 0.02}, daemon=True)

    @property
    def url(self) -> str:
        host, port = self._httpd.server_address[:2]
        return f"http://{host}:{port}"

    def push(self, *replies: Reply) -> None:
        self.script.extend(replies)

    def __enter__(self) -> FakeServer:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stopping.set()
        self._httpd.shutdown()
        self._httpd.server_close()
        self._thread.join(timeout=5)


# ----------------------------------------------------------------------------------- fixtures
_ENV_TO_CLEAR = (
    "OPENAI_API_KEY",
    "OPENAI_BASE_URL",
    "OPENAI_ORG_ID",
    "OPENAI_PROJECT_ID",
    "GEMINI_API_KEY",
    "GOOGLE_API_KEY",
    "GOOGLE_GENAI_USE_VERTEXAI",
    "GOOGLE_CLOUD_PROJECT",
    "ANTHROPIC_API_KEY",
    "ANTHROPIC_AUTH_TOKEN",
    "ANTHROPIC_BASE_URL",
    "SIGNSCENE_VLM",
    "HTTP_PROXY",
    "HTTPS_PROXY",
    "ALL_PROXY",
    "http_proxy",
    "https_proxy",
    "all_proxy",
)
_LOOPBACK = {"127.0.0.1", "::1", "localhost"}


@pytest.fixture(autouse=True)
def offline(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    """No keys, no proxies, a private cache path, and no socket beyond the loopback."""
    for name in _ENV_TO_CLEAR:
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setenv("NO_PROXY", "127.0.0.1,localhost")
    monkeypatch.setenv("SIGNSCENE_CACHE", str(tmp_path / "default-cache.sqlite"))

    real_connect = socket.socket.connect
    real_connect_ex = socket.socket.connect_ex
    real_getaddrinfo = socket.getaddrinfo

    def check(address: object) -> None:
        host = address[0] if isinstance(address, tuple) else address
        if isinstance(host, str) and host not in _LOOPBACK and not str(host).startswith("/"):
            raise OSError(f"VLM tests may only connect to 127.0.0.1, not {host!r}")

    def connect(self: socket.socket, address: object) -> None:
        check(address)
        return real_connect(self, address)

    def connect_ex(self: socket.socket, address: object) -> int:
        check(address)
        return real_connect_ex(self, address)

    def getaddrinfo(host: object, *args: object, **kwargs: object) -> object:
        if isinstance(host, bytes):
            host = host.decode()
        check((host,))
        return real_getaddrinfo(host, *args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(socket.socket, "connect", connect)
    monkeypatch.setattr(socket.socket, "connect_ex", connect_ex)
    monkeypatch.setattr(socket, "getaddrinfo", getaddrinfo)


@pytest.fixture
def server() -> Iterator[FakeServer]:
    with FakeServer() as srv:
        yield srv


@pytest.fixture
def sign_image() -> np.ndarray:
    """A 1600x1200 RGB test card (so the 1024 px bound shrinks it to 1024x768)."""
    rng = np.random.default_rng(7)
    image = np.zeros((1200, 1600, 3), np.uint8)
    image[:, :, 0] = np.linspace(0, 255, 1600, dtype=np.uint8)[None, :]
    image[:, :, 1] = np.linspace(0, 255, 1200, dtype=np.uint8)[:, None]
    image[200:400, 300:900] = rng.integers(0, 255, (200, 600, 3), dtype=np.uint8)
    return image


class SleepRecorder:
    """Stands in for time.sleep: records the backoff delays, waits for nothing."""

    def __init__(self) -> None:
        self.delays: list[float] = []

    def __call__(self, seconds: float) -> None:
        self.delays.append(seconds)


@pytest.fixture
def sleeps() -> SleepRecorder:
    return SleepRecorder()


# ------------------------------------------------------------------------ provider wire formats


def openai_reply(text: str | None, *, prompt_tokens: int = 17, completion_tokens: int = 4, refusal: str | None = None) -> Reply:
    return Reply.json(
        {
            "id": "chatcmpl-test",
            "object": "chat.completion",
            "created": 0,
            "model": "served-model",
            "choices": [
                {"index": 0, "finish_reason": "stop", "message": {"role": "assistant", "content": text, "refusal": refusal}}
            ],
            "usage": {"prompt_tokens": prompt_tokens, "completion_tokens": completion_tokens, "total_tokens": prompt_tokens + completion_tokens},
        }
    )


def gemini_reply(text: str, *, prompt_tokens: int = 17, completion_tokens: int = 4) -> Reply:
    return Reply.json(
        {
            "candidates": [{"content": {"role": "model", "parts": [{"text": text}]}, "finishReason": "STOP", "index": 0}],
            "usageMetadata": {"promptTokenCount": prompt_tokens, "candidatesTokenCount": completion_tokens},
        }
    )


def anthropic_reply(text: str, *, prompt_tokens: int = 17, completion_tokens: int = 4) -> Reply:
    return Reply.json(
        {
            "id": "msg_test",
            "type": "message",
            "role": "assistant",
            "model": "claude-test",
            "content": [{"type": "text", "text": text}],
            "stop_reason": "end_turn",
            "usage": {"input_tokens": prompt_tokens, "output_tokens": completion_tokens},
        }
    )


def anthropic_tool_reply(name: str, tool_input: Any, *, prompt_tokens: int = 17, completion_tokens: int = 4) -> Reply:
    return Reply.json(
        {
            "id": "msg_test",
            "type": "message",
            "role": "assistant",
            "model": "claude-test",
            "content": [{"type": "tool_use", "id": "toolu_1", "name": name, "input": tool_input}],
            "stop_reason": "tool_use",
            "usage": {"input_tokens": prompt_tokens, "output_tokens": completion_tokens},
        }
    )


def error_reply(status: int, message: str = "boom") -> Reply:
    return Reply.json({"error": {"message": message, "type": "test_error", "code": status}}, status)


def decode_image(data: str | bytes) -> np.ndarray:
    """Base64 (or raw bytes) of an encoded image -> RGB array."""
    # google-genai sends URL-safe base64; the others the standard alphabet.
    raw = base64.b64decode(data.replace("-", "+").replace("_", "/"), validate=True) if isinstance(data, str) else data
    with Image.open(io.BytesIO(raw)) as im:
        return np.asarray(im.convert("RGB"))


def data_url_image(url: str) -> tuple[str, np.ndarray]:
    match = re.fullmatch(r"data:(image/[a-z]+);base64,(.+)", url, re.DOTALL)
    assert match, url[:60]
    return match[1], decode_image(match[2])


@dataclass
class WireView:
    """A provider-neutral view of one recorded request, for shared assertions."""

    model: str
    roles: list[str]
    texts: list[str]
    images: list[tuple[str, np.ndarray]]
    system: str | None
    schema: dict[str, Any] | None


def view_openai(req: Recorded) -> WireView:
    assert req.path == "/v1/chat/completions", req.path
    body = req.json
    roles, texts, images, system = [], [], [], None
    for message in body["messages"]:
        if message["role"] == "system":
            system = message["content"]
            continue
        roles.append(message["role"])
        content = message["content"]
        if isinstance(content, str):
            texts.append(content)
            continue
        for part in content:
            if part["type"] == "text":
                texts.append(part["text"])
            else:
                assert part["type"] == "image_url"
                images.append(data_url_image(part["image_url"]["url"]))
    schema = None
    if "response_format" in body:
        assert body["response_format"]["type"] == "json_schema"
        schema = body["response_format"]["json_schema"]["schema"]
    return WireView(body["model"], roles, texts, images, system, schema)


def view_gemini(req: Recorded) -> WireView:
    match = re.fullmatch(r"/v1[a-z0-9]*/models/([^/:]+):generateContent", req.path)
    assert match, req.path
    body = req.json
    roles, texts, images = [], [], []
    for content in body["contents"]:
        roles.append({"model": "assistant"}.get(content["role"], content["role"]))
        for part in content["parts"]:
            if "text" in part:
                texts.append(part["text"])
            else:
                blob = part["inlineData"]
                images.append((blob.get("mimeType") or blob["mime_type"], decode_image(blob["data"])))
    system = None
    if "systemInstruction" in body:
        system = "".join(p["text"] for p in body["systemInstruction"]["parts"])
    config = body.get("generationConfig", {})
    schema = None
    if "responseJsonSchema" in config:
        assert config["responseMimeType"] == "application/json"
        schema = config["responseJsonSchema"]
    return WireView(match[1], roles, texts, images, system, schema)


def view_anthropic(req: Recorded) -> WireView:
    assert req.path == "/v1/messages", req.path
    body = req.json
    roles, texts, images = [], [], []
    for message in body["messages"]:
        roles.append(message["role"])
        for block in message["content"]:
            if block["type"] == "text":
                texts.append(block["text"])
            else:
                assert block["type"] == "image" and block["source"]["type"] == "base64"
                images.append((block["source"]["media_type"], decode_image(block["source"]["data"])))
    schema = None
    if "tools" in body:
        assert body["tool_choice"] == {"type": "tool", "name": body["tools"][0]["name"]}
        schema = body["tools"][0]["input_schema"]
    system = body.get("system")
    return WireView(body["model"], roles, texts, images, system, schema)
