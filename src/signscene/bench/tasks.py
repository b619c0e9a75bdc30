"""Task graphs with the authors' interactive harness semantics, and our system as its agent.

The harness gives the agent a destination, then at each scenario asks for one of the query's
letters, ``"done"`` (the destination is here) or ``"back"`` (return to the previous
scenario). A task fails on an invalid action, a dead end (node 666), ``"done"`` at the wrong
scenario, ``"back"`` at the start, or more than 50 steps.

:class:`SignSceneAgent` has the authors' algorithm interface (``SetGoal``,
``ProcessScenario``, ``Clear``), so it plugs into their harness as is; :class:`RandomAgent`
is its chance level (the ``random`` method).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from signscene.errors import SignSceneError
from signscene.io import open_scenario
from signscene.io.dataset import Dataset
from signscene.io.tasks import DEAD_END, TaskGraph, read_task
from signscene.reason.ground import choose_option, ground, lift_pixel
from signscene.reason.match import match_locations
from signscene.scene import SignScene

__all__ = ["MAX_STEPS", "TaskResult", "RandomAgent", "SignSceneAgent", "run_task", "run_tasks"]

MAX_STEPS = 50


class SignSceneAgent:
    """Our system behind the authors' algorithm interface.

    Args:
        config: a :class:`signscene.bench.run.BenchConfig`.
        scenes_dir: where built scenes are cached (``<env>_<scenario>.signscene``); scenes
            not found there are built and saved.
    """

    def __init__(self, config: Any, scenes_dir: str | Path) -> None:
        from signscene.bench.run import _reasoner

        self.config = config
        self.scenes_dir = Path(scenes_dir)
        self.reasoner = _reasoner(config)
        self.goal: str | None = None
        self.log: list[dict[str, Any]] = []
        self.tried: dict[str, set[str]] = {}

    def SetGoal(self, destination: str) -> None:  # noqa: N802 (the authors' interface)
        self.goal = destination

    def Clear(self) -> None:  # noqa: N802
        self.goal = None
        self.log = []
        self.tried = {}

    def _scene(self, scenario_dir: Path, env: str, scenario: str) -> SignScene:
        from signscene.bench.run import build_for_method

        path = self.scenes_dir / f"{env}_{scenario}.signscene"
        if path.exists():
            return SignScene.load(path)
        scene = build_for_method(open_scenario(scenario_dir, bad_poses="skip"), self.config)
        path.parent.mkdir(parents=True, exist_ok=True)
        scene.save(path)
        return scene

    def ProcessScenario(self, root: str | Path, env: str, scenario: str) -> str:  # noqa: N802
        """A letter of this scenario's query, ``"done"`` or ``"back"``."""
        if self.goal is None:
            raise RuntimeError("call SetGoal(destination) first")
        scenario_dir = Path(root) / env / scenario
        scene = self._scene(scenario_dir, env, scenario)
        here = [m for m in match_locations(scene, self.goal, include_locational=True)
                if m.instruction.value == "locational" and m.score >= self.config.threshold]
        if here:
            self.log.append({"scenario": scenario, "action": "done", "why": f"'you are here' line {here[0].location!r}"})
            return "done"
        g = ground(scene, self.goal, self.reasoner, threshold=self.config.threshold)
        sc = open_scenario(scenario_dir, bad_poses="skip", check_gravity=False)
        if g.subgoal is None or sc.query is None:
            self.log.append({"scenario": scenario, "action": "back", "why": g.failures[0]["message"] if g.failures else "no subgoal"})
            return "back"
        options = {}
        for o in sc.query.options:
            try:
                options[o.letter] = lift_pixel(sc.frame_by_id(o.frame_id), o.point_uv)
            except SignSceneError:
                continue
        if not options:
            return "back"
        _, dists = choose_option(g.subgoal, options)
        # Coming back to a scenario means the last choice here was wrong: take the next one.
        tried = self.tried.setdefault(scenario, set())
        ranked = [k for k in sorted(dists, key=lambda k: (dists[k], k)) if k not in tried]
        if not ranked:
            self.log.append({"scenario": scenario, "action": "back", "why": "every option here was tried"})
            return "back"
        letter = ranked[0]
        tried.add(letter)
        why = g.decision.reason if g.decision else ""
        self.log.append({"scenario": scenario, "action": letter, "why": why if len(tried) == 1 else f"next option after {sorted(tried - {letter})}"})
        return letter


class RandomAgent:
    """Chance: at each scenario a seeded uniform pick among the query's letters and ``"done"``.

    The pick depends only on ``seed``, the goal, the scenario and the step, so reruns agree.
    """

    def __init__(self, seed: int = 0) -> None:
        self.seed = seed
        self.goal: str | None = None
        self.log: list[dict[str, Any]] = []

    def SetGoal(self, destination: str) -> None:  # noqa: N802 (the authors' interface)
        self.goal = destination

    def Clear(self) -> None:  # noqa: N802
        self.goal = None
        self.log = []

    def ProcessScenario(self, root: str | Path, env: str, scenario: str) -> str:  # noqa: N802
        from signscene.bench.run import random_letter
        from signscene.io.query import read_query

        if self.goal is None:
            raise RuntimeError("call SetGoal(destination) first")
        path = Path(root) / env / scenario / "VQA" / "query.json"
        letters = list(read_query(path).letters) if path.exists() else []
        action = random_letter([*letters, "done"], seed=self.seed, key=f"{env}/{scenario}/{self.goal}/{len(self.log)}")
        assert action is not None
        self.log.append({"scenario": scenario, "action": action, "why": f"uniform pick among {len(letters) + 1} actions"})
        return action


@dataclass(frozen=True, slots=True, kw_only=True)
class TaskResult:
    """The outcome of one task."""

    key: str
    destination: str
    succeeded: bool
    steps: int
    reason: str
    actions: tuple[str, ...]

    def to_json_dict(self) -> dict[str, Any]:
        return {"key": self.key, "destination": self.destination, "succeeded": self.succeeded, "steps": self.steps,
                "reason": self.reason, "actions": list(self.actions)}


def run_task(task: TaskGraph, agent: Any, root: str | Path, env: str) -> TaskResult:
    """Run one task with the harness semantics (see the module docstring)."""
    key = f"{env}/T{task.task_id}"
    agent.Clear()
    agent.SetGoal(task.destination)
    node = task.start_id
    history: list[int] = []
    actions: list[str] = []
    for step in range(1, MAX_STEPS + 1):
        action = agent.ProcessScenario(root, env, f"S{node}")
        actions.append(action)
        if action == "done":
            ok = node == task.end_id
            return TaskResult(key=key, destination=task.destination, succeeded=ok, steps=step,
                              reason="reached" if ok else f"'done' at S{node}, not S{task.end_id}", actions=tuple(actions))
        if action == "back":
            if not history:
                return TaskResult(key=key, destination=task.destination, succeeded=False, steps=step,
                                  reason="'back' at the start", actions=tuple(actions))
            node = history.pop()
            continue
        target = task.action_target(node, action)
        if target is None:
            return TaskResult(key=key, destination=task.destination, succeeded=False, steps=step,
                              reason=f"invalid action {action!r} at S{node}", actions=tuple(actions))
        if target == DEAD_END:
            return TaskResult(key=key, destination=task.destination, succeeded=False, steps=step,
                              reason=f"dead end after {action!r} at S{node}", actions=tuple(actions))
        history.append(node)
        node = target
    return TaskResult(key=key, destination=task.destination, succeeded=False, steps=MAX_STEPS,
                      reason=f"more than {MAX_STEPS} steps", actions=tuple(actions))


def run_tasks(dataset: Dataset, out_dir: Path, config: Any, *, resume: bool = False) -> list[dict[str, Any]]:
    """Every task of the dataset; records appended to ``tasks.jsonl`` as they finish."""
    path = out_dir / "tasks.jsonl"
    done: dict[str, dict[str, Any]] = {}
    if resume and path.exists():
        for line in path.read_text(encoding="utf-8").splitlines():
            if line.strip():
                rec = json.loads(line)
                done[rec["key"]] = rec
    elif path.exists():
        path.unlink()
    agent: SignSceneAgent | RandomAgent = (
        RandomAgent(config.seed) if config.method == "random" else SignSceneAgent(config, out_dir / "scenes")
    )
    results = []
    with path.open("a", encoding="utf-8") as sink:
        for env in dataset.environments:
            for task_path in env.tasks.values():
                task = read_task(task_path)
                key = f"{env.name}/T{task.task_id}"
                if key in done:
                    results.append(done[key])
                    continue
                rec = run_task(task, agent, dataset.root, env.name).to_json_dict()
                rec["log"] = list(agent.log)
                sink.write(json.dumps(rec, sort_keys=True) + "\n")
                sink.flush()
                results.append(rec)
    return results
