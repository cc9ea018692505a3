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
(median of draws 1-3 and frames 1-2) and that cost scaled to the first code's noise level,
s x (ratio / ratio_first)^2 (MC variance falls as 1/spp; fixed per-frame work does not scale,
so this flatters the noisier code slightly). Codes run alternately per config: the machine is
shared, quote the ratios.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

FIGURES = ("bands_median", "bands_p95", "pan_median", "pan_p95")


def worker(config: str, site: str) -> dict:
    """Runs inside the subprocess of one (config, code) pair: the measurement described above."""
    import drjit as dr
    import numpy as np

    import hsuav.generator
    from hsuav.generator import mitsuba_setup
    from hsuav.generator.camera import render_noise
    from hsuav.generator.frame_render import render_frame
    from hsuav.generator.generate import load_plan
    from hsuav.generator.world import World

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
    world = World(mi, sp, plan.spec, bg_spec)
    if 0 in world.still_keys:
        raise SystemExit(f"{config}: frame 0 holds still; this benchmark times moving frames")
    films, secs = {}, []
    for k, draw in ((0, 0), (0, 1), (0, 2), (0, 3), (1, 0), (2, 0)):
        if hasattr(world, "set_exposure"):  # auto-exposure code: the configured exposure
            world.set_exposure(k, world.cam.config.exposure_s)
        mask = (lambda t: world.renderer.render_mask()) if k else None
        t0 = time.perf_counter()
        f = render_frame(world, k, world.subframe_times(k), sp.seed, ("cube", "pan"), draw, mask)
        secs.append(time.perf_counter() - t0)
        if k == 0:
            films[draw] = f
    gain = world.signal_gain(0)
    out = {"code": code, "sequence": sp.id, "seed": sp.seed, "s_per_frame": secs}
    out["s_steady"] = float(np.median(secs[1:]))
    for name, (a, b) in {"pair01": (0, 1), "pair23": (2, 3)}.items():
        fa, fb = films[a], films[b]
        nr = render_noise.ratio(
            world.cam, fa["cube"][0], fb["cube"][0], fa["pan"][0], fb["pan"][0], gain
        ).to_dict()
        out[name] = {x: nr[x] for x in FIGURES}
    return out


def run_pair(config: Path, label: str, site: Path) -> dict:
    """One (config, code) measurement in a clean process."""
    env = {**os.environ, "PYTHONPATH": str(site), "OMP_NUM_THREADS": "1"}
    with tempfile.TemporaryDirectory() as cwd:  # not a source tree: no stray hsuav on the path
        cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", str(config), str(site)]
        done = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True)
    if done.returncode:
        raise SystemExit(f"{label} on {config}: worker failed\n{done.stderr[-2000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    if len(sys.argv) == 4 and sys.argv[1] == "--worker":
        print(json.dumps(worker(sys.argv[2], sys.argv[3])))
        return
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("configs", nargs="+", type=Path)
    ap.add_argument("--code", action="append", required=True, help="LABEL=SITE (2 or more)")
    ap.add_argument("--json", type=Path, help="write every measurement here")
    args = ap.parse_args()
    codes = [tuple(c.split("=", 1)) for c in args.code]
    if len(codes) < 2 or any(len(c) != 2 or not Path(c[1]).is_dir() for c in codes):
        raise SystemExit("--code LABEL=SITE twice or more, each SITE an existing folder")
    results: dict[str, dict[str, dict]] = {}
    for config in args.configs:
        if not config.is_file():
            raise SystemExit(f"{config}: no such config")
        for label, site in codes:
            r = run_pair(config.resolve(), label, Path(site))
            results.setdefault(str(config), {})[label] = r
            print(
                f"{config.name} {label}: {r['code']} {r['sequence']} seed {r['seed']}", flush=True
            )
    head = f"{'config':<24} {'code':<10} " + " ".join(f"{x:>12}" for x in FIGURES)
    print(f"\n{head} {'s/frame':>8} {'s@1st_med':>9} {'s@1st_p95':>9}")
    for config, by_code in results.items():
        first = next(iter(by_code.values()))["pair01"]
        for label, r in by_code.items():
            p = r["pair01"]
            scaled = [r["s_steady"] * (p[x] / first[x]) ** 2 for x in ("bands_median", "bands_p95")]
            figs = " ".join(f"{p[x]:>5.3f}/{r['pair23'][x]:<6.3f}" for x in FIGURES)
            print(
                f"{Path(config).name:<24} {label:<10} {figs} {r['s_steady']:>8.2f} "
                f"{scaled[0]:>9.2f} {scaled[1]:>9.2f}"
            )
    print("\nfigures: draws 0/1 / draws 2/3; s/frame: steady render of one frame, 1 thread;")
    print("s@1st: that cost at the first code's bands median (p95) noise, s x (ratio/first)^2")
    if args.json is not None:
        args.json.write_text(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
