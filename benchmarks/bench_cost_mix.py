"""Benchmark: what a frame of datasets/paper.yaml costs when every frame meets the noise budget,
per background, for two or more generator commits in one run (issues 13 and 15: "render cost
per frame reported beside today's at the same noise budget").

    python benchmarks/bench_cost_mix.py --code old=SITE_A --code new=SITE_B [--size 96x51]
        [--backgrounds building,glass] [--budget 0.3] [--seeds 1]

SITE_x is a folder holding a non-editable install of one commit (`pip install --no-deps
--target SITE_x <source tree>`); every (background, code) measurement runs in its own process
with PYTHONPATH=SITE_x from a temporary folder, one Dr.Jit thread, codes alternating in ABBA
order over the backgrounds. Each code renders its own `hsuav sensor check --scene` frame
(hsuav.generator.frame_render.scene_noise at its `default` preset: every mode it has: moving,
still and, where the code has it, shifted) and reports MC std / sensor std (worst of the bands'
and the pan's p95) and seconds per frame (clean background amortised per frame area over the
code's clean-background frame areas per frame of datasets/paper.yaml: one frame area per pose
for code before the image shift, the poses' shift windows after).

The paper mix weights the code's modes by its own shares of datasets/paper.yaml's frames: on
its ScenePlans where the code has shift windows (bench_noise_budget.paper_modes), else by the
rule of the code before plan.py (frames of jitter or tracking sequences and of pan windows render
plain). At the budget each sensor's seconds are priced at (its p95 / budget)^2 where over it
(bench_noise_budget.frame_cost: MC variance ~ 1 / samples; fixed per-frame work does not scale,
which over-prices the noisier code slightly; per-sensor seconds from kind_timed). Printed per
background and code: the mix as rendered, the mix at the budget, and each code's at-budget
figure over the first code's.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

MIN_STILL = 8  # frames a pose must hold for its clean background (every code so far)


def share_worker() -> dict:
    """How datasets/paper.yaml's frames render under the imported code (bench_noise_budget.
    paper_modes where the code has ScenePlan with shift windows; before plan.py, the events
    rule: frames of jitter or tracking sequences and of pan windows render plain, each still
    run of MIN_STILL frames or more is one pose whose window is the frame)."""
    import hsuav.generator

    home = Path(hsuav.generator.__file__).resolve().parent
    try:  # an editable install's finder may supply a module the code under test lacks
        from hsuav.generator import plan

        if Path(plan.__file__).resolve().parent != home or not hasattr(plan, "MAX_WINDOW_AREA"):
            raise ImportError("no shift windows in this code")
        from bench_noise_budget import paper_modes

        return paper_modes() | {"rule": "plan"}
    except ImportError:
        pass
    from hsuav.generator.planner import plan_dataset
    from hsuav.generator.specs import load_dataset

    still = total = poses = 0
    for p in plan_dataset(load_dataset("datasets/paper.yaml")):
        total += p.frames
        types = {e.type for e in p.events}
        moving = [bool(types & {"camera_jitter", "camera_track"})] * p.frames
        for e in p.events:
            if e.type == "camera_pan":
                moving[e.start : e.end + 1] = [True] * (e.end + 1 - e.start)
        run = 0
        for m in moving + [True]:
            if not m:
                run += 1
                continue
            if run >= MIN_STILL:
                still, poses = still + run, poses + 1
            run = 0
    weights = {"still": still / total, "moving": 1 - still / total}
    return {"frames": total, "weights": weights, "areas_per_frame": poses / total, "rule": "events"}


def noise_worker(background: str, size: str, seed: int) -> dict:
    """scene_noise of the imported code at its default preset, every mode it has, with
    per-sensor seconds (bench_noise_budget.kind_timed)."""
    import drjit as dr
    from bench_noise_budget import kind_timed

    import hsuav.generator
    from hsuav.generator import mitsuba_setup
    from hsuav.generator.frame_render import scene_noise
    from hsuav.generator.render import RenderQuality

    mi = mitsuba_setup.load()
    dr.set_thread_count(1)
    w, h = (int(v) for v in size.split("x"))
    res = kind_timed(scene_noise)(mi, background, RenderQuality.preset("default"), w, h, seed=seed)
    keep = ("bands_median", "bands_p95", "pan_median", "pan_p95", "frame_s", "window_area",
            "clean_background_s", "cube_s", "pan_s", "clean_cube_s", "clean_pan_s")  # fmt: skip
    out = {m: {k: r[k] for k in keep if k in r} for m, r in res.items()}
    return {"code": str(Path(hsuav.generator.__file__).resolve().parent), "modes": out}


def run(site: Path, *args: str) -> dict:
    env = {**os.environ, "PYTHONPATH": str(site), "OMP_NUM_THREADS": "1"}
    with tempfile.TemporaryDirectory() as cwd:  # not a source tree: no stray hsuav on the path
        cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", *args]
        done = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True)
    if done.returncode:
        raise SystemExit(f"{site}: worker {args} failed\n{done.stderr[-2000:]}")
    got = json.loads(done.stdout.strip().splitlines()[-1])
    if "code" in got and not got["code"].startswith(str(site.resolve())):
        raise SystemExit(f"{site}: hsuav.generator imported from {got['code']}")
    return got


def main() -> None:
    if len(sys.argv) >= 2 and sys.argv[1] == "--worker":
        args = sys.argv[2:]
        out = share_worker() if args[0] == "share" else noise_worker(args[0], args[1], int(args[2]))
        print(json.dumps(out))
        return
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--code", action="append", required=True, help="LABEL=SITE (2 or more)")
    ap.add_argument("--size", default="96x51")
    ap.add_argument("--backgrounds", default="building,tile,glass,sky,wood")
    ap.add_argument("--budget", type=float, default=0.3)
    ap.add_argument("--seeds", type=int, default=1, help="sequences per background and code")
    args = ap.parse_args()
    from bench_noise_budget import frame_cost, mix_cost

    codes = [(c.split("=", 1)[0], Path(c.split("=", 1)[1])) for c in args.code]
    if len(codes) < 2 or any(not s.is_dir() for _, s in codes):
        raise SystemExit("--code LABEL=SITE: two or more existing install folders")
    shares = {}
    for label, site in codes:
        shares[label] = run(site, "share")
        sh = shares[label]
        print(f"{label}: paper.yaml frames "
              + ", ".join(f"{m} {v:.1%}" for m, v in sh["weights"].items())
              + f"; clean-background frame areas per frame {sh['areas_per_frame']:.4f} "
              f"(rule: {sh['rule']})", flush=True)  # fmt: skip
    print(f"\n{args.size}, default preset, budget p95 <= {args.budget}; worst p95 = max of the "
          "bands' and the pan's; s/frame per mode (clean background amortised)")  # fmt: skip
    print(f"{'background':<10}{'code':<6}{'seed':>5}  modes (worst p95 / s per frame)")
    rows: dict[tuple[str, str], list[tuple[float, float]]] = {}
    bgs = args.backgrounds.split(",")
    for i, bg in enumerate(bgs):
        order = codes if i % 2 == 0 else codes[::-1]  # ABBA: load spikes land on both codes
        for seed in range(1, args.seeds + 1):
            for label, site in order:
                got = run(site, bg, args.size, str(seed))["modes"]
                sh = shares[label]
                as_is = mix_cost(got, sh["weights"], sh["areas_per_frame"])
                at = mix_cost(got, sh["weights"], sh["areas_per_frame"], args.budget)
                rows.setdefault((bg, label), []).append((as_is, at))
                desc = "  ".join(
                    f"{m} {max(r['bands_p95'], r['pan_p95']):.2f}/"
                    f"{frame_cost(r, sh['areas_per_frame']):.2f}"
                    for m, r in got.items()
                )
                print(f"{bg:<10}{label:<6}{seed:>5}  {desc}", flush=True)
    first = codes[0][0]
    print(
        f"\npaper mix s/frame, as rendered and at the budget; x {first}: at-budget over {first}'s"
    )
    print(f"{'background':<10}{'code':<6}{'as rendered':>12}{'at budget':>11}{'x ' + first:>10}")
    for bg in bgs:
        ref = sum(a for _, a in rows[(bg, first)]) / len(rows[(bg, first)])
        for label, _ in codes:
            r = rows[(bg, label)]
            as_is, at = (sum(v[j] for v in r) / len(r) for j in (0, 1))
            print(f"{bg:<10}{label:<6}{as_is:>12.2f}{at:>11.2f}{at / ref:>10.2f}")


if __name__ == "__main__":
    os.environ.setdefault("PYTHONUNBUFFERED", "1")
    main()
