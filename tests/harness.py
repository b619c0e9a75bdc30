"""Our re-statement of the authors' harness loop (SiGNgapore ``TaskEngine.Run`` and ``BenchmarkEngine``).

Written from how their scripts behave, not copied: it reads ``task.json`` with plain ``json`` and
``networkx``, calls the algorithm with integers, never calls ``Clear``, and lets the same errors
escape where theirs would (an empty stack, a letter without an edge, a missing ``query.json``).
Import as ``harness`` in tests, to check that ``signscene.bench.tasks.run_task`` scores tasks
the way theirs does.
"""

from __future__ import annotations

import json
import os
import re
from collections import deque
from pathlib import Path
from typing import Any

from networkx.readwrite import json_graph

FAILED = -1
ENV_FOLDER = re.compile(r"^E(?!1b)(0|\d+)$")
TASK_FOLDER = re.compile(r"^T(?!1b)(0|\d+)$")


def _letters(root: str, env: int, scenario: int) -> list[str]:
    with open(f"{root}/E{env}/S{scenario}/VQA/query.json", encoding="utf-8") as f:
        query = json.load(f)
    return [next(iter(answer)) for answer in query["answers"]]


def run_task(root: str, env: int, task: int, algorithm: Any) -> int:
    """Their ``TaskEngine.Run``: the step count on success, -1 on failure; may raise as theirs does."""
    with open(f"{root}/E{env}/T{task}/task.json", encoding="utf-8") as f:
        spec = json.load(f)
    graph = json_graph.node_link_graph(spec["graph"], edges="links")
    current, end = spec["startID"], spec["endID"]
    steps = 1
    visited: deque[int] = deque([current])
    algorithm.SetGoal([spec["destination"]])
    while True:
        if current == 666:
            return FAILED
        if graph.nodes[current].get("type") == "terminal" and current == end:
            return steps
        if steps > 50:
            return FAILED
        action = algorithm.ProcessScenario(root, env, current)
        if action not in [*_letters(root, env, current), "done", "back"]:
            return FAILED
        if action == "done":
            return steps if current == end else FAILED
        if action == "back":
            current = visited.pop()
            continue
        current = [v for _, v, data in graph.edges(current, data=True) if data["action"] == action][0]
        visited.append(current)
        steps += 1


def run_all(root: str, algorithm: Any) -> dict[str, int]:
    """Their ``BenchmarkEngine.RunAll``: every task of every numbered environment, ``"E<env>/T<task>" -> result``."""
    results = {}
    for env_name in sorted(os.listdir(root)):
        if not (Path(root, env_name).is_dir() and ENV_FOLDER.search(env_name)):
            continue
        env = int(env_name[1:])
        for task_name in sorted(os.listdir(Path(root, env_name))):
            if Path(root, env_name, task_name).is_dir() and TASK_FOLDER.search(task_name):
                results[f"{env_name}/{task_name}"] = run_task(root, env, int(task_name[1:]), algorithm)
    return results
