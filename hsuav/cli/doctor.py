"""Machine and camera self-tests: `hsuav doctor`, `hsuav sensor check`."""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

import typer
from rich.table import Table

from hsuav.cli.common import app, console, fail, parse_size, sensor_app


@app.command()
def doctor() -> None:
    """Check this machine: Python, Mitsuba/Dr.Jit, LLVM, usable variants, onnxruntime, disk."""
    import platform

    from hsuav import llvm
    from hsuav.generator import mitsuba_setup

    ok = True
    table = Table(title="hsuav doctor", show_header=True)
    table.add_column("check")
    table.add_column("value")
    table.add_row("python", f"{platform.python_version()} ({sys.executable})")
    for mod in ("mitsuba", "drjit", "numpy", "zarr", "cv2"):
        try:
            m = __import__(mod)
            table.add_row(mod, getattr(m, "__version__", "?"))
        except Exception as exc:  # report, don't crash: this command diagnoses
            ok = ok and mod not in ("mitsuba", "drjit")
            table.add_row(mod, f"[red]not importable: {exc}[/]")
    try:
        lib = llvm.find()
        table.add_row("libLLVM", f"{lib.path} (LLVM {lib.major})")
    except llvm.LLVMNotFoundError as exc:
        table.add_row("libLLVM", f"[red]{exc}[/]")
    variants = mitsuba_setup.usable_variants()
    for name, status in variants.items():
        table.add_row(
            f"variant {name}", "[green]ok[/]" if status == "ok" else f"[yellow]{status}[/]"
        )
    if not any(v == "ok" for v in variants.values()):
        ok = False
    try:
        import onnxruntime as ort

        table.add_row(
            "onnxruntime", f"{ort.__version__}: {', '.join(ort.get_available_providers())}"
        )
    except ImportError:
        table.add_row(
            "onnxruntime", "not installed (needed by the detector: pip install -e .\\[train])"
        )
    free = shutil.disk_usage(Path.cwd()).free / 2**30
    table.add_row("free disk", f"{free:.1f} GiB in {Path.cwd()}")
    console.print(table)
    if not ok:
        fail("rendering cannot work on this machine (see the rows above). " + llvm.FIX_HINT)
    console.print("[green]rendering works[/]")


@sensor_app.command("check")
def sensor_check(
    size: str = typer.Option("409x217", help="band-grid size WxH"),
    quality: str = typer.Option(
        None, help="render quality preset (flat field: legacy = ldsampler 256; --scene: default)"
    ),
    scene: str = typer.Option(
        None, "--scene", help="a background: render noise of a lit frame against sensor noise"
    ),
    as_json: bool = typer.Option(False, "--json", help="print JSON only"),
) -> None:
    """Flat field through the camera (per-band bias and render CV, photon-transfer fit), or
    with --scene the Monte Carlo noise of a lit frame / the sensor's noise, per band and pan."""
    from hsuav.generator.camera import self_test as sc
    from hsuav.generator.render import RenderQuality

    w, h = parse_size(size)
    q = RenderQuality.preset(quality or ("default" if scene else "legacy"))
    if scene is not None:
        _scene_check(scene, q, w, h, as_json)
        return
    result = sc.run(w, h, q)
    if as_json:
        print(json.dumps(result.to_dict(), indent=2))
        return
    table = Table(
        title=f"flat field {w}x{h}, {result.sampler} {result.spp} spp "
        f"({result.render_seconds:.2f} s render)"
    )
    for col in (
        "band nm",
        "analytic DN",
        "rendered DN",
        "bias %",
        "render CV %",
        "render sd DN",
        "sensor sd DN",
    ):
        table.add_column(col, justify="right")
    for b in result.bands:
        table.add_row(
            f"{b.wavelength_nm:.1f}",
            f"{b.analytic_dn:.2f}",
            f"{b.rendered_dn:.2f}",
            f"{b.bias_pct:+.3f}",
            f"{b.render_cv_pct:.2f}",
            f"{b.render_std_dn:.2f}",
            f"{b.sensor_std_dn:.2f}",
        )
    console.print(table)
    console.print(
        f"mosaic positions: bias max {result.position_bias_pct_max:.3f} %, render CV "
        f"median {result.position_cv_pct_median:.2f} % / max {result.position_cv_pct_max:.2f} %"
    )
    console.print(
        f"virtual bands: bias max {result.bias_pct_max:.3f} %, render CV median "
        f"{result.virtual_cv_pct_median:.2f} % / max {result.virtual_cv_pct_max:.2f} %; "
        f"pan render CV {result.pan_cv_pct:.2f} %"
    )
    console.print(
        f"photon transfer ({result.ptc_levels} levels): gain {result.gain_dn_per_e:.4f} DN/e- "
        f"(configured {result.gain_configured:.4f}), read noise {result.read_noise_e:.2f} e- "
        f"(configured {result.read_noise_configured:.2f})"
    )


def _scene_check(background: str, q, w: int, h: int, as_json: bool) -> None:
    from hsuav.generator import mitsuba_setup
    from hsuav.generator.frame_render import scene_noise
    from hsuav.generator.specs import BACKGROUNDS

    if background not in BACKGROUNDS:
        fail(f"--scene: unknown background '{background}' (choose {', '.join(BACKGROUNDS)})")
    res = scene_noise(mitsuba_setup.load(), background, q, w, h)
    if as_json:
        print(json.dumps({"background": background, "quality": q.model_dump(), **res}, indent=2))
        return
    from hsuav.generator.camera.spectral_camera import SpectralCamera

    wl = SpectralCamera().virtual_wavelengths_nm
    table = Table(
        title=f"{background} {w}x{h}, quality '{q.name}': MC std / sensor std "
        f"(two seeds, through the correction matrix)"
    )
    table.add_column("band nm", justify="right")
    for mode in res:
        table.add_column(f"{mode} median", justify="right")
        table.add_column(f"{mode} p95", justify="right")
    rows = [(f"{v:.1f}", i) for i, v in enumerate(wl)]
    for label, i in rows:
        cells = []
        for r in res.values():
            cells += [f"{r['band_median'][i]:.3f}", f"{r['band_p95'][i]:.3f}"]
        table.add_row(label, *cells)
    summary = [("bands (median of medians / worst p95)", "bands_median", "bands_p95")]
    summary.append(("pan", "pan_median", "pan_p95"))
    for label, a, b in summary:
        cells = []
        for r in res.values():
            cells += [f"{r[a]:.3f}", f"{r[b]:.3f}"]
        table.add_row(label, *cells)
    console.print(table)
    for mode, r in res.items():
        worst = max(r["bands_p95"], r["pan_p95"])
        budget = q.budget_p95
        verdict = (
            ""
            if budget is None
            else (" within" if worst <= budget else " OVER") + (f" the budget {budget}")
        )
        extra = (
            f", clean background {r['clean_background_s']:.1f} s once per pose"
            if "clean_background_s" in r
            else ""
        )
        if r.get("clean_renders"):
            extra += (
                " (renders per half: "
                + ", ".join(f"{kind} {n}" for kind, n in r["clean_renders"].items())
                + ")"
            )
        console.print(
            f"{mode}: worst p95 {worst:.3f}{verdict}; {r['frame_s']:.2f} s per frame{extra}"
        )
