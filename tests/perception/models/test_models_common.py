"""Model folders, offline loading, devices, thresholds, timing; registry entries."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from signscene.errors import BackendError, ConfigError
from signscene.perception import create, list_backends
from signscene.perception.models.common import (
    MODELS_ENV,
    ModelSpec,
    StageTimer,
    force_offline,
    parse_thresholds,
    resolve_model_dir,
)

SPEC = ModelSpec(folder="grounding-dino-tiny", hub_id="IDEA-Research/grounding-dino-tiny", description="GroundingDINO detector")
MODEL_BACKENDS = {
    ("signs", "grounding-dino"), ("signs", "owlv2"), ("structures", "grounding-dino"), ("structures", "owlv2"),
    ("masks", "sam2"), ("paths", "sam2-path"), ("depth", "depth-anything"),
}


def test_registry_lists_model_backends_under_the_models_extra() -> None:
    infos = {(str(i.role), i.name): i for i in list_backends()}
    assert MODEL_BACKENDS <= set(infos)
    for key in MODEL_BACKENDS:
        assert infos[key].extra == "models"


def test_missing_folder_error_names_model_place_and_download(tmp_path: Path) -> None:
    with pytest.raises(BackendError) as info:
        resolve_model_dir(None, tmp_path, spec=SPEC)
    text = str(info.value)
    assert "GroundingDINO" in text
    assert str(tmp_path / "grounding-dino-tiny") in text
    assert f"hf download IDEA-Research/grounding-dino-tiny --local-dir {tmp_path / 'grounding-dino-tiny'}" in text


def test_no_models_dir_configured_says_how_to_set_one(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(MODELS_ENV, raising=False)
    with pytest.raises(BackendError, match=rf"--models-dir DIR .*{MODELS_ENV}=DIR.*hf download IDEA-Research/grounding-dino-tiny"):
        resolve_model_dir(None, None, spec=SPEC)


def test_folder_without_config_is_rejected(tmp_path: Path) -> None:
    (tmp_path / "grounding-dino-tiny").mkdir()
    with pytest.raises(BackendError, match="has no config.json"):
        resolve_model_dir(None, tmp_path, spec=SPEC)


def test_env_var_and_explicit_paths(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    for name in ("grounding-dino-tiny", "my-finetune"):
        (tmp_path / name).mkdir()
        (tmp_path / name / "config.json").write_text("{}")
    monkeypatch.setenv(MODELS_ENV, str(tmp_path))
    assert resolve_model_dir(None, None, spec=SPEC) == tmp_path / "grounding-dino-tiny"
    assert resolve_model_dir("my-finetune", None, spec=SPEC) == tmp_path / "my-finetune"
    other = tmp_path / "elsewhere"
    assert resolve_model_dir(str(tmp_path / "my-finetune"), other, spec=SPEC) == tmp_path / "my-finetune"


def test_a_hub_id_is_never_fetched(tmp_path: Path, no_network: list[object]) -> None:
    pytest.importorskip("torch")
    pytest.importorskip("transformers")
    with pytest.raises(BackendError, match="not found: looked in"):
        create("signs", "grounding-dino", models_dir=str(tmp_path), model="IDEA-Research/grounding-dino-tiny")
    assert no_network == []


def test_loading_forces_offline_and_opens_no_socket(models_dir: Path, no_network: list[object], monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("HF_HUB_OFFLINE", raising=False)
    monkeypatch.delenv("TRANSFORMERS_OFFLINE", raising=False)
    detector = create("signs", "grounding-dino", models_dir=str(models_dir), device="cpu")
    import huggingface_hub.constants

    assert os.environ["HF_HUB_OFFLINE"] == "1"
    assert os.environ["TRANSFORMERS_OFFLINE"] == "1"
    assert huggingface_hub.constants.HF_HUB_OFFLINE is True
    assert detector.folder == models_dir / "grounding-dino-tiny"
    assert no_network == []


def test_force_offline_sets_the_hub_constant(monkeypatch: pytest.MonkeyPatch) -> None:
    pytest.importorskip("huggingface_hub")
    import huggingface_hub.constants

    monkeypatch.setattr(huggingface_hub.constants, "HF_HUB_OFFLINE", False)
    monkeypatch.delenv("HF_HUB_OFFLINE", raising=False)
    force_offline()
    assert huggingface_hub.constants.HF_HUB_OFFLINE is True


def test_thresholds_per_class() -> None:
    labels = ("escalator", "stairs", "lift")
    assert parse_thresholds(None, labels=labels, default=0.3) == {"escalator": 0.3, "stairs": 0.3, "lift": 0.3}
    assert parse_thresholds("stairs=0.4, lift=0.25", labels=labels, default=0.3) == {"escalator": 0.3, "stairs": 0.4, "lift": 0.25}
    assert parse_thresholds({"lift": 0.1}, labels=labels, default=0.5)["lift"] == 0.1
    with pytest.raises(ConfigError, match="unknown class.*travelator"):
        parse_thresholds({"travelator": 0.2}, labels=labels, default=0.3)
    with pytest.raises(ConfigError, match=r"in \[0, 1\]"):
        parse_thresholds("lift=1.5", labels=labels, default=0.3)
    with pytest.raises(ConfigError, match="label=0.3"):
        parse_thresholds("lift", labels=labels, default=0.3)


def test_device_and_dtype_choice() -> None:
    torch = pytest.importorskip("torch")
    from signscene.perception.models.common import choose_device, choose_dtype

    expected = "cuda" if torch.cuda.is_available() else "cpu"
    assert choose_device("auto").type == expected
    assert choose_dtype("auto", torch.device("cpu")) is torch.float32
    assert choose_dtype("auto", torch.device("cuda")) is torch.float16
    with pytest.raises(ConfigError, match="dtype must be"):
        choose_dtype("int8", torch.device("cpu"))
    if not torch.cuda.is_available():
        with pytest.raises(ConfigError, match="no CUDA device"):
            choose_device("cuda")


def test_stage_timer_accumulates() -> None:
    timer = StageTimer()
    for _ in range(3):
        with timer.stage("forward"):
            pass
    with timer.stage("postprocess"):
        pass
    record = timer.as_dict()
    assert list(record) == ["forward", "postprocess"]
    assert record["forward"]["calls"] == 3 and record["forward"]["seconds"] >= 0.0
    timer.reset()
    assert timer.as_dict() == {}


def test_unknown_option_lists_the_options(models_dir: Path) -> None:
    with pytest.raises(ConfigError, match="thresholds"):
        create("structures", "grounding-dino", models_dir=str(models_dir), threshhold=0.2)


def test_without_torch_the_backends_say_which_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "torch" else real(name, *a))
    info = next(i for i in list_backends("masks") if i.name == "sam2")
    assert not info.available and "pip install 'signscene[models]'" in info.reason
    with pytest.raises(BackendError, match=r"missing Python package\(s\) torch.*signscene\[models\]"):
        create("paths", "sam2-path", models_dir="/nowhere")
