"""The benchmark's queries: (scenario, destination, correct letter).

For simulated data the truth comes from ``annotations/`` (one entry per destination). For
real data it comes from the task graphs: in a task to ``destination``, the correct letter at
scenario ``s`` is the action of the first edge on the path from ``s`` to the task's end that
avoids the dead end; ``"done"`` at the end itself.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import networkx as nx

from signscene.io.annotations import read_annotations
from signscene.io.dataset import Dataset
from signscene.io.tasks import DEAD_END, TaskGraph, read_task

__all__ = ["BenchQuery", "collect_queries", "correct_action"]


@dataclass(frozen=True, slots=True, kw_only=True)
class BenchQuery:
    """One multiple-choice grounding query."""

    env: str
    scenario: str
    scenario_path: str
    destination: str
    answer: str
    source: str  # "annotations" or "task T<n>"

    @property
    def key(self) -> str:
        return f"{self.env}/{self.scenario}/{self.destination}"


def correct_action(task: TaskGraph, node: int) -> str | None:
    """The letter to choose at ``node`` in ``task`` (``"done"`` at the end), or None if unreachable."""
    if node == task.end_id:
        return "done"
    g = task.graph.copy()
    if DEAD_END in g:
        g.remove_node(DEAD_END)
    try:
        path = nx.shortest_path(g, node, task.end_id)
    except (nx.NetworkXNoPath, nx.NodeNotFound):
        return None
    for _, target, data in task.graph.out_edges(path[0], data=True):
        if target == path[1]:
            return str(data["action"])
    return None


def collect_queries(dataset: Dataset) -> list[BenchQuery]:
    """Every query of a dataset, deduplicated by (scenario, destination), in a stable order."""
    found: dict[str, BenchQuery] = {}
    for env in dataset.environments:
        for _, scenario_path in env.scenarios.items():
            if (scenario_path / "annotations" / "instances.json").exists():
                for q in read_annotations(scenario_path).queries:
                    bq = BenchQuery(
                        env=env.name, scenario=scenario_path.name, scenario_path=str(scenario_path),
                        destination=q.destination, answer=q.answer, source="annotations",
                    )
                    found.setdefault(bq.key, bq)
        for task_path in env.tasks.values():
            task = read_task(task_path)
            for node in sorted(n for n in task.graph.nodes if n != DEAD_END):
                scenario_path = env.path / f"S{node}"
                if not scenario_path.is_dir():
                    continue
                action = correct_action(task, int(node))
                if action is None or action == "done":
                    continue
                bq = BenchQuery(
                    env=env.name, scenario=scenario_path.name, scenario_path=str(scenario_path),
                    destination=task.destination, answer=action, source=f"task {Path(task_path).name}",
                )
                found.setdefault(bq.key, bq)
    return sorted(found.values(), key=lambda q: (_num(q.env), _num(q.scenario), q.destination))


def _num(name: str) -> tuple[int, str]:
    digits = "".join(ch for ch in name if ch.isdigit())
    return (int(digits) if digits else 0, name)
