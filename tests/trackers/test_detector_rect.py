"""Rectangular inference (YOLOv5's): the input is the frame's aspect, each side a multiple of 32.

Known answers for the letterbox geometry (a painted box in a synthetic frame maps back to its
frame pixels exactly), then real onnxruntime sessions on the tiny model trained in the tests
(hsuav.testing.detector): a dynamic-H/W export agrees with torch at a rectangular input and its
detections are the torch pipeline's, its card records the input, and an old fixed-square model
(card without ``input``) still loads and runs at its own shape.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from hsuav.trackers.detector import DetectorError
from hsuav.trackers.detector.infer import CARD_KEY, OnnxDetector, postprocess, to_source
from hsuav.trackers.detector.views import PAD_VALUE, letterbox, rect_shape


@pytest.mark.parametrize(
    ("hw", "long_side", "want"),
    [
        ((272, 512), 512, (288, 512)),  # the fused CI/paper frame: 16 rows of padding
        ((512, 272), 512, (512, 288)),  # portrait
        ((68, 128), 512, (288, 512)),  # the cube grid, scaled 4x first
        ((300, 300), 512, (512, 512)),  # square stays square
        ((256, 512), 512, (256, 512)),  # already a multiple of 32: no padding
    ],
)
def test_rect_shape(hw, long_side, want):
    assert rect_shape(*hw, long_side) == want


@pytest.mark.parametrize(("frame_hw", "g"), [((272, 512), 1), ((544, 1024), 2)])
def test_rect_letterbox_maps_a_painted_box_back_exactly(frame_hw, g):
    """A box painted at even pixels of a frame: found in the 288x512 canvas and mapped back by
    to_source (the detector's own mapping), it is the painted box (r = 1 pads only; r = 0.5 is
    INTER_AREA's exact 2x2 average). `g` divides view pixels into cube pixels."""
    x, y, w, h = 100, 40, 36, 18  # view pixels
    img = np.zeros((*frame_hw, 3), np.float32)
    img[y : y + h, x : x + w] = 1.0
    canvas, r, pad = letterbox(img, rect_shape(*frame_hw, 512))
    assert canvas.shape == (288, 512, 3) and r == 512 / frame_hw[1]
    assert pad == (0.0, 8.0)
    assert np.all(canvas[:8] == np.float32(PAD_VALUE)) and np.all(canvas[-8:] == PAD_VALUE)
    rows, cols = np.nonzero(canvas[..., 0] == 1.0)
    found = np.array([[cols.min(), rows.min(), cols.max() + 1, rows.max() + 1]], np.float64)
    np.testing.assert_array_equal(to_source(found, r, pad, g)[0], np.array([x, y, w, h]) / g)


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """(training folder, dynamic-H/W ONNX) of the tests' tiny model."""
    pytest.importorskip("torch")
    from hsuav.testing.detector import tiny_detector_model

    out, onnx_path, check = tiny_detector_model(tmp_path_factory.getbasetemp() / "tinydet")
    assert check["max_abs_diff"] < 1e-4, check
    return out, onnx_path


def _frame_image(seed: int = 0) -> np.ndarray:
    """A 20x64 view image with a bright patch (a wide frame: rectangular input 32x64)."""
    img = np.random.default_rng(seed).random((20, 64, 3), dtype=np.float32) * 0.3
    img[6:12, 20:32] = 1.0
    return img


def _assert_same_boxes(a: np.ndarray, b: np.ndarray, tol: float = 1e-3) -> None:
    """The same set of boxes (the untrained model ties scores: NMS may order ties differently)."""
    assert len(a) == len(b) > 0
    gap = np.abs(a[:, None, :] - b[None, :, :]).max(axis=2)
    assert gap.min(axis=1).max() < tol and gap.min(axis=0).max() < tol


def test_rect_export_round_trip(tiny):
    """The dynamic export runs at the rectangular shape, agrees with torch there, and
    detect_image is exactly letterbox -> model -> NMS -> to_source on the cube grid."""
    import torch

    from hsuav.trackers.detector.export import load_trained

    out, onnx_path = tiny
    card = json.loads(onnx_path.with_suffix(".card.json").read_text())
    assert card["input"]["spatial"] == "dynamic" and card["input"]["long_side"] == 64
    assert card["input"]["stride"] == 32
    # the tiny frames are 34x64 at the long side: 34 rows round up to 64, the check's shape
    assert card["input"]["dataset_frame_hw"] == [64, 64]
    # ... and the check also runs a wide input (rect_shape(32, 64, 64)): a dynamic model runs at
    # every frame's aspect, so the export is never checked at a square shape only
    assert card["export"]["inputs"] == [[3, 3, 64, 64], [2, 3, 32, 64]]
    det = OnnxDetector(onnx_path)
    assert det.fixed_hw is None and det.size == 64
    img = _frame_image()
    assert det.input_hw(*img.shape[:2]) == (32, 64)
    assert OnnxDetector(onnx_path, shape="square").input_hw(*img.shape[:2]) == (64, 64)
    canvas, r, pad = letterbox(img, (32, 64))
    x = canvas.transpose(2, 0, 1)[None]
    got = det.run(x)
    model, _ = load_trained(out)
    with torch.no_grad():
        ref = model(torch.from_numpy(np.ascontiguousarray(x))).numpy()
    assert got.shape == ref.shape == (1, 3 * (4 * 8 + 2 * 4 + 1 * 2), 6)
    assert np.max(np.abs(got - ref)) < 1e-4
    found = det.detect_image(img, g=2.0, conf=0.0)
    xyxy, scores = postprocess(ref[0], 0.0)
    want = to_source(xyxy, r, pad, 2.0)
    assert len(found) == len(want) > 0
    _assert_same_boxes(found.boxes, want)
    np.testing.assert_allclose(found.scores, scores, atol=1e-5)


def test_old_fixed_square_model_still_loads(tiny, tmp_path):
    """A fixed 64x64 export whose card has no ``input`` (the format before rectangular inference)
    loads, runs every frame at 64x64, and detects what the dynamic model detects when that one
    is asked for a square letterbox (same weights)."""
    import onnx

    from hsuav.trackers.detector.export import export_onnx

    out, onnx_path = tiny
    path = tmp_path / "square.onnx"
    check = export_onnx(out, path, fixed_hw=(64, 64))
    assert all(s[2:] == [64, 64] for s in check["inputs"]) and check["max_abs_diff"] < 1e-4
    assert json.loads(path.with_suffix(".card.json").read_text())["input"]["hw"] == [64, 64]
    proto = onnx.load(str(path))
    meta = next(m for m in proto.metadata_props if m.key == CARD_KEY)
    card = json.loads(meta.value)
    del card["input"]
    meta.value = json.dumps(card)
    onnx.save(proto, str(path))
    old = OnnxDetector(path)
    assert (old.fixed_hw, old.size, old.input_hw(20, 64)) == ((64, 64), 64, (64, 64))
    img = _frame_image(1)
    a = old.detect_image(img, 1.0, conf=0.0)
    b = OnnxDetector(onnx_path, shape="square").detect_image(img, 1.0, conf=0.0)
    _assert_same_boxes(a.boxes, b.boxes)
    with pytest.raises(DetectorError, match="multiples of 32"):
        export_onnx(out, tmp_path / "bad.onnx", fixed_hw=(30, 64))
    with pytest.raises(DetectorError, match="rect or square"):
        OnnxDetector(onnx_path, shape="wide")
    assert not (tmp_path / "bad.onnx").exists()


def test_rect_validation_data_is_the_inference_input(tiny):
    """Training-time validation sees what inference sees: a rect DetectionData item is the
    letterboxed view infer.py builds (to the float16 frame cache), its labels map back through
    to_source to the ground-truth box on the cube grid, and evaluate_torch on it scores the same
    mAP as the inference pipeline's cube-grid boxes on the same inputs (IoU is scale-free)."""
    import torch

    from hsuav.dataset import SequenceReader
    from hsuav.testing.detector import tiny_detector_dataset
    from hsuav.trackers.detector.data import DetectionData, list_frames
    from hsuav.trackers.detector.export import load_trained
    from hsuav.trackers.detector.metrics import ImageResult, summarise
    from hsuav.trackers.detector.train import HYP_SCRATCH_LOW, evaluate_torch
    from hsuav.trackers.detector.views import frame_grid_scale, frame_view

    out, _ = tiny
    refs = list_frames(tiny_detector_dataset(out.parent), "val")
    long_side = 128  # the tiny frames are 128x68 on the pan grid: rect 96x128, not square
    data = DetectionData(refs, "fused", long_side, False, HYP_SCRATCH_LOW, rect=True)
    model, _ = load_trained(out)
    model.eval()
    via_inference = []
    for i, ref in enumerate(refs):
        img, lab = data[i]
        frame = SequenceReader(ref.seq_dir).frame(ref.t)
        view = frame_view(frame, "fused")
        canvas, r, pad = letterbox(view, rect_shape(*view.shape[:2], long_side))
        assert img.shape == (3, 96, 128) == canvas.transpose(2, 0, 1).shape
        np.testing.assert_allclose(img, canvas.transpose(2, 0, 1), atol=2e-3)
        g = frame_grid_scale(frame, "fused")
        hh, ww = img.shape[1:]
        cx, cy, w, h = lab[0, 1:] * [ww, hh, ww, hh]
        xyxy = np.array([[cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2]])
        np.testing.assert_allclose(to_source(xyxy, r, pad, g)[0], ref.box, atol=1e-3)
        with torch.no_grad():
            rows = model(torch.from_numpy(img[None].copy()))[0].numpy()
        found, scores = postprocess(rows, 0.001, 0.6)
        via_inference.append(
            ImageResult(np.asarray([ref.box]), to_source(found, r, pad, g), scores)
        )
    got, want = evaluate_torch(model, data), summarise(via_inference)
    for key in ("mAP50", "mAP50_95", "precision", "recall"):
        assert got[key] == pytest.approx(want[key], abs=1e-9), key
    with pytest.raises(DetectorError, match="validation data"):
        DetectionData(refs, "fused", long_side, True, HYP_SCRATCH_LOW, rect=True)
