"""Pixel-exact labels through the detector's augmentations (known answer).

Frames are painted: a white rectangle (value 1) exactly on each labelled box, on YOLOv5's grey
(the padding value, so canvas borders add no edges). Whatever mosaic, random affine, flips and
letterbox do to the image, they must do to the labels: every label must be the bounding box of
one white region of the augmented image (to within the half pixel that bilinear resampling
blurs each edge by), and every white region that the output's border does not cut must carry
a label. The frames are injected into DetectionData's frame cache (what ``load`` reads), so the
augmentation code under test is exactly the one training uses.
"""

from __future__ import annotations

import numpy as np
import pytest

from hsuav.trackers.detector.data import DetectionData, FrameRef
from hsuav.trackers.detector.train import HYP_SCRATCH_LOW
from hsuav.trackers.detector.views import PAD_VALUE

SIZE = 96


def _painted_data(hyp: dict, n: int = 6, seed: int = 0, frame: int = SIZE) -> DetectionData:
    rng = np.random.default_rng(123)
    refs, cache = [], {}
    for i in range(n):
        short = int(rng.integers(40, frame + 1))  # load() gives frames whose long side is `frame`
        h, w = (short, frame) if i % 2 == 0 else (frame, short)
        img = np.full((h, w, 3), PAD_VALUE, np.float16)
        bw, bh = (int(v) for v in rng.integers(10, 24, 2))
        x, y = int(rng.integers(0, w - bw)), int(rng.integers(0, h - bh))
        img[y : y + bh, x : x + bw] = 1.0
        cache[i] = (img, np.array([[x, y, x + bw, y + bh]], np.float32))
        refs.append(FrameRef("painted", i, "synthetic", "train", (x, y, bw, bh)))
    data = DetectionData(refs, "fused", SIZE, True, hyp, seed, frame_size=frame)
    data._cache.update(cache)
    return data


def _regions(img: np.ndarray) -> list[tuple[np.ndarray, bool]]:
    """White regions of a (C, H, W) image: (x1y1x2y2 box in pixel edges, touches the border)."""
    import cv2

    white = (img[0] > (1.0 + PAD_VALUE) / 2).astype(np.uint8)
    n, lab = cv2.connectedComponents(white, connectivity=4)
    out = []
    for k in range(1, n):
        ys, xs = np.nonzero(lab == k)
        box = np.array([xs.min(), ys.min(), xs.max() + 1, ys.max() + 1], np.float64)
        cut = box[0] == 0 or box[1] == 0 or box[2] == img.shape[2] or box[3] == img.shape[1]
        out.append((box, bool(cut)))
    return out


def _check_sample(img: np.ndarray, labels: np.ndarray) -> int:
    boxes = np.stack(
        [
            (labels[:, 1] - labels[:, 3] / 2) * SIZE,
            (labels[:, 2] - labels[:, 4] / 2) * SIZE,
            (labels[:, 1] + labels[:, 3] / 2) * SIZE,
            (labels[:, 2] + labels[:, 4] / 2) * SIZE,
        ],
        1,
    )
    regions = _regions(img)
    matched = set()
    for b in boxes:
        err = [np.abs(r - b).max() for r, _ in regions]
        assert err and min(err) <= 1.0, (b, [r for r, _ in regions])
        matched.add(int(np.argmin(err)))
    for k, (r, cut) in enumerate(regions):
        if not cut and (r[2] - r[0]) > 3 and (r[3] - r[1]) > 3:
            assert k in matched, ("an uncut target without a label", r, boxes)
    return len(boxes)


@pytest.mark.parametrize(
    "overrides",
    [
        {"mosaic": 0.0, "scale": 0.0, "translate": 0.0, "fliplr": 0.0},  # letterbox only
        {"mosaic": 0.0, "fliplr": 0.5},  # letterbox + random affine + flips
        {"mosaic": 1.0, "fliplr": 0.5},  # mosaic + random affine + flips (training)
        {"mosaic": 1.0, "fliplr": 0.5, "flipud": 0.5, "scale": 0.9},
    ],
)
@pytest.mark.parametrize("frame", [SIZE, 160])  # 160: native-resolution windows of larger frames
def test_augmented_labels_sit_on_the_painted_targets(overrides, frame):
    hyp = {**HYP_SCRATCH_LOW, "hsv_v": 0.0, "band_gain": 0.0, **overrides}
    data = _painted_data(hyp, frame=frame)
    n_boxes = 0
    for epoch in range(8):
        data.set_epoch(epoch)
        for i in range(len(data)):
            img, labels = data[i]
            assert img.shape == (3, SIZE, SIZE)
            n_boxes += _check_sample(img, labels)
    assert n_boxes >= len(data) * 8 // 4  # the check saw many labelled targets


def test_letterbox_label_is_the_painted_box_exactly():
    hyp = {**HYP_SCRATCH_LOW, "mosaic": 0.0, "scale": 0.0, "translate": 0.0, "fliplr": 0.0}
    data = _painted_data({**hyp, "hsv_v": 0.0, "band_gain": 0.0})
    data.augment = False
    for i in range(len(data)):
        img, labels = data[i]
        (r, _), *rest = _regions(img)
        assert not rest
        cx, cy, w, h = labels[0, 1:] * SIZE
        np.testing.assert_allclose([cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2], r, atol=1e-4)


@pytest.mark.parametrize("window_target", [0.0, 1.0])
def test_windows_hold_a_target_whole_or_miss_it(window_target):
    """A native-resolution window stands in for a whole-frame mosaic tile: it never cuts a
    painted target that fits in it. With window_target 1 it always holds it; with 0 some
    windows miss it (so both outcomes are checked)."""
    hyp = {**HYP_SCRATCH_LOW, "window_target": window_target}
    data = _painted_data(hyp, frame=160)
    held = missed = 0
    for epoch in range(12):
        for i in range(len(data)):
            rng = np.random.default_rng([0, epoch, i])
            win, boxes = data._window(i, rng)
            h, w = data._cache[i][0].shape[:2]
            assert win.shape[:2] == (min(SIZE, h), min(SIZE, w))
            whole = data._cache[i][1][0]
            if len(boxes):
                np.testing.assert_allclose(boxes[0, 2:] - boxes[0, :2], whole[2:] - whole[:2])
                white = np.argwhere(win[..., 0] > (1.0 + PAD_VALUE) / 2)
                np.testing.assert_allclose(
                    [*white.min(0)[::-1], *(white.max(0)[::-1] + 1)], boxes[0], atol=1e-4
                )
                held += 1
            else:
                assert not (win[..., 0] > (1.0 + PAD_VALUE) / 2).any()  # no sliver left
                missed += 1
    assert held > 0
    assert missed == 0 if window_target == 1.0 else missed > 0
