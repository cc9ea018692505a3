"""Benchmark: the frame-0 auto-exposure preview at a quarter of the samples (sequence.
PREVIEW_DIVISOR, a plain render) against the full-count preview it replaced (the frame's own
render path at every pass's count), in one run: the exposure each gives the AE and the seconds
each takes (issue 15 review item 3).

    python benchmarks/bench_ae_preview.py [--size 96x51] [--seeds 2] [--preset default]
        [--backgrounds building,tile,glass,sky,wood] [--threads 1]

Per background and seed: the noise-check world (frame_render.noise_world), its frame-0 cube
film both ways (same seed), the AE's ideal exposure from each (AutoExposure in `frame` mode,
the camera's electronics as a sequence builds them), their ratio quarter / full, and the
render seconds of each (each timed after one untimed warm-up draw, so compiles are excluded),
and, for scale, the ratio of a full-count preview with the next seed to the full one (the
spread the full preview itself has). Frames the AE clips at its maximum give ratio 1.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

BGS = ("building", "tile", "glass", "sky", "wood")


def measure(world) -> tuple[tuple[float, float], ...]:
    """(exposure s, seconds) of the full-count preview, of the quarter-count one, and of a
    full-count one with the next seed (the full preview's own MC spread)."""
    from hsuav.generator.camera.exposure import AutoExposure
    from hsuav.generator.camera.recording import CameraRecorder
    from hsuav.generator.frame_render import render_frame
    from hsuav.generator.sequence import preview_cube

    cam, cfg = world.cam, world.cam.config
    elec = CameraRecorder(cam).electronics
    ae = AutoExposure(
        mode="frame",
        max_exposure_s=cfg.exposure_s,
        saturation_dn=elec.saturation_dn,
        conversion_gain=cfg.noise.conversion_gain_dn_per_e,
        fps=world.fps,
    )
    e_per_s = np.float32(cam.electrons_per_unit(1.0))
    times, s = world.subframe_times(0), world.plan.seed
    ways = (
        lambda: render_frame(world, 0, times, s, ("cube",), 0)["cube"][0],
        lambda: preview_cube(world, times, s),
        lambda: render_frame(world, 0, times, s + 1, ("cube",), 0)["cube"][0],
    )
    out = []
    for fn in ways:
        fn()  # compile
        t0 = time.perf_counter()
        film = fn()
        out.append((ae._ideal(film * e_per_s), time.perf_counter() - t0))
    return out[0], out[1], out[2]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", default="96x51")
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--preset", default="default")
    ap.add_argument("--backgrounds", default=",".join(BGS))
    ap.add_argument("--threads", type=int, default=0, help="Dr.Jit threads (0: all cores)")
    args = ap.parse_args()
    w, h = (int(x) for x in args.size.split("x"))

    from hsuav.generator import mitsuba_setup
    from hsuav.generator.frame_render import noise_world
    from hsuav.generator.render import RenderQuality

    mi = mitsuba_setup.load()
    if args.threads:
        import drjit as dr

        dr.set_thread_count(args.threads)
    q = RenderQuality.preset(args.preset)
    print(f"{'background':<10} {'seed':>4} {'full ms':>9} {'quarter ms':>10} {'ratio':>7} "
          f"{'seed+1':>7} {'full s':>7} {'quarter s':>9}")  # fmt: skip
    ratios, spread, t_full, t_quarter = [], [], 0.0, 0.0
    for bg in args.backgrounds.split(","):
        for seed in range(7, 7 + args.seeds):
            world = noise_world(mi, bg, q, w, h, seed)
            (xf, tf), (xq, tq), (xs, _) = measure(world)
            spread.append(xs / xf)
            ratios.append(xq / xf)
            t_full += tf
            t_quarter += tq
            print(f"{bg:<10} {seed:>4} {xf * 1e3:>9.4f} {xq * 1e3:>10.4f} {xq / xf:>7.4f} "
                  f"{xs / xf:>7.4f} {tf:>7.2f} {tq:>9.2f}")  # fmt: skip
    r = np.abs(np.log(ratios))
    print(
        f"exposure quarter / full: max |log ratio| {r.max():.4f} (x{np.exp(r.max()):.4f}), "
        f"median {np.median(r):.4f}; time quarter / full {t_quarter / t_full:.3f}"
    )


if __name__ == "__main__":
    main()
