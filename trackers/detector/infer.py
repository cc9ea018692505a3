"""Detector inference with onnxruntime (no torch): load an exported model and its card, detect.

The ONNX file carries its model card as metadata (key ``hsuav_card``, JSON): view, input size,
channels, anchors, training config. ``OnnxDetector.detect`` takes a Frame, builds the card's view
(views.py), letterboxes it to the model's input, runs the session and turns the decoded rows
(centre x, y, w, h in input pixels, objectness, class scores) into boxes on the cube grid:
score = objectness x class probability, confidence threshold, then DIoU-NMS (nms.py).

Input shape. A model exported with dynamic height and width (export.py; the card's ``input``
says so) is run rectangularly, as YOLOv5 runs inference: the frame's long side at the card's
``img``, the short side rounded up to a multiple of 32 (views.rect_shape), so a 512x272 fused
frame costs a 288x512 run instead of 512x512 (docs/proposed.md, "Speed"). ``shape="square"``
letterboxes it to img x img instead (the training-time validation shape; measured against the
rectangular one on validation). A model with a fixed input (older exports: square) is always
run at that shape.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hsuav.trackers.detector import DetectorError
from hsuav.trackers.detector.nms import diou_nms
from hsuav.trackers.detector.views import (
    STRIDE,
    check_view,
    frame_grid_scale,
    frame_view,
    letterbox,
    rect_shape,
    view_channels,
)

CARD_KEY = "hsuav_card"


@dataclass
class Detections:
    """boxes (N, 4) x y w h on the cube grid (hsuav.boxes), scores (N,), best first."""

    boxes: np.ndarray
    scores: np.ndarray

    def __len__(self) -> int:
        return len(self.scores)


def postprocess(
    rows: np.ndarray, conf: float = 0.25, iou: float = 0.45, max_det: int = 300
) -> tuple[np.ndarray, np.ndarray]:
    """Decoded rows (N, 5 + nc) of one image -> (x1y1x2y2 boxes (K, 4), scores (K,)), input px."""
    rows = np.asarray(rows, np.float32)
    cls = rows[:, 5:] if rows.shape[1] > 5 else np.ones((len(rows), 1), np.float32)
    score = rows[:, 4] * cls.max(axis=1)
    keep = score > conf
    rows, score = rows[keep], score[keep]
    if len(rows) > 30000:  # YOLOv5's max_nms: bound the NMS cost
        top = np.argsort(-score, kind="stable")[:30000]
        rows, score = rows[top], score[top]
    xyxy = np.concatenate([rows[:, :2] - rows[:, 2:4] / 2, rows[:, :2] + rows[:, 2:4] / 2], 1)
    idx = diou_nms(xyxy, score, iou, max_det)
    return xyxy[idx], score[idx]


def to_source(xyxy: np.ndarray, r: float, pad: tuple[float, float], g: float) -> np.ndarray:
    """Letterboxed-input x1y1x2y2 -> cube-grid x y w h (view grid divided by g)."""
    b = (np.asarray(xyxy, np.float64) - [pad[0], pad[1], pad[0], pad[1]]) / r / g
    return np.stack([b[:, 0], b[:, 1], b[:, 2] - b[:, 0], b[:, 3] - b[:, 1]], 1)


def _session(path: Path, threads: int = 1):
    """An onnxruntime CPU session (DetectorError when the file is missing or not a model)."""
    import onnxruntime as ort

    path = Path(path)
    if not path.is_file():
        raise DetectorError(f"{path}: no such model file")
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = int(threads)
    opts.inter_op_num_threads = 1
    try:
        return ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])
    except Exception as exc:  # onnxruntime raises its own types for a corrupt file
        msg = " ".join(str(exc).split())[:160]
        raise DetectorError(f"{path}: not a valid ONNX model ({msg})") from exc


def read_card(path: Path, session=None) -> dict:
    """The model card embedded in an exported model (DetectorError when it has none)."""
    sess = session if session is not None else _session(path)
    meta = sess.get_modelmeta().custom_metadata_map
    if CARD_KEY not in meta:
        raise DetectorError(f"{path}: ONNX model without an hsuav model card (not exported by us)")
    try:
        return json.loads(meta[CARD_KEY])
    except ValueError as exc:
        raise DetectorError(f"{path}: unreadable model card ({exc})") from exc


class OnnxDetector:
    """One onnxruntime session (CPU, `threads` intra-op threads) and the model's card.

    ``size`` is the long side of the input; ``fixed_hw`` the model's fixed (H, W), or None when
    its height and width are dynamic; ``shape`` "rect" or "square" (module docstring)."""

    def __init__(self, path, threads: int = 1, shape: str = "rect") -> None:
        self.path = Path(path)
        if shape not in ("rect", "square"):
            raise DetectorError(f"input shape must be rect or square, got {shape!r}")
        self.shape = shape
        self.session = _session(self.path, threads)
        self.card = read_card(self.path, self.session)
        inp = self.session.get_inputs()[0]
        self.input_name = inp.name
        dims = inp.shape  # ints for fixed axes, names (or None) for dynamic ones
        n_fixed = sum(isinstance(v, int) for v in dims[2:])
        if len(dims) != 4 or not isinstance(dims[1], int) or n_fixed == 1:
            raise DetectorError(
                f"{self.path}: input shape {dims}, expected (batch, C, H, W) with H and W both "
                "fixed or both dynamic"
            )
        self.channels = int(dims[1])
        info = self.card.get("input", {})
        self.stride = int(info.get("stride", STRIDE))
        if n_fixed == 2:
            self.fixed_hw: tuple[int, int] | None = (int(dims[2]), int(dims[3]))
            self.size = max(self.fixed_hw)
        else:
            self.fixed_hw = None
            self.size = int(info.get("long_side", self.card.get("img", 0)))
            if self.size <= 0 or self.size % self.stride:
                raise DetectorError(
                    f"{self.path}: dynamic input without a long side that is a multiple of "
                    f"{self.stride} in its card (got {self.size})"
                )
        self.view = check_view(str(self.card.get("view", "")))
        if view_channels(self.view) != self.channels:
            raise DetectorError(
                f"{self.path}: the model takes {self.channels} input channels but its view "
                f"{self.view!r} gives {view_channels(self.view)}"
            )

    def input_hw(self, h0: int, w0: int) -> tuple[int, int]:
        """The (H, W) input a view image of h0 x w0 pixels is letterboxed to."""
        if self.fixed_hw is not None:
            return self.fixed_hw
        if self.shape == "square":
            return self.size, self.size
        return rect_shape(h0, w0, self.size, self.stride)

    def check_view(self, view: str) -> None:
        """A DetectorError unless this model was trained on `view` (same channels, same data)."""
        if view_channels(view) != self.channels:
            raise DetectorError(
                f"{self.path}: model input has {self.channels} channels, view {view!r} gives "
                f"{view_channels(view)}"
            )
        if view != self.view:
            raise DetectorError(f"{self.path}: model trained on view {self.view!r}, not {view!r}")

    def run(self, batch: np.ndarray) -> np.ndarray:
        """(B, C, H, W) float32 -> decoded rows (B, N, 5 + nc)."""
        return self.session.run(None, {self.input_name: np.ascontiguousarray(batch, np.float32)})[0]

    def detect_image(
        self, img: np.ndarray, g: float, conf: float = 0.25, iou: float = 0.45
    ) -> Detections:
        """Detections on one normalised view image (H, W, C) whose grid is g x the cube grid."""
        canvas, r, pad = letterbox(img, self.input_hw(*img.shape[:2]))
        rows = self.run(canvas.transpose(2, 0, 1)[None])[0]
        xyxy, scores = postprocess(rows, conf, iou)
        return Detections(to_source(xyxy, r, pad, g), scores.astype(np.float64))

    def detect(self, frame, conf: float = 0.25, iou: float = 0.45) -> Detections:
        """Detections on a hsuav.trackers.base.Frame (boxes on its cube grid)."""
        img = frame_view(frame, self.view)
        return self.detect_image(img, frame_grid_scale(frame, self.view), conf, iou)
