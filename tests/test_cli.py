from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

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
