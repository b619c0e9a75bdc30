"""The project's error hierarchy.

Every error a user can cause (bad data, bad configuration, a missing backend, a malformed
model reply) is one of these, and its message says what was expected, what was found, and
how to fix it. Internal invariants use ``assert``.
"""

from __future__ import annotations

from pathlib import Path

__all__ = [
    "SignSceneError",
    "DataError",
    "ConfigError",
    "BackendError",
    "VLMResponseError",
]


class SignSceneError(Exception):
    """Base class of every error raised on purpose by SignScene."""


class DataError(SignSceneError):
    """Input data is missing, malformed or inconsistent.

    Args:
        message: What was expected and what was found.
        path: The file or folder at fault, if any.
        line: 1-based line number inside ``path``, if it is a text file.
        field: The field (column, JSON key, array name) at fault, if any.
    """

    def __init__(
        self,
        message: str,
        *,
        path: str | Path | None = None,
        line: int | None = None,
        field: str | None = None,
    ) -> None:
        self.path = None if path is None else Path(path)
        self.line = line
        self.field = field
        where = []
        if path is not None:
            where.append(str(path) if line is None else f"{path}:{line}")
        if field is not None:
            where.append(f"field {field!r}")
        prefix = f"{', '.join(where)}: " if where else ""
        super().__init__(prefix + message)
        self.message = message


class ConfigError(SignSceneError):
    """An option or combination of options is invalid."""


class BackendError(SignSceneError):
    """A backend is unknown, unavailable (missing extra or weights), or failed."""


class VLMResponseError(SignSceneError):
    """A model reply does not satisfy the expected schema.

    Args:
        message: What is wrong.
        field_path: Where in the reply, e.g. ``"cues[2].instruction"``.
    """

    def __init__(self, message: str, *, field_path: str = "") -> None:
        self.field_path = field_path
        super().__init__(f"{field_path}: {message}" if field_path else message)
        self.message = message
