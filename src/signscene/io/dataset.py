"""Dataset discovery: ``<root>/E<env>/S<n>/`` scenarios and ``<root>/E<env>/T<n>/`` tasks.

:func:`open_dataset` finds everything; :func:`harness_selection` keeps what the authors'
``BenchmarkEngine`` runs (folders matching :data:`HARNESS_ENV` and :data:`HARNESS_TASK`, which
leave out ``E1b`` and ``T1b``).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

from signscene.errors import DataError

__all__ = ["HARNESS_ENV", "HARNESS_TASK", "EnvironmentEntry", "Dataset", "HarnessSelection", "harness_selection", "open_dataset"]

_ENV = re.compile(r"^E(\w+)$")
_SCENARIO = re.compile(r"^S(\d+)$")
_TASK = re.compile(r"^T(\d+)([a-z]*)$")

HARNESS_ENV = re.compile(r"^E(?!1b)(0|\d+)$")
"""Environment folders the authors' ``BenchmarkEngine`` runs (``E1b`` is not one)."""
HARNESS_TASK = re.compile(r"^T(?!1b)(0|\d+)$")
"""Task folders the authors' ``BenchmarkEngine`` runs (``T1b`` is not one)."""
_ONE_B = re.compile(r"^[ET]1b$")


def _numbered(folder: Path, pattern: re.Pattern[str]) -> dict[int, Path]:
    found = {}
    for child in folder.iterdir():
        m = pattern.match(child.name)
        if m and child.is_dir():
            found[int(m.group(1))] = child
    return dict(sorted(found.items()))


def _task_folders(folder: Path) -> dict[str, Path]:
    found = [c for c in folder.iterdir() if c.is_dir() and _TASK.match(c.name)]
    return {c.name: c for c in sorted(found, key=lambda c: _folder_key(c.name))}


def _folder_key(name: str) -> tuple[int, str]:
    m = re.match(r"^[A-Z](\d+)(.*)$", name)
    return (int(m.group(1)), m.group(2)) if m else (1 << 30, name)


@dataclass(frozen=True, slots=True, kw_only=True)
class EnvironmentEntry:
    """One ``E<env>`` folder: its scenario folders by number, its task folders by name (``T1``, ``T1b``)."""

    name: str
    path: Path
    scenarios: dict[int, Path] = field(default_factory=dict)
    tasks: dict[str, Path] = field(default_factory=dict)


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
        EnvironmentEntry(name=d.name, path=d, scenarios=_numbered(d, _SCENARIO), tasks=_task_folders(d))
        for d in env_dirs
    )
    if not any(e.scenarios for e in envs):
        raise DataError(
            "no scenarios found; expected <root>/E<env>/S<n>/ folders with odometry.csv (the SiGNgapore layout)",
            path=path,
        )
    return Dataset(root=root, environments=envs)


@dataclass(frozen=True, slots=True, kw_only=True)
class HarnessSelection:
    """The part of a dataset that the authors' benchmark runs.

    Attributes:
        dataset: the kept environments, each with its kept tasks (scenarios untouched).
        skipped: ``E<env>`` and ``E<env>/T<n>`` folder names left out, in order.
        include_1b: whether ``E1b`` / ``T1b`` were added to the authors' selection.
    """

    dataset: Dataset
    skipped: tuple[str, ...]
    include_1b: bool


def harness_selection(dataset: Dataset, *, include_1b: bool = False) -> HarnessSelection:
    """Keep the environments and tasks that the authors' ``BenchmarkEngine`` runs.

    Their engine walks folders matching ``^E(?!1b)(0|\\d+)$`` and, inside each, tasks matching
    ``^T(?!1b)(0|\\d+)$``: ``E1b`` and ``T1b`` (and any folder not named by a number) are
    left out. ``include_1b`` adds ``E1b`` and ``T1b`` back.

    >>> bool(HARNESS_ENV.match("E2")), bool(HARNESS_ENV.match("E1b")), bool(HARNESS_TASK.match("T10"))
    (True, False, True)
    """

    def keep(name: str, pattern: re.Pattern[str]) -> bool:
        return bool(pattern.match(name)) or (include_1b and bool(_ONE_B.match(name)))

    envs: list[EnvironmentEntry] = []
    skipped: list[str] = []
    for env in dataset.environments:
        if not keep(env.name, HARNESS_ENV):
            skipped.append(env.name)
            continue
        tasks = {}
        for name, path in env.tasks.items():
            if keep(name, HARNESS_TASK):
                tasks[name] = path
            else:
                skipped.append(f"{env.name}/{name}")
        envs.append(EnvironmentEntry(name=env.name, path=env.path, scenarios=env.scenarios, tasks=tasks))
    return HarnessSelection(
        dataset=Dataset(root=dataset.root, environments=tuple(envs)), skipped=tuple(skipped), include_1b=include_1b
    )


def _scenario_number(path: Path) -> int:
    m = _SCENARIO.match(path.name)
    return int(m.group(1)) if m else 0


def _env_key(path: Path) -> tuple[int, str]:
    return _folder_key(path.name)
