from __future__ import annotations

import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from signscene.errors import BackendError, ConfigError, DataError
from signscene.perception import (
    BackendSpec,
    DepthEstimator,
    PathSegmenter,
    Role,
    SignDetector,
    backend_names,
    create,
    list_backends,
    register,
    unregister,
)
from signscene.types import Detection, Frame, Intrinsics

BUILTIN = {
    ("signs", "ocr"),
    ("signs", "annotations"),
    ("structures", "annotations"),
    ("paths", "geometric"),
    ("paths", "seeded"),
    ("paths", "annotations"),
    ("depth", "sensor"),
    ("depth", "densify"),
}


class CannedSignDetector:
    """A test backend: one fixed detection per frame."""

    def __init__(self, *, label_text: str = "Exit") -> None:
        self.label_text = label_text

    def detect_signs(self, frame: Frame) -> list[Detection]:
        return [Detection(label="sign", box_xyxy=(0.0, 0.0, 1.0, 1.0), score=1.0, backend="canned", text=self.label_text)]


class NotADetector:
    def __init__(self) -> None:
        pass


@pytest.fixture
def canned() -> Iterator[str]:
    register(BackendSpec(role=Role.SIGNS, name="canned", target=f"{__name__}:CannedSignDetector", description="test"))
    yield "canned"
    unregister("signs", "canned")


@pytest.fixture
def needs_models() -> Iterator[str]:
    register(
        BackendSpec(
            role=Role.SIGNS,
            name="needs-models",
            target="signscene_not_installed_backend:Detector",
            description="test entry whose package is missing",
            requires=("signscene_not_installed_pkg",),
            extra="models",
        )
    )
    yield "needs-models"
    unregister("signs", "needs-models")


def test_list_backends_covers_builtin_and_all_available() -> None:
    infos = list_backends()
    assert {(i.role.value, i.name) for i in infos} >= BUILTIN
    for info in infos:
        if (info.role.value, info.name) in BUILTIN:
            assert info.available, info.reason
            assert info.reason == "" and info.description and info.extra is None
    assert [i.name for i in list_backends("paths")] == ["annotations", "geometric", "sam2-path", "seeded"]


def test_import_loads_no_backend() -> None:
    code = (
        "import sys, signscene.perception as p; p.list_backends(); "
        "bad = [m for m in ('rapidocr', 'onnxruntime', 'signscene.perception.signs_ocr', "
        "'signscene.perception.depth', 'signscene.perception.paths') if m in sys.modules]; "
        "print(bad); sys.exit(1 if bad else 0)"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert result.returncode == 0, result.stdout + result.stderr


def test_unknown_name_lists_known_ones() -> None:
    with pytest.raises(BackendError, match="known paths backends: annotations, geometric, sam2-path, seeded"):
        create("paths", "genie")


def test_unknown_role() -> None:
    with pytest.raises(BackendError, match="roles: signs, structures, paths, depth, masks"):
        create("segmentation", "seeded")


def test_missing_extra_names_pip_install(needs_models: str) -> None:
    info = next(i for i in list_backends("signs") if i.name == needs_models)
    assert not info.available and info.extra == "models"
    assert "signscene_not_installed_pkg" in info.reason and "pip install 'signscene[models]'" in info.reason
    with pytest.raises(BackendError, match=r"pip install 'signscene\[models\]'"):
        create("signs", needs_models)


def test_canned_backend_round_trip(canned: str) -> None:
    assert canned in backend_names("signs")
    detector = create("signs", canned, label_text="Taxi")
    assert isinstance(detector, SignDetector)
    frame = Frame(index=0, timestamp=0.0, rgb=np.zeros((4, 4, 3), np.uint8),
                  intrinsics=Intrinsics(fx=1, fy=1, cx=1, cy=1, width=4, height=4), world_from_camera=np.eye(4))
    assert detector.detect_signs(frame)[0].text == "Taxi"


def test_unregister_removes(canned: str) -> None:
    unregister("signs", canned)
    with pytest.raises(BackendError, match="unknown signs backend 'canned'"):
        create("signs", canned)
    register(BackendSpec(role=Role.SIGNS, name=canned, target=f"{__name__}:CannedSignDetector", description="test"))


def test_duplicate_registration_needs_replace(canned: str) -> None:
    spec = BackendSpec(role=Role.SIGNS, name=canned, target=f"{__name__}:CannedSignDetector", description="again")
    with pytest.raises(BackendError, match="already registered"):
        register(spec)
    register(spec, replace=True)
    assert next(i for i in list_backends("signs") if i.name == canned).description == "again"


def test_bad_target_rejected() -> None:
    with pytest.raises(BackendError, match="module:Class"):
        register(BackendSpec(role=Role.SIGNS, name="bad", target="no_colon_here", description=""))


def test_class_not_implementing_protocol() -> None:
    register(BackendSpec(role=Role.PATHS, name="not-a-segmenter", target=f"{__name__}:NotADetector", description=""))
    try:
        with pytest.raises(BackendError, match="does not implement PathSegmenter"):
            create("paths", "not-a-segmenter")
    finally:
        unregister("paths", "not-a-segmenter")


def test_unknown_option_lists_options() -> None:
    with pytest.raises(ConfigError, match="its options: seed, height_band_m"):
        create("paths", "geometric", height_band=0.1)


@pytest.mark.parametrize(
    ("role", "name", "protocol"),
    [
        ("depth", "sensor", DepthEstimator),
        ("depth", "densify", DepthEstimator),
        ("paths", "geometric", PathSegmenter),
        ("paths", "seeded", PathSegmenter),
        ("signs", "ocr", SignDetector),
    ],
)
def test_create_builtin_without_options(role: str, name: str, protocol: type) -> None:
    assert isinstance(create(role, name), protocol)


@pytest.mark.parametrize("role", ["signs", "structures", "paths"])
def test_annotation_backends_need_annotations(role: str, tmp_path: Path) -> None:
    with pytest.raises(DataError, match="no simulator annotations"):
        create(role, "annotations", scenario_dir=tmp_path)
