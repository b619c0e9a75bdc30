"""GroundingDINO and OWLv2 adapters on tiny random models, through the real processors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("torch")
pytest.importorskip("transformers")

from scenes import make_frames  # noqa: E402
from signscene.instructions import StructureClass  # noqa: E402
from signscene.perception import STRUCTURE_LABELS, create  # noqa: E402
from signscene.perception.models.detect import STRUCTURE_VOCABULARY, box_mask, nms  # noqa: E402
from signscene.types import Detection, Frame  # noqa: E402

# 120x50: neither the tiny GroundingDINO resize (64..96) nor OWLv2's square 32x32.
WIDTH, HEIGHT = 120, 50
BACKENDS = [("signs", "grounding-dino"), ("structures", "grounding-dino"), ("signs", "owlv2"), ("structures", "owlv2")]


def _frames(n: int = 2, width: int = WIDTH, height: int = HEIGHT) -> list[Frame]:
    return make_frames(n, width=width, height=height, depth_size=None)


def _uniform(width: int, height: int) -> Frame:
    frame = _frames(1, width, height)[0]
    rgb = np.full((height, width, 3), (90, 140, 200), np.uint8)
    return Frame(index=0, timestamp=0.0, rgb=rgb, intrinsics=frame.intrinsics, world_from_camera=frame.world_from_camera)


def test_structure_vocabulary_is_the_instruction_dictionary() -> None:
    assert STRUCTURE_VOCABULARY == tuple(c.value for c in StructureClass) == STRUCTURE_LABELS


@pytest.mark.parametrize(("role", "name"), BACKENDS)
def test_detections_in_original_pixels_with_box_masks(models_dir: Path, role: str, name: str) -> None:
    detector = create(role, name, models_dir=str(models_dir), threshold=0.0, device="cpu")
    batches = detector.detect_batch(_frames())
    assert len(batches) == 2
    labels = ("sign",) if role == "signs" else STRUCTURE_LABELS
    assert sum(map(len, batches)) > 0
    for detections in batches:
        scores = [d.score for d in detections]
        assert scores == sorted(scores, reverse=True)
        for det in detections:
            assert isinstance(det, Detection) and det.label in labels
            x0, y0, x1, y1 = det.box_xyxy
            assert 0.0 <= x0 <= x1 <= WIDTH and 0.0 <= y0 <= y1 <= HEIGHT
            assert x1 - x0 >= 1.0 and y1 - y0 >= 1.0
            assert det.mask is not None and det.mask.shape == (HEIGHT, WIDTH) and det.mask.dtype == np.bool_
            assert np.array_equal(det.mask, box_mask(det.box_xyxy, WIDTH, HEIGHT))
            assert det.backend == f"{name}(box-mask)"
    single = getattr(detector, "detect_signs" if role == "signs" else "detect_structures")(_frames()[1])
    np.testing.assert_allclose([d.box_xyxy for d in single], [d.box_xyxy for d in batches[1]], atol=1e-3)
    assert [d.label for d in single] == [d.label for d in batches[1]]
    timing = detector.timer.as_dict()
    assert {"preprocess", "forward", "postprocess"} <= set(timing) and timing["forward"]["calls"] == 2


@pytest.mark.parametrize("name", ["grounding-dino", "owlv2"])
def test_boxes_scale_with_the_original_image(models_dir: Path, name: str) -> None:
    # Both sizes resize to the same model input, so the model sees the same image: boxes in
    # original pixels must differ by exactly the size ratio.
    # OWLv2 pads to a square before resizing (and its anti-aliasing blur depends on the
    # scale, which would change the pad edge), so it gets square images here and the padded
    # case is checked against the raw predictions below.
    (ws, hs), (wb, hb) = ((80, 40), (160, 80)) if name == "grounding-dino" else ((40, 40), (80, 80))
    detector = create("structures", name, models_dir=str(models_dir), threshold=0.0, nms_iou=1.0, device="cpu")
    (boxes_s, scores_s), = detector._read(*_run(detector, _uniform(ws, hs)), [(hs, ws)])
    (boxes_b, scores_b), = detector._read(*_run(detector, _uniform(wb, hb)), [(hb, wb)])
    np.testing.assert_allclose(scores_b, scores_s, atol=1e-5)
    np.testing.assert_allclose(boxes_b, 2.0 * boxes_s, rtol=1e-4, atol=1e-3)


def _run(detector, frame: Frame):  # type: ignore[no-untyped-def]
    import torch

    inputs = detector._inputs([frame.rgb])
    with torch.inference_mode():
        return detector.model(**inputs), inputs


def test_owlv2_boxes_are_scaled_by_the_padded_square(models_dir: Path) -> None:
    detector = create("signs", "owlv2", models_dir=str(models_dir), device="cpu")
    outputs, inputs = _run(detector, _frames(1)[0])
    cx, cy, w, h = outputs.pred_boxes[0].numpy().T.astype(np.float64)
    (boxes, _), = detector._read(outputs, inputs, [(HEIGHT, WIDTH)])
    side = max(WIDTH, HEIGHT)  # the image fills the top-left of a side x side square
    np.testing.assert_allclose(boxes, side * np.stack([cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2], 1), rtol=1e-5, atol=1e-3)


def test_grounding_dino_boxes_match_the_processor_post_processing(models_dir: Path) -> None:
    detector = create("signs", "grounding-dino", models_dir=str(models_dir), device="cpu")
    frame = _frames(1)[0]
    outputs, inputs = _run(detector, frame)
    (boxes, scores), = detector._read(outputs, inputs, [(HEIGHT, WIDTH)])
    reference = detector.processor.post_process_grounded_object_detection(
        outputs, input_ids=inputs["input_ids"], threshold=-1.0, target_sizes=[(HEIGHT, WIDTH)]
    )[0]
    np.testing.assert_allclose(boxes, reference["boxes"].numpy(), rtol=1e-5, atol=1e-4)
    # One class ("sign" is one token): its score is the reference's max over the prompt tokens.
    assert scores.shape == (detector.model.config.num_queries, 1)
    assert np.all(scores[:, 0] <= reference["scores"].numpy() + 1e-6)


@pytest.mark.parametrize("name", ["grounding-dino", "owlv2"])
def test_per_class_thresholds_select_exactly(models_dir: Path, name: str) -> None:
    frame = _frames(1)[0]
    probe = create("structures", name, models_dir=str(models_dir), threshold=0.0, device="cpu")
    (boxes, scores), = probe._read(*_run(probe, frame), [(HEIGHT, WIDTH)])
    label_idx = scores.argmax(axis=1)
    best = scores.max(axis=1)
    # Threshold each class at the median best score of its queries.
    thresholds = {label: float(np.median(best[label_idx == c])) if np.any(label_idx == c) else 1.0
                  for c, label in enumerate(STRUCTURE_LABELS)}
    clipped = np.clip(boxes, 0, [WIDTH, HEIGHT, WIDTH, HEIGHT])
    big = (clipped[:, 2] - clipped[:, 0] >= 1) & (clipped[:, 3] - clipped[:, 1] >= 1)
    expected = {
        (STRUCTURE_LABELS[label_idx[q]], *np.round(clipped[q], 3))
        for q in range(len(best))
        if big[q] and best[q] >= thresholds[STRUCTURE_LABELS[label_idx[q]]]
    }
    detector = create("structures", name, models_dir=str(models_dir), thresholds=thresholds, nms_iou=1.0,
                      max_detections=1000, device="cpu")
    got = {(d.label, *np.round(d.box_xyxy, 3)) for d in detector.detect_structures(frame)}
    assert got == expected
    none = create("structures", name, models_dir=str(models_dir), threshold=1.0, device="cpu")
    assert all(d.score >= 1.0 for d in none.detect_structures(frame))


def test_prompts_override_the_text(models_dir: Path) -> None:
    detector = create("structures", "grounding-dino", models_dir=str(models_dir), prompts={"lift": "elevator"}, device="cpu")
    assert detector.text == "escalator. stairs. elevator. travelator."
    ids = detector._inputs([_frames(1)[0].rgb])["input_ids"][0].tolist()
    spans = detector._spans(ids)
    elevator = detector.processor.tokenizer.convert_tokens_to_ids("elevator")
    assert [ids[i] for i in spans[2]] == [elevator]  # the "lift" class scores the "elevator" token
    assert all(d.label in STRUCTURE_LABELS for d in detector.detect_structures(_frames(1)[0]))


def test_box_mask_and_nms_by_hand() -> None:
    mask = box_mask((0.4, 0.6, 2.6, 1.4), 4, 3)
    assert mask.astype(int).tolist() == [[0, 0, 0, 0], [1, 1, 1, 0], [0, 0, 0, 0]]
    assert box_mask((3.9, 2.9, 3.95, 2.95), 4, 3).sum() == 1  # always at least one pixel
    boxes = np.array([[0, 0, 10, 10], [1, 1, 11, 11], [20, 20, 30, 30], [0, 0, 10, 4]], float)
    scores = np.array([0.9, 0.8, 0.7, 0.95])
    # IoU(0,1) = 81/119 = 0.68 -> 1 dropped at 0.5; IoU(3,0) = 0.4 -> both kept.
    assert nms(boxes, scores, 0.5).tolist() == [3, 0, 2]
    assert nms(boxes, scores, 0.3).tolist() == [3, 1, 2]
