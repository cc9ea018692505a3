"""Detector training data read straight from the zarr store, with YOLOv5's augmentations.

One item is one frame of one sequence: the detector view (views.py) and its ground-truth box
scaled to the view grid; frames whose target is absent are negatives (no box). The ground truth
names only the target, so only it is labelled (distractors, if a dataset has them, are background).

Augmentation (YOLOv5 v6.0 utils/augmentations.py and datasets.py, hyp.scratch-low values, read to
learn): mosaic of four frames on a 2s x 2s canvas around a random centre, then a random affine
(scale 1 +- 0.5, translation +- 0.1, no rotation or shear) cropping to s x s, boxes kept when
wider and taller than 2 px with >= 10 % of their scaled area left; horizontal flip with p 0.5.
YOLOv5's HSV jitter has no meaning on spectral bands; instead every channel gets its own gain
exp(N(0, band_gain)) and the whole image one gain U(1 - hsv_v, 1 + hsv_v) (exposure). Without
augmentation (validation) an image is only letterboxed.

Native-resolution crops (ours; YOLOv5 resizes every frame to the input size): with
``frame_size`` larger than the input size ``img_size``, frames are resized so their long side is
``frame_size`` (the size the model is validated, exported and run at, on the whole frame; the
network is fully convolutional) and every augmented sample first takes a random window of at most
img x img of each frame, so training steps are cheap while the targets keep the scale they have
at inference. Validation data are built with img_size = frame_size: the whole frame.

Randomness: item i of epoch e draws from numpy's Generator seeded with (seed, e, i), so results do
not depend on the number of loader workers or on where a run was resumed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hsuav.trackers.detector import DetectorError
from hsuav.trackers.detector.views import PAD_VALUE, frame_view, grid_scale, letterbox, rect_shape


@dataclass(frozen=True)
class FrameRef:
    """One frame: sequence folder, index, background, split and box (cube grid x y w h, or None
    when the target is absent)."""

    seq_dir: str
    t: int
    background: str
    split: str
    box: tuple[float, float, float, float] | None


def list_frames(root, split: str) -> list[FrameRef]:
    """Every frame of `split` of the dataset at `root` (an error naming the missing split)."""
    from hsuav import groundtruth as gtmod
    from hsuav.dataset import Dataset

    ds = Dataset(root)
    ids = ds.ids(split)
    if not ids:
        have = sorted({e.get("split", "?") for e in ds.index["sequences"]})
        raise DetectorError(
            f"{ds.root}: no sequence in split '{split}' (splits: {', '.join(have)})"
        )
    refs = []
    for sid in ids:
        seq = ds.sequence(sid)
        gt = seq.groundtruth
        boxes = gtmod.boxes(gt)
        absent = gt["absent"].to_numpy()
        bg = str(seq.meta.get("background", seq.meta.get("scene", {}).get("background", "")))
        for t in range(seq.n_frames):
            ok = absent[t] == 0 and boxes[t, 2] > 0 and boxes[t, 3] > 0
            box = tuple(float(v) for v in boxes[t]) if ok else None
            refs.append(FrameRef(str(seq.path), t, bg, split, box))
    return refs


def dataset_hash(root) -> str:
    """sha256 (16 hex) of dataset.json: names the exact data a model was trained on."""
    import hashlib
    from pathlib import Path

    return hashlib.sha256((Path(root) / "dataset.json").read_bytes()).hexdigest()[:16]


def box_candidates(b1: np.ndarray, b2: np.ndarray, area_thr: float = 0.1) -> np.ndarray:
    """YOLOv5: keep boxes (x1y1x2y2, (n, 4)) wider and taller than 2 px after augmentation,
    with >= area_thr of their augmented-scale area and aspect ratio < 100."""
    w1, h1 = b1[:, 2] - b1[:, 0], b1[:, 3] - b1[:, 1]
    w2, h2 = b2[:, 2] - b2[:, 0], b2[:, 3] - b2[:, 1]
    ar = np.maximum(w2 / (h2 + 1e-16), h2 / (w2 + 1e-16))
    return (w2 > 2) & (h2 > 2) & (w2 * h2 / (w1 * h1 + 1e-16) > area_thr) & (ar < 100)


CUT_FREE_TRIES = 32  # uniform window draws tried before one that cuts a box is accepted
EDGE_EPS = 1e-3  # px: a box edge this close to the window edge counts as inside


def cuts(boxes: np.ndarray, x0: int, y0: int, cw: int, ch: int) -> bool:
    """Whether the window [x0, x0 + cw) x [y0, y0 + ch) cuts any x1y1x2y2 box: overlaps it
    without holding it whole."""
    if not len(boxes):
        return False
    ix = np.minimum(boxes[:, 2], x0 + cw) - np.maximum(boxes[:, 0], x0)
    iy = np.minimum(boxes[:, 3], y0 + ch) - np.maximum(boxes[:, 1], y0)
    overlap = (ix > EDGE_EPS) & (iy > EDGE_EPS)
    whole = (
        (boxes[:, 0] >= x0 - EDGE_EPS)
        & (boxes[:, 1] >= y0 - EDGE_EPS)
        & (boxes[:, 2] <= x0 + cw + EDGE_EPS)
        & (boxes[:, 3] <= y0 + ch + EDGE_EPS)
    )
    return bool((overlap & ~whole).any())


class DetectionData:
    """Map-style dataset (a torch DataLoader takes it as is): item -> (C, H, W) float32 image,
    (n, 5) float32 labels (class, cx, cy, w, h normalised to W and H). H = W = s, except with
    ``rect`` (not augmented only): the frame letterboxed as inference runs it (views.rect_shape:
    long side s, short side up to a multiple of 32; infer.py). frame_size: long side frames are
    resized to (default s; larger: augmented samples are crops, module docstring)."""

    def __init__(
        self,
        refs: list[FrameRef],
        view: str,
        img_size: int,
        augment: bool,
        hyp: dict,
        seed: int = 0,
        frame_size: int | None = None,
        rect: bool = False,
    ) -> None:
        self.refs, self.view, self.size, self.augment = refs, view, int(img_size), augment
        if rect and augment:
            raise DetectorError("rectangular letterbox is for validation data (augment off)")
        self.rect = rect
        self.frame_size = int(frame_size or img_size)
        if self.frame_size < self.size:
            raise DetectorError(f"frame size {self.frame_size} below the input size {self.size}")
        self.hyp, self.seed, self.epoch = hyp, int(seed), 0
        self._cache: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._readers: dict[str, object] = {}

    def __len__(self) -> int:
        return len(self.refs)

    def set_epoch(self, epoch: int) -> None:
        self.epoch = int(epoch)

    def _reader(self, seq_dir: str):
        from hsuav.dataset import SequenceReader

        if seq_dir not in self._readers:
            self._readers[seq_dir] = SequenceReader(seq_dir)
        return self._readers[seq_dir]

    def load(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """Frame i resized to a long side of frame_size (float16 cached), boxes (n, 4) x1y1x2y2."""
        if i not in self._cache:
            ref = self.refs[i]
            seq = self._reader(ref.seq_dir)
            img = frame_view(seq.frame(ref.t), self.view)
            g = grid_scale(self.view, seq.pan_scale)
            h0, w0 = img.shape[:2]
            r = self.frame_size / max(h0, w0)
            import cv2

            interp = cv2.INTER_AREA if r < 1 else cv2.INTER_LINEAR
            img = cv2.resize(
                img, (max(round(w0 * r), 1), max(round(h0 * r), 1)), interpolation=interp
            )
            if img.ndim == 2:
                img = img[..., None]
            boxes = np.zeros((0, 4), np.float32)
            if ref.box is not None:
                x, y, w, h = (v * g * r for v in ref.box)
                boxes = np.array([[x, y, x + w, y + h]], np.float32)
            self._cache[i] = (img.astype(np.float16), boxes)
        img, boxes = self._cache[i]
        return img.astype(np.float32), boxes.copy()

    def preload(self, progress=None) -> None:
        """Load (and cache) every frame now, e.g. before forking loader workers."""
        for i in range(len(self)):
            self.load(i)
            if progress:
                progress(i + 1, len(self))

    def __getitem__(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        rng = np.random.default_rng([self.seed, self.epoch, int(i)])
        hyp = self.hyp
        if self.augment and rng.random() < hyp["mosaic"]:
            img, boxes = self._mosaic(i, rng)
        else:
            im, boxes = self._window(i, rng) if self.augment else self.load(i)
            shape = rect_shape(*im.shape[:2], self.size) if self.rect else self.size
            img, _, (dx, dy) = letterbox(im, shape)  # scale 1: load() resized already
            boxes[:, [0, 2]] += dx
            boxes[:, [1, 3]] += dy
            if self.augment:
                img, boxes = self._affine(img, boxes, rng, border=0)
        if self.augment:
            img = self._gain(img, rng)
            if rng.random() < hyp["fliplr"]:
                img = img[:, ::-1]
                boxes[:, [0, 2]] = self.size - boxes[:, [2, 0]]
            if rng.random() < hyp["flipud"]:
                img = img[::-1]
                boxes[:, [1, 3]] = self.size - boxes[:, [3, 1]]
        hh, ww = (float(v) for v in img.shape[:2])
        labels = np.zeros((len(boxes), 5), np.float32)
        if len(boxes):
            labels[:, 1] = (boxes[:, 0] + boxes[:, 2]) / 2 / ww
            labels[:, 2] = (boxes[:, 1] + boxes[:, 3]) / 2 / hh
            labels[:, 3] = (boxes[:, 2] - boxes[:, 0]) / ww
            labels[:, 4] = (boxes[:, 3] - boxes[:, 1]) / hh
        return np.ascontiguousarray(img.transpose(2, 0, 1), dtype=np.float32), labels

    def _mosaic(self, i: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        s = self.size
        xc, yc = (int(rng.uniform(s / 2, 3 * s / 2)) for _ in range(2))
        idx = [i] + [int(v) for v in rng.integers(0, len(self), 3)]
        c = self.load(i)[0].shape[2]
        canvas = np.full((2 * s, 2 * s, c), PAD_VALUE, np.float32)
        all_boxes = []
        for k, j in enumerate(idx):
            im, boxes = self._window(j, rng)
            h, w = im.shape[:2]
            if k == 0:  # top left
                x1a, y1a, x2a, y2a = max(xc - w, 0), max(yc - h, 0), xc, yc
                x1b, y1b, x2b, y2b = w - (x2a - x1a), h - (y2a - y1a), w, h
            elif k == 1:  # top right
                x1a, y1a, x2a, y2a = xc, max(yc - h, 0), min(xc + w, 2 * s), yc
                x1b, y1b, x2b, y2b = 0, h - (y2a - y1a), min(w, x2a - x1a), h
            elif k == 2:  # bottom left
                x1a, y1a, x2a, y2a = max(xc - w, 0), yc, xc, min(2 * s, yc + h)
                x1b, y1b, x2b, y2b = w - (x2a - x1a), 0, w, min(y2a - y1a, h)
            else:  # bottom right
                x1a, y1a, x2a, y2a = xc, yc, min(xc + w, 2 * s), min(2 * s, yc + h)
                x1b, y1b, x2b, y2b = 0, 0, min(w, x2a - x1a), min(y2a - y1a, h)
            canvas[y1a:y2a, x1a:x2a] = im[y1b:y2b, x1b:x2b]
            boxes[:, [0, 2]] += x1a - x1b
            boxes[:, [1, 3]] += y1a - y1b
            all_boxes.append(boxes)
        boxes = np.concatenate(all_boxes)
        np.clip(boxes, 0, 2 * s, out=boxes)
        return self._affine(canvas, boxes, rng, border=-s // 2)

    def _window(self, i: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """Frame i, or a window of at most s x s of it when it is larger (boxes shifted and
        clipped; a box left with < 10 % of its area is dropped, as at YOLOv5's mosaic borders).

        The window stands in for YOLOv5's mosaic tile, which is a whole frame: so it does not
        cut a target that it could hold whole. With probability ``hyp['window_target']``
        (default 0.5) it is placed uniformly among the positions that hold the whole box (a
        small window of a large frame would otherwise rarely show the target; a box larger
        than the window: the positions that hold its centre); otherwise uniformly among the
        positions that hold every box whole or miss it (drawn by rejection, up to
        ``CUT_FREE_TRIES`` draws, then the last draw). Placing only the target's centre, and
        uniform windows free to cut, made 40 % of the windows' labels cut-off slivers
        (detector-sizes, measured), a target that whole frames at inference almost never show."""
        im, boxes = self.load(i)
        h, w = im.shape[:2]
        cw, ch = min(w, self.size), min(h, self.size)
        if (cw, ch) == (w, h):
            return im, boxes
        size = np.array([cw, ch])
        top = np.array([w - cw, h - ch])
        if len(boxes) and rng.random() < self.hyp.get("window_target", 0.5):
            b = boxes[0]
            lo = np.ceil(b[2:] - size - EDGE_EPS).astype(int)  # holds the whole box
            hi = np.floor(b[:2] + EDGE_EPS).astype(int)
            c = (b[:2] + b[2:]) / 2
            too_big = lo > hi
            lo = np.where(too_big, np.ceil(c - size), lo).astype(int)  # holds the centre
            hi = np.where(too_big, np.floor(c), hi).astype(int)
            lo = np.clip(lo, 0, top)
            hi = np.clip(hi, lo, top)
            x0, y0 = (int(rng.integers(lo[k], hi[k] + 1)) for k in range(2))
        else:
            for _ in range(CUT_FREE_TRIES):
                x0, y0 = (int(rng.integers(0, top[k] + 1)) for k in range(2))
                if not cuts(boxes, x0, y0, cw, ch):
                    break
        shifted = boxes - np.array([x0, y0, x0, y0], np.float32)
        clipped = shifted.copy()
        clipped[:, [0, 2]] = clipped[:, [0, 2]].clip(0, cw)
        clipped[:, [1, 3]] = clipped[:, [1, 3]].clip(0, ch)
        keep = box_candidates(shifted, clipped)
        return im[y0 : y0 + ch, x0 : x0 + cw], clipped[keep]

    def _affine(self, img, boxes, rng, border: int):
        """YOLOv5's random_perspective with perspective = rotation = shear = 0."""
        import cv2

        hyp = self.hyp
        height, width = img.shape[0] + 2 * border, img.shape[1] + 2 * border
        C = np.eye(3)
        C[0, 2], C[1, 2] = -img.shape[1] / 2, -img.shape[0] / 2
        R = np.eye(3)
        a = rng.uniform(-hyp["degrees"], hyp["degrees"])
        sc = rng.uniform(1 - hyp["scale"], 1 + hyp["scale"])
        R[:2] = cv2.getRotationMatrix2D((0, 0), a, sc)
        S = np.eye(3)
        S[0, 1] = math.tan(rng.uniform(-hyp["shear"], hyp["shear"]) * math.pi / 180)
        S[1, 0] = math.tan(rng.uniform(-hyp["shear"], hyp["shear"]) * math.pi / 180)
        T = np.eye(3)
        T[0, 2] = rng.uniform(0.5 - hyp["translate"], 0.5 + hyp["translate"]) * width
        T[1, 2] = rng.uniform(0.5 - hyp["translate"], 0.5 + hyp["translate"]) * height
        M = T @ S @ R @ C
        out = cv2.warpAffine(
            img, M[:2], (width, height), flags=cv2.INTER_LINEAR, borderValue=(PAD_VALUE,) * 4
        )
        if out.ndim == 2:
            out = out[..., None]
        if len(boxes):
            xy = np.ones((len(boxes) * 4, 3))
            xy[:, :2] = boxes[:, [0, 1, 2, 3, 0, 3, 2, 1]].reshape(-1, 2)
            xy = (xy @ M.T)[:, :2].reshape(len(boxes), 8)
            x, y = xy[:, [0, 2, 4, 6]], xy[:, [1, 3, 5, 7]]
            new = np.stack([x.min(1), y.min(1), x.max(1), y.max(1)], 1)
            new[:, [0, 2]] = new[:, [0, 2]].clip(0, width)
            new[:, [1, 3]] = new[:, [1, 3]].clip(0, height)
            keep = box_candidates(boxes * sc, new)
            boxes = new[keep].astype(np.float32)
        return out, boxes

    def _gain(self, img: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        c = img.shape[2]
        band = np.exp(rng.normal(0.0, self.hyp["band_gain"], c))
        v = rng.uniform(1 - self.hyp["hsv_v"], 1 + self.hyp["hsv_v"])
        return (img * (band * v).astype(np.float32)).astype(np.float32)


def collate(batch):
    """torch collation: images (B, C, s, s) and targets (N, 6) image index, class, cx, cy, w, h."""
    import torch

    imgs = torch.from_numpy(np.stack([b[0] for b in batch]))
    rows = [
        np.concatenate([np.full((len(lab), 1), k, np.float32), lab], 1)
        for k, (_, lab) in enumerate(batch)
    ]
    targets = torch.from_numpy(np.concatenate(rows) if rows else np.zeros((0, 6), np.float32))
    return imgs, targets
