"""The benchmark harness on a tiny simulated dataset, with ground-truth perception (fast)."""

from __future__ import annotations

import json
from pathlib import Path

import networkx as nx
import pytest

from signscene.bench.report import compare_runs
from signscene.bench.run import BenchConfig, run_benchmark
from signscene.bench.stats import mcnemar_exact, wilson_interval
from signscene.bench.tasks import run_task
from signscene.cli import main
from signscene.io import DEAD_END, TaskGraph
from signscene.sim.dataset import DatasetConfig, simulate_dataset
from signscene.sim.record import RecordConfig

FAST = dict(signs="annotations", paths="annotations", parser="offline")


@pytest.fixture(scope="module")
def dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("bench") / "data"
    simulate_dataset(root, DatasetConfig(seed=5, env_types=("hospital_b",), scenarios_per_env=3, tasks_per_env=1,
                                         record=RecordConfig(width=480, height=360, frames=20, query_walk_frames=3)))
    return root


def test_wilson_and_mcnemar_known_values() -> None:
    lo, hi = wilson_interval(0, 10)
    assert lo == 0.0 and hi == pytest.approx(0.2775, abs=1e-4)
    assert wilson_interval(5, 10) == pytest.approx((0.2366, 0.7634), abs=1e-4)
    assert mcnemar_exact(0, 0) == 1.0 and mcnemar_exact(5, 0) == pytest.approx(0.0625)


def test_run_writes_records_summary_report_and_resumes(dataset: Path, tmp_path: Path) -> None:
    out = tmp_path / "run"
    summary = run_benchmark(dataset, out, BenchConfig(**FAST))
    records = [json.loads(line) for line in (out / "queries.jsonl").read_text().splitlines()]
    assert summary["queries"]["total"] == len(records) >= 3
    assert summary["queries"]["correct"] == sum(r["correct"] for r in records)
    lo, hi = summary["queries"]["wilson95"]
    assert lo <= summary["queries"]["accuracy"] <= hi
    assert set(summary) >= {"method", "config", "queries", "by_env", "parsing", "tasks"}
    assert summary["tasks"]["total"] == 1 and (out / "tasks.jsonl").exists()
    report = (out / "report.md").read_text()
    assert "paper table 1" in report and "| E1 |" in report
    for r in records:
        assert r["answer"] is None or r["answer"] in "ABCD"
        if r.get("map_png"):
            assert (out / r["map_png"]).exists()
    # Resume: nothing is recomputed, the summary is the same.
    (out / "scenes").rename(tmp_path / "scenes-moved")
    again = run_benchmark(dataset, out, BenchConfig(**FAST), resume=True)
    assert again["queries"] == summary["queries"] and again["tasks"] == summary["tasks"]


def test_jobs_do_not_change_results(dataset: Path, tmp_path: Path) -> None:
    a = run_benchmark(dataset, tmp_path / "a", BenchConfig(**FAST), jobs=1)
    b = run_benchmark(dataset, tmp_path / "b", BenchConfig(**FAST), jobs=2)
    strip = lambda p: sorted(  # noqa: E731
        json.dumps({k: v for k, v in json.loads(line).items() if k != "timings_s"}, sort_keys=True)
        for line in (p / "queries.jsonl").read_text().splitlines()
    )
    assert strip(tmp_path / "a") == strip(tmp_path / "b") and a["queries"] == b["queries"]


def test_baselines_and_compare(dataset: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    run_benchmark(dataset, tmp_path / "full", BenchConfig(**FAST))
    ego = run_benchmark(dataset, tmp_path / "ego", BenchConfig(method="egocentric", **FAST))
    assert ego["config"]["method"] == "egocentric"
    # From its one frame it still reads signs (a sign seen once is all it has).
    assert ego["parsing"]["correct"] > 0
    rn = run_benchmark(dataset, tmp_path / "rn", BenchConfig(method="reasonnav", **FAST))
    assert rn["config"]["paths"] == "geometric" and rn["config"]["parser"] == "reasonnav"
    cmp_ = compare_runs([tmp_path / "full", tmp_path / "ego", tmp_path / "rn"])
    assert cmp_["runs"][0]["paired_vs_first"]["difference"] == 0.0
    assert main(["compare", str(tmp_path / "full"), str(tmp_path / "ego")]) == 0
    assert "egocentric" in capsys.readouterr().out


class _Scripted:
    """An agent that plays a fixed list of actions (for the harness semantics)."""

    def __init__(self, actions: list[str]) -> None:
        self.actions = list(actions)

    def SetGoal(self, destination: str) -> None:  # noqa: N802
        pass

    def Clear(self) -> None:  # noqa: N802
        pass

    def ProcessScenario(self, root: object, env: str, scenario: str) -> str:  # noqa: N802
        return self.actions.pop(0) if self.actions else "A"


def _task() -> TaskGraph:
    g = nx.MultiDiGraph()
    g.add_edge(1, 2, action="A")
    g.add_edge(1, DEAD_END, action="B")
    g.add_edge(2, 3, action="C")
    g.add_edge(2, 1, action="D")
    g.nodes[3]["type"] = "terminal"
    return TaskGraph(task_id=1, destination="X", start_id=1, end_id=3, graph=g)


@pytest.mark.parametrize(
    "actions, ok, reason",
    [
        (["A", "C", "done"], True, "reached"),
        (["A", "back", "A", "C", "done"], True, "reached"),
        (["B"], False, "dead end"),
        (["Z"], False, "invalid action"),
        (["done"], False, "'done' at S1"),
        (["back"], False, "'back' at the start"),
        (["A", "D"] * 30, False, "more than 50 steps"),
    ],
)
def test_harness_semantics(actions: list[str], ok: bool, reason: str) -> None:
    result = run_task(_task(), _Scripted(actions), "/nowhere", "E1")
    assert result.succeeded is ok and reason in result.reason
