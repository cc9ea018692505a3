"""Benchmark: seconds per 409x217x25 frame plus its pan frame at the default quality.

Renders one building sequence of demo.yaml (events off) and splits hsuav's per-frame cost into
render / sensor model / write; compares the total wall time per frame with a bare Mitsuba
render of the same scenes and spp (both sensors, every light pass, films copied to numpy,
nothing else), in the same process. The still-background control variate is off here (it
changes what a frame renders; benchmarks/bench_noise_budget.py measures it). Target: total <=
1.15x bare. Also prints the full-size flat-field figures of `hsuav sensor check`.

    python benchmarks/bench_frame.py [--frames 4] [--variant cuda_ad_spectral]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np


def _world(mi, frames: int, quality):
    """The demo's building sequence, events off, storing the contract's cube + pan (+ mask);
    its target shown (planner.shown: the plan as generate would render it, then checked again
    with its events off, another seed if they hid it)."""
    from hsuav.generator.planner import plan_dataset, shown
    from hsuav.generator.specs import load_background, load_dataset
    from hsuav.generator.world import World

    spec = load_dataset("datasets/demo.yaml")
    bg_spec = load_background("backgrounds/building.yaml")
    plan = next(p for p in plan_dataset(spec) if p.background == "building")
    plan = shown(plan, spec, bg_spec).model_copy(update={"events": [], "frames": frames})
    spec = spec.model_copy(
        update={"outputs": spec.outputs.model_copy(update={"raw": False, "clean": False})}
    )
    return spec, World(mi, shown(plan, spec, bg_spec, redraw="seed"), spec, bg_spec, quality)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=4)
    ap.add_argument("--quality", default="default")
    ap.add_argument("--variant", default=None, help="e.g. cuda_ad_spectral (GPU mode)")
    args = ap.parse_args()
    from hsuav.generator import mitsuba_setup
    from hsuav.generator.camera import self_test as sensor_check
    from hsuav.generator.render import RenderQuality
    from hsuav.generator.sequence import render_world

    mi = mitsuba_setup.load(args.variant)
    quality = RenderQuality.preset(args.quality).model_copy(update={"static_background": False})
    spec, world = _world(mi, args.frames, quality)
    r = world.renderer
    r.render_cube(0), r.render_pan(1)  # compile kernels once
    with tempfile.TemporaryDirectory() as tmp:
        timing = render_world(Path(tmp), world, {"background": "building"}, spec.outputs)
    ours = timing.per_frame()
    t0 = time.perf_counter()
    for k in range(args.frames):
        for p in r.pass_names():
            np.array(mi.render(r.scenes[p], sensor=r.sensors[p]["cube"], seed=10 + 2 * k))
            np.array(mi.render(r.scenes[p], sensor=r.sensors[p]["pan"], seed=11 + 2 * k))
    bare = (time.perf_counter() - t0) / args.frames
    total = ours["wall_s"]
    print(
        f"frame 409x217x25 + pan 818x434, building background, {mi.variant()}, quality "
        f"'{r.quality.name}' ({r.quality.sampler}, cube {r.quality.passes('cube')} spp, pan "
        f"{r.quality.passes('pan')}), {args.frames} frames"
    )
    print(f"{'part':<22}{'s/frame':>10}{'x bare':>10}")
    for k in ("render_s", "sensor_s", "write_s"):
        print(f"{k:<22}{ours[k]:>10.3f}{ours[k] / bare:>10.3f}")
    print(
        f"{'total (wall)':<22}{total:>10.3f}{total / bare:>10.3f}   (target <= 1.15; sensor "
        f"model and write overlap the next render)"
    )
    print(f"{'bare mitsuba render':<22}{bare:>10.3f}{1.0:>10.3f}")
    ff = sensor_check.run(409, 217, RenderQuality.preset("legacy"), ptc_levels=8)
    print("flat field 409x217, ldsampler 256 (hsuav sensor check):")
    print(
        f"  virtual bands: bias max {ff.bias_pct_max:.3f} %, render CV median "
        f"{ff.virtual_cv_pct_median:.2f} % / max {ff.virtual_cv_pct_max:.2f} %"
    )
    print(
        f"  positions: render CV median {ff.position_cv_pct_median:.2f} % / max "
        f"{ff.position_cv_pct_max:.2f} %; pan render CV {ff.pan_cv_pct:.2f} %"
    )
    print(
        f"  photon transfer: gain {ff.gain_dn_per_e:.4f} DN/e- (set {ff.gain_configured}), "
        f"read noise {ff.read_noise_e:.2f} e- (set {ff.read_noise_configured})"
    )


if __name__ == "__main__":
    main()
