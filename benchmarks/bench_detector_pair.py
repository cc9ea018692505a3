"""Benchmark: exported detectors on one dataset split, with a paired bootstrap of their gaps.

The models (OLD and one or more NEW) see every frame of the split as ``hsuav detector eval``
runs them (onnxruntime, rectangular letterbox, confidence 0.001, DIoU-NMS IoU 0.6) and are scored
with its metrics (hsuav.trackers.detector.metrics): mAP@0.5 and mAP@0.5:0.95 overall and on the
issue-14 goal band (targets >= 8 px, ``metrics.POOLED_BANDS``). Each gap new - old gets a 95 %
percentile interval from a paired bootstrap that resamples whole sequences (the frames of one
sequence are one scene, so resampling frames would understate the spread; Efron & Tibshirani
1993, ch. 6 / cluster bootstrap), the same resample for every model (each image is matched once,
metrics.match_images). Use it on the validation split to decide; the test split is for
reporting only.

    python benchmarks/bench_detector_pair.py DATASET OLD.onnx NEW.onnx [NEW2.onnx ...]
        [--split val] [--resamples 2000] [--seed 0]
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


def matches(images: list) -> dict[str, list]:
    """Per band (overall, >= 8 px): each image's matching (metrics.match_images)."""
    from hsuav.trackers.detector.metrics import POOLED_BANDS, match_images

    lo, hi = POOLED_BANDS[">=8px"]
    bands = {"overall": (0.0, 1e10), ">=8px": (lo * lo, hi * hi)}
    return {band: match_images(images, area_rng=area) for band, area in bands.items()}


def figures(parts: dict[str, list], idx) -> dict[str, float]:
    """mAP@0.5 and @0.5:0.95 per band over the images `idx` (with repeats)."""
    from hsuav.trackers.detector.metrics import precision_from_matches

    out = {}
    for band, per_image in parts.items():
        ap, _ = precision_from_matches([per_image[k] for k in idx])
        out[f"{band} mAP50"], out[f"{band} mAP50-95"] = float(ap[0]), float(np.mean(ap))
    return out


def main() -> None:
    from hsuav.trackers.detector.data import list_frames

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("dataset")
    ap.add_argument("old")
    ap.add_argument("new", nargs="+")
    ap.add_argument("--split", default="val")
    ap.add_argument("--resamples", type=int, default=2000)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    refs = list_frames(args.dataset, args.split)
    parts = [matches(detections(path, refs)) for path in (args.old, *args.new)]
    seqs = sorted({r.seq_dir for r in refs})
    frames_of = [[k for k, r in enumerate(refs) if r.seq_dir == s] for s in seqs]
    full = [figures(p, range(len(refs))) for p in parts]
    rng = np.random.default_rng(args.seed)
    gaps = [{key: [] for key in full[0]} for _ in args.new]
    for b in range(args.resamples):
        idx = [k for s in rng.integers(0, len(seqs), len(seqs)) for k in frames_of[s]]
        base = figures(parts[0], idx)
        for j, p in enumerate(parts[1:]):
            new = figures(p, idx)
            for key in base:
                gaps[j][key].append(new[key] - base[key])
        if (b + 1) % 100 == 0:
            print(f"\rbootstrap {b + 1}/{args.resamples}", end="", file=sys.stderr, flush=True)
    print(file=sys.stderr)
    print(f"{args.dataset} split {args.split}: {len(refs)} frames, {len(seqs)} sequences")
    print(f"old {args.old}")
    for j, path in enumerate(args.new):
        print(f"\nnew {path}")
        print(
            f"| figure | old | new | new - old | 95 % interval ({args.resamples} seq. resamples) |"
        )
        print("|---|---|---|---|---|")
        for key, g in gaps[j].items():
            g = np.asarray(g)
            g = g[np.isfinite(g)]
            lo, hi = np.percentile(g, [2.5, 97.5])
            o, n = full[0][key], full[j + 1][key]
            print(f"| {key} | {o:.3f} | {n:.3f} | {n - o:+.3f} | [{lo:+.3f}, {hi:+.3f}] |")


if __name__ == "__main__":
    main()
