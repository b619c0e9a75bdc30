"""The benchmark harness on a tiny simulated dataset, with ground-truth perception (fast)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import networkx as nx
import numpy as np
import pytest
from PIL import Image

from signscene.bench.agents import random_letter
from signscene.bench.config import BenchConfig
from signscene.bench.methods import parse_oracle
from signscene.bench.report import compare_runs
from signscene.bench.run import run_benchmark
from signscene.errors import ConfigError, DataError
from signscene.bench.stats import mcnemar_exact, wilson_interval
from signscene.bench.tasks import run_task
from signscene.build import BuildConfig
from signscene.cli import main
from signscene.io import DEAD_END, Query, QueryOption, TaskGraph, write_query
from signscene.map.render import RenderConfig
from signscene.sim.dataset import DatasetConfig, simulate_dataset
from signscene.sim.record import RecordConfig

FAST = dict(build=BuildConfig(signs="annotations", paths="annotations"), parser="offline")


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
    render = RenderConfig(size_px=480)
    summary = run_benchmark(dataset, out, BenchConfig(**FAST, render=render))
    records = [json.loads(line) for line in (out / "queries.jsonl").read_text().splitlines()]
    assert RenderConfig(**json.loads((out / "summary.json").read_text())["config"]["render"]) == render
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
    maps = [Image.open(out / r["map_png"]).size for r in records if r.get("map_png")]
    assert maps and set(maps) == {(480, 480)}
    # Resume: nothing is recomputed, the summary is the same.
    (out / "scenes").rename(tmp_path / "scenes-moved")
    again = run_benchmark(dataset, out, BenchConfig(**FAST, render=render), resume=True)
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
    assert "our ablation with ReasonNav's limitations" in rn["description"]
    assert "our ablation with ReasonNav's limitations" in (tmp_path / "rn" / "report.md").read_text()
    run_benchmark(dataset, tmp_path / "random", BenchConfig(method="random"))
    cmp_ = compare_runs([tmp_path / "full", tmp_path / "ego", tmp_path / "rn", tmp_path / "random"])
    assert cmp_["runs"][0]["paired_vs_first"]["difference"] == 0.0
    rows = {r["run"]: r for r in cmp_["runs"]}
    # FAST takes signs and paths from the simulator: an oracle row, labelled as such.
    assert rows[str(tmp_path / "full")]["row"] == "oracle" and rows[str(tmp_path / "full")]["label"] == "signscene+oracle(signs,paths)"
    assert rows[str(tmp_path / "random")]["row"] == "chance"
    chances = {r["chance"] for r in cmp_["runs"]}
    assert len(chances) == 1 and 0.0 < chances.pop() < 1.0  # same data, same chance beside every method
    assert main(["compare", str(tmp_path / "full"), str(tmp_path / "ego"), str(tmp_path / "random")]) == 0
    out = capsys.readouterr().out
    assert "egocentric" in out and "chance %" in out and "signscene+oracle(signs,paths)" in out and "random" in out


def test_default_pipeline_reads_no_truth(dataset: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Perception only by default: with every annotations/ folder replaced by a file, the answers are the same.

    Every second frame (``stride=2``, the default backends otherwise) keeps the two runs within the suite's time.
    """
    summary = run_benchmark(dataset, tmp_path / "with", BenchConfig(build=BuildConfig(stride=2)))
    assert summary["oracle"] == [] and summary["label"] == "signscene"
    assert summary["perception"] == {"signs": "ocr", "paths": "seeded", "structures": "geometric"}
    q = summary["queries"]
    assert set(q["by_kind"]) >= {"arrow", "compound", "structure"}
    assert sum(v["total"] for v in q["by_kind"].values()) == q["total"]
    report = (tmp_path / "with" / "report.md").read_text()
    assert "Perception only: no stage read simulator truth" in report and "chance" in report

    hidden = tmp_path / "hidden"
    shutil.copytree(dataset, hidden)
    folders = sorted(hidden.glob("E*/S*/annotations"))
    assert folders
    for folder in folders:
        # Tests run as root, where chmod 000 does not stop reads: a file where the folder was does.
        shutil.rmtree(folder)
        folder.write_text("not the simulator's truth\n")
    blind = run_benchmark(hidden, tmp_path / "without", BenchConfig(build=BuildConfig(stride=2)))
    assert blind["perception"] == summary["perception"] and blind["oracle"] == []

    def answers(run: Path) -> dict[str, tuple[object, ...]]:
        recs = [json.loads(line) for line in (run / "queries.jsonl").read_text().splitlines()]
        return {r["scenario"] + "/" + r["destination"]: (r["answer"], r["subgoal"], r["matched"], r["instruction"], r["map_answer"])
                for r in recs}

    seen, blind_answers = answers(tmp_path / "with"), answers(tmp_path / "without")
    common = set(seen) & set(blind_answers)
    assert common  # the task graphs still give queries where annotations/ cannot
    assert {k: seen[k] for k in common} == {k: blind_answers[k] for k in common}
    strip = lambda recs: [{k: v for k, v in r.items() if k != "log"} for r in recs]  # noqa: E731
    tasks = [json.loads(line) for line in (tmp_path / "with" / "tasks.jsonl").read_text().splitlines()]
    blind_tasks = [json.loads(line) for line in (tmp_path / "without" / "tasks.jsonl").read_text().splitlines()]
    assert strip(tasks) == strip(blind_tasks)
    from signscene.map.scene import SignScene

    built = sorted(p.name for p in (tmp_path / "without" / "scenes").glob("*.signscene"))
    assert built
    for name in built:
        a, b = (SignScene.load(tmp_path / run / "scenes" / name).summary() for run in ("with", "without"))
        assert a == b and a["oracle"] == [] and a["backends"]["structures"] == "geometric"

    # The Python API on a plain list of one scenario's frames builds the same scene as the
    # benchmark's build, and grounds every query's goal where `signscene ground` does: on the
    # first scenario where the benchmark grounded a query, so the comparison means something.
    from signscene import Pipeline, PipelineConfig, open_scenario

    records = [json.loads(x) for x in (tmp_path / "with" / "queries.jsonl").read_text().splitlines()]
    env, scenario = min((r["env"], r["scenario"]) for r in records if r["subgoal"] is not None)
    frames = list(open_scenario(hidden / env / scenario))
    pipe = Pipeline(PipelineConfig(stride=2))
    for frame in frames[::2]:
        pipe.add(frame)
    scene = pipe.scene()
    saved = tmp_path / "with" / "scenes" / f"{env}_{scenario}.signscene"
    assert scene.summary() == SignScene.load(saved).summary()
    assert len(pipe._views) <= sum(len(s.views) for s in pipe.fused().signs)  # only parsing views are kept
    goals = sorted({r["destination"] for r in records if (r["env"], r["scenario"]) == (env, scenario)})
    assert goals
    grounded = 0
    for goal in goals:
        result = pipe.ground(goal)
        assert main(["ground", str(saved), "--goal", goal, "--json"]) == 0
        cli = json.loads(capsys.readouterr().out)
        assert result.candidate == cli["answer"]
        if cli["subgoal"] is not None:
            grounded += 1
            assert np.allclose(result.subgoal, cli["subgoal"], atol=1e-4) and result.sign is not None
            assert result.map is not None and result.map.ndim == 3
    assert grounded  # at least one goal reaches a subgoal, so the comparison means something


def test_bench_config_is_recorded_flat_and_read_back() -> None:
    from signscene.fuse import FusionConfig
    from signscene.fuse.keyframes import KeyframeConfig
    from signscene.reason.factory import ReasonerConfig

    record = BenchConfig().effective().to_json_dict()
    assert list(record) == ["method", "signs", "paths", "structures", "oracle", "parser", "reasoner", "vlm", "threshold",
                            "render", "stride", "keyframes", "max_views", "prompts", "depth", "masks", "backend_options",
                            "vlm_options", "seed", "min_confidence"]
    assert (record["signs"], record["structures"], record["reasoner"], record["threshold"]) == ("ocr", "geometric", "geometric", 90.0)
    assert record["keyframes"] is True and record["oracle"] == () and record["render"]["size_px"] == 640
    assert BenchConfig(build=BuildConfig(structures=None)).effective().to_json_dict()["structures"] == "none"
    custom = BenchConfig(
        method="no-temporal", oracle=("paths",), max_views=2, min_confidence=0,
        build=BuildConfig(stride=2, keyframes=KeyframeConfig(min_rotation_deg=10.0), fusion=FusionConfig(tau_dist_m=4.0),
                          backend_options={"signs": {"min_score": 0.5}}),
        reasoner=ReasonerConfig(threshold=80.0, vlm_options={"no_cache": True}),
    )
    again = json.loads(json.dumps(custom.to_json_dict()))
    assert again["keyframes"]["min_rotation_deg"] == 10.0 and again["fusion"]["tau_dist_m"] == 4.0
    assert list(again).index("fusion") == list(again).index("keyframes") + 1
    assert BenchConfig.from_json_dict(again) == custom
    assert BenchConfig.from_json_dict(record) == BenchConfig().effective()
    with pytest.raises(ConfigError, match="'stride'"):
        BenchConfig.from_json_dict({k: v for k, v in record.items() if k != "stride"})


def test_oracle_stages_are_labelled(dataset: Path, tmp_path: Path) -> None:
    assert parse_oracle("structures, signs") == ("signs", "structures") and parse_oracle("") == ()
    with pytest.raises(ConfigError, match="signs, paths, structures"):
        parse_oracle("signs,depth")
    with pytest.raises(ConfigError, match="auto"):
        BenchConfig(build=BuildConfig(structures="auto")).effective()
    config = BenchConfig(oracle=("structures",))
    assert config.perception() == {"signs": "ocr", "paths": "seeded", "structures": "annotations"}
    assert config.label() == "signscene+oracle(structures)"
    # Naming the truth backend is the same ablation, labelled the same way.
    assert BenchConfig(**FAST).truth_stages() == ["signs", "paths"]
    assert BenchConfig(method="reasonnav", oracle=("paths",)).effective().build.paths == "annotations"
    summary = run_benchmark(dataset, tmp_path / "oracle", BenchConfig(oracle=("signs", "paths", "structures")))
    assert summary["oracle"] == ["signs", "paths", "structures"]
    assert summary["perception"] == {"signs": "annotations", "paths": "annotations", "structures": "annotations"}
    assert summary["label"] == "signscene+oracle(signs,paths,structures)"
    report = (tmp_path / "oracle" / "report.md").read_text()
    assert "Oracle run: signs, paths, structures from simulator truth" in report


def test_random_method_is_seeded_chance(dataset: Path, tmp_path: Path) -> None:
    a = run_benchmark(dataset, tmp_path / "a", BenchConfig(method="random"), jobs=1)
    b = run_benchmark(dataset, tmp_path / "b", BenchConfig(method="random"), jobs=2)
    recs = [json.loads(line) for line in (tmp_path / "a" / "queries.jsonl").read_text().splitlines()]
    assert (tmp_path / "a" / "queries.jsonl").read_text() == (tmp_path / "b" / "queries.jsonl").read_text()
    assert a["queries"] == b["queries"] and a["tasks"] == b["tasks"]
    assert not (tmp_path / "a" / "scenes").exists()  # nothing is built
    for r in recs:
        assert r["answer"] in "ABCD"[: r["options"]]
    expected = sum(1 / r["options"] for r in recs) / len(recs)
    assert a["queries"]["chance"] == pytest.approx(expected, abs=1e-4) and 0.2 <= expected <= 0.5
    assert a["perception"] == {"signs": "none", "paths": "none", "structures": "none"} and a["oracle"] == []
    assert random_letter(["B", "A"], seed=3, key="k") == random_letter(["A", "B"], seed=3, key="k")
    assert random_letter([], seed=0, key="k") is None
    other = {random_letter(list("ABCD"), seed=s, key="E1/S1/x") for s in range(40)}
    assert other == set("ABCD")


class _Scripted:
    """An algorithm that plays a fixed list of actions (for the harness semantics)."""

    def __init__(self, actions: list[str]) -> None:
        self.actions = list(actions)
        self.calls: list[tuple[object, object]] = []
        self.goals: list[object] = []

    def SetGoal(self, destination: object) -> None:  # noqa: N802
        self.goals.append(destination)

    def ProcessScenario(self, root: object, env: object, scenario: object) -> str:  # noqa: N802
        self.calls.append((env, scenario))
        return self.actions.pop(0) if self.actions else "A"


def _task() -> TaskGraph:
    g = nx.MultiDiGraph()
    g.add_edge(1, 2, action="A")
    g.add_edge(1, DEAD_END, action="B")
    g.add_edge(2, 3, action="C")
    g.add_edge(2, 1, action="D")
    g.nodes[3]["type"] = "terminal"
    return TaskGraph(task_id=1, destination="X", start_id=1, end_id=3, graph=g)


@pytest.fixture
def harness_root(tmp_path: Path) -> Path:
    """E1/T1 of :func:`_task`: queries at S1 (A, B, E: E has no edge) and S2 (C, D); S3 is a terminal node without a folder."""
    from signscene.io import write_task

    for scenario, letters in ((1, "ABE"), (2, "CD")):
        write_query(tmp_path / "E1" / f"S{scenario}" / "VQA" / "query.json",
                    Query(options=tuple(QueryOption(letter=c, point_uv=(1.0, 1.0), frame_id=0) for c in letters)))
    write_task(tmp_path / "E1" / "T1", _task())
    return tmp_path


@pytest.mark.parametrize(
    "actions, steps, reason",
    [
        (["A", "C"], 3, "reached terminal end node S3"),
        (["A", "back", "back", "A", "C"], 4, "reached terminal end node S3"),
        (["A", "back", "C"], 3, "reached terminal end node S3"),
        (["B"], -1, "dead end after 'B' at S1"),
        (["Z"], -1, "invalid action 'Z' at S1"),
        (["C"], -1, "invalid action 'C' at S1"),
        (["done"], -1, "'done' at S1"),
        (["back", "back"], -1, "empty scenario stack"),
        (["E"], -1, "has no edge"),
        (["A", "D"] * 30, -1, "more than 50 steps"),
    ],
)
def test_harness_semantics(harness_root: Path, actions: list[str], steps: int, reason: str) -> None:
    import harness

    result = run_task(_task(), _Scripted(actions), harness_root, "E1")
    assert (result.succeeded, result.steps) == (steps != -1, steps) and reason in result.reason
    if "their harness stops with an error" in result.reason:
        with pytest.raises(IndexError):
            harness.run_task(str(harness_root), 1, 1, _Scripted(actions))
    else:
        assert harness.run_task(str(harness_root), 1, 1, _Scripted(actions)) == steps


def test_harness_calls_with_integers_and_a_list_goal(harness_root: Path) -> None:
    algorithm = _Scripted(["A", "back", "C"])
    result = run_task(_task(), algorithm, harness_root, "E1")
    assert algorithm.goals == [["X"]] and algorithm.calls == [(1, 1), (1, 2), (1, 2)]
    assert result.actions == ("A", "back", "C") and result.scenarios == (1, 2, 2) and result.step_count == 3
    letters = run_task(_task(), _Scripted(["A", "D"] * 30), harness_root, "E1")
    assert letters.step_count == 51 and len(letters.actions) == 50  # 50 letters are taken, the 51st is not asked


def test_harness_selection_skips_1b(tmp_path: Path) -> None:
    from signscene.io import open_dataset
    from signscene.io.dataset import harness_selection

    for folder in ("E1/S1", "E1/T1", "E1/T1b", "E1/T2", "E1b/S1", "E1b/T1", "Emall/S1", "E10/S1", "E10/T1"):
        (tmp_path / folder).mkdir(parents=True)
    ds = open_dataset(tmp_path)
    assert [e.name for e in ds.environments] == ["E1", "E1b", "E10", "Emall"]
    default = harness_selection(ds)
    assert [(e.name, list(e.tasks)) for e in default.dataset.environments] == [("E1", ["T1", "T2"]), ("E10", ["T1"])]
    assert default.skipped == ("E1/T1b", "E1b", "Emall")
    both = harness_selection(ds, include_1b=True)
    assert [(e.name, list(e.tasks)) for e in both.dataset.environments] == [
        ("E1", ["T1", "T1b", "T2"]), ("E1b", ["T1"]), ("E10", ["T1"])]
    assert both.skipped == ("Emall",)


@pytest.fixture(scope="module")
def plain_run(dataset: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("plain_run")
    run_benchmark(dataset, out, BenchConfig(**FAST))
    return out


def _tasks(run: Path) -> dict[str, dict]:
    return {r["key"]: r for r in map(json.loads, (run / "tasks.jsonl").read_text().splitlines())}


def test_restated_harness_and_bench_give_the_same_task_outcomes(dataset: Path, plain_run: Path) -> None:
    import harness
    from signscene.bench.agents import SignSceneAgent

    ours = _tasks(plain_run)
    summary = json.loads((plain_run / "summary.json").read_text())
    assert ours and summary["tasks"]["rules"].startswith("SiGNgapore TaskEngine rules")
    assert "Rules: SiGNgapore TaskEngine rules" in (plain_run / "report.md").read_text()
    agent = SignSceneAgent(BenchConfig(**FAST), scenes_dir=plain_run / "scenes")  # the scenes the run built
    assert harness.run_all(str(dataset), agent) == {key: r["steps"] for key, r in ours.items()}


def test_published_form_gives_the_same_signs_answers_and_tasks(dataset: Path, plain_run: Path, tmp_path: Path) -> None:
    """The dataset as the app and the authors publish it: rgb.mp4 (lossless), depth.zip, the app's CSV spellings.

    S2 and S3 are also held on the side (the world appears turned clockwise in S2, anticlockwise
    in S3): their pictures, depth, confidence, intrinsics, poses and query points are stored
    turned, and the reader turns them back upright.
    """
    import harness
    from published import write_published_dataset
    from signscene.bench.agents import SignSceneAgent
    from signscene.io import images as imio
    from signscene.io import open_scenario
    from signscene.io.summary import summarize
    from signscene.map.scene import SignScene

    copy = write_published_dataset(dataset, tmp_path / "published", odometry_columns=15, sideways={"E1/S2": 3, "E1/S3": 1})
    assert not (copy / "E1" / "S1" / "images").exists() and (copy / "E1" / "S1" / "depth.zip").exists()
    # Stored sideways (360 wide, 480 high), read upright: the reader says it turned them.
    for name in ("S1", "S2", "S3"):
        video = imio.VideoReader(copy / "E1" / name / "rgb.mp4")
        assert (video.width, video.height) == ((480, 360) if name == "S1" else (360, 480))
        video.close()
    info = {s.scenario: s for s in summarize(copy).scenarios}
    assert {k: (s.turned_deg, s.rgb_size) for k, s in info.items()} == {
        "S1": (0, (480, 360)), "S2": (90, (480, 360)), "S3": (270, (480, 360))}
    assert "held on its side: turned 90 deg upright" in info["S2"].notes
    for name in ("S2", "S3"):
        turned, upright = open_scenario(copy / "E1" / name), open_scenario(dataset / "E1" / name)
        assert turned.query == upright.query and turned.intrinsics == upright.intrinsics
    run = tmp_path / "run"
    run_benchmark(copy, run, BenchConfig(**FAST))
    scenes = sorted((plain_run / "scenes").iterdir())
    assert [p.name for p in scenes] == ["E1_S1.signscene", "E1_S2.signscene", "E1_S3.signscene"]
    for path in scenes:
        a, b = SignScene.load(path), SignScene.load(run / "scenes" / path.name)
        assert len(a.signs) == len(b.signs) and a.signs
        for sa, sb in zip(a.signs, b.signs, strict=True):
            np.testing.assert_allclose(sa.position, sb.position, atol=1e-6)
            assert sa.cues == sb.cues
    answers = {k: (r["answer"], r["correct"]) for k, r in _records(plain_run).items()}
    assert {k.split("/")[1] for k in answers} == {"S1", "S2", "S3"}  # the sideways ones are asked too
    assert {k: (r["answer"], r["correct"]) for k, r in _records(run).items()} == answers
    tasks = _tasks(run)
    assert {k: (r["steps"], r["actions"]) for k, r in tasks.items()} == {
        k: (r["steps"], r["actions"]) for k, r in _tasks(plain_run).items()}
    agent = SignSceneAgent(BenchConfig(**FAST), scenes_dir=run / "scenes")
    assert harness.run_all(str(copy), agent) == {key: r["steps"] for key, r in tasks.items()}


def _records(run: Path) -> dict[str, dict]:
    return {r["key"]: r for r in map(json.loads, (run / "queries.jsonl").read_text().splitlines())}


def test_signscene_agent_is_a_drop_in_for_their_algorithm(
    scenario_dir: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from signscene.bench.agents import SignSceneAgent

    monkeypatch.setenv("SIGNSCENE_CACHE", str(tmp_path / "cache"))
    agent = SignSceneAgent()  # offline defaults: no network, no weights, no simulator truth
    assert agent.config == BenchConfig().effective() and agent.config.truth_stages() == []
    with pytest.raises(ConfigError, match="SetGoal"):
        agent.ProcessScenario(scenario_dir.parent.parent, 1, 1)
    agent.SetGoal(["Pharmacy"])
    assert agent.goal == "Pharmacy"
    root = scenario_dir.parent.parent
    action = agent.ProcessScenario(str(root), 1, 1)  # their TaskEngine passes integers
    assert action in ("A", "B", "done", "back") and agent.log[-1]["scenario"] == "S1"
    cached = agent.scene_cache_path(scenario_dir)
    assert cached.exists() and cached.is_relative_to(tmp_path / "cache" / "scenes")
    assert agent.ProcessScenario(root, "E1", "S1") == action and cached == agent.scene_cache_path(root / "E1" / "S1")
    agent.tried["S1"] = {"A"}
    agent.SetGoal("Taxi Stand")  # a new task forgets the last one (their harness never calls Clear)
    assert (agent.goal, agent.log, agent.tried) == ("Taxi Stand", [], {})
    with pytest.raises(ConfigError, match="one-element list"):
        agent.SetGoal(["Pharmacy", "Taxi Stand"])
    agent.Clear()
    assert agent.goal is None
    agent.SetGoal("Pharmacy")
    assert agent.ProcessScenario(root, 1, 9) == "back" and "scenario folder not found" in agent.log[-1]["why"]
    strict = SignSceneAgent(strict=True)
    strict.SetGoal("Pharmacy")
    with pytest.raises(DataError, match="scenario folder not found"):
        strict.ProcessScenario(root, 1, 9)
