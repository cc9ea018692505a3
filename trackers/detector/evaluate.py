"""Evaluate an exported detector on a dataset split with onnxruntime (``hsuav detector eval``).

Every frame of the split goes through OnnxDetector.detect with YOLOv5 val.py's settings
(confidence 0.001, DIoU-NMS IoU 0.6, at most 300 boxes); boxes are compared on the cube grid
(metrics.py): overall, per background and per size band. ``shape`` is the letterbox of a
dynamic-input model (infer.py): "rect" (the frame's aspect, as the tracker runs it) or "square".
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hsuav.trackers.detector.metrics import ImageResult, report


def evaluate_onnx(
    model: Path, dataset: Path, split: str = "test", threads: int = 1, shape: str = "rect"
) -> dict:
    from hsuav.dataset import SequenceReader
    from hsuav.trackers.detector.data import list_frames
    from hsuav.trackers.detector.infer import OnnxDetector
    from hsuav.trackers.detector.views import frame_view_hw

    det = OnnxDetector(model, threads=threads, shape=shape)
    refs = list_frames(dataset, split)
    images, readers, shapes = [], {}, set()
    for ref in refs:
        seq = readers.setdefault(ref.seq_dir, SequenceReader(ref.seq_dir))
        frame = seq.frame(ref.t)
        found = det.detect(frame, conf=0.001, iou=0.6)
        shapes.add(frame_view_hw(frame, det.view))
        gt = np.asarray([ref.box]) if ref.box is not None else np.zeros((0, 4))
        images.append(ImageResult(gt, found.boxes, found.scores, {"background": ref.background}))
    rep = report(images)
    rep.update({"model": str(model), "dataset": str(dataset), "split": split, "frames": len(refs)})
    rep["input_hw"] = sorted({det.input_hw(*hw) for hw in shapes})  # (H, W) runs, input px
    return rep
