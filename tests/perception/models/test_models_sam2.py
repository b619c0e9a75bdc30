"""SAM2 box-prompted masks and bottom-point path masks on a tiny random model."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("transformers")

import tiny_models  # noqa: E402
from scenes import make_frames  # noqa: E402
from signscene.errors import BackendError  # noqa: E402
from signscene.perception import create  # noqa: E402
from signscene.perception.models.detect import box_mask  # noqa: E402
from signscene.perception.models.sam2 import _seeded_components, bottom_points  # noqa: E402
from signscene.types import Detection  # noqa: E402

WIDTH, HEIGHT = 120, 50
S = tiny_models.SAM2_SIZE


def _frame():  # type: ignore[no-untyped-def]
    return make_frames(1, width=WIDTH, height=HEIGHT, depth_size=None)[0]


def _detections() -> list[Detection]:
    boxes = [(10.0, 5.0, 50.0, 25.0), (70.0, 20.0, 110.0, 45.0)]
    return [
        Detection(label="sign", box_xyxy=b, score=0.8, backend="grounding-dino(box-mask)", mask=box_mask(b, WIDTH, HEIGHT))
        for b in boxes
    ]


def _capture(module, monkeypatch: pytest.MonkeyPatch) -> dict[str, object]:  # type: ignore[no-untyped-def]
    seen: dict[str, object] = {}
    forward = module.forward

    def spy(*args, **kwargs):  # type: ignore[no-untyped-def]
        seen.update(kwargs)
        return forward(*args, **kwargs)

    monkeypatch.setattr(module, "forward", spy)
    return seen


def _grown(box: tuple[float, float, float, float], margin: float) -> tuple[float, float, float, float]:
    x0, y0, x1, y1 = box
    mx, my = margin * (x1 - x0), margin * (y1 - y0)
    return (x0 - mx, y0 - my, x1 + mx, y1 + my)


def test_box_prompts_in_model_pixels_and_masks_within_their_boxes(models_dir: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    refiner = create("masks", "sam2", models_dir=str(models_dir), device="cpu")
    seen = _capture(refiner.sam.model, monkeypatch)
    dets = _detections()
    refined = refiner.refine_masks(_frame(), dets)
    expected = [[x0 * S / WIDTH, y0 * S / HEIGHT, x1 * S / WIDTH, y1 * S / HEIGHT] for x0, y0, x1, y1 in (d.box_xyxy for d in dets)]
    np.testing.assert_allclose(seen["input_boxes"].numpy(), [expected], rtol=1e-6)
    assert seen["pixel_values"].shape == (1, 3, S, S)
    assert len(refined) == 2
    for before, after in zip(dets, refined, strict=True):
        assert after.box_xyxy == before.box_xyxy and after.score == before.score and after.label == before.label
        assert after.mask.shape == (HEIGHT, WIDTH) and after.mask.dtype == np.bool_ and after.mask.any()
        assert not np.any(after.mask & ~box_mask(_grown(before.box_xyxy, 0.1), WIDTH, HEIGHT))
        assert after.backend.startswith("grounding-dino+sam2")
    assert refiner.refine_masks(_frame(), []) == []


def test_mask_threshold_extremes_give_exact_masks(models_dir: Path) -> None:
    dets = _detections()
    everything = create("masks", "sam2", models_dir=str(models_dir), mask_threshold=-1e9, box_margin=0.2, device="cpu")
    for det, out in zip(dets, everything.refine_masks(_frame(), dets), strict=True):
        assert np.array_equal(out.mask, box_mask(_grown(det.box_xyxy, 0.2), WIDTH, HEIGHT))
        assert out.backend == "grounding-dino+sam2"
    nothing = create("masks", "sam2", models_dir=str(models_dir), mask_threshold=1e9, device="cpu")
    for det, out in zip(dets, nothing.refine_masks(_frame(), dets), strict=True):
        assert np.array_equal(out.mask, box_mask(det.box_xyxy, WIDTH, HEIGHT))
        assert out.backend == "grounding-dino+sam2(empty: box-mask)"


def test_path_prompts_are_bottom_points(models_dir: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    segmenter = create("paths", "sam2-path", models_dir=str(models_dir), n_points=4, row_fraction=0.9, span_fraction=0.5, device="cpu")
    seen = _capture(segmenter.sam.model, monkeypatch)
    frames = make_frames(3, width=WIDTH, height=HEIGHT, depth_size=None)
    masks = segmenter.segment_paths_batch(frames)
    uv = bottom_points(WIDTH, HEIGHT, n_points=4, row_fraction=0.9, span_fraction=0.5)
    assert uv[:, 1].tolist() == [45.0] * 4 and uv[0, 0] == 30.0 and uv[-1, 0] == 90.0
    points = seen["input_points"].numpy()  # the last batch: 3 frames, batch_size 4 -> one batch
    assert points.shape == (3, 1, 4, 2)
    np.testing.assert_allclose(points[0, 0], uv * [S / WIDTH, S / HEIGHT], rtol=1e-6)
    assert seen["input_labels"].tolist() == [[[1, 1, 1, 1]]] * 3
    for mask in masks:
        assert mask.shape == (HEIGHT, WIDTH) and mask.dtype == np.bool_
        assert np.array_equal(mask, _seeded_components(mask, uv))
    assert np.array_equal(segmenter.segment_paths(frames[2]), masks[2])


def test_path_mask_threshold_extremes(models_dir: Path) -> None:
    full = create("paths", "sam2-path", models_dir=str(models_dir), mask_threshold=-1e9, device="cpu")
    assert full.segment_paths(_frame()).all()
    empty = create("paths", "sam2-path", models_dir=str(models_dir), mask_threshold=1e9, device="cpu")
    assert not empty.segment_paths(_frame()).any()


def test_seeded_components_by_hand() -> None:
    mask = np.zeros((6, 8), bool)
    mask[3:6, 0:3] = True  # touches the seed at (1, 4)
    mask[0:2, 5:8] = True  # does not
    mask[4:6, 6:8] = True  # touches the seed at (6.5, 5.2)
    seeds = np.array([[1.0, 4.0], [6.5, 5.2], [4.0, 0.5]])
    expected = mask.copy()
    expected[0:2, 5:8] = False
    assert np.array_equal(_seeded_components(mask, seeds), expected)


def test_finetuned_checkpoint_over_the_base_model(models_dir: Path, tmp_path: Path) -> None:
    from safetensors.torch import save_file
    from transformers import Sam2Model

    other = tiny_models.save_sam2(tmp_path / "other", seed=7)
    state = Sam2Model.from_pretrained(str(other), local_files_only=True).mask_decoder.state_dict()
    ckpt = tmp_path / "path-decoder.safetensors"
    save_file({f"mask_decoder.{k}": v.contiguous() for k, v in state.items()}, str(ckpt))
    segmenter = create("paths", "sam2-path", models_dir=str(models_dir), checkpoint=str(ckpt), device="cpu")
    loaded = segmenter.sam.model.mask_decoder.state_dict()
    assert all(torch.equal(loaded[k], v) for k, v in state.items())
    assert segmenter.backend == "sam2-path(checkpoint=path-decoder.safetensors)"
    bad = tmp_path / "original-layout.pt"
    torch.save({"model": {"sam_mask_decoder.transformer.weight": torch.zeros(1)}}, str(bad))
    with pytest.raises(BackendError, match="convert_sam2_to_hf"):
        create("paths", "sam2-path", models_dir=str(models_dir), checkpoint=str(bad), device="cpu")
    with pytest.raises(BackendError, match="checkpoint not found"):
        create("paths", "sam2-path", models_dir=str(models_dir), checkpoint=str(tmp_path / "missing.pt"), device="cpu")
