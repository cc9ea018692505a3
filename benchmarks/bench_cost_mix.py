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

The paper mix weights the code's modes by its own share of control-variate frames in
datasets/paper.yaml: counted on its ScenePlans (frames in still_keys) where the code has them,
else by the rule of the code before plan.py (frames of jitter or tracking sequences and of pan
windows render plain). At the budget, a mode whose p95 is over it is priced at s x (p95 /
budget)^2 (MC variance ~ 1 / samples; fixed per-frame work does not scale, which flatters the
noisier code slightly), one under it as it is. Printed per background and code: the mix as
rendered, the mix at the budget, and each code's at-budget figure over the first code's.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

CV_MODES = ("still", "shifted")
MIN_STILL = 8  # frames a pose must hold for its clean background (every code so far)


def share_worker() -> dict:
    """Control-variate share, frames and clean-background frame areas per frame of
    datasets/paper.yaml under the imported code (module docstring)."""
    from hsuav.generator.planner import plan_dataset
    from hsuav.generator.specs import load_background, load_dataset

    spec = load_dataset("datasets/paper.yaml")
    plans = plan_dataset(spec)
    cv = total = 0
    areas = 0.0
    frame = spec.camera.width * spec.camera.height
    import hsuav.generator

    home = Path(hsuav.generator.__file__).resolve().parent
    try:  # an editable install's finder may supply a module the code under test lacks
        from hsuav.generator import plan

        ScenePlan = plan.ScenePlan if Path(plan.__file__).resolve().parent == home else None
    except ImportError:
        ScenePlan = None
    bgs: dict = {}
    for p in plans:
        total += p.frames
        if ScenePlan is None:
            types = {e.type for e in p.events}
            moving = [bool(types & {"camera_jitter", "camera_track"})] * p.frames
            for e in p.events:
                if e.type == "camera_pan":
                    moving[e.start : e.end + 1] = [True] * (e.end + 1 - e.start)
            runs, n = [], 0  # still runs: one pose each, the frame's own window
            for m in moving + [True]:
                if m:
                    runs, n = runs + [n] if n else runs, 0
                else:
                    n += 1
            cv += sum(r for r in runs if r >= MIN_STILL)
            areas += sum(1 for r in runs if r >= MIN_STILL)
        else:
            bg = bgs.setdefault(p.background, load_background(f"backgrounds/{p.background}.yaml"))
            sp = ScenePlan(p, spec, bg)
            cv += len(sp.still_keys)
            wins = sp.shift_windows().values() if hasattr(sp, "shift_windows") else []
            areas += sum((x1 - x0) * (y1 - y0) / frame for x0, y0, x1, y1 in wins)
    return {
        "share": cv / total,
        "frames": total,
        "areas_per_frame": areas / total,
        "rule": "plan" if ScenePlan else "events",
    }


def noise_worker(background: str, size: str, seed: int) -> dict:
    """scene_noise of the imported code at its default preset, every mode it has."""
    import drjit as dr

    import hsuav.generator
    from hsuav.generator import mitsuba_setup
    from hsuav.generator.frame_render import scene_noise
    from hsuav.generator.render import RenderQuality

    mi = mitsuba_setup.load()
    dr.set_thread_count(1)
    w, h = (int(v) for v in size.split("x"))
    res = scene_noise(mi, background, RenderQuality.preset("default"), w, h, seed=seed)
    keep = ("bands_median", "bands_p95", "pan_median", "pan_p95", "frame_s", "clean_background_s",
            "window_area")  # fmt: skip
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


def per_frame(r: dict, areas_per_frame: float) -> float:
    """Seconds of one frame of mode result `r`, its clean background amortised per frame area
    over the paper mix's clean-background frame areas per frame."""
    clean = r.get("clean_background_s", 0.0) / r.get("window_area", 1.0)
    return r["frame_s"] + clean * areas_per_frame


def mix(modes: dict, shares: dict, budget: float | None) -> float:
    """Paper-mix s/frame; with `budget`, modes over it priced at (p95 / budget)^2."""
    share, areas = shares["share"], shares["areas_per_frame"]

    def cost(names: tuple[str, ...]) -> float | None:
        rs = [modes[m] for m in names if m in modes]
        if not rs:
            return None
        s = sum(per_frame(r, areas) for r in rs) / len(rs)
        p95 = max(max(r["bands_p95"], r["pan_p95"]) for r in rs)
        return s * max(1.0, (p95 / budget) ** 2) if budget else s

    cv, mov = cost(CV_MODES), cost(("moving",))
    if cv is None or share >= 1.0:
        return mov if cv is None else cv
    return share * cv + (1 - share) * mov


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
    codes = [(c.split("=", 1)[0], Path(c.split("=", 1)[1])) for c in args.code]
    if len(codes) < 2 or any(not s.is_dir() for _, s in codes):
        raise SystemExit("--code LABEL=SITE: two or more existing install folders")
    shares = {}
    for label, site in codes:
        shares[label] = run(site, "share")
        sh = shares[label]
        print(f"{label}: control-variate share of paper.yaml frames {sh['share']:.1%}, "
              f"clean-background frame areas per frame {sh['areas_per_frame']:.4f} "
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
                as_is = mix(got, shares[label], None)
                at = mix(got, shares[label], args.budget)
                rows.setdefault((bg, label), []).append((as_is, at))
                desc = "  ".join(
                    f"{m} {max(r['bands_p95'], r['pan_p95']):.2f}/"
                    f"{per_frame(r, shares[label]['areas_per_frame']):.2f}"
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
