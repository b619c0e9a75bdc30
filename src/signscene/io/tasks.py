"""Task graphs of the authors' interactive harness: ``E<env>/T<task>/task.json`` and ``GT.json``.

``task.json`` is ``{"destination": str, "startID": int, "endID": int, "graph": node-link}``.
Nodes are scenario numbers of the same environment; edges carry ``"action": <letter>``; nodes
may have ``"type": "terminal"``; node 666 is a dead end. ``GT.json`` is ``{"GT": ...}``.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import networkx as nx

from signscene.errors import DataError

__all__ = ["DEAD_END", "TaskGraph", "read_json", "read_task", "write_task"]

DEAD_END = 666
"""Node id of the dead end that wrong choices lead to."""


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class TaskGraph:
    """One navigation task: reach ``destination`` from scenario ``start_id``.

    Attributes:
        task_id: the ``<n>`` of ``T<n>``.
        destination: the goal text, as a person would type it.
        start_id: scenario number to start in.
        end_id: scenario number where the destination is (``"done"`` is correct there).
        graph: directed graph (a MultiDiGraph when several letters lead to the same node, e.g.
            the dead end); edge ``(a, b)`` with ``action`` letter moves from scenario a to b.
        ground_truth: the ``"GT"`` value of ``GT.json`` (None when the file is absent).
    """

    task_id: int
    destination: str
    start_id: int
    end_id: int
    graph: nx.DiGraph | nx.MultiDiGraph
    ground_truth: Any = field(default=None)

    def action_target(self, node: int, action: str) -> int | None:
        """The node that ``action`` leads to from ``node``, or None if it is not an edge."""
        for _, target, data in self.graph.out_edges(node, data=True):
            if data.get("action") == action:
                return int(target)
        return None

    def to_json_dict(self) -> dict[str, Any]:
        return {
            "destination": self.destination,
            "startID": self.start_id,
            "endID": self.end_id,
            "graph": nx.node_link_data(self.graph, edges="links"),
        }


def read_json(path: str | Path, *, missing: str = "file not found", malformed: str = "invalid JSON") -> Any:
    """The JSON in ``path`` (UTF-8); a missing, unreadable or malformed file is a ``DataError`` naming it.

    Args:
        path: the file.
        missing: the message when the file does not exist, e.g. ``"ground truth not found"``.
        malformed: the message when the file is not UTF-8 JSON; the decoder's reason follows in
            brackets and the line goes beside the path.

    Raises:
        DataError: the file is missing, cannot be read, or is not JSON.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError as exc:
        raise DataError(missing, path=path) from exc
    except UnicodeDecodeError as exc:
        raise DataError(f"{malformed} ({exc})", path=path) from exc
    except OSError as exc:
        raise DataError(f"cannot read the file ({exc.strerror or exc})", path=path) from exc
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise DataError(f"{malformed} ({exc})", path=path, line=exc.lineno) from exc


def read_task(task_dir: str | Path) -> TaskGraph:
    """Read ``T<n>/task.json`` (and ``GT.json`` if present) with validation.

    The folder is named ``T<number>``, optionally with a lower-case suffix (the release's
    ``T1b``); ``task_id`` is the number.
    """
    task_dir = Path(task_dir)
    name = task_dir.name
    numbered = re.match(r"^T(\d+)[a-z]*$", name)
    if numbered is None:
        raise DataError("task folder must be named T<number> (optionally with a suffix, as in T1b)", path=task_dir)
    path = task_dir / "task.json"
    data = read_json(path)
    if not isinstance(data, dict):
        raise DataError("expected a JSON object", path=path)
    for key, kind in (("destination", str), ("startID", int), ("endID", int), ("graph", dict)):
        if not isinstance(data.get(key), kind) or isinstance(data.get(key), bool):
            raise DataError(f"missing or not a {kind.__name__}", path=path, field=key)
    graph_data = data["graph"]
    edges_key = "links" if "links" in graph_data else "edges"
    if not isinstance(graph_data.get("nodes"), list) or not isinstance(graph_data.get(edges_key), list):
        raise DataError('graph must be node-link data with "nodes" and "links" lists', path=path, field="graph")
    try:
        graph = nx.node_link_graph(
            graph_data, directed=True, multigraph=bool(graph_data.get("multigraph", False)), edges=edges_key
        )
    except (KeyError, TypeError, AttributeError, nx.NetworkXError) as exc:
        raise DataError(f"graph is not networkx node-link data ({exc!r})", path=path, field="graph") from exc
    graph = nx.MultiDiGraph(graph) if graph.is_multigraph() else nx.DiGraph(graph)
    for a, b, edge in graph.edges(data=True):
        if not isinstance(edge.get("action"), str):
            raise DataError(f"edge {a}->{b} has no string 'action'", path=path, field="graph.links")
    for key in ("startID", "endID"):
        if data[key] not in graph:
            raise DataError(f"node {data[key]} is not in the graph", path=path, field=key)
    gt_path = task_dir / "GT.json"
    ground_truth = None
    if gt_path.exists():
        gt = read_json(gt_path)
        if not isinstance(gt, dict) or "GT" not in gt:
            raise DataError('expected {"GT": ...}', path=gt_path, field="GT")
        ground_truth = gt["GT"]
    return TaskGraph(
        task_id=int(numbered.group(1)),
        destination=data["destination"],
        start_id=int(data["startID"]),
        end_id=int(data["endID"]),
        graph=graph,
        ground_truth=ground_truth,
    )


def write_task(task_dir: str | Path, task: TaskGraph) -> None:
    """Write ``task.json`` and, when ``ground_truth`` is set, ``GT.json``."""
    task_dir = Path(task_dir)
    task_dir.mkdir(parents=True, exist_ok=True)
    (task_dir / "task.json").write_text(json.dumps(task.to_json_dict(), indent=2) + "\n", encoding="utf-8")
    if task.ground_truth is not None:
        (task_dir / "GT.json").write_text(json.dumps({"GT": task.ground_truth}, indent=2) + "\n", encoding="utf-8")
