"""Dataset discovery: ``<root>/E<env>/S<n>/`` scenarios and ``<root>/E<env>/T<n>/`` tasks."""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

from signscene.errors import DataError

__all__ = ["EnvironmentEntry", "Dataset", "open_dataset"]

_ENV = re.compile(r"^E(\w+)$")
_SCENARIO = re.compile(r"^S(\d+)$")
_TASK = re.compile(r"^T(\d+)$")


def _numbered(folder: Path, pattern: re.Pattern[str]) -> dict[int, Path]:
    found = {}
    for child in folder.iterdir():
        m = pattern.match(child.name)
        if m and child.is_dir():
            found[int(m.group(1))] = child
    return dict(sorted(found.items()))


@dataclass(frozen=True, slots=True, kw_only=True)
class EnvironmentEntry:
    """One ``E<env>`` folder: its scenario and task folders by number."""

    name: str
    path: Path
    scenarios: dict[int, Path] = field(default_factory=dict)
    tasks: dict[int, Path] = field(default_factory=dict)


@dataclass(frozen=True, slots=True, kw_only=True)
class Dataset:
    """A dataset root (or a part of one) and what it contains. Nothing is read yet."""

    root: Path
    environments: tuple[EnvironmentEntry, ...]

    @property
    def scenario_paths(self) -> list[Path]:
        return [p for env in self.environments for p in env.scenarios.values()]

    @property
    def task_paths(self) -> list[Path]:
        return [p for env in self.environments for p in env.tasks.values()]


def open_dataset(path: str | Path) -> Dataset:
    """Find the scenarios and tasks under a dataset root, an ``E<env>`` folder, or one ``S<n>``.

    Raises:
        DataError: if the path does not exist or holds no scenario.
    """
    path = Path(path)
    if not path.is_dir():
        raise DataError("folder not found", path=path)
    if _SCENARIO.match(path.name) or (path / "odometry.csv").exists():
        env = EnvironmentEntry(name=path.parent.name, path=path.parent, scenarios={_scenario_number(path): path})
        return Dataset(root=path.parent.parent, environments=(env,))
    if _ENV.match(path.name):
        env_dirs = [path]
        root = path.parent
    else:
        env_dirs = sorted((c for c in path.iterdir() if c.is_dir() and _ENV.match(c.name)), key=_env_key)
        root = path
    envs = tuple(
        EnvironmentEntry(name=d.name, path=d, scenarios=_numbered(d, _SCENARIO), tasks=_numbered(d, _TASK))
        for d in env_dirs
    )
    if not any(e.scenarios for e in envs):
        raise DataError(
            "no scenarios found; expected <root>/E<env>/S<n>/ folders with odometry.csv (the SiGNgapore layout)",
            path=path,
        )
    return Dataset(root=root, environments=envs)


def _scenario_number(path: Path) -> int:
    m = _SCENARIO.match(path.name)
    return int(m.group(1)) if m else 0


def _env_key(path: Path) -> tuple[int, str]:
    suffix = path.name[1:]
    return (int(suffix), "") if suffix.isdigit() else (1 << 30, suffix)
