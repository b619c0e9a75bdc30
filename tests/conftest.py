"""Shared fixtures; the helpers they use live in ``scenes.py`` (import that, not conftest)."""

from __future__ import annotations

from pathlib import Path

import pytest

from scenes import make_frames, write_scenario
from signscene.io import Query, QueryOption
from signscene.types import Frame


@pytest.fixture
def frames() -> list[Frame]:
    return make_frames()


@pytest.fixture
def scenario_dir(tmp_path: Path, frames: list[Frame]) -> Path:
    query = Query(
        options=(
            QueryOption(letter="A", point_uv=(10.0, 40.0), frame_id=1),
            QueryOption(letter="B", point_uv=(50.5, 30.0), frame_id=2),
        )
    )
    return write_scenario(tmp_path / "E1" / "S1", frames, query=query)
