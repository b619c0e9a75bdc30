"""The benchmark runner: per-query grounding (paper table 1), parsing (table 2), tasks.

For each scenario: build the SignScene the method prescribes, save it, and answer every query
of that scenario: match the destination, render, reason, lift the query's options to 3D and
choose the one nearest the subgoal. Records go to ``queries.jsonl`` as each scenario finishes
(a crash loses nothing; ``resume`` skips scenarios already there); scenarios run in parallel
on an executor (local processes or Ray, :mod:`signscene.parallel`) and the records depend on
neither. A scenario whose task raises twice gets a record per query with ``failure_stage``
``"error"``.

What each method builds is in :mod:`signscene.bench.scenes`; its configuration, with the
``oracle`` stages that read simulator truth, in :mod:`signscene.bench.config`. The judge
(correct letters, true instructions and sign positions for the failure stages) reads
``annotations/`` after the answers are made.
"""

from __future__ import annotations

import json
import logging
import os
import re
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from signscene.bench.agents import random_letter
from signscene.bench.config import BenchConfig
from signscene.bench.queries import BenchQuery, collect_queries
from signscene.bench.scenes import build_for_method
from signscene.bench.tasks import HARNESS_RULES, run_tasks
from signscene.errors import SignSceneError
from signscene.io import open_dataset, open_scenario
from signscene.io.signgapore import Scenario
from signscene.map.scene import SignScene
from signscene.parallel import Executor, ExecutorSpec, TaskFailure, ordered_map
from signscene.reason.ground import choose_option, ground, lift_pixel
from signscene.timing import timed
from signscene.types import Failure

__all__ = ["run_benchmark", "run_scenario", "scene_path", "slug"]

log = logging.getLogger(__name__)


def slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "-", text).strip("-").lower()[:60] or "x"


def scene_path(out_dir: Path, env: str, scenario: str) -> Path:
    return out_dir / "scenes" / f"{env}_{scenario}.signscene"


def run_scenario(args: tuple[str, list[dict[str, Any]], BenchConfig, str]) -> list[dict[str, Any]]:
    scenario_path, query_dicts, config, out_dir = args
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    queries = [BenchQuery(**q) for q in query_dicts]
    out = Path(out_dir)
    build: dict[str, float] = {}
    with timed("build", into=build):
        try:
            scenario = open_scenario(scenario_path, bad_poses="skip")
            query = scenario.query  # a malformed query.json fails here: the benchmark needs its options
        except SignSceneError as exc:
            return [_failed(q, config, "build", str(exc)) for q in queries]
        letters = [] if query is None else [o.letter for o in query.options]
        if config.method == "random":
            return _run_random(scenario, queries, config, letters)
        try:
            scene = build_for_method(scenario, config)
        except SignSceneError as exc:
            truth = _truth_instructions(scenario)
            return [_failed(q, config, "build", str(exc), options=len(letters), truth_instruction=truth.get(q.destination))
                    for q in queries]
    path = scene_path(out, queries[0].env, queries[0].scenario)
    path.parent.mkdir(parents=True, exist_ok=True)
    scene.save(path)
    reasoner = config.reasoner.create()
    # The judge's side: read after the scene is built, never by it.
    truth_by_dest = _truth_instructions(scenario)
    sign_centres = _truth_sign_centres(scenario)
    options: dict[str, np.ndarray] = {}
    option_failures: list[Failure] = []
    if query is not None:
        # In frame order: a video is decoded forward, and a read behind the decoder restarts it.
        for o in sorted(query.options, key=lambda o: scenario.position_of(o.frame_id)):
            try:
                options[o.letter] = lift_pixel(scenario.frame_by_id(o.frame_id), o.point_uv,
                                               min_confidence=config.min_confidence)
            except SignSceneError as exc:
                option_failures.append(Failure(stage="options", frame=None, message=f"option {o.letter}: {exc}"))
    records: list[dict[str, Any]] = []
    for q in queries:
        timings = dict(build)
        with timed("ground", into=timings):
            g = ground(scene, q.destination, reasoner, threshold=config.reasoner.threshold, render=config.render)
            letter, dists = (None, {})
            if g.subgoal is not None and options:
                letter, dists = choose_option(g.subgoal, options)
        record = {
            "key": q.key, "env": q.env, "scenario": q.scenario, "destination": q.destination,
            "truth": q.answer, "answer": letter, "correct": letter == q.answer,
            "method": config.method, "options": len(letters),
            "matched": None if g.matched is None else {"sign": g.matched.sign_id, "location": g.matched.location, "score": g.matched.score},
            "instruction": None if g.matched is None else g.matched.instruction.value,
            "truth_instruction": truth_by_dest.get(q.destination),
            "map_answer": g.answer, "reason": None if g.decision is None else g.decision.reason,
            "tie": bool(g.decision and g.decision.tie),
            "subgoal": None if g.subgoal is None else [round(float(v), 3) for v in g.subgoal],
            "option_distances_m": {k: round(v, 3) for k, v in dists.items()},
            "vlm_calls": getattr(reasoner, "calls", 0),
            "timings_s": {"build": round(timings["build"], 3), "ground": round(timings["ground"], 4)},
            "failures": [f.to_json_dict() for f in (*g.failures, *option_failures)],
            "source": q.source,
        }
        record["parse_correct"] = (
            None if record["truth_instruction"] is None else record["instruction"] == record["truth_instruction"]
        )
        record["failure_stage"] = _failure_stage(record, scene, sign_centres)
        if g.topdown is not None:
            png = out / "maps" / f"{q.env}_{q.scenario}_{slug(q.destination)}.png"
            png.parent.mkdir(parents=True, exist_ok=True)
            g.topdown.save_png(str(png))
            record["map_png"] = str(png.relative_to(out))
        records.append(record)
    return records


def _run_random(scenario: Scenario, queries: list[BenchQuery], config: BenchConfig, letters: list[str]) -> list[dict[str, Any]]:
    """The ``random`` method: a seeded uniform pick among the query's options, nothing built."""
    truth_by_dest = _truth_instructions(scenario)
    records = []
    for q in queries:
        letter = random_letter(letters, seed=config.seed, key=q.key)
        correct = letter == q.answer
        records.append({
            "key": q.key, "env": q.env, "scenario": q.scenario, "destination": q.destination,
            "truth": q.answer, "answer": letter, "correct": correct, "method": config.method, "options": len(letters),
            "matched": None, "instruction": None, "truth_instruction": truth_by_dest.get(q.destination),
            "parse_correct": None, "failure_stage": None if correct else "random",
            "reason": f"uniform pick among {len(letters)} options (seed {config.seed})",
            "failures": [], "source": q.source,
        })
    return records


def _truth_instructions(scenario: Scenario) -> dict[str, str]:
    if scenario.annotations_dir is None:
        return {}
    from signscene.io.annotations import read_annotations

    return {q.destination: q.instruction for q in read_annotations(scenario.root).queries if q.instruction}


def _truth_sign_centres(scenario: Scenario) -> dict[str, np.ndarray]:
    """Simulated data: the true centre of the sign each destination is written on."""
    if scenario.annotations_dir is None:
        return {}
    from signscene.io.annotations import read_annotations

    ann = read_annotations(scenario.root)
    signs = ann.world.get("signs", [])
    out = {}
    for q in ann.queries:
        if q.sign_id is not None and q.sign_id < len(signs):
            out[q.destination] = np.asarray(signs[q.sign_id]["world_from_sign"], dtype=np.float64)[:3, 3]
    return out


def _failure_stage(record: dict[str, Any], scene: SignScene, sign_centres: dict[str, np.ndarray]) -> str | None:
    """Where a wrong answer comes from: detection, parsing, reasoning or grounding.

    With simulator ground truth (``sign_centres``: destination -> true board centre, read once
    per scenario by :func:`_truth_sign_centres`), a destination whose sign was never fused (no sign within
    1 m of the true board) is a detection failure; one whose sign was fused but not read with
    the destination on it, or read with the wrong instruction, is a parsing failure.
    """
    if record["correct"]:
        return None
    if not scene.signs:
        return "detection"
    if record["matched"] is None:
        centre = sign_centres.get(record["destination"])
        if centre is not None and min(float(np.linalg.norm(s.position - centre)) for s in scene.signs) > 1.0:
            return "detection"
        return "parsing" if any(s.cues for s in scene.signs) else "detection"
    if record["parse_correct"] is False:
        return "parsing"
    if record["map_answer"] is None:
        return "reasoning"
    return "grounding"


def _failed(
    q: BenchQuery, config: BenchConfig, stage: str, message: str, *, options: int | None = None,
    truth_instruction: str | None = None,
) -> dict[str, Any]:
    return {
        "key": q.key, "env": q.env, "scenario": q.scenario, "destination": q.destination, "truth": q.answer,
        "answer": None, "correct": False, "method": config.method, "options": options, "matched": None,
        "instruction": None, "truth_instruction": truth_instruction, "parse_correct": None, "failure_stage": stage,
        "failures": [Failure(stage=stage, frame=None, message=message).to_json_dict()], "source": q.source,
    }


def _task_failed(item: tuple[str, list[dict[str, Any]], BenchConfig, str], failure: TaskFailure) -> list[dict[str, Any]]:
    """The records of a scenario whose task raised on every attempt: each query failed at stage ``error``."""
    _, query_dicts, config, _ = item
    return [_failed(BenchQuery(**q), config, "error", failure.message) for q in query_dicts]


def run_benchmark(
    dataset: str | Path,
    out_dir: str | Path,
    config: BenchConfig,
    *,
    jobs: int = 1,
    executor: str | ExecutorSpec | Executor = "local",
    resume: bool = False,
    include_1b: bool = False,
    on_scenario: Callable[[int, int], None] | None = None,
) -> dict[str, Any]:
    """Run the per-query benchmark and the tasks; write JSONL, summary.json and report.md.

    Tasks run by the authors' harness rules (:mod:`signscene.bench.tasks`) on the tasks their
    benchmark runs: ``E1b`` and ``T1b`` only with ``include_1b``. Queries come from every scenario.
    Scenarios run as ``jobs`` tasks at a time on ``executor`` (``local``, ``ray``, ``ray:auto``,
    ``ray:HOST:PORT`` or an open :class:`~signscene.parallel.Executor`).
    """
    from signscene.bench.report import summarize_run, write_report
    from signscene.io.dataset import harness_selection

    config = config.effective()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    ds = open_dataset(dataset)
    queries = collect_queries(ds)
    queries_path = out / "queries.jsonl"
    done: dict[str, dict[str, Any]] = {}
    if resume and queries_path.exists():
        for line in queries_path.read_text(encoding="utf-8").splitlines():
            if line.strip():
                rec = json.loads(line)
                done[rec["key"]] = rec
    elif queries_path.exists():
        queries_path.unlink()
    by_scenario: dict[str, list[BenchQuery]] = {}
    for q in queries:
        if q.key not in done:
            by_scenario.setdefault(q.scenario_path, []).append(q)
    work = [(p, [asdict(q) for q in qs], config, str(out)) for p, qs in by_scenario.items()]
    finished = 0
    with queries_path.open("a", encoding="utf-8") as sink:
        def take(records: list[dict[str, Any]]) -> None:
            nonlocal finished
            for r in records:
                sink.write(json.dumps(r, sort_keys=True) + "\n")
                done[r["key"]] = r
            sink.flush()
            finished += 1
            if on_scenario:
                on_scenario(finished, len(work))

        for result in ordered_map(run_scenario, work, jobs, executor=executor):
            take(_task_failed(work[result.index], result) if isinstance(result, TaskFailure) else result)
    records = [done[q.key] for q in queries if q.key in done]
    tasks = run_tasks(ds, out, config, resume=resume, include_1b=include_1b)
    summary = summarize_run(records, tasks, config, dataset=str(dataset))
    summary["tasks"].update(rules=HARNESS_RULES, include_1b=include_1b,
                            skipped=list(harness_selection(ds, include_1b=include_1b).skipped))
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    write_report(out, records, tasks, summary)
    return summary
