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

The paper mix weights the modes by their shares of datasets/paper.yaml's frames at default
(paper_modes: still, shifted, moving; legacy renders every frame moving); the at-budget rows
price each sensor's seconds at (its p95 / budget)^2 where over the budget (frame_cost: MC
variance ~ 1 / samples; per-sensor seconds from kind_timed). `legacy` is the published default
before the light split (one scene, both emitters, ldsampler 256 / pan 16); `spectral` is ours
(hsuav.generator.spectral_path: default's counts, 16 wavelengths per cube path).
"""

from __future__ import annotations

import argparse
import os

import numpy as np

BGS = ("building", "tile", "glass", "sky", "wood")


def paper_modes(config: str = "datasets/paper.yaml") -> dict:
    """How a config's frames render at the default preset: {"frames": total, "weights": {mode:
    share of frames}, "areas_per_frame": clean-background frame areas per frame}. 'still':
    frames of a pose whose window is the frame itself, 'shifted': of a pose with image shifts
    (tracking, pans, jitter), 'moving': frames outside every ScenePlan.still_keys (a pose whose
    window exceeds plan.MAX_WINDOW_AREA, or held for fewer than MIN_STILL frames). Counted on
    the plans as drawn (planner.plan_dataset), without the visibility check, which would
    ray-cast every sequence first (a redrawn sequence's events may differ)."""
    from hsuav.generator.plan import ScenePlan
    from hsuav.generator.planner import plan_dataset
    from hsuav.generator.render import RenderQuality
    from hsuav.generator.specs import load_background, load_dataset

    spec = load_dataset(config)
    cam = spec.camera
    counts = {"still": 0, "shifted": 0, "moving": 0}
    areas = 0.0
    bgs: dict = {}
    for p in plan_dataset(spec):
        bg = bgs.setdefault(p.background, load_background(f"backgrounds/{p.background}.yaml"))
        sp = ScenePlan(p, spec, bg, RenderQuality.preset("default"))
        wins = sp.shift_windows()
        for key in sp.still_keys.values():
            counts["shifted" if wins[key].area(cam.width, cam.height) > 1.0 else "still"] += 1
        counts["moving"] += p.frames - len(sp.still_keys)
        areas += sum(w.area(cam.width, cam.height) for w in wins.values())
    total = sum(counts.values())
    weights = {m: n / total for m, n in counts.items()}
    return {"frames": total, "weights": weights, "areas_per_frame": areas / total}


def kind_timed(scene_noise):
    """scene_noise with per-sensor seconds: every mode result gains cube_s and pan_s (its timed
    second draw, one sensor at a time) and, with a clean background, clean_cube_s and
    clean_pan_s, so that a preset is priced at the budget by each sensor's own p95 (frame_cost).
    Works on any generator commit whose scene_noise renders through frame_render.render_frame
    and StaticBackground.prepare (patched for the call)."""
    import time

    from hsuav.generator import frame_render, static_background

    events: list[tuple[str, dict]] = []
    render_frame, prepare = frame_render.render_frame, static_background.StaticBackground.prepare

    def timed_render(world, k, times, seed, kinds, draw, *a, **kw):
        if draw != 1:
            return render_frame(world, k, times, seed, kinds, draw, *a, **kw)
        out, secs = {}, {}
        for kind in kinds:
            t0 = time.perf_counter()
            out.update(render_frame(world, k, times, seed, (kind,), draw, *a, **kw))
            secs[kind] = time.perf_counter() - t0
        events.append(("draw", secs))
        return out

    def timed_prepare(self, key, kinds, seed):
        secs = {}
        for kind in kinds:
            t0 = time.perf_counter()
            prepare(self, key, (kind,), seed)
            secs[kind] = time.perf_counter() - t0
        events.append(("clean", secs))

    def run(*args, **kwargs) -> dict:
        events.clear()
        frame_render.render_frame = timed_render
        static_background.StaticBackground.prepare = timed_prepare
        try:
            res = scene_noise(*args, **kwargs)
        finally:
            frame_render.render_frame = render_frame
            static_background.StaticBackground.prepare = prepare
        todo = iter(events)
        for r in res.values():  # per mode, in order: its clean render (if any), its draws
            kind, secs = next(todo)
            if kind == "clean":
                r["clean_cube_s"], r["clean_pan_s"] = secs["cube"], secs["pan"]
                kind, secs = next(todo)
            r["cube_s"], r["pan_s"] = secs["cube"], secs["pan"]
        return res

    return run


def frame_cost(
    r: dict, areas_per_frame: float, budget: float | None = None, sequence_frames: int = 0
) -> float:
    """Seconds of one frame of mode result `r`: each sensor's render plus its clean background
    amortised per frame area over `areas_per_frame` (or over `sequence_frames` frames). With
    `budget`, each sensor's part priced at max(1, (its p95 / budget)^2): the samples it would
    need to meet the budget (MC variance ~ 1 / samples; fixed per-frame work does not scale,
    so a noisy sensor is slightly over-priced)."""

    def amortised(clean_s: float) -> float:
        if sequence_frames:
            return clean_s / sequence_frames
        return clean_s / r.get("window_area", 1.0) * areas_per_frame

    def price(p95: float) -> float:
        return max(1.0, (p95 / budget) ** 2) if budget else 1.0

    if "cube_s" not in r:  # no per-sensor times: the whole frame at the worse sensor's price
        total = r["frame_s"] + amortised(r.get("clean_background_s", 0.0))
        return total * price(max(r["bands_p95"], r["pan_p95"]))
    cube = r["cube_s"] + amortised(r.get("clean_cube_s", 0.0))
    pan = r["pan_s"] + amortised(r.get("clean_pan_s", 0.0))
    return cube * price(r["bands_p95"]) + pan * price(r["pan_p95"])


def mix_cost(results: dict, weights: dict, areas: float, budget=None, seq_frames: int = 0) -> float:
    """Paper-mix seconds per frame of one (background, preset): the modes' frame_cost weighted
    by `weights` (renormalised over the modes measured)."""
    got = {m: w for m, w in weights.items() if m in results and w > 0}
    if not got:
        got = {m: 1.0 for m in results}
    cost = sum(w * frame_cost(results[m], areas, budget, seq_frames) for m, w in got.items())
    return cost / sum(got.values())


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
    paper = paper_modes()
    weights, areas = paper["weights"], paper["areas_per_frame"]
    noise = kind_timed(scene_noise)
    print(f"{w}x{h}, {mi.variant()}, {args.seeds} sequences per background and preset; "
          "datasets/paper.yaml at default: "
          + ", ".join(f"{m} {v:.1%}" for m, v in weights.items())
          + f" of frames, clean-background frame areas per frame {areas:.4f}")  # fmt: skip
    head = (f"{'background':<10}{'preset':<9}{'seed':>5} {'mode':<8}{'bands med':>10}"
            f"{'bands p95':>10}{'pan med':>9}{'pan p95':>9}{'s/frame':>9}  budget")  # fmt: skip
    print(head, flush=True)
    results: dict[tuple[str, str], list[dict]] = {}  # (bg, preset) -> per seed {mode: result}
    for bg in bgs:
        for name in presets:
            q = RenderQuality.preset(name)
            for seed in range(1, args.seeds + 1):
                res = noise(mi, bg, q, w, h, seed=seed, modes=modes)
                if args.warm and "moving" in res:
                    res["moving"]["frame_s"] = steady_moving_s(mi, bg, q, w, h, seed)
                    res["moving"].pop("cube_s", None)  # the warm time is for both sensors
                results.setdefault((bg, name), []).append(res)
                for mode, r in res.items():
                    s = frame_cost(r, areas, None, args.sequence_frames)
                    p95 = max(r["bands_p95"], r["pan_p95"])
                    verdict = (
                        "-"
                        if q.budget_p95 is None
                        else f"{'ok' if p95 <= q.budget_p95 else 'OVER'} <= {q.budget_p95}"
                    )
                    n = r.get("clean_renders")
                    clean = f"  clean renders/half {n}" if n else ""
                    print(f"{bg:<10}{name:<9}{seed:>5} {mode:<8}{r['bands_median']:>10.3f}"
                          f"{r['bands_p95']:>10.3f}{r['pan_median']:>9.3f}{r['pan_p95']:>9.3f}"
                          f"{s:>9.2f}  {verdict}{clean}", flush=True)  # fmt: skip

    def weights_of(name: str) -> dict:
        return weights if RenderQuality.preset(name).static_background else {"moving": 1.0}

    def mean_cost(bg: str, name: str, budget=None) -> float:
        runs = results[(bg, name)]
        c = [mix_cost(r, weights_of(name), areas, budget, args.sequence_frames) for r in runs]
        return float(np.mean(c))

    print(f"\nper background over the {args.seeds} sequences: mean of the medians, worst p95, "
          "mean s/frame")  # fmt: skip
    print(head.replace(f"{'seed':>5} ", ""))
    for (bg, name), runs in results.items():
        for mode in runs[0]:
            rs = [r[mode] for r in runs if mode in r]
            bm, pm = (float(np.mean([r[k] for r in rs])) for k in ("bands_median", "pan_median"))
            bp, pp = (max(r[k] for r in rs) for k in ("bands_p95", "pan_p95"))
            s = np.mean([frame_cost(r, areas, None, args.sequence_frames) for r in rs])
            print(f"{bg:<10}{name:<9}{mode:<8}{bm:>10.3f}{bp:>10.3f}{pm:>9.3f}{pp:>9.3f}"
                  f"{s:>9.2f}")  # fmt: skip

    print("\npaper-mix s/frame per background (modes weighted as datasets/paper.yaml renders "
          "at the preset), as rendered and at the budget (p95 <= "
          f"{args.budget}: each sensor priced at (p95 / budget)^2 where over it)")  # fmt: skip
    print(f"{'preset':<9}{'':<11}" + "".join(f"{bg:>10}" for bg in bgs) + f"{'mean':>10}"
          f"{'x legacy':>10}{'paper.yaml h':>14}")  # fmt: skip
    for budget_row in (None, args.budget):
        ref = None
        if "legacy" in presets:
            ref = float(np.mean([mean_cost(bg, "legacy", budget_row) for bg in bgs]))
        for name in presets:
            row = [mean_cost(bg, name, budget_row) for bg in bgs]
            mean = float(np.mean(row))
            label = "as rendered" if budget_row is None else "at budget"
            ratio = f"{ref / mean:>10.2f}" if ref else f"{'':>10}"
            hours = mean * paper["frames"] * (409 * 217) / (w * h) / 3600
            hours /= 2 if args.threads == 1 else 1
            print(f"{name:<9}{label:<11}" + "".join(f"{v:>10.2f}" for v in row)
                  + f"{mean:>10.2f}{ratio}{hours:>14.1f}")  # fmt: skip
    print(
        "x legacy: legacy's mean / the preset's, in the same block. paper.yaml hours: mean "
        f"s/frame x {paper['frames']:,} frames, scaled to 409x217 by pixel count when --size "
        f"differs ({args.size}); one process on all cores, or with --threads 1 two one-thread "
        "workers on 2 cores (divided by 2)"
    )


if __name__ == "__main__":
    os.environ.setdefault("PYTHONUNBUFFERED", "1")
    main()
