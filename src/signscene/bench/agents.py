"""Our system behind the authors' algorithm interface, and its chance level.

:class:`SignSceneAgent` is a drop-in for their ``MyAlgorithm`` (``SetGoal``, ``ProcessScenario``);
:class:`RandomAgent` is its chance level (the ``random`` method, whose seeded pick
:func:`random_letter` also answers the per-query benchmark). Both keep the interface in
:class:`HarnessAgent` and implement only :meth:`HarnessAgent.act`.
:func:`~signscene.bench.tasks.run_task` runs either by the rules of the authors' harness.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import zlib
from abc import ABC, abstractmethod
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from signscene.bench.config import BenchConfig
from signscene.bench.scenes import build_for_method
from signscene.errors import ConfigError, SignSceneError
from signscene.io import open_scenario
from signscene.io.query import read_query
from signscene.map.scene import SignScene
from signscene.reason.ground import choose_option, ground, lift_pixel
from signscene.reason.match import match_locations

__all__ = ["HarnessAgent", "RandomAgent", "SignSceneAgent", "default_cache_dir", "random_letter", "scenario_folder"]

log = logging.getLogger(__name__)


def random_letter(letters: list[str], *, seed: int, key: str) -> str | None:
    """A uniform pick among ``letters``, the same for the same ``seed`` and ``key`` on any machine.

    >>> random_letter(["A", "B", "C"], seed=0, key="E1/S1/x") == random_letter(["A", "B", "C"], seed=0, key="E1/S1/x")
    True
    """
    if not letters:
        return None
    rng = np.random.default_rng([seed, zlib.crc32(key.encode("utf-8"))])
    return sorted(letters)[int(rng.integers(len(letters)))]


def _folder_name(value: int | str, prefix: str) -> str:
    text = str(value).strip()
    if not text:
        raise ConfigError(f"empty {prefix} name; pass a number such as 2 or a folder name such as '{prefix}2'")
    return text if text.startswith(prefix) else f"{prefix}{text}"


def scenario_folder(root: str | Path, env: int | str, sequence: int | str) -> Path:
    """The scenario folder ``{root}/E{env}/S{sequence}/`` their harness names.

    ``env`` and ``sequence`` are numbers (as their ``TaskEngine`` passes them) or folder names.

    >>> scenario_folder("/data", 2, 12) == scenario_folder("/data", "E2", "S12") == Path("/data/E2/S12")
    True
    """
    return Path(root) / _folder_name(env, "E") / _folder_name(sequence, "S")


def default_cache_dir() -> Path:
    """Where :class:`SignSceneAgent` caches built scenes by default.

    ``$SIGNSCENE_CACHE`` if set, else ``$XDG_CACHE_HOME/signscene`` (``~/.cache/signscene``),
    with a ``scenes/`` folder inside.
    """
    base = os.environ.get("SIGNSCENE_CACHE")
    if base:
        return Path(base) / "scenes"
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "signscene" / "scenes"


def _goal_text(destination: str | Sequence[str]) -> str:
    if isinstance(destination, str):
        goal = destination
    elif isinstance(destination, Sequence) and len(destination) == 1 and isinstance(destination[0], str):
        goal = destination[0]
    else:
        raise ConfigError(
            f"SetGoal takes a destination string or a one-element list of it (as the authors' TaskEngine "
            f"passes), got {destination!r}"
        )
    if not goal.strip():
        raise ConfigError("SetGoal got an empty destination")
    return goal


class HarnessAgent(ABC):
    """The authors' algorithm interface: ``SetGoal`` once per task, then ``ProcessScenario`` per step.

    Subclasses implement :meth:`act`; one that remembers more of a task than the goal and
    ``log`` (one dict per answer: ``scenario``, ``action``, ``why``) extends :meth:`Clear`.
    """

    def __init__(self) -> None:
        self.goal: str | None = None
        self.log: list[dict[str, Any]] = []

    def SetGoal(self, destination: str | Sequence[str]) -> None:  # noqa: N802 (the authors' interface)
        """Start a task: a destination string, or a one-element list of it (what their harness passes)."""
        goal = _goal_text(destination)
        self.Clear()
        self.goal = goal

    def Clear(self) -> None:  # noqa: N802
        """Forget the goal and the log."""
        self.goal = None
        self.log = []

    def ProcessScenario(self, root: str | Path, env: int | str, sequence: int | str) -> str:  # noqa: N802
        """A letter of this scenario's query, ``"done"`` or ``"back"``.

        Args:
            root: the dataset root.
            env: the environment number (``2``) or folder name (``"E2"``).
            sequence: the scenario number (``12``) or folder name (``"S12"``).
        """
        if self.goal is None:
            raise ConfigError("call SetGoal(destination) before ProcessScenario")
        return self.act(scenario_folder(root, env, sequence))

    @abstractmethod
    def act(self, scenario_dir: Path) -> str:
        """The answer at ``scenario_dir`` (``{root}/E<env>/S<n>``) for ``self.goal``, which is set."""


class SignSceneAgent(HarnessAgent):
    """Our system behind the authors' algorithm interface (a drop-in for their ``MyAlgorithm``).

    ``SetGoal`` starts a task and resets everything the agent remembers about the last one
    (their harness never calls ``Clear``); built scenes and lifted query points do not depend on
    the goal and are kept across tasks.

    Args:
        config: a :class:`signscene.bench.config.BenchConfig`; default: offline perception and
            parsing with the geometric reasoner (no network, no weights, no simulator truth).
        scenes_dir: where built scenes are cached as ``<env>_<scenario>.signscene`` (scenes not
            found there are built and saved). Default: a folder under :func:`default_cache_dir`
            per dataset root and configuration, so scenes of different datasets never mix.
        strict: raise when a scenario cannot be read or built. By default the agent logs the
            error, records it in ``log`` and answers ``"back"``, so that one broken scenario does
            not stop the authors' benchmark (which catches nothing).

    Example:
        >>> agent = SignSceneAgent()  # doctest: +SKIP
        >>> agent.SetGoal(["Taxi Stand"])  # doctest: +SKIP
        >>> agent.ProcessScenario("/Data", 2, 12)  # doctest: +SKIP
        'B'
    """

    def __init__(self, config: Any = None, scenes_dir: str | Path | None = None, *, strict: bool = False) -> None:
        super().__init__()
        self.config = (config if config is not None else BenchConfig()).effective()
        self.scenes_dir = None if scenes_dir is None else Path(scenes_dir)
        self.strict = strict
        self.reasoner = self.config.reasoner.create()
        self.tried: dict[str, set[str]] = {}
        self._scenes: dict[Path, SignScene] = {}
        self._options: dict[Path, tuple[list[str], dict[str, np.ndarray]]] = {}

    def Clear(self) -> None:  # noqa: N802
        """Forget the goal and what was tried (kept scenes stay cached)."""
        super().Clear()
        self.tried = {}

    def scene_cache_path(self, scenario_dir: Path) -> Path:
        """The cache file of a scenario's built scene."""
        name = f"{scenario_dir.parent.name}_{scenario_dir.name}.signscene"
        if self.scenes_dir is not None:
            return self.scenes_dir / name
        key = json.dumps([str(scenario_dir.parent.parent.resolve()), repr(self.config)])
        return default_cache_dir() / hashlib.sha1(key.encode("utf-8")).hexdigest()[:16] / name

    def _scene(self, scenario_dir: Path) -> SignScene:
        if scenario_dir in self._scenes:
            return self._scenes[scenario_dir]
        path = self.scene_cache_path(scenario_dir)
        if path.exists():
            scene = SignScene.load(path)
        else:
            scene = build_for_method(open_scenario(scenario_dir, bad_poses="skip"), self.config)
            path.parent.mkdir(parents=True, exist_ok=True)
            scene.save(path)
        self._scenes[scenario_dir] = scene
        return scene

    def _query_points(self, scenario_dir: Path) -> tuple[list[str], dict[str, np.ndarray]]:
        """The query's letters and the 3D points of those that lift (with enough depth confidence)."""
        if scenario_dir not in self._options:
            sc = open_scenario(scenario_dir, bad_poses="skip", check_gravity=False)
            letters: list[str] = [] if sc.query is None else list(sc.query.letters)
            points: dict[str, np.ndarray] = {}
            # In frame order: a video is decoded forward, and a read behind the decoder restarts it.
            for o in sorted(() if sc.query is None else sc.query.options, key=lambda o: sc.position_of(o.frame_id)):
                try:
                    points[o.letter] = lift_pixel(sc.frame_by_id(o.frame_id), o.point_uv,
                                                  min_confidence=self.config.min_confidence)
                except SignSceneError as exc:
                    log.info("%s: option %s does not lift: %s", scenario_dir, o.letter, exc)
            sc.close()
            self._options[scenario_dir] = (letters, points)
        return self._options[scenario_dir]

    def act(self, scenario_dir: Path) -> str:
        """What :meth:`_decide` answers; ``"back"`` when it fails and ``strict`` is off."""
        try:
            return self._decide(scenario_dir)
        except SignSceneError as exc:
            if self.strict:
                raise
            log.warning("%s: %s; answering 'back'", scenario_dir, exc)
            self.log.append({"scenario": scenario_dir.name, "action": "back", "why": f"error: {exc}"})
            return "back"

    def _decide(self, scenario_dir: Path) -> str:
        assert self.goal is not None
        name = scenario_dir.name
        scene = self._scene(scenario_dir)
        here = [m for m in match_locations(scene, self.goal, include_locational=True)
                if m.instruction.value == "locational" and m.score >= self.config.reasoner.threshold]
        if here:
            self.log.append({"scenario": name, "action": "done", "why": f"'you are here' line {here[0].location!r}"})
            return "done"
        g = ground(scene, self.goal, self.reasoner, threshold=self.config.reasoner.threshold, render=self.config.render)
        letters, points = self._query_points(scenario_dir)
        if g.subgoal is None or not letters:
            why = g.failures[0].message if g.failures else ("no query" if not letters else "no subgoal")
            self.log.append({"scenario": name, "action": "back", "why": why})
            return "back"
        if not points:
            self.log.append({"scenario": name, "action": "back", "why": "no query option lifts to 3D"})
            return "back"
        _, dists = choose_option(g.subgoal, points)
        # Coming back to a scenario means the last choice here was wrong: take the next one.
        tried = self.tried.setdefault(name, set())
        ranked = [k for k in sorted(dists, key=lambda k: (dists[k], k)) if k not in tried]
        if not ranked:
            self.log.append({"scenario": name, "action": "back", "why": "every option here was tried"})
            return "back"
        letter = ranked[0]
        tried.add(letter)
        why = g.decision.reason if g.decision else ""
        self.log.append({"scenario": name, "action": letter,
                         "why": why if len(tried) == 1 else f"next option after {sorted(tried - {letter})}"})
        return letter


class RandomAgent(HarnessAgent):
    """Chance: at each scenario a seeded uniform pick among the query's letters and ``"done"``.

    The pick depends only on ``seed``, the goal, the scenario and the step, so reruns agree.
    """

    def __init__(self, seed: int = 0) -> None:
        super().__init__()
        self.seed = seed

    def act(self, scenario_dir: Path) -> str:
        path = scenario_dir / "VQA" / "query.json"
        letters = list(read_query(path).letters) if path.exists() else []
        action = random_letter([*letters, "done"], seed=self.seed,
                               key=f"{scenario_dir.parent.name}/{scenario_dir.name}/{self.goal}/{len(self.log)}")
        assert action is not None
        self.log.append({"scenario": scenario_dir.name, "action": action, "why": f"uniform pick among {len(letters) + 1} actions"})
        return action
