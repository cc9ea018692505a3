"""Export a trained detector to ONNX (opset 17, dynamic batch) and check it against torch.

The EMA weights of ``best.pt`` go into a model whose Detect head decodes boxes (eval mode), so
the ONNX output is (batch, N, 5 + nc) rows (infer.py). The model card rides along as ONNX
metadata, with an ``input`` entry saying how the model is fed.

Input shape. By default height and width are dynamic too (the network is fully convolutional
and its anchors are in pixels, so the same weights run at any multiple of 32), and infer.py
letterboxes each frame rectangularly (long side at the card's ``img``, short side rounded up to
a multiple of 32: YOLOv5's rectangular inference). onnxruntime runs a dynamic-H/W model as fast
as one exported at the fixed 288x512 shape (docs/proposed.md, "Speed"). ``fixed_hw`` exports one
fixed (H, W) instead (the older exports were fixed img x img squares).

The check runs the same inputs through torch and onnxruntime and reports the largest absolute
difference of all outputs (box pixels and probabilities): up to 4 validation frames of the
training dataset when it is still there (else seeded noise) at the rectangular shape of those
frames (or the fixed shape), and for a dynamic model also a seeded-noise batch at img x img;
batch >= 2 to exercise the dynamic axis.
The file is written to a temporary name and renamed only when the check has run.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from hsuav.trackers.detector import DetectorError
from hsuav.trackers.detector.infer import CARD_KEY
from hsuav.trackers.detector.views import STRIDE, letterbox, rect_shape

OPSET = 17


def load_trained(model_dir: Path):
    """(torch model in eval mode with the EMA weights, card) from a training folder."""
    import torch

    from hsuav.trackers.detector.model import YOLOv5
    from hsuav.trackers.detector.views import view_channels

    model_dir = Path(model_dir)
    best = model_dir / "best.pt" if model_dir.is_dir() else model_dir
    card_path = (model_dir if model_dir.is_dir() else model_dir.parent) / "card.json"
    if not best.is_file():
        raise DetectorError(
            f"{best}: no such trained model (train one with `hsuav detector train`)"
        )
    try:
        state = torch.load(best, map_location="cpu", weights_only=False)
        cfg = state["config"]
        model = YOLOv5(cfg["size"], view_channels(cfg["view"]), 1, state["anchors"])
        model.load_state_dict(state["ema"])
    except Exception as exc:
        raise DetectorError(f"{best}: not a readable detector checkpoint ({exc})") from exc
    card = json.loads(card_path.read_text()) if card_path.is_file() else {"config": cfg}
    return model.eval(), card


def _val_frames(card: dict, long_side: int, n: int = 4) -> list[np.ndarray]:
    """Up to n validation frames of the training dataset, (H, W, C) resized to `long_side` as
    for validation (data.DetectionData.load); [] when that dataset is not here."""
    from hsuav.trackers.detector.data import DetectionData, list_frames

    cfg = card.get("config", {})
    try:
        refs = list_frames(cfg["dataset"], "val")
        step = max(len(refs) // n, 1)
        data = DetectionData(refs[::step][:n], cfg["view"], long_side, False, cfg["hyp"])
        return [data.load(i)[0] for i in range(len(data))]
    except Exception:  # noqa: BLE001 - dataset moved or deleted: fall back to noise
        return []


def _check_batches(
    card: dict, c: int, s: int, fixed_hw: tuple[int, int] | None
) -> tuple[list[np.ndarray], tuple[int, int] | None]:
    """The export check's input batches (module docstring) and the (H, W) the training
    dataset's frames are run at (None without that dataset)."""
    frames = _val_frames(card, s)
    frame_hw = rect_shape(*frames[0].shape[:2], s) if frames else None
    shape = fixed_hw or frame_hw or (s, s)
    batches = []
    if len(frames) >= 2 and all(f.shape == frames[0].shape for f in frames):
        imgs = [letterbox(f, shape)[0].transpose(2, 0, 1) for f in frames]
        batches.append(np.stack(imgs).astype(np.float32))
    rng = np.random.default_rng(0)
    if not batches:
        batches.append(rng.random((2, c, *shape), dtype=np.float32))
    if fixed_hw is None:
        # a dynamic model runs at every frame's own aspect: check a square and a wide input
        # whichever the dataset gave (without it only noise at (s, s) would be checked)
        for hw in ((s, s), rect_shape(s // 2, s, s)):
            if hw != shape:
                batches.append(rng.random((2, c, *hw), dtype=np.float32))
    return batches, frame_hw


def export_onnx(
    model_dir: Path,
    out: Path,
    fixed_hw: tuple[int, int] | None = None,
) -> dict:
    """Write `out` (.onnx) and `out`.card.json (the card with the export check); returns the
    check. Height and width are dynamic unless `fixed_hw` (multiples of 32) is given."""
    import onnx
    import onnxruntime as ort
    import torch

    torch.set_num_threads(1)  # see train.train: oversubscribed threads are far slower here
    model, card = load_trained(model_dir)
    cfg = card["config"]
    c, s = model.in_channels, int(cfg.get("frame") or cfg["img"])  # the whole-frame size
    if fixed_hw is not None:
        fixed_hw = (int(fixed_hw[0]), int(fixed_hw[1]))
        if min(fixed_hw) <= 0 or fixed_hw[0] % STRIDE or fixed_hw[1] % STRIDE:
            raise DetectorError(f"input {fixed_hw[0]}x{fixed_hw[1]}: sides must be multiples of 32")
    batches, frame_hw = _check_batches(card, c, s, fixed_hw)
    axes = {"images": {0: "batch"}, "detections": {0: "batch"}}
    if fixed_hw is None:
        axes = {"images": {0: "batch", 2: "height", 3: "width"}, "detections": {0: "batch", 1: "n"}}
    trace_hw = fixed_hw or tuple(batches[0].shape[2:])
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.{os.getpid()}.tmp")
    try:
        torch.onnx.export(
            model,
            (torch.zeros(1, c, *trace_hw),),
            str(tmp),
            opset_version=OPSET,
            input_names=["images"],
            output_names=["detections"],
            dynamic_axes=axes,
            dynamo=False,
        )
        proto = onnx.load(str(tmp))
        onnx.checker.check_model(proto)
        sess = ort.InferenceSession(str(tmp), providers=["CPUExecutionProvider"])
        box_diff = prob_diff = 0.0
        for x in batches:
            x = np.ascontiguousarray(x, np.float32)
            with torch.no_grad():
                ref = model(torch.from_numpy(x)).numpy()
            got = sess.run(None, {"images": x})[0]
            box_diff = max(box_diff, float(np.max(np.abs(got[..., :4] - ref[..., :4]))))
            prob_diff = max(prob_diff, float(np.max(np.abs(got[..., 4:] - ref[..., 4:]))))
        check = {
            "opset": OPSET,
            "inputs": [list(x.shape) for x in batches],
            "max_abs_diff": max(box_diff, prob_diff),
            "max_abs_diff_box_px": box_diff,
            "max_abs_diff_prob": prob_diff,
            "onnxruntime": ort.__version__,
        }
        card = {**card, "input": _input_entry(s, fixed_hw, frame_hw), "export": check}
        meta = proto.metadata_props.add()
        meta.key, meta.value = CARD_KEY, json.dumps(card)
        onnx.save(proto, str(tmp))
        os.replace(tmp, out)
    finally:
        if tmp.exists():
            tmp.unlink()
    card_path = out.with_suffix(".card.json")
    card_path.write_text(json.dumps(card, indent=2) + "\n")
    return check


def _input_entry(s: int, fixed_hw: tuple[int, int] | None, frame_hw: tuple | None) -> dict:
    """The card's ``input``: how infer.py feeds the model (NCHW float32, about [0, 1])."""
    if fixed_hw is not None:
        return {"layout": "NCHW", "spatial": "fixed", "hw": list(fixed_hw)}
    entry = {
        "layout": "NCHW",
        "spatial": "dynamic",
        "long_side": s,
        "stride": STRIDE,
        "letterbox": "rect: long side at long_side, short side rounded up to a multiple of stride",
    }
    if frame_hw is not None:  # the shape the training dataset's frames are run at
        entry["dataset_frame_hw"] = list(frame_hw)
    return entry
