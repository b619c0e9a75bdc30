"""Helpers the provider modules share: vendor imports, API keys, URLs."""

from __future__ import annotations

import importlib
import ipaddress
import os
from collections.abc import Sequence
from types import ModuleType
from urllib.parse import urlsplit, urlunsplit

from signscene.errors import BackendError, ConfigError

INSTALL_HINT = "pip install 'signscene[vlm]'"
DUMMY_KEY = "not-needed"
"""Sent to local servers that run without a key (the vendor clients insist on one)."""


class Secret:
    """Holds an API key; never shows it in ``repr``/``str``."""

    __slots__ = ("_value",)

    def __init__(self, value: str) -> None:
        self._value = value

    def reveal(self) -> str:
        return self._value

    def __repr__(self) -> str:
        return "Secret('***')"

    __str__ = __repr__


def import_vendor(module: str, *, provider: str) -> ModuleType:
    """Import a vendor client library, or raise :class:`BackendError` naming the extra."""
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise BackendError(
            f"the {provider!r} VLM provider needs the Python package {module.split('.')[0]!r}, which is not "
            f"installed; install it with: {INSTALL_HINT}"
        ) from exc


def url_host(url: str | None) -> str:
    """Lower-case host name of a URL, without port or credentials (``""`` for None)."""
    if not url:
        return ""
    return (urlsplit(url).hostname or "").lower()


def redact_url(url: str | None) -> str | None:
    """The URL without any ``user:password@`` part."""
    if not url:
        return url
    parts = urlsplit(url)
    if parts.username is None and parts.password is None:
        return url
    netloc = parts.hostname or ""
    if parts.port is not None:
        netloc += f":{parts.port}"
    return urlunsplit((parts.scheme, netloc, parts.path, parts.query, parts.fragment))


def check_base_url(url: str) -> str:
    parts = urlsplit(url)
    if parts.scheme not in ("http", "https") or not parts.hostname:
        raise ConfigError(f"base_url must be an http(s) URL like http://127.0.0.1:8000/v1, got {redact_url(url)!r}")
    return url.rstrip("/")


def is_local_host(host: str) -> bool:
    """True for loopback, private-network and ``.local`` hosts (servers that may run keyless)."""
    if host in ("localhost",) or host.endswith((".localhost", ".local", ".internal")):
        return True
    try:
        address = ipaddress.ip_address(host.strip("[]"))
    except ValueError:
        return False
    return address.is_loopback or address.is_private or address.is_link_local


def api_key_from_env(variables: Sequence[str], *, required: bool, provider: str, model: str) -> Secret:
    """The first non-empty of ``variables``; the dummy key if none and ``required`` is False.

    Raises:
        BackendError: No key and the endpoint needs one; says which variable to set.
    """
    for name in variables:
        value = os.environ.get(name, "").strip()
        if value:
            return Secret(value)
    if required:
        names = " or ".join(variables)
        raise BackendError(
            f"no API key found for {provider}:{model}; set the environment variable {names} "
            f"(e.g. export {variables[0]}=...), or point the spec at a local server: "
            f"{provider}:MODEL@http://127.0.0.1:PORT"
        )
    return Secret(DUMMY_KEY)
