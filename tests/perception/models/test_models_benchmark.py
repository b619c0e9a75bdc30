"""benchmarks/models.py: honest 'no weights found' without weights, measurements with them."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path
from types import ModuleType

import pytest

pytest.importorskip("torch")
pytest.importorskip("transformers")

BENCHMARK = Path(__file__).resolve().parents[3] / "benchmarks" / "models.py"


def _load() -> ModuleType:
    spec = importlib.util.spec_from_file_location("models_benchmark", BENCHMARK)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def test_no_weights_is_reported_not_faked(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert _load().main(["--models-dir", str(tmp_path), "--frames", "1"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert len(report["backends"]) == 7
    for key, entry in report["backends"].items():
        assert entry["status"] == "no weights found", key
        assert entry["looked_in"].startswith(str(tmp_path))
        assert "frames_per_s" not in entry
    assert report["backends"]["depth/depth-anything"]["looked_in"] == str(tmp_path / "depth-anything-v2-metric-indoor-small")


def test_measures_every_backend_with_weights(models_dir: Path, capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["--models-dir", str(models_dir), "--frames", "2", "--batch-size", "2", "--size", "64x48", "--device", "cpu", "--warmup", "0"]
    assert _load().main(argv) == 0
    report = json.loads(capsys.readouterr().out)
    for key, entry in report["backends"].items():
        assert entry["status"] == "measured", key
        assert entry["frames_per_s"] > 0 and entry["frames"] == 2
        assert entry["stages_s"]["forward"]["calls"] >= 1, key
