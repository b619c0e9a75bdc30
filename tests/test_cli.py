from __future__ import annotations

import importlib
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from scenes import make_frames, write_scenario
from signscene.cli import build_parser, main
from signscene.io import TaskGraph, write_task


def _subcommands() -> list[str]:
    parser = build_parser()
    action = next(a for a in parser._actions if a.dest == "command")
    return sorted(action.choices)  # type: ignore[arg-type]


@pytest.mark.parametrize("command", _subcommands())
def test_every_subcommand_has_help(command: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as info:
        main([command, "--help"])
    assert info.value.code == 0
    assert "usage: signscene " + command in capsys.readouterr().out


def test_info_text_and_json(scenario_dir: Path, capsys: pytest.CaptureFixture[str]) -> None:
    import networkx as nx

    g = nx.DiGraph()
    g.add_edge(1, 2, action="A")
    write_task(scenario_dir.parent / "T1", TaskGraph(task_id=1, destination="Pharmacy", start_id=1, end_id=2, graph=g))
    write_scenario(scenario_dir.parent / "S2", make_frames(3, depth_size=None), imu=False)
    root = scenario_dir.parent.parent

    assert main(["info", str(root)]) == 0
    text = capsys.readouterr().out
    assert "1 environment(s), 2 scenario(s), 1 task(s), 7 frames" in text
    assert "rgb 64x48" in text and "depth 32x24" in text and "'Pharmacy'" in text

    assert main(["info", str(scenario_dir), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    (s,) = data["scenarios"]
    assert s["frames"] == 4 and s["rgb_size"] == [64, 48] and s["depth_size"] == [32, 24]
    assert s["query_options"] == 2 and s["has_imu"] and s["has_confidence"]
    assert s["duration_s"] == pytest.approx(0.1, abs=1e-3)
    # The test trajectory steps (0.3, 0.1) m per frame: 3 steps of sqrt(0.1) m.
    assert s["trajectory_length_m"] == pytest.approx(3 * 0.1**0.5, abs=1e-3)


def test_info_missing_path_is_a_clear_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["info", str(tmp_path / "nope")]) == 1
    err = capsys.readouterr().err
    assert "folder not found" in err and "nope" in err


def test_info_empty_root_explains_layout(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["info", str(tmp_path)]) == 1
    assert "E<env>/S<n>" in capsys.readouterr().err


def test_strict_turns_convention_warning_into_error(scenario_dir: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["info", str(scenario_dir), "--camera-convention", "opengl"]) == 0
    assert main(["--strict", "info", str(scenario_dir), "--camera-convention", "opengl"]) == 1
    assert "--camera-convention opencv" in capsys.readouterr().err


def test_console_script_runs() -> None:
    out = subprocess.run([sys.executable, "-m", "signscene.cli", "--version"], capture_output=True, text=True, check=True)
    assert out.stdout.startswith("signscene ")


_HEAVY = ("signscene.pipeline", "signscene.fuse", "signscene.build", "signscene.bench.config", "signscene.reason",
          "signscene.sim", "signscene.vlm", "scipy", "cv2")
"""What the config classes behind some commands' flags import: only those commands should pay for it."""

_RUNNING = ("scipy", "shapely", "signscene.build", "signscene.pipeline.core", "signscene.fuse.builder",
            "signscene.robot.active", "signscene.sim.nav.episode", "signscene.sim.nav.robot")
"""What running a build, a benchmark or an episode imports, and reading their configs for flags does not."""


def _heavy_modules_after(code: str, heavy: tuple[str, ...] = _HEAVY) -> list[str]:
    """The modules of ``heavy`` (and their submodules) that ``code`` imports, run in a fresh interpreter."""
    script = f"import contextlib, sys\nwith contextlib.suppress(SystemExit):\n    {code}\nprint(*sys.modules, file=sys.stderr)"
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True)
    return sorted(m for m in out.stderr.split() if any(m == h or m.startswith(h + ".") for h in heavy))


def test_top_level_help_imports_no_command_config() -> None:
    assert _heavy_modules_after("from signscene.cli import build_parser; build_parser()") == []
    assert _heavy_modules_after("from signscene.cli import main; main(['--help'])") == []


def test_a_command_imports_its_own_configs_only() -> None:
    parse = "from signscene.cli import build_parser; build_parser().parse_args"
    assert _heavy_modules_after(parse + "(['info', 'data'])") == []
    bench = _heavy_modules_after(parse + "(['bench', 'data', '--out', 'runs'])")
    assert "signscene.bench.config" in bench  # its flags were added when it was parsed


@pytest.mark.parametrize("argv", [["build", "x", "--out", "y"], ["bench", "data", "--out", "runs"], ["navigate"],
                                  ["navigate-bench"]])
def test_a_commands_flags_import_none_of_what_runs_it(argv: list[str]) -> None:
    assert _heavy_modules_after(f"from signscene.cli import build_parser; build_parser().parse_args({argv!r})",
                                _RUNNING) == []


@pytest.mark.parametrize("package", ["signscene.fuse", "signscene.pipeline", "signscene.robot"])
def test_lazy_package_names_resolve(package: str) -> None:
    module = importlib.import_module(package)
    assert all(getattr(module, name) is not None for name in module.__all__)
    with pytest.raises(AttributeError, match=f"module '{package}' has no attribute 'nope'"):
        module.nope  # noqa: B018 - the attribute access is the test


@pytest.fixture(scope="module")
def sim_root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("cli") / "sim"
    assert main(["-q", "sim", "--out", str(root), "--env", "hospital_b", "--scenarios-per-env", "1",
                 "--tasks-per-env", "0", "--size", "320x240", "--frames", "16", "--jobs", "1", "--seed", "2"]) == 0
    return root


def test_sim_build_ground_end_to_end(sim_root: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from signscene.io.annotations import read_annotations

    scenario = sim_root / "E1" / "S1"
    assert (sim_root / "sim.json").exists() and (scenario / "VQA" / "query.json").exists()
    capsys.readouterr()
    out = tmp_path / "s1.signscene"
    assert main(["-q", "build", str(scenario), "--out", str(out), "--signs", "annotations", "--paths", "annotations",
                 "--parser", "none", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["frames"] == 16 and summary["signs"] and summary["path_voxels"] > 100
    assert {"id", "position", "normal", "cues"} <= set(summary["signs"][0])
    ann = read_annotations(scenario)
    from signscene.sim.world import World

    world = World.from_json_dict(ann.world)
    truth = world.signs[0].centre
    assert min(np.linalg.norm(np.array(s["position"]) - truth) for s in summary["signs"]) < 0.3

    # Ground with the true cues attached (parsing is tested on its own): the answer is a map label.
    from signscene.map.scene import SignScene
    from signscene.types import Cue

    scene = SignScene.load(out)
    nearest = min(scene.signs, key=lambda s: np.linalg.norm(s.position - truth))
    cues = tuple(Cue(location=r.location, instruction=r.instruction) for r in world.signs[0].rows)
    scene = scene.with_signs(tuple(s.with_cues(cues, ()) if s.id == nearest.id else s for s in scene.signs))
    scene.save(out)
    goal = ann.queries[0].destination
    png = tmp_path / "map.png"
    assert main(["ground", str(out), "--goal", goal, "--render", str(png), "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["matched"]["location"] == goal and result["matched"]["score"] == 100.0
    assert png.exists()
    if result["answer"] is not None:
        assert result["answer"] in {c["label"] for c in result["candidates"]} and len(result["subgoal"]) == 3
    assert main(["ground", str(out), "--goal", "Nowhere At All"]) == 0
    assert "not on any sign" in capsys.readouterr().out


def test_backends_lists_every_role(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["backends", "--json"]) == 0
    roles = {b["role"] for b in json.loads(capsys.readouterr().out)}
    assert roles == {"signs", "structures", "paths", "depth", "masks"}


def test_parse_command_on_a_sign_texture(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from PIL import Image

    from signscene.sim.envs import env_spec
    from signscene.sim.generate import generate_world
    from signscene.sim.signs import render_sign_texture

    world = generate_world("mrt", 1)
    texture = render_sign_texture(world.signs[0], env_spec("mrt").look.sign, px_per_m=300)
    Image.fromarray(texture).save(tmp_path / "sign.png")
    assert main(["parse", str(tmp_path / "sign.png"), "--crop", "--json"]) == 0
    from signs_synth import reads

    from signscene.types import Cue

    cues = [Cue(location=c["location"], instruction=c["instruction"]) for c in json.loads(capsys.readouterr().out)["cues"]]
    truth = [Cue(location=r.location, instruction=r.instruction) for r in world.signs[0].rows]
    ok, why = reads(cues, truth)
    assert ok, why


def test_vlm_build_and_ground_against_a_local_openai_compatible_server(
    sim_root: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import sys as _sys

    _sys.path.insert(0, str(Path(__file__).parent / "vlm"))
    from vlm_fakes import FakeServer, openai_reply

    from signscene.io.annotations import read_annotations
    from signscene.sim.world import World

    scenario = sim_root / "E1" / "S1"
    world = World.from_json_dict(read_annotations(scenario).world)
    reply: dict[str, list[str]] = {}
    for r in world.signs[0].rows:
        key = r.instruction.value
        reply.setdefault(key, []).append(r.location)
    out = tmp_path / "vlm.signscene"
    with FakeServer() as server:
        server.push(openai_reply("Understood: I know the 20 symbols."), *[openai_reply(json.dumps(reply)) for _ in range(12)])
        spec = f"openai:qwen2.5-vl@{server.url}/v1"
        assert main(["-q", "build", str(scenario), "--out", str(out), "--signs", "annotations", "--paths", "annotations",
                     "--parser", "vlm", "--vlm", spec, "--no-cache", "--json"]) == 0
        summary = json.loads(capsys.readouterr().out)
        cues = {(c["location"], c["instruction"]) for s in summary["signs"] for c in s["cues"]}
        assert (world.signs[0].rows[-1].location, world.signs[0].rows[-1].instruction.value) in cues
        parse_requests = len(server.requests)
        assert parse_requests >= 2
        server.script.clear()  # parse replies the build did not need
        server.push(openai_reply('{"answer": "A"}'))
        goal = world.signs[0].rows[-1].location
        assert main(["ground", str(out), "--goal", goal, "--reasoner", "vlm", "--vlm", spec, "--no-cache", "--json"]) == 0
        result = json.loads(capsys.readouterr().out)
        assert result["answer"] == "A" and len(server.requests) == parse_requests + 1


def test_structures_default_is_geometric_and_auto_is_gone(scenario_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    for command in ("build", "bench"):
        with pytest.raises(SystemExit):
            main([command, "--help"])
        assert "default: geometric: escalators and stairs, up or down, travelators and lifts" in " ".join(capsys.readouterr().out.split())
    assert main(["build", str(scenario_dir), "--out", str(tmp_path / "s.signscene"), "--structures", "auto"]) == 1
    assert "'auto' is gone" in capsys.readouterr().err
    assert main(["bench", str(tmp_path), "--out", str(tmp_path / "run"), "--structures", "auto"]) == 1
    assert "'auto' is gone" in capsys.readouterr().err
    assert main(["bench", str(tmp_path), "--out", str(tmp_path / "run"), "--oracle", "signs,depth"]) == 1
    assert "unknown oracle stage(s) depth" in capsys.readouterr().err


def test_bench_prints_chance_and_truth(sim_root: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    capsys.readouterr()
    assert main(["-q", "bench", str(sim_root), "--out", str(tmp_path / "random"), "--method", "random", "--seed", "1"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("random: queries ") and "chance" in out and "by kind: arrow" in out
    assert "Perception only: no stage read simulator truth" in out
    summary = json.loads((tmp_path / "random" / "summary.json").read_text())
    assert summary["config"]["seed"] == 1 and summary["queries"]["chance"] is not None
