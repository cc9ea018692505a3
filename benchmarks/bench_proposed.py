"""Benchmark: the proposed tracker's detector latency, tracker speed and re-detection rate.

Goals (issue 14, on 2 cores): onnxruntime latency per detection at the model's input size
<= 30 ms for the n model; >= 30 fps for the whole tracker including its front end.

Reports, after warm-up (numba compiles on first use):
- onnxruntime latency of one (1, C, H, W) run, median and min over --repeats, 1 intra-op thread:
  a dynamic-H/W model at the square img x img input and at the frames' rectangular input
  (infer.py), any --peer-model (e.g. a fixed-shape export) beside it, interleaved; and the whole
  detection (view + letterbox + run + NMS) on real frames with each letterbox;
- tracker fps (frames / summed update time) with the front end on the search window (default),
  on the whole frame, without denoising, and without denoising or fusion, beside kcf-dsst run on
  the same frames as the peer (ratios are against it: the machine is shared and noisy);
- the re-detection rate: frames lost, detector runs and re-detections per frame.

    python benchmarks/bench_proposed.py [--model results/models/detector-n.onnx]
        [--dataset runs/detector/dataset] [--split test] [--sequences 5] [--repeats 30]
        [--peer-model OTHER.onnx]
"""

from __future__ import annotations

import argparse
import itertools
import statistics
import time
from pathlib import Path

import numpy as np

VARIANTS = [
    ("proposed (window front end)", "proposed", {}),
    ("proposed, whole-frame front end", "proposed", {"frontend_region": "frame"}),
    ("proposed-nodenoise", "proposed-nodenoise", {}),
    ("no front end (nodenoise, nofusion)", "proposed-nodenoise", {"fuse": "false"}),
    ("kcf-dsst (peer)", "kcf-dsst", {}),
]


def _timings(runs: list, repeats: int) -> list[list[float]]:
    """Seconds of each run() over `repeats` rounds, interleaved so load drift hits all alike."""
    for run in runs:
        for _ in range(3):  # warm-up
            run()
    t: list[list[float]] = [[] for _ in runs]
    for _ in range(repeats):
        for i, run in enumerate(runs):
            t0 = time.perf_counter()
            run()
            t[i].append(time.perf_counter() - t0)
    return t


def latency(model: Path, repeats: int, frames, peers: list[Path]) -> None:
    """onnxruntime run at each input shape of `model` (a dynamic-H/W model: square and the
    frames' rectangular shape; a fixed one: its own) and of each peer model, then the whole
    detection on `frames` with the square and the rectangular letterbox."""
    from hsuav.trackers.detector.infer import OnnxDetector
    from hsuav.trackers.detector.views import frame_view_hw

    det = OnnxDetector(model, threads=1)
    frame_hw = frame_view_hw(frames[0], det.view) if frames else None
    rng = np.random.default_rng(0)
    rows, runs = [], []
    for path in [model, *peers]:
        d = det if path == model else OnnxDetector(path, threads=1)
        shapes = [d.fixed_hw] if d.fixed_hw else [(d.size, d.size)]
        if d.fixed_hw is None:
            hw = (
                d.input_hw(*frame_hw)
                if frame_hw
                else d.card.get("input", {}).get("dataset_frame_hw")
            )
            shapes += [tuple(hw)] if hw and tuple(hw) != shapes[0] else []
        for hw in shapes:
            x = rng.random((1, d.channels, *hw), dtype=np.float32)
            kind = "fixed" if d.fixed_hw else "dynamic H/W"
            rows.append(f"{path.name} ({kind}) {hw[0]}x{hw[1]}")
            runs.append(lambda d=d, x=x: d.run(x))
    print(f"model {model} ({det.card.get('model')}, view {det.view}, long side {det.size})")
    print(f"onnxruntime run, 1 thread, {repeats} repeats (ratio: against the first row)")
    t = _timings(runs, repeats)
    ref = statistics.median(t[0])
    for label, ti in zip(rows, t, strict=True):
        med = statistics.median(ti)
        print(
            f"  {label:52s} median {1e3 * med:6.1f} ms  min {1e3 * min(ti):6.1f} ms  "
            f"x{med / ref:5.2f}"
        )
    if not frames:
        return
    shapes = ("square", "rect") if det.fixed_hw is None else ("fixed",)
    dets = {s: det if s == "fixed" else OnnxDetector(model, threads=1, shape=s) for s in shapes}
    for d in dets.values():
        d.detect(frames[0])  # warm-up
    t = {s: [] for s in dets}
    for f in frames:  # interleaved, as above
        for s, d in dets.items():
            t0 = time.perf_counter()
            d.detect(f)
            t[s].append(time.perf_counter() - t0)
    for s, d in dets.items():
        hw = d.input_hw(*frame_hw)
        print(
            f"whole detection, {s} input {hw[0]}x{hw[1]}, {len(frames)} frames of view "
            f"{frame_hw[0]}x{frame_hw[1]} (view + letterbox + run + NMS): median "
            f"{1e3 * statistics.median(t[s]):.1f} ms, min {1e3 * min(t[s]):.1f} ms"
        )


def tracker_speed(model: Path, seqs) -> None:
    from hsuav.eval.runner import run_sequence
    from hsuav.trackers.base import create

    print(
        f"\n{'tracker':38s} {'fps':>7s} {'x peer':>7s} {'lost/frame':>10s} "
        f"{'det runs/frame':>14s} {'redet/frame':>11s}"
    )
    rows = []
    for label, name, over in VARIANTS:
        kw = dict(over)
        if name.startswith("proposed"):
            kw["model"] = str(model)
        run_sequence(name, seqs[0], tracker=create(name, kw))  # warm-up (numba)
        frames, secs, lost, runs, redet = 0, 0.0, 0, 0, 0
        for seq in seqs:
            trk = create(name, kw)
            r = run_sequence(name, seq, tracker=trk)
            frames += r.n_frames - r.init_frame - 1
            secs += float(r.times_s[r.init_frame + 1 :].sum())
            st = getattr(trk, "stats", {})
            lost += st.get("lost_frames", 0)
            runs += st.get("detector_runs", 0)
            redet += st.get("redetections", 0)
        rows.append((label, frames / secs, lost / frames, runs / frames, redet / frames))
    peer = rows[-1][1]
    for label, fps, lost, runs, redet in rows:
        print(f"{label:38s} {fps:7.1f} {fps / peer:7.2f} {lost:10.3f} {runs:14.3f} {redet:11.3f}")


def _trackable(seq) -> bool:
    """Whether `seq` has a frame to initialise on (a target absent throughout has none; the
    runner refuses it, and hsuav bench leaves it unscored)."""
    from hsuav import groundtruth as gtmod

    gt = seq.groundtruth
    return gtmod.init_frame(gtmod.boxes(gt), gt["absent"].to_numpy()) is not None


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--model", type=Path, default=Path("results/models/detector-n.onnx"))
    ap.add_argument("--dataset", type=Path, default=Path("runs/detector/dataset"))
    ap.add_argument("--split", default="test")
    ap.add_argument("--sequences", type=int, default=5)
    ap.add_argument("--repeats", type=int, default=30)
    ap.add_argument(
        "--peer-model",
        type=Path,
        action="append",
        default=[],
        help="another model to time beside it, e.g. a fixed-shape export (`hsuav detector "
        "export ... --fixed 288x512`); repeatable",
    )
    args = ap.parse_args()
    seqs, frames = [], []
    if (args.dataset / "dataset.json").is_file():
        from hsuav.dataset import Dataset

        ds = Dataset(args.dataset)
        trackable = (s for s in map(ds.sequence, ds.ids(args.split)) if _trackable(s))
        seqs = list(itertools.islice(trackable, args.sequences))  # opens only those it uses
        frames = [s.frame(t) for s in seqs for t in range(0, s.n_frames, 5)]
    else:
        print(
            f"{args.dataset}: no dataset (hsuav generate scenes/datasets/detector.yaml --out ...);"
            " latency only"
        )
    latency(args.model, args.repeats, frames, args.peer_model)
    if seqs:
        tracker_speed(args.model, seqs)


if __name__ == "__main__":
    main()
