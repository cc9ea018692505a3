"""Benchmark: render cost per frame of two generator commits at the same noise budget (issue 15:
"render cost per frame reported beside today's at the same noise budget").

    python benchmarks/bench_cost_pair.py --code old=SITE_A --code new=SITE_B CONFIG [CONFIG ...]

SITE_x is a folder holding a non-editable install of one commit (`pip install --no-deps
--target SITE_x <source tree>`): each (config, code) pair runs in its own process with
PYTHONPATH=SITE_x from a temporary folder, so no other hsuav is imported (the worker prints and
checks which code renders). Each config's first sequence is planned as that code's `hsuav
generate` plans it (the newer code's visibility redraw included, planner.shown, where it has
one); frame 0 is rendered four times with draws 0-3 (seeds differing by 2^30, as generate's
noise check), frames 1 and 2 once with the ground-truth mask, all with compiled kernels after
the first draw and one Dr.Jit thread. Draws 0/1 give the MC std / sensor std that generate
records in meta.json (render.noise.moving), draws 2/3 an independent second estimate
(hsuav.generator.camera.render_noise: per-pixel 5x5-window MC std through the correction
matrix over the EMVA 1288 sensor std at the same DN).

Printed per config: for each code the median and 95th percentile of the ratio (virtual bands:
median over bands of the per-band median, worst band's p95; pan), the steady seconds per frame
(median of draws 1-3 and frames 1-2; wall clock, or with --clock cpu the process's CPU time,
which a loaded shared machine inflates less) and that cost scaled to the first code's noise level
by the bands median, the bands p95 and the pan p95, s x (ratio / ratio_first)^2 (MC variance
falls as 1/spp; fixed per-frame work does not scale, so this flatters the noisier code
slightly). Codes run alternately per config: the machine is
shared, quote the ratios.

    --quality LABEL=SPEC   render code LABEL at another quality than the config's: a preset name
                           or a JSON object of RenderQuality fields over the config's preset
                           (e.g. '{"integrator": "spectral_path", "quads": 4}'); the same SITE
                           may be given under two labels to compare estimators of one code
    --repeats N            run every (config, code) pair N times, codes in ABBA order (the
                           second pass reversed), and quote the median steady s/frame: a load
                           spike on the shared machine then lands on both codes (the noise
                           figures are the same in every repeat: same seeds)
    --flat-maps LABEL      code LABEL renders the building's facade weight maps (brickwork,
                           soiling; hsuav.generator.facade) as their means, the same draws
                           taken: how much of the noise is sub-pixel texture (the answer on
                           building: about 1 %, docs/realism.md "Session 7")
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

FIGURES = ("bands_median", "bands_p95", "pan_median", "pan_p95")
CLOCK = {"wall": "s", "cpu": "cpu"}  # --clock: which steady seconds the costs use
FLAT_MAPS = "HSUAV_BENCH_FLAT_MAPS"  # worker environment: "1" flattens the facade maps
SCALED = ("bands_median", "bands_p95", "pan_p95")  # the figures each cost is scaled by


def worker(config: str, site: str, quality: str = "") -> dict:
    """Runs inside the subprocess of one (config, code) pair: the measurement described above,
    at `quality` (a preset name or a JSON object of fields over the config's preset; "" for
    the config's own)."""
    import drjit as dr
    import numpy as np

    import hsuav.generator
    from hsuav.generator import mitsuba_setup
    from hsuav.generator.camera import render_noise
    from hsuav.generator.frame_render import render_frame
    from hsuav.generator.generate import load_plan
    from hsuav.generator.world import World

    if os.environ.get(FLAT_MAPS) == "1":
        _flatten_facade_maps()
    code = str(Path(hsuav.generator.__file__).resolve().parent)
    if not code.startswith(str(Path(site).resolve())):
        raise SystemExit(f"{site}: hsuav.generator imports from {code}, not from this site")
    mi = mitsuba_setup.load()
    dr.set_thread_count(1)
    plan = load_plan(config)
    sp = plan.plans[0]
    bg_spec = plan.bg_specs[sp.background]
    try:
        from hsuav.generator.planner import shown
    except ImportError:  # code before the visibility redraw renders the plan as drawn
        shown = None
    if shown is not None:
        sp = shown(sp, plan.spec, bg_spec)
    q = [_quality(plan.spec, quality)] if quality else []  # code before this takes none
    world = World(mi, sp, plan.spec, bg_spec, *q)
    if 0 in world.still_keys:
        raise SystemExit(f"{config}: frame 0 holds still; this benchmark times moving frames")
    films, secs, cpu = {}, [], []
    for k, draw in ((0, 0), (0, 1), (0, 2), (0, 3), (1, 0), (2, 0)):
        if hasattr(world, "set_exposure"):  # auto-exposure code: the configured exposure
            world.set_exposure(k, world.cam.config.exposure_s)
        mask = (lambda t: world.renderer.render_mask()) if k else None
        t0, c0 = time.perf_counter(), time.process_time()
        f = render_frame(world, k, world.subframe_times(k), sp.seed, ("cube", "pan"), draw, mask)
        secs.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
        if k == 0:
            films[draw] = f
    gain = world.signal_gain(0)
    out = {"code": code, "sequence": sp.id, "seed": sp.seed, "s_per_frame": secs}
    out["quality"] = world.quality.model_dump() if hasattr(world, "quality") else None
    out["s_steady"] = float(np.median(secs[1:]))
    out["cpu_per_frame"] = cpu
    out["cpu_steady"] = float(np.median(cpu[1:]))
    for name, (a, b) in {"pair01": (0, 1), "pair23": (2, 3)}.items():
        fa, fb = films[a], films[b]
        nr = render_noise.ratio(
            world.cam, fa["cube"][0], fb["cube"][0], fa["pan"][0], fb["pan"][0], gain
        ).to_dict()
        out[name] = {x: nr[x] for x in FIGURES}
    return out


def _flatten_facade_maps() -> None:
    """Replace facade.brick_map and facade.soiling_map by maps of their own mean (each still
    draws what it drew, so every other part of the layout stays the same)."""
    import numpy as np

    from hsuav.generator import facade

    brick, soiling = facade.brick_map, facade.soiling_map

    def flat_brick(rng):
        w, size = brick(rng)
        return np.full_like(w, w.mean()), size

    def flat_soiling(*args):
        w = soiling(*args)
        return np.full_like(w, w.mean())

    facade.brick_map, facade.soiling_map = flat_brick, flat_soiling


def _quality(spec, text: str):
    """The RenderQuality of --quality text: a preset name, or JSON fields over the config's
    preset (validated: an unknown field or a count the sampler cannot honour is an error)."""
    from hsuav.generator.render import RenderQuality

    if not text.lstrip().startswith("{"):
        return RenderQuality.preset(text)
    base = RenderQuality.preset(spec.camera.quality).model_dump()
    return RenderQuality(**{**base, **json.loads(text), "name": "custom"})


def run_pair(config: Path, label: str, site: Path, quality: str = "", flat: bool = False) -> dict:
    """One (config, code) measurement in a clean process."""
    env = {**os.environ, "PYTHONPATH": str(site), "OMP_NUM_THREADS": "1", FLAT_MAPS: str(int(flat))}
    with tempfile.TemporaryDirectory() as cwd:  # not a source tree: no stray hsuav on the path
        here = str(Path(__file__).resolve())
        cmd = [sys.executable, here, "--worker", str(config), str(site), quality]
        done = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True)
    if done.returncode:
        raise SystemExit(f"{label} on {config}: worker failed\n{done.stderr[-2000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    if len(sys.argv) == 5 and sys.argv[1] == "--worker":
        print(json.dumps(worker(sys.argv[2], sys.argv[3], sys.argv[4])))
        return
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("configs", nargs="+", type=Path)
    ap.add_argument("--code", action="append", required=True, help="LABEL=SITE (2 or more)")
    ap.add_argument("--quality", action="append", default=[], help="LABEL=PRESET or LABEL=JSON")
    ap.add_argument("--repeats", type=int, default=1, help="runs per pair, ABBA order")
    ap.add_argument("--flat-maps", action="append", default=[], help="LABEL: facade maps flat")
    ap.add_argument(
        "--clock", choices=("wall", "cpu"), default="wall", help="steady seconds: wall or CPU"
    )
    ap.add_argument("--json", type=Path, help="write every measurement here")
    args = ap.parse_args()
    codes = [tuple(c.split("=", 1)) for c in args.code]
    if len(codes) < 2 or any(len(c) != 2 or not Path(c[1]).is_dir() for c in codes):
        raise SystemExit("--code LABEL=SITE twice or more, each SITE an existing folder")
    if len({label for label, _ in codes}) < len(codes):
        raise SystemExit("--code: each LABEL once")
    quality = dict(q.split("=", 1) for q in args.quality if "=" in q)
    if len(quality) < len(args.quality) or not set(quality) <= {label for label, _ in codes}:
        raise SystemExit("--quality LABEL=SPEC, LABEL one of the --code labels")
    if not set(args.flat_maps) <= {label for label, _ in codes}:
        raise SystemExit("--flat-maps LABEL, LABEL one of the --code labels")
    if args.repeats < 1:
        raise SystemExit(f"--repeats {args.repeats}: needs >= 1")
    results: dict[str, dict[str, dict]] = {}
    for config in args.configs:
        if not config.is_file():
            raise SystemExit(f"{config}: no such config")
        runs: dict[str, list[dict]] = {}
        for rep in range(args.repeats):
            for label, site in codes if rep % 2 == 0 else codes[::-1]:
                flat = label in args.flat_maps
                r = run_pair(config.resolve(), label, Path(site), quality.get(label, ""), flat)
                runs.setdefault(label, []).append(r)
                print(
                    f"{config.name} {label} run {rep + 1}/{args.repeats}: {r['code']} "
                    f"{r['sequence']} seed {r['seed']} {r['s_steady']:.2f} s/frame "
                    f"({r['cpu_steady']:.2f} s CPU)",
                    flush=True,
                )
        for label, rs in runs.items():
            first = dict(rs[0])
            first["s_steady_runs"] = [r[f"{CLOCK[args.clock]}_steady"] for r in rs]
            first["s_steady"] = statistics.median(first["s_steady_runs"])
            results.setdefault(str(config), {})[label] = first
    head = f"{'config':<24} {'code':<10} " + " ".join(f"{x:>12}" for x in FIGURES)
    print(f"\n{head} {'s/frame':>8} {'s@1st_med':>9} {'s@1st_p95':>9} {'s@1st_pan':>9}")
    for config, by_code in results.items():
        first = next(iter(by_code.values()))["pair01"]
        for label, r in by_code.items():
            p = r["pair01"]
            scaled = [r["s_steady"] * (p[x] / first[x]) ** 2 for x in SCALED]
            figs = " ".join(f"{p[x]:>5.3f}/{r['pair23'][x]:<6.3f}" for x in FIGURES)
            print(
                f"{Path(config).name:<24} {label:<10} {figs} {r['s_steady']:>8.2f} "
                + " ".join(f"{v:>9.2f}" for v in scaled)
            )
    for label, spec in quality.items():
        print(f"{label}: quality {spec}")
    for label in args.flat_maps:
        print(f"{label}: facade weight maps flat (their means)")
    print("\nfigures: draws 0/1 / draws 2/3; s/frame: steady render of one frame, 1 thread,")
    print(f"{args.clock} clock")
    if args.repeats > 1:
        print(f"s/frame: median over {args.repeats} runs per code, ABBA order")
    print("s@1st: that cost at the first code's bands median (bands p95, pan p95) noise,")
    print("s x (ratio/first)^2")
    if args.json is not None:
        args.json.write_text(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
