"""Executors (:mod:`signscene.parallel`): Ray against the local one, on one module-wide local Ray instance.

Ray runs here with ``num_cpus=2`` and no dashboard; nothing leaves the machine. The task
functions of this file travel to the Ray workers by value (this folder is not on their path).
"""

from __future__ import annotations

import json
import os
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from signscene.bench.config import BenchConfig
from signscene.bench.run import run_benchmark
from signscene.cli import main
from signscene.errors import BackendError, ConfigError
from signscene.parallel import (
    ExecutorKind,
    ExecutorSpec,
    RayExecutor,
    TaskFailure,
    ordered_map,
    worker_cache,
)
from signscene.sim.dataset import DatasetConfig, simulate_dataset
from signscene.sim.record import RecordConfig

ray = pytest.importorskip("ray")
ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])


@pytest.fixture(scope="module")
def ray_executor() -> Iterator[RayExecutor]:
    """Two Ray workers, kept for the whole module (starting Ray and its workers is the slow part)."""
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    executor = RayExecutor(jobs=2)
    yield executor
    executor.close()
    ray.shutdown()


def _square_late(x: int) -> int:
    """Later items finish first, so the order of completion is not the order of the items."""
    time.sleep(0.02 * (5 - x % 6))
    return x * x


def _flaky(item: tuple[str, str]) -> str:
    """``once``: raises on the first call only (a marker file remembers it across processes); ``always``: every time."""
    folder, name = item
    marker = Path(folder) / name
    if name == "always" or not marker.exists():
        marker.touch()
        raise ValueError(f"{name} failed")
    return name


def _worker_model(_: int) -> tuple[int, int]:
    """(process, the identity of the 'model' that process made): one model per worker, whatever the items."""
    return os.getpid(), id(worker_cache(("test_executor", "model"), object))


def test_executor_spec_parses_the_option() -> None:
    assert ExecutorSpec.parse("local") == ExecutorSpec()
    assert ExecutorSpec.parse("ray") == ExecutorSpec(kind=ExecutorKind.RAY)
    assert ExecutorSpec.parse("ray:auto").address == "auto"
    spec = ExecutorSpec.parse("ray:10.0.0.1:6379", gpus_per_worker=1)
    assert (spec.address, spec.gpus_per_worker, str(spec)) == ("10.0.0.1:6379", 1, "ray:10.0.0.1:6379")
    for bad in ("slurm", "ray:", "local:host"):
        with pytest.raises(ConfigError, match="local, ray, ray:auto or ray:HOST:PORT"):
            ExecutorSpec.parse(bad)
    with pytest.raises(ConfigError, match="--executor ray"):
        ExecutorSpec.parse("local", gpus_per_worker=1)


@pytest.mark.parametrize("command", ["bench", "sim", "navigate-bench", "eval-signs", "build"])
def test_every_command_takes_the_executor_option(command: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    inputs = {"bench": [str(tmp_path), "--out", str(tmp_path / "o")], "sim": ["--out", str(tmp_path / "o")],
              "navigate-bench": ["--out", str(tmp_path / "o")], "eval-signs": [str(tmp_path / "gt.json")],
              "build": [str(tmp_path / "a"), str(tmp_path / "b"), "--out", str(tmp_path / "o")]}[command]
    with pytest.raises(SystemExit) as exit_:
        main([command, *inputs, "--executor", "slurm"])
    assert exit_.value.code == 2
    assert "unknown executor 'slurm'; expected local, ray, ray:auto or ray:HOST:PORT" in capsys.readouterr().err


def test_missing_ray_names_the_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)  # as if Ray were not installed
    with pytest.raises(BackendError, match=r"pip install 'signscene\[ray\]'"):
        list(ordered_map(abs, [1, 2], 2, executor="ray"))


def test_results_in_input_order_as_local(ray_executor: RayExecutor) -> None:
    items = list(range(12))
    expected = [x * x for x in items]
    assert list(ordered_map(_square_late, items, 2)) == expected
    assert list(ordered_map(_square_late, items, executor=ray_executor)) == expected
    assert list(ordered_map(_square_late, [], executor=ray_executor)) == []


@pytest.mark.parametrize("where", ["inline", "local", "ray"])
def test_a_failed_task_is_retried_once_then_recorded(where: str, ray_executor: RayExecutor, tmp_path: Path) -> None:
    items = [(str(tmp_path), name) for name in ("fine", "once", "always", "later")]
    (tmp_path / "fine").touch()
    (tmp_path / "later").touch()
    jobs, executor = {"inline": (1, "local"), "local": (2, "local"), "ray": (2, ray_executor)}[where]
    results = list(ordered_map(_flaky, items, jobs, executor=executor))
    assert results == ["fine", "once", TaskFailure(index=2, attempts=2, error="ValueError: always failed"), "later"]
    assert results[2].message == "ValueError: always failed (raised on all 2 attempts)"  # type: ignore[union-attr]


def test_models_load_once_per_worker(ray_executor: RayExecutor) -> None:
    for results in (list(ordered_map(_worker_model, range(8), 2)), list(ordered_map(_worker_model, range(8), executor=ray_executor))):
        models = {}
        for pid, model in results:
            models.setdefault(pid, set()).add(model)
        assert 1 <= len(models) <= 2
        assert all(len(ids) == 1 for ids in models.values())


def test_gpus_asked_of_a_cluster_without_gpus(ray_executor: RayExecutor) -> None:
    with pytest.raises(ConfigError, match="has 0"):
        list(ordered_map(abs, [1], executor=ExecutorSpec(kind=ExecutorKind.RAY, gpus_per_worker=1)))


# The seeded uniform picks of --method random (seed 0) on this dataset's 11 queries, S1 then S2.
KNOWN_RANDOM_CORRECT = [True, False, True, True, False, False, False, False, False, True, False]


def _answers(run: Path) -> list[dict]:
    """queries.jsonl without the wall-clock timings."""
    records = [json.loads(line) for line in (run / "queries.jsonl").read_text().splitlines()]
    return [{k: v for k, v in r.items() if k != "timings_s"} for r in records]


@pytest.fixture(scope="module")
def data(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Two tiny simulated scenarios (the cheapest settings of the tests)."""
    root = tmp_path_factory.mktemp("executor") / "data"
    config = DatasetConfig(seed=2, env_types=("mall_a",), scenarios_per_env=2, tasks_per_env=0,
                           record=RecordConfig(width=160, height=120, frames=4, query_walk_frames=1))
    meta = simulate_dataset(root, config)
    assert "failures" not in meta and sorted(p.name for p in (root / "E1").iterdir()) == ["S1", "S2"]
    return root


def test_build_several_inputs(data: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "scenes"
    assert main(["-q", "build", str(data / "E1" / "S1"), str(data / "E1" / "S2"), "--out", str(out), "--signs", "annotations",
                 "--paths", "annotations", "--structures", "annotations", "--parser", "none", "--json"]) == 0
    results = json.loads(capsys.readouterr().out)
    assert [(Path(r["input"]).name, Path(r["out"]).name, r["frames"]) for r in results] == [
        ("S1", "S1.signscene", 4), ("S2", "S2.signscene", 4)]
    assert sorted(p.name for p in out.iterdir()) == ["S1.signscene", "S2.signscene"]
    assert main(["-q", "build", str(data / "E1" / "S1"), str(data / "E1" / "S9"), "--out", str(out), "--signs", "annotations",
                 "--paths", "annotations", "--structures", "annotations", "--parser", "none", "--json"]) == 1
    results = json.loads(capsys.readouterr().out)
    assert "error" not in results[0] and "S9" in results[1]["error"]


def test_bench_on_ray_answers_as_local_and_resumes(data: Path, ray_executor: RayExecutor, tmp_path: Path) -> None:
    # The seeded chance method: right on some queries, wrong on others, nothing built (the pipeline's
    # own results are compared across processes in test_bench; Ray runs the same task function).
    chance = BenchConfig(method="random")
    run_benchmark(data, tmp_path / "local-random", chance, jobs=1)
    run_benchmark(data, tmp_path / "ray-random", chance, executor=ray_executor)
    answers = _answers(tmp_path / "local-random")
    assert [r["correct"] for r in answers] == KNOWN_RANDOM_CORRECT
    assert _answers(tmp_path / "ray-random") == answers
    # A run cut short after its first scenario resumes to the same answers.
    queries = tmp_path / "ray-random" / "queries.jsonl"
    queries.write_text("".join(line for line in queries.read_text().splitlines(keepends=True) if '"scenario": "S1"' in line))
    run_benchmark(data, tmp_path / "ray-random", chance, executor=ray_executor, resume=True)
    assert _answers(tmp_path / "ray-random") == answers
