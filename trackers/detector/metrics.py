"""Detection metrics: precision, recall and COCO-style average precision.

AP follows the COCO evaluation (pycocotools COCOeval, bbox): per IoU threshold, detections in
descending score (at most `max_dets` per image) are matched greedily to the unmatched ground
truth box of highest IoU >= threshold; the precision envelope is sampled at 101 recall points
0, 0.01, ..., 1 and averaged. mAP@0.5 is AP at IoU 0.5, mAP@0.5:0.95 the mean over 0.5:0.05:0.95.
A size band (an area range, pixels^2) ignores ground truth outside it, the detections matched to
ignored ground truth, and the unmatched detections outside it (COCO's areaRng rule), so per-band
figures cross-check against pycocotools (tests/trackers/test_detector_metrics.py).

Boxes are x, y, w, h (hsuav.boxes), in any one pixel grid. Precision and recall are reported at
the confidence that maximises F1 at IoU 0.5 (as YOLOv5's val.py), with that confidence.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hsuav.trackers.detector.nms import iou_matrix

IOU_THRESHOLDS = np.linspace(0.5, 0.95, 10)
RECALL_POINTS = np.linspace(0.0, 1.0, 101)
# Size bands on sqrt(w h) of the ground truth box, cube pixels (the ">= 8 px" goal).
SIZE_BANDS = {
    "<8px": (0.0, 8.0),
    "8-16px": (8.0, 16.0),
    "16-32px": (16.0, 32.0),
    ">=32px": (32.0, 1e5),
}
POOLED_BANDS = {">=8px": (8.0, 1e5)}  # issue 14's goal band, reported after the partition


@dataclass
class ImageResult:
    """Ground truth (G, 4) and detections (D, 4) + scores (D,) of one image, x y w h."""

    gt: np.ndarray
    dets: np.ndarray
    scores: np.ndarray
    tags: dict[str, str] = field(default_factory=dict)


def _xyxy(b: np.ndarray) -> np.ndarray:
    b = np.asarray(b, np.float64).reshape(-1, 4)
    return np.concatenate([b[:, :2], b[:, :2] + b[:, 2:]], axis=1)


def _match_image(img: ImageResult, thresholds, area_rng, max_dets):
    """pycocotools evaluateImg for one image: (scores, matched (T, D), ignored (T, D), n_gt)."""
    gt = np.asarray(img.gt, np.float64).reshape(-1, 4)
    order = np.argsort(-np.asarray(img.scores, np.float64), kind="mergesort")[:max_dets]
    dets = np.asarray(img.dets, np.float64).reshape(-1, 4)[order]
    scores = np.asarray(img.scores, np.float64)[order]
    g_area = gt[:, 2] * gt[:, 3]
    g_ign = (g_area < area_rng[0]) | (g_area > area_rng[1])
    g_order = np.argsort(g_ign, kind="mergesort")  # non-ignored first
    gt, g_ign = gt[g_order], g_ign[g_order]
    ious = iou_matrix(_xyxy(dets), _xyxy(gt)) if len(dets) and len(gt) else None
    t_n, d_n = len(thresholds), len(dets)
    matched = np.zeros((t_n, d_n), bool)
    ignored = np.zeros((t_n, d_n), bool)
    for ti, thr in enumerate(thresholds):
        g_taken = np.zeros(len(gt), bool)
        for di in range(d_n):
            best, m = min(thr, 1 - 1e-10), -1
            for gi in range(len(gt)):
                if g_taken[gi]:
                    continue
                if m > -1 and not g_ign[m] and g_ign[gi]:
                    break
                if ious[di, gi] < best:
                    continue
                best, m = ious[di, gi], gi
            if m == -1:
                continue
            g_taken[m] = True
            matched[ti, di] = True
            ignored[ti, di] = g_ign[m]
    d_area = dets[:, 2] * dets[:, 3]
    outside = (d_area < area_rng[0]) | (d_area > area_rng[1])
    ignored |= (~matched) & outside[None, :]
    return scores, matched, ignored, int((~g_ign).sum())


def average_precision(
    images: list[ImageResult],
    thresholds=IOU_THRESHOLDS,
    area_rng: tuple[float, float] = (0.0, 1e10),
    max_dets: int = 100,
) -> tuple[np.ndarray, dict]:
    """AP per IoU threshold ((T,), NaN when no ground truth counts) and the operating point."""
    thresholds = np.asarray(thresholds, np.float64)
    return precision_from_matches(match_images(images, thresholds, area_rng, max_dets), thresholds)


def match_images(
    images: list[ImageResult],
    thresholds=IOU_THRESHOLDS,
    area_rng: tuple[float, float] = (0.0, 1e10),
    max_dets: int = 100,
) -> list[tuple]:
    """Each image's matching (pycocotools evaluateImg), once: a bootstrap over images then
    resamples these lists instead of matching again (precision_from_matches)."""
    thresholds = np.asarray(thresholds, np.float64)
    return [_match_image(im, thresholds, area_rng, max_dets) for im in images]


def precision_from_matches(
    parts: list[tuple], thresholds=IOU_THRESHOLDS
) -> tuple[np.ndarray, dict]:
    """average_precision from match_images' per-image results (any resample of them)."""
    thresholds = np.asarray(thresholds, np.float64)
    n_gt = sum(p[3] for p in parts)
    if not parts or n_gt == 0:
        return np.full(len(thresholds), np.nan), {"precision": np.nan, "recall": np.nan, "conf": 0}
    scores = np.concatenate([p[0] for p in parts])
    order = np.argsort(-scores, kind="mergesort")
    matched = np.concatenate([p[1] for p in parts], axis=1)[:, order]
    ignored = np.concatenate([p[2] for p in parts], axis=1)[:, order]
    tps = np.cumsum(matched & ~ignored, axis=1, dtype=np.float64)
    fps = np.cumsum(~matched & ~ignored, axis=1, dtype=np.float64)
    ap = np.zeros(len(thresholds))
    for ti in range(len(thresholds)):
        tp, fp = tps[ti], fps[ti]
        rc = tp / n_gt
        pr = tp / np.maximum(tp + fp, np.finfo(np.float64).eps)
        if not len(pr):  # no detection at all
            continue
        pr = np.maximum.accumulate(pr[::-1])[::-1]  # precision envelope
        idx = np.searchsorted(rc, RECALL_POINTS, side="left")
        ap[ti] = np.where(idx < len(pr), pr[np.minimum(idx, len(pr) - 1)], 0.0).mean()
    op = _operating_point(tps[0], fps[0], n_gt, scores[order])
    return ap, op


def _operating_point(tp, fp, n_gt, scores) -> dict:
    """Precision and recall at the confidence that maximises F1 (IoU 0.5)."""
    if not len(tp):
        return {"precision": 0.0, "recall": 0.0, "conf": 0.0}
    p = tp / np.maximum(tp + fp, 1e-12)
    r = tp / n_gt
    f1 = 2 * p * r / np.maximum(p + r, 1e-12)
    i = int(np.argmax(f1))
    return {"precision": float(p[i]), "recall": float(r[i]), "conf": float(scores[i])}


def summarise(images: list[ImageResult], max_dets: int = 100) -> dict:
    """precision, recall, conf, mAP50, mAP50_95 and n_gt over `images` (all sizes)."""
    ap, op = average_precision(images, max_dets=max_dets)
    n_gt = int(sum(len(np.asarray(im.gt).reshape(-1, 4)) for im in images))
    return {**op, "mAP50": float(ap[0]), "mAP50_95": float(np.mean(ap)), "n_gt": n_gt}


def report(images: list[ImageResult], group_by: str = "background") -> dict:
    """Overall, per `group_by` tag and per size band (SIZE_BANDS, then POOLED_BANDS) summaries."""
    out = {"overall": summarise(images), group_by: {}, "size": {}}
    for tag in sorted({im.tags.get(group_by, "") for im in images}):
        out[group_by][tag] = summarise([im for im in images if im.tags.get(group_by, "") == tag])
    for name, (lo, hi) in (SIZE_BANDS | POOLED_BANDS).items():
        ap, op = average_precision(images, area_rng=(lo * lo, hi * hi))
        n = sum(
            int(((g[:, 2] * g[:, 3] >= lo * lo) & (g[:, 2] * g[:, 3] <= hi * hi)).sum())
            for g in (np.asarray(im.gt, np.float64).reshape(-1, 4) for im in images)
        )
        out["size"][name] = {**op, "mAP50": float(ap[0]), "mAP50_95": float(np.mean(ap)), "n_gt": n}
    return out
