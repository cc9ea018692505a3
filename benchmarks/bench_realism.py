"""Benchmark: the realism report on the fixed config scenes/datasets/realism.yaml.

    nice -n 10 python benchmarks/bench_realism.py [--out runs/realism] [--workers 1] [--json F]

Renders the config (five backgrounds, three 8-frame sequences each at 204x108, default quality;
resumable: finished sequences are kept, so a rerun only measures), one background after the
other (--backgrounds), then prints the realism table of hsuav.eval.realism (docs/realism.md
explains each row), each background's seconds per rendered frame (the workers' own: render,
sensor, write; the render cost compared before/after) with the generate call's wall time, and
the seconds the report took per frame. --json writes the full report. --pictures DIR writes
frame 0 of each background's first sequence as a pseudo-colour (virtual bands nearest 700, 800
and 900 nm as R, G, B) and a pan PNG, each stretched between its 1st and 99th percentile
(`--label` names them: DIR/<background>_<label>_rgb.png, _pan.png); --pictures-only skips
rendering and the report.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

CONFIG = "datasets/realism.yaml"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("runs/realism"))
    ap.add_argument("--config", default=CONFIG)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--backgrounds", default="building,glass,sky,tile,wood")
    ap.add_argument("--json", type=Path, default=None, help="write the report as JSON here")
    ap.add_argument("--pictures", type=Path, default=None, help="write frame-0 PNGs here")
    ap.add_argument("--label", default="after", help="picture name label (before, after)")
    ap.add_argument("--pictures-only", action="store_true", help="only write the pictures")
    args = ap.parse_args()
    import hsuav.generator

    # an editable install maps hsuav.generator to its own checkout whatever PYTHONPATH says
    # (a `git archive` on PYTHONPATH without the package layout renders the working tree's
    # code): say which code renders
    print(f"generator code: {Path(hsuav.generator.__file__).parent}", flush=True)
    if args.pictures_only:
        write_pictures(args.out / "dataset", args.pictures or args.out / "pictures", args.label)
        return
    from hsuav.eval import realism as rl
    from hsuav.generator.generate import generate

    dataset = args.out / "dataset"
    per_bg: dict[str, tuple[float, float]] = {}  # wall s, workers' s per frame
    for bg in args.backgrounds.split(","):  # one background at a time: its own render cost
        t0 = time.perf_counter()
        summary = generate(args.config, dataset, workers=args.workers, backgrounds=[bg])
        if summary.failures:
            raise SystemExit(f"sequences failed: {summary.failures}")
        if summary.rendered:  # summary.frames counts the whole config: the worker's own s/frame
            per_bg[bg] = (time.perf_counter() - t0, summary.seconds_per_frame.get(bg, float("nan")))
            print(f"{bg}: {per_bg[bg][1]:.2f} s per frame", flush=True)
    t0 = time.perf_counter()
    report = rl.measure(dataset, progress=lambda sid: print(f"measured {sid}", flush=True))
    measure_s = time.perf_counter() - t0
    frames = sum(b.frames for b in report.backgrounds.values())
    print(f"\nrealism of {args.config} ({frames} frames; median [5th, 95th percentile])\n")
    print(rl.markdown_table(report))
    lo, hi = rl.NATURAL_SLOPE
    print(f"\nnatural amplitude-spectrum slopes: {lo} to {hi} (Tolhurst, Tadmor & Chao 1992)")
    for bg, (secs, spf) in per_bg.items():
        print(f"rendered {bg}: {spf:.2f} s per frame (the generate call: {secs:.0f} s wall)")
    if not per_bg:
        print(f"every sequence was already in {dataset}")
    print(f"report: {measure_s:.1f} s, {1e3 * measure_s / max(frames, 1):.0f} ms per frame")
    if args.json is not None:
        args.json.write_text(json.dumps(report.to_json(), indent=1, allow_nan=False))
    if args.pictures is not None:
        write_pictures(dataset, args.pictures, args.label)


def _stretch(img: np.ndarray) -> np.ndarray:
    lo, hi = np.percentile(img, [1, 99])
    return (255 * np.clip((img - lo) / max(hi - lo, 1e-9), 0, 1)).astype(np.uint8)


def write_pictures(dataset: Path, out: Path, label: str) -> None:
    """Frame 0 of each background's first sequence: pseudo-colour and pan PNGs."""
    from PIL import Image

    from hsuav.dataset import SequenceReader

    out.mkdir(parents=True, exist_ok=True)
    seen: set[str] = set()
    finished = (p for p in sorted((dataset / "sequences").iterdir()) if not p.name.startswith("."))
    for seq in map(SequenceReader, finished):  # also a dataset still being rendered
        bg = str(seq.meta.get("background"))
        if bg in seen:
            continue
        seen.add(bg)
        wl = np.asarray(seq.meta["wavelengths_nm"], float)
        cube = seq.cube_dn(0).astype(float)
        bands = [int(np.argmin(abs(wl - nm))) for nm in (700, 800, 900)]
        rgb = np.stack([_stretch(cube[..., b]) for b in bands], axis=-1)
        Image.fromarray(rgb).save(out / f"{bg}_{label}_rgb.png")
        Image.fromarray(_stretch(seq.pan_dn(0).astype(float))).save(out / f"{bg}_{label}_pan.png")
        print(f"pictures: {out}/{bg}_{label}_{{rgb,pan}}.png ({seq.id})")


if __name__ == "__main__":
    main()
