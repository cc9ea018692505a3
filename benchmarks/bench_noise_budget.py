"""Benchmark: rendering noise against the camera's noise, and seconds per frame, per background
and render-quality preset, in one run (issue 13).

    python benchmarks/bench_noise_budget.py [--size 409x217] [--seeds 2] [--presets ...]
        [--backgrounds ...] [--variant cuda_ad_spectral] [--threads 1] [--modes moving] [--warm]

For each background, preset and sequence seed, one lit frame (hsuav.generator.frame_render.
scene_noise: a quadcopter in view, events off) is rendered twice with different seeds; MC std /
sensor std per pixel through the correction matrix (hsuav.generator.camera.render_noise) gives
the median and 95th percentile per virtual band (the worst band's p95 is the budget figure)
and for the pan. Presets with the still-background control variate report three modes:
'moving' (plain: how legacy renders every frame; at default only the frames of a pose whose
shift window exceeds plan.MAX_WINDOW_AREA, none in datasets/paper.yaml), 'still' (clean
background once per camera pose) and 'shifted' (a frame in the middle of a pan with tripod
shake: the control variate at an image shift, its clean background over the pan's window).
Clean-background seconds are amortised per frame area over the paper mix's clean-background
frame areas per frame (tracking, pans and jitter widen the windows), or over --sequence-frames
frames. Seconds are per frame; without --warm the timed draw of a new scene includes one
kernel compile (steady_moving_s), with it moving frames are timed with compiled kernels.

The paper mix weights the modes by the share of control-variate frames in datasets/paper.yaml's
plans at default; the at-budget table prices every frame at the budget (modes over
it scaled by (p95 / budget)^2: MC variance ~ 1 / samples). `legacy` is the published default
before the light split (one scene, both emitters, ldsampler 256 / pan 16); `spectral` is ours
(hsuav.generator.spectral_path: default's counts, 16 wavelengths per cube path).
"""

from __future__ import annotations

import argparse
import os

import numpy as np

BGS = ("building", "tile", "glass", "sky", "wood")


def still_share(config: str = "datasets/paper.yaml") -> tuple[float, int, float]:
    """(share of frames rendered through the control variate, total frames, clean-background
    frame areas per frame) of a config's plans at the default preset: the frames in each
    ScenePlan's still_keys (every frame whose pose's shift window stays within
    plan.MAX_WINDOW_AREA), and the summed window areas of their poses over all frames (what the
    clean backgrounds cost, amortised). Counted on the plans as drawn (planner.plan_dataset),
    without the visibility check, which would ray-cast every sequence first (a redrawn
    sequence's events may differ). The frames this benchmark renders are noise_world's."""
    from hsuav.generator.plan import ScenePlan
    from hsuav.generator.planner import plan_dataset
    from hsuav.generator.render import RenderQuality
    from hsuav.generator.specs import load_background, load_dataset

    spec = load_dataset(config)
    cv = total = 0
    areas = 0.0
    bgs: dict = {}
    frame = spec.camera.width * spec.camera.height
    for p in plan_dataset(spec):
        bg = bgs.setdefault(p.background, load_background(f"backgrounds/{p.background}.yaml"))
        sp = ScenePlan(p, spec, bg, RenderQuality.preset("default"))
        cv += len(sp.still_keys)
        total += p.frames
        areas += sum(
            (x1 - x0) * (y1 - y0) / frame for x0, y0, x1, y1 in sp.shift_windows().values()
        )
    return cv / total, total, areas / total


def steady_moving_s(mi, bg: str, quality, w: int, h: int, seed: int) -> float:
    """Seconds per moving-camera frame with every kernel compiled: the third draw of one world.
    A new scene's first two draws compile (its first move changes the kernels' call-data
    layout, Dr.Jit's log shows a second cache miss), so scene_noise's timed second draw
    includes a compile: about 0.1-1 s for stock `path`, 4-12 s for spectral_path's larger
    kernels on this machine."""
    import time

    from hsuav.generator.frame_render import noise_world, render_frame

    world = noise_world(mi, bg, quality, w, h, seed)
    times = world.subframe_times(0)
    for draw in (0, 1):
        render_frame(world, 0, times, seed, ("cube", "pan"), draw, still=False)
    t0 = time.perf_counter()
    render_frame(world, 0, times, seed, ("cube", "pan"), 0, still=False)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", default="409x217")
    ap.add_argument("--seeds", type=int, default=2, help="sequences per background and preset")
    ap.add_argument("--presets", default="legacy,draft,default,high,spectral")
    ap.add_argument("--backgrounds", default=",".join(BGS))
    ap.add_argument(
        "--sequence-frames",
        type=int,
        default=0,
        help="amortise each clean background over this many frames (default 0: over the paper "
        "mix, by the clean-background frame areas per frame of datasets/paper.yaml)",
    )
    ap.add_argument("--variant", default=None, help="e.g. cuda_ad_spectral (GPU mode)")
    ap.add_argument("--threads", type=int, default=0, help="Dr.Jit threads (0: all cores)")
    ap.add_argument("--modes", default=None, help="moving,still,shifted (default: the preset's)")
    ap.add_argument(
        "--budget",
        type=float,
        default=0.3,
        help="p95 of MC std / sensor std at which presets are compared (the at-budget table)",
    )
    ap.add_argument(
        "--warm",
        action="store_true",
        help="moving s/frame from a third draw (steady_moving_s): the timed second draw of a "
        "new scene otherwise includes a kernel compile",
    )
    args = ap.parse_args()
    modes = tuple(args.modes.split(",")) if args.modes else None
    w, h = (int(v) for v in args.size.split("x"))
    from hsuav.generator import mitsuba_setup
    from hsuav.generator.frame_render import scene_noise
    from hsuav.generator.render import RenderQuality

    mi = mitsuba_setup.load(args.variant)
    if args.threads:
        import drjit as dr

        dr.set_thread_count(args.threads)
    presets = args.presets.split(",")
    bgs = args.backgrounds.split(",")
    share, paper_frames, areas_per_frame = still_share()
    print(f"{w}x{h}, {mi.variant()}, {args.seeds} sequences per background and preset; "
          "control-variate share of datasets/paper.yaml frames at default: "
          f"{share:.1%}, clean-background frame areas per frame {areas_per_frame:.4f}")  # fmt: skip
    head = (f"{'background':<10}{'preset':<9}{'seed':>5} {'mode':<7}{'bands med':>10}"
            f"{'bands p95':>10}{'pan med':>9}{'pan p95':>9}{'s/frame':>9}  budget")  # fmt: skip
    print(head, flush=True)

    def clean_share(r: dict) -> float:
        """A control-variate frame's share of clean-background seconds: per frame area, times
        the paper mix's clean-background frame areas per frame (--sequence-frames given: one
        window of the measured size per that many frames)."""
        if "clean_background_s" not in r:
            return 0.0
        if args.sequence_frames:
            return r["clean_background_s"] / args.sequence_frames
        return r["clean_background_s"] / r["window_area"] * areas_per_frame

    spf: dict[tuple[str, str, str], list[float]] = {}
    worst: dict[tuple[str, str, str], float] = {}
    figs: dict[tuple[str, str, str], list[dict]] = {}
    for bg in bgs:
        for name in presets:
            q = RenderQuality.preset(name)
            for seed in range(1, args.seeds + 1):
                res = scene_noise(mi, bg, q, w, h, seed=seed, modes=modes)
                if args.warm and "moving" in res:
                    res["moving"]["frame_s"] = steady_moving_s(mi, bg, q, w, h, seed)
                for mode, r in res.items():
                    s = r["frame_s"] + clean_share(r)
                    p95 = max(r["bands_p95"], r["pan_p95"])
                    spf.setdefault((name, mode, bg), []).append(s)
                    figs.setdefault((bg, name, mode), []).append(r)
                    worst[(name, mode, bg)] = max(worst.get((name, mode, bg), 0.0), p95)
                    verdict = (
                        "-"
                        if q.budget_p95 is None
                        else f"{'ok' if p95 <= q.budget_p95 else 'OVER'} <= {q.budget_p95}"
                    )
                    print(f"{bg:<10}{name:<9}{seed:>5} {mode:<7}{r['bands_median']:>10.3f}"
                          f"{r['bands_p95']:>10.3f}{r['pan_median']:>9.3f}{r['pan_p95']:>9.3f}"
                          f"{s:>9.2f}  {verdict}", flush=True)  # fmt: skip
    print(f"\nper background over the {args.seeds} sequences: mean of the medians, worst p95, "
          "mean s/frame")  # fmt: skip
    print(head.replace(f"{'seed':>5} ", ""))
    for (bg, name, mode), rs in figs.items():
        bm, pm = (float(np.mean([r[k] for r in rs])) for k in ("bands_median", "pan_median"))
        bp, pp = (max(r[k] for r in rs) for k in ("bands_p95", "pan_p95"))
        print(f"{bg:<10}{name:<9}{mode:<7}{bm:>10.3f}{bp:>10.3f}{pm:>9.3f}{pp:>9.3f}"
              f"{np.mean(spf[(name, mode, bg)]):>9.2f}")  # fmt: skip
    print("\nseconds per frame averaged over the backgrounds (paper mix: moving and control-"
          "variate frames (cv: mean of still and shifted) weighted by the control-variate share; "
          "x legacy, x default: times faster than those, paper mix)")  # fmt: skip
    print(f"{'preset':<9}{'moving':>9}{'cv':>9}{'paper mix':>11}{'x legacy':>10}"
          f"{'x default':>11}{'worst p95':>11}{'paper.yaml h':>14}")  # fmt: skip

    def mean_spf(name: str, mode: str) -> float | None:
        v = [np.mean(spf[(name, mode, bg)]) for bg in bgs if (name, mode, bg) in spf]
        return float(np.mean(v)) if v else None

    def cv_spf(name: str) -> float | None:
        """Control-variate frames: the mean of the still and shifted modes measured."""
        v = [x for x in (mean_spf(name, "still"), mean_spf(name, "shifted")) if x is not None]
        return float(np.mean(v)) if v else None

    def mix(name: str) -> float:
        mov, sti = mean_spf(name, "moving"), cv_spf(name)
        return mov if sti is None else share * sti + (1 - share) * mov

    base = mix("legacy") if "legacy" in presets else None
    base_default = mix("default") if "default" in presets else None
    for name in presets:
        mov, sti = mean_spf(name, "moving"), cv_spf(name)
        m = mix(name)
        wp = max(v for k, v in worst.items() if k[0] == name)
        speed = f"{base / m:>10.2f}" if base else f"{'':>10}"
        speed += f"{base_default / m:>11.2f}" if base_default else f"{'':>11}"
        hours = m * paper_frames * (409 * 217) / (w * h) / 3600 / (2 if args.threads == 1 else 1)
        print(f"{name:<9}{mov:>9.2f}{(sti if sti is not None else float('nan')):>9.2f}{m:>11.2f}"
              f"{speed}{wp:>11.3f}{hours:>14.1f}")  # fmt: skip
    print(
        "paper.yaml hours: paper mix s/frame x 12,209 frames, scaled to 409x217 by pixel count "
        f"when --size differs ({args.size}); one process on all cores, or with --threads 1 two "
        "one-thread workers on 2 cores (divided by 2)"
    )

    # Cost at equal noise: a mode over the budget would need (p95 / budget)^2 times its samples
    # (MC variance ~ 1 / samples; the same scaling as bench_cost_pair), one under it is taken
    # as it is. Per background, then averaged: what a frame of the paper mix costs when every
    # frame meets the budget.
    def at_budget(name: str, bg: str) -> float | None:
        parts = []
        for mode_set, weight in ((("still", "shifted"), share), (("moving",), 1 - share)):
            got = [m for m in mode_set if (name, m, bg) in spf]
            if not got:
                continue
            sec = float(np.mean([np.mean(spf[(name, m, bg)]) for m in got]))
            p95 = max(worst[(name, m, bg)] for m in got)
            parts.append((weight, sec * max(1.0, (p95 / args.budget) ** 2)))
        if not parts:
            return None
        return sum(wt * c for wt, c in parts) / sum(wt for wt, _ in parts)

    print(f"\nat the budget (p95 <= {args.budget}): paper-mix s/frame if every frame met it, "
          "modes over it scaled by (p95 / budget)^2; x legacy: legacy's figure / the "
          "preset's")  # fmt: skip
    print(f"{'preset':<9}" + "".join(f"{bg:>10}" for bg in bgs) + f"{'mean':>10}{'x legacy':>10}")
    costs = {n: [at_budget(n, bg) for bg in bgs] for n in presets}
    ref = float(np.mean(costs["legacy"])) if "legacy" in presets else None
    for name in presets:
        c = costs[name]
        mean = float(np.mean(c))
        ratio = f"{ref / mean:>10.2f}" if ref else ""
        print(f"{name:<9}" + "".join(f"{v:>10.2f}" for v in c) + f"{mean:>10.2f}{ratio}")


if __name__ == "__main__":
    os.environ.setdefault("PYTHONUNBUFFERED", "1")
    main()
