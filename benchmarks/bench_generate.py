"""Benchmark: generation speed per background, peak memory, 2-worker efficiency, paper.yaml ETA,
and the target-versus-background spectral contrast of each background.

    python benchmarks/bench_generate.py [--frames 4] [--size 409x217] [--quality default]
        [--variant cuda_ad_spectral]

Each background renders one sequence of `--frames` frames at --quality (one worker,
all cores), then two sequences are rendered with 1 and with 2 workers for the parallel
efficiency (throughput ratio / 2). The paper.yaml estimate is sum over backgrounds of
frames x seconds per frame, divided by the 2-worker speed-up.
"""

from __future__ import annotations

import argparse
import os
import resource
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

BGS = ("building", "tile", "glass", "sky", "wood")


def _config(
    tmp: Path,
    name: str,
    bgs: dict[str, int],
    frames: int,
    size: tuple[int, int],
    quality: str = "default",
) -> Path:
    w, h = size
    doc = {
        "name": name,
        "seed": 31,
        "backgrounds": {
            bg: {"frames": {"test": frames * n}, "sequence_frames": frames} for bg, n in bgs.items()
        },
        "camera": {
            "width": w,
            "height": h,
            "quality": quality,
            "focal_length_mm": [75 * w / 409, 150 * w / 409],
        },
        "outputs": {"raw": False, "clean": True, "mask": True},
    }
    p = tmp / f"{name}.yaml"
    p.write_text(yaml.safe_dump(doc))
    return p


def contrast(out: Path) -> dict[str, tuple[float, float]]:
    """Per background: mean relative contrast |target - ring| / ring over bands, and the spectral
    angle (degrees) between the target's and its local background's mean spectra."""
    from hsuav.dataset import Dataset
    from hsuav.preview import target_and_background_spectra

    res: dict[str, list[tuple[float, float]]] = {}
    ds = Dataset(out)
    for seq in ds:
        for t in range(seq.n_frames):
            s = target_and_background_spectra(seq, t)
            if s is None:
                continue
            tgt, bg = s
            rel = float(np.mean(np.abs(tgt - bg) / np.maximum(np.abs(bg), 1e-6)))
            cos = float(np.dot(tgt, bg) / (np.linalg.norm(tgt) * np.linalg.norm(bg)))
            res.setdefault(seq.meta["background"], []).append(
                (rel, float(np.degrees(np.arccos(np.clip(cos, -1, 1)))))
            )
    return {
        k: (float(np.mean([a for a, _ in v])), float(np.mean([b for _, b in v])))
        for k, v in res.items()
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=4)
    ap.add_argument("--size", default="409x217")
    ap.add_argument("--quality", default="default")
    ap.add_argument("--variant", default=None, help="e.g. cuda_ad_spectral (GPU mode)")
    args = ap.parse_args()
    if args.variant:
        os.environ["HSUAV_VARIANT"] = args.variant  # workers are spawned: they read it
    size = tuple(int(v) for v in args.size.split("x"))
    from hsuav.generator.generate import generate
    from hsuav.generator.planner import describe, plan_dataset
    from hsuav.generator.specs import load_dataset
    from hsuav.generator.world import MIN_STILL

    with tempfile.TemporaryDirectory() as tmpd:
        tmp = Path(tmpd)
        cfg = _config(tmp, "per_bg", {bg: 1 for bg in BGS}, args.frames, size, args.quality)
        spf = {}
        for bg in BGS:
            t0 = time.perf_counter()
            s = generate(cfg, tmp / "per_bg", workers=1, only=[f"{bg}_test_000"])
            spf[bg] = (time.perf_counter() - t0) / args.frames
            assert not s.failures, s.failures
        peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        cst = contrast(tmp / "per_bg")
        cfg2 = _config(tmp, "par", {"sky": 2}, args.frames, size, args.quality)
        t0 = time.perf_counter()
        generate(cfg2, tmp / "w1", workers=1)
        one = time.perf_counter() - t0
        t0 = time.perf_counter()
        generate(cfg2, tmp / "w2", workers=2)
        two = time.perf_counter() - t0
        child_mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    speedup = one / two
    paper = describe(plan_dataset(load_dataset("datasets/paper.yaml")))
    eta_s = sum(sum(v.values()) * spf[bg] for bg, v in paper.items()) / max(speedup, 1.0)
    print(
        f"generation at {size[0]}x{size[1]}, quality {args.quality}, {args.frames}-frame sequences "
        f"(seconds include scene building and kernel compilation)"
    )
    print(f"{'background':<12}{'s/frame':>9}{'frames/s':>10}{'contrast':>10}{'SAM deg':>9}")
    for bg in BGS:
        c = cst.get(bg, (float("nan"), float("nan")))
        print(f"{bg:<12}{spf[bg]:>9.2f}{1 / spf[bg]:>10.3f}{c[0]:>10.3f}{c[1]:>9.2f}")
    print(f"peak memory: {peak_mb:.0f} MB in-process renders, {child_mb:.0f} MB largest worker")
    print(
        f"2 workers vs 1 on 2 sequences: speed-up {speedup:.2f}x, "
        f"parallel efficiency {speedup / 2:.0%}"
    )
    print(f"estimated paper.yaml (12,209 frames) on this machine: {eta_s / 3600:.1f} h")
    if args.frames < MIN_STILL:
        print(
            f"  (plain frames: {args.frames}-frame sequences are shorter than a pose's "
            f"{MIN_STILL} frames, so none took the clean-background control variate, which "
            "every paper.yaml frame takes at default since output version 6; "
            "benchmarks/bench_noise_budget.py prices that mix, clean backgrounds included)"
        )


if __name__ == "__main__":
    main()
