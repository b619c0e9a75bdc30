from __future__ import annotations

import json
from pathlib import Path

import networkx as nx
import pytest

from signscene.errors import DataError
from signscene.io import DEAD_END, TaskGraph, read_task, write_task


def _task() -> TaskGraph:
    g = nx.DiGraph()
    g.add_node(1)
    g.add_node(2)
    g.add_node(3, type="terminal")
    g.add_node(DEAD_END)
    g.add_edge(1, 2, action="A")
    g.add_edge(1, DEAD_END, action="B")
    g.add_edge(2, 3, action="C")
    return TaskGraph(task_id=4, destination="Pharmacy", start_id=1, end_id=3, graph=g, ground_truth=["A", "C", "done"])


def test_task_round_trip(tmp_path: Path) -> None:
    write_task(tmp_path / "E1" / "T4", _task())
    t = read_task(tmp_path / "E1" / "T4")
    assert (t.task_id, t.destination, t.start_id, t.end_id) == (4, "Pharmacy", 1, 3)
    assert sorted(t.graph.edges(data="action")) == sorted(_task().graph.edges(data="action"))
    assert t.graph.nodes[3]["type"] == "terminal"
    assert t.ground_truth == ["A", "C", "done"]
    assert t.action_target(1, "B") == DEAD_END and t.action_target(1, "Z") is None


def test_reads_new_style_edges_key(tmp_path: Path) -> None:
    d = tmp_path / "T1"
    d.mkdir()
    data = _task().to_json_dict()
    data["graph"]["edges"] = data["graph"].pop("links")
    (d / "task.json").write_text(json.dumps(data))
    assert read_task(d).action_target(2, "C") == 3


@pytest.mark.parametrize(
    "mutate, field",
    [
        (lambda d: d.pop("destination"), "destination"),
        (lambda d: d.update(startID="1"), "startID"),
        (lambda d: d.update(endID=42), "endID"),
        (lambda d: d["graph"]["links"][0].pop("action"), "graph.links"),
        (lambda d: d.update(graph={"nodes": "x"}), "graph"),
    ],
)
def test_bad_task_names_field(tmp_path: Path, mutate, field: str) -> None:  # type: ignore[no-untyped-def]
    d = tmp_path / "T1"
    d.mkdir()
    data = _task().to_json_dict()
    mutate(data)
    (d / "task.json").write_text(json.dumps(data))
    with pytest.raises(DataError) as info:
        read_task(d)
    assert info.value.field == field and info.value.path == d / "task.json"


def test_bad_task_folder_name(tmp_path: Path) -> None:
    (tmp_path / "task1").mkdir()
    with pytest.raises(DataError, match="T<number>"):
        read_task(tmp_path / "task1")


def test_multigraph_keeps_every_wrong_letter(tmp_path: Path) -> None:
    g = nx.MultiDiGraph()
    g.add_edge(1, 2, action="A")
    g.add_edge(1, DEAD_END, action="B")
    g.add_edge(1, DEAD_END, action="C")
    write_task(tmp_path / "T1", TaskGraph(task_id=1, destination="X", start_id=1, end_id=2, graph=g))
    t = read_task(tmp_path / "T1")
    assert t.graph.is_multigraph()
    assert [t.action_target(1, a) for a in "ABCD"] == [2, DEAD_END, DEAD_END, None]
