"""``signscene navigate``: one episode from the command line, its outputs and exit status."""

from __future__ import annotations

import json

from signscene.cli import main


def test_navigate_writes_plot_maps_record_and_json(tmp_path, capsys):
    out = tmp_path / "out"
    code = main(["navigate", "--env", "mall_c", "--seed", "2", "--hops", "1", "--out", str(out),
                 "--record", str(tmp_path / "scenario"), "--json"])
    rec = json.loads(capsys.readouterr().out)
    assert code == 0 and rec["succeeded"] and rec["pipeline"] == "offline"
    assert {"path_ratio", "signs_read", "vlm_calls", "decision_ms", "control_tick_ms"} <= set(rec)
    assert (out / "episode.png").exists() and (out / "episode.json").exists()
    assert list((out / "episode_maps").glob("*.png"))
    lines = (tmp_path / "scenario" / "odometry.csv").read_text().splitlines()
    assert len(lines) - 1 == len(list((tmp_path / "scenario" / "images").glob("*.png"))) > 10


def test_navigate_rejects_unknown_env(tmp_path, capsys):
    code = main(["navigate", "--env", "moon_base", "--out", str(tmp_path)])
    assert code != 0
    assert "moon_base" in capsys.readouterr().err
