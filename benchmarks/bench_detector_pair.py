"""Benchmark: two exported detectors on one dataset split, with a paired bootstrap of the gap.

Both models see every frame of the split as ``hsuav detector eval`` runs them (onnxruntime,
rectangular letterbox, confidence 0.001, DIoU-NMS IoU 0.6) and are scored with its metrics
(hsuav.trackers.detector.metrics): mAP@0.5 and mAP@0.5:0.95 overall and on the issue-14 goal band
(targets >= 8 px, ``metrics.POOLED_BANDS``). The gap new - old gets a 95 % percentile interval
from a paired bootstrap that resamples whole sequences (the frames of one sequence are one scene,
so resampling frames would understate the spread; Efron & Tibshirani 1993, ch. 6 / cluster
bootstrap), the same resample for both models. Use it on the validation split to decide; the
test split is for reporting only.

    python benchmarks/bench_detector_pair.py OLD.onnx NEW.onnx DATASET [--split val]
        [--resamples 2000] [--seed 0]
"""

from __future__ import annotations

import argparse
import sys

import numpy as np


def detections(model: str, refs: list) -> list:
    """ImageResult per frame of `refs` for one model (as evaluate.evaluate_onnx builds them)."""
    from hsuav.dataset import SequenceReader
    from hsuav.trackers.detector.infer import OnnxDetector
    from hsuav.trackers.detector.metrics import ImageResult

    det = OnnxDetector(model, threads=1, shape="rect")
    readers, out = {}, []
    for k, ref in enumerate(refs):
        seq = readers.setdefault(ref.seq_dir, SequenceReader(ref.seq_dir))
        found = det.detect(seq.frame(ref.t), conf=0.001, iou=0.6)
        gt = np.asarray([ref.box]) if ref.box is not None else np.zeros((0, 4))
        out.append(ImageResult(gt, found.boxes, found.scores, {"background": ref.background}))
        print(f"\r{model}: {k + 1}/{len(refs)} frames", end="", file=sys.stderr, flush=True)
    print(file=sys.stderr)
    return out


def figures(images: list) -> dict[str, float]:
    """mAP@0.5 and @0.5:0.95, overall and >= 8 px."""
    from hsuav.trackers.detector.metrics import POOLED_BANDS, average_precision

    lo, hi = POOLED_BANDS[">=8px"]
    out = {}
    for band, area in (("overall", (0.0, 1e10)), (">=8px", (lo * lo, hi * hi))):
        ap, _ = average_precision(images, area_rng=area)
        out[f"{band} mAP50"], out[f"{band} mAP50-95"] = float(ap[0]), float(np.mean(ap))
    return out


def main() -> None:
    from hsuav.trackers.detector.data import list_frames

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("old")
    ap.add_argument("new")
    ap.add_argument("dataset")
    ap.add_argument("--split", default="val")
    ap.add_argument("--resamples", type=int, default=2000)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    refs = list_frames(args.dataset, args.split)
    res = {name: detections(path, refs) for name, path in (("old", args.old), ("new", args.new))}
    seqs = sorted({r.seq_dir for r in refs})
    frames_of = [[k for k, r in enumerate(refs) if r.seq_dir == s] for s in seqs]
    full = {name: figures(imgs) for name, imgs in res.items()}
    rng = np.random.default_rng(args.seed)
    gaps: dict[str, list[float]] = {key: [] for key in full["old"]}
    for b in range(args.resamples):
        idx = [k for s in rng.integers(0, len(seqs), len(seqs)) for k in frames_of[s]]
        a, c = (figures([res[name][k] for k in idx]) for name in ("old", "new"))
        for key in gaps:
            gaps[key].append(c[key] - a[key])
        if (b + 1) % 100 == 0:
            print(f"\rbootstrap {b + 1}/{args.resamples}", end="", file=sys.stderr, flush=True)
    print(file=sys.stderr)
    print(f"{args.dataset} split {args.split}: {len(refs)} frames, {len(seqs)} sequences")
    print(f"old {args.old}\nnew {args.new}")
    print(
        f"| figure | old | new | new - old | 95 % interval ({args.resamples} sequence resamples) |"
    )
    print("|---|---|---|---|---|")
    for key, g in gaps.items():
        g = np.asarray(g)
        g = g[np.isfinite(g)]
        lo, hi = np.percentile(g, [2.5, 97.5])
        o, n = full["old"][key], full["new"][key]
        print(f"| {key} | {o:.3f} | {n:.3f} | {n - o:+.3f} | [{lo:+.3f}, {hi:+.3f}] |")


if __name__ == "__main__":
    main()
