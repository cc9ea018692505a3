"""Detector metrics, NMS and anchors (numpy only): known answers and pycocotools as an oracle."""

from __future__ import annotations

import numpy as np
import pytest

from hsuav.trackers.detector.anchors import DEFAULT_ANCHORS, auto_anchors, fit
from hsuav.trackers.detector.metrics import ImageResult, average_precision, report, summarise
from hsuav.trackers.detector.nms import diou_nms


def _random_images(seed: int, n: int = 25) -> list[ImageResult]:
    rng = np.random.default_rng(seed)
    images = []
    for i in range(n):
        g = rng.integers(0, 3)
        gt = np.column_stack([rng.uniform(0, 100, (g, 2)), rng.uniform(3, 40, (g, 2))])
        # detections: jittered copies of the ground truth plus random false positives
        jit = gt + rng.normal(0, 2.0, gt.shape) * np.array([1, 1, 0.3, 0.3])
        fp = np.column_stack([rng.uniform(0, 100, (2, 2)), rng.uniform(3, 40, (2, 2))])
        dets = np.concatenate([jit, fp])
        dets[:, 2:] = np.maximum(dets[:, 2:], 1.0)
        scores = rng.uniform(0.05, 1.0, len(dets))
        images.append(ImageResult(gt, dets, scores, {"background": "ab"[i % 2]}))
    return images


def _coco_oracle(images: list[ImageResult], area_rng=(0.0, 1e10)) -> np.ndarray:
    """pycocotools' AP per IoU threshold on the same boxes."""
    pytest.importorskip("pycocotools")
    import contextlib
    import io

    from pycocotools.coco import COCO
    from pycocotools.cocoeval import COCOeval

    gt = {"images": [], "annotations": [], "categories": [{"id": 1, "name": "uav"}]}
    dets = []
    for i, im in enumerate(images):
        gt["images"].append({"id": i, "width": 200, "height": 200})
        for b in np.asarray(im.gt).reshape(-1, 4):
            gt["annotations"].append(
                {
                    "id": len(gt["annotations"]) + 1,
                    "image_id": i,
                    "category_id": 1,
                    "bbox": [float(v) for v in b],
                    "area": float(b[2] * b[3]),
                    "iscrowd": 0,
                }
            )
        for b, s in zip(np.asarray(im.dets).reshape(-1, 4), im.scores):
            dets.append(
                {"image_id": i, "category_id": 1, "bbox": [float(v) for v in b], "score": float(s)}
            )
    with contextlib.redirect_stdout(io.StringIO()):
        coco = COCO()
        coco.dataset = gt
        coco.createIndex()
        ev = COCOeval(coco, coco.loadRes(dets), "bbox")
        ev.params.areaRng = [list(area_rng)]
        ev.params.areaRngLbl = ["band"]
        ev.params.maxDets = [100]
        ev.evaluate()
        ev.accumulate()
    p = ev.eval["precision"][:, :, 0, 0, 0]  # (T, R)
    return np.where((p > -1).any(axis=1), np.where(p > -1, p, 0).mean(axis=1), np.nan)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_map_matches_pycocotools(seed):
    images = _random_images(seed)
    ours, _ = average_precision(images)
    np.testing.assert_allclose(ours, _coco_oracle(images), atol=1e-9)


@pytest.mark.parametrize("area_rng", [(0.0, 64.0), (64.0, 256.0), (256.0, 1024.0)])
def test_size_band_matches_pycocotools(area_rng):
    images = _random_images(7, 40)
    ours, _ = average_precision(images, area_rng=area_rng)
    np.testing.assert_allclose(ours, _coco_oracle(images, area_rng), atol=1e-9)


def test_known_answers():
    gt = np.array([[10.0, 10.0, 20.0, 20.0]])
    perfect = [ImageResult(gt, gt.copy(), np.array([0.9]))]
    assert summarise(perfect)["mAP50"] == 1.0 and summarise(perfect)["mAP50_95"] == 1.0
    # shifted by 4 px of 20: IoU = 16/24 x 1 = 0.667: counts at 0.5 .. 0.65, not above
    shifted = [ImageResult(gt, gt + [4, 0, 0, 0], np.array([0.9]))]
    ap, op = average_precision(shifted)
    assert ap[0] == 1.0 and ap[-1] == 0.0 and np.isclose(np.mean(ap), 0.4)
    assert op["precision"] == 1.0 and op["recall"] == 1.0
    missed = [ImageResult(gt, np.zeros((0, 4)), np.zeros(0))]
    assert summarise(missed)["mAP50"] == 0.0
    none = [ImageResult(np.zeros((0, 4)), gt, np.array([0.5]))]
    assert np.isnan(summarise(none)["mAP50"])  # no ground truth: undefined, not 0


def test_report_groups():
    rep = report(_random_images(3))
    assert set(rep["background"]) == {"a", "b"}
    assert list(rep["size"]) == ["<8px", "8-16px", "16-32px", ">=32px", ">=8px"]
    pooled = sum(rep["size"][k]["n_gt"] for k in ("8-16px", "16-32px", ">=32px"))
    assert rep["size"][">=8px"]["n_gt"] == pooled
    assert sum(v["n_gt"] for v in rep["background"].values()) == rep["overall"]["n_gt"]


def test_diou_nms():
    a = [0.0, 0.0, 10.0, 10.0]
    boxes = np.array([a, [1.0, 1.0, 11.0, 11.0], [50.0, 50.0, 60.0, 60.0]])
    keep = diou_nms(boxes, np.array([0.9, 0.8, 0.7]), 0.45)
    assert keep.tolist() == [0, 2]
    # IoU 0.48 > 0.45, but DIoU = 0.48 - 35^2 / (10^2 + 135^2) = 0.415 < 0.45: both kept
    wide = np.array([[0.0, 0.0, 10.0, 100.0], [0.0, 35.0, 10.0, 135.0]])
    assert diou_nms(wide, np.array([0.9, 0.8]), 0.45).tolist() == [0, 1]


def test_autoanchor_recovers_clusters():
    rng = np.random.default_rng(0)
    centres = np.array(
        [[4, 4], [6, 9], [10, 6], [12, 12], [16, 24], [24, 16], [30, 30], [40, 60], [60, 40]], float
    )
    wh = np.concatenate([0.6 * c * rng.uniform(0.95, 1.05, (50, 2)) for c in centres])
    default = np.asarray(DEFAULT_ANCHORS)
    assert fit(wh, default.reshape(-1, 2), 4.0)[0] < 0.98  # the defaults do not fit 2.4 px boxes
    anchors, rep = auto_anchors(wh, default, 4.0, seed=0)
    assert rep["kmeans"] and rep["bpr"] == 1.0
    assert anchors.shape == (3, 3, 2)
    areas = anchors.reshape(-1, 2).prod(axis=1)
    assert np.all(np.diff(areas) >= 0)  # P3 smallest
