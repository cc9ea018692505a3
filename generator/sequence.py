"""Render one planned sequence (a World) frame by frame into the dataset contract.

Objects move between frames through `mi.traverse(scene)` + `params.update()` (1-2 ms), never by
reloading the scene (~1.7 s; DESIGN.md). A motion-blurred frame averages `subframes` renders at
times spread over its exposure, each with the count RenderQuality.subframe_spp gives (spp /
subframes with the independent sampler; never below the stratified sampler's floor); its visible
box is the box of the union of the sub-frame masks, its amodal box the union of the sub-frame
projections, and MB is set when that streak is longer than 1 px.

Pipelining: frame k's sensor model, ground truth and write run on one worker thread while frame
k+1 renders (numpy and zarr release the GIL; Mitsuba leaves the cores partly idle between
kernels); a single worker keeps frames, and so the noise stream, in order.

Exposure: the auto-exposure loop (hsuav.generator.camera.exposure) meters a preview of the
first frame (its cube film rendered at the configured exposure, same seed, at a quarter of the
samples: PREVIEW_DIVISOR) before anything is recorded, and, in ``frame`` mode, each rendered
frame for the next one, before the next one renders: every frame is rendered knowing the
exposure it is recorded with, which sets how its rotor discs and strobes look
(World.set_exposure; hsuav.generator.uav). Each frame's exposure
and the fraction of its raw mosaic values that clipped go to meta.json `exposure`.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hsuav.boxes import Box
from hsuav.dataset import ArraySpec, SequenceWriter
from hsuav.generator.camera.exposure import AutoExposure, saturated_fraction
from hsuav.generator.camera.recording import CameraRecorder
from hsuav.generator.frame_render import measure_noise, noise_record, render_frame
from hsuav.generator.frame_truth import frame_row
from hsuav.generator.render import largest_honoured
from hsuav.generator.specs import OutputSpec


@dataclass
class FrameTiming:
    render_s: float = 0.0
    sensor_s: float = 0.0
    write_s: float = 0.0
    wall_s: float = 0.0
    frames: int = 0

    def per_frame(self) -> dict[str, float]:
        """Seconds per frame; render/sensor/write overlap, so wall_s <= their sum."""
        n = max(self.frames, 1)
        return {
            "render_s": self.render_s / n,
            "sensor_s": self.sensor_s / n,
            "write_s": self.write_s / n,
            "wall_s": self.wall_s / n,
        }


def _union_box(boxes: list[Box | None]) -> Box | None:
    bs = [b for b in boxes if b is not None]
    if not bs:
        return None
    return Box.from_corners(
        min(b.x for b in bs),
        min(b.y for b in bs),
        max(b.x + b.w for b in bs),
        max(b.y + b.h for b in bs),
    )


def _union_silhouette(world, k: int, times: list[float]) -> int:
    """Pixels covered by the target over frame k's exposure (union of sub-frame silhouettes,
    of the target as ground truth counts it: World.truth_mesh)."""
    masks = []
    for t in times:
        v, f = world.truth_mesh(t, k)
        masks.append(world.projector(t).silhouette_mask(v, f))
    if len(masks) == 1:
        return int(masks[0][0].sum())
    x0 = min(m[1] for m in masks)
    y0 = min(m[2] for m in masks)
    x1 = max(m[1] + m[0].shape[1] for m in masks)
    y1 = max(m[2] + m[0].shape[0] for m in masks)
    canvas = np.zeros((y1 - y0, x1 - x0), dtype=bool)
    for m, mx, my in masks:
        canvas[my - y0 : my - y0 + m.shape[0], mx - x0 : mx - x0 + m.shape[1]] |= m
    return int(canvas.sum())


PREVIEW_DIVISOR = 4
"""The auto-exposure preview of frame 0 renders the cube at 1 / PREVIEW_DIVISOR of each pass's
count, always as a plain render (no clean background): the meter bins the film 2x2 and
median-filters it 3x3 (hsuav.generator.camera.exposure), so it tolerates the extra noise."""


def _preview_count(sampler: str, n: int) -> int:
    """The largest count <= n / PREVIEW_DIVISOR that `sampler` honours (n itself if none)."""
    return largest_honoured(sampler, n // PREVIEW_DIVISOR) or n


def preview_cube(world, times: list[float], seed: int) -> np.ndarray:
    """Frame 0's cube film at the preview's sample counts (PREVIEW_DIVISOR), same seed."""
    r = world.renderer
    q = r.quality
    fewer = {
        f: _preview_count(q.sampler, getattr(q, f)) if getattr(q, f) else 0
        for f in ("cube_sun_spp", "cube_sky_spp")
    }
    r.quality = q.model_copy(update=fewer)
    try:
        return render_frame(world, 0, times, seed, ("cube",), 0, still=False)["cube"][0]
    finally:
        r.quality = q


def clean_background_record(world) -> list[dict]:
    """meta.json's account of the clean backgrounds: per still pose (in order of its first
    frame), the frames it serves, its window in frame areas and, per sensor, the renders per
    half it took and its own measured percentile (StaticBackground.clean_renders)."""
    cfg = world.cam.config
    static = world.static
    out = []
    for key in dict.fromkeys(world.still_keys.values()):
        out.append({
            "frames": sum(v == key for v in world.still_keys.values()),
            "window_area": round(static.window(key).area(cfg.width, cfg.height), 4),
            **static.records.get(key, {}),
        })  # fmt: skip
    return out


def render_world(
    root: Path,
    world,
    meta: dict,
    outputs: OutputSpec,
    progress: Callable[[int, int], None] | None = None,
) -> FrameTiming:
    """Render all frames of `world` and commit the sequence atomically."""
    r = world.renderer
    cam = world.cam
    cfg = cam.config
    pipeline = CameraRecorder(cam)
    seed = world.plan.seed
    arrays = {
        "cube": ArraySpec((cfg.height, cfg.width, 25), "uint16"),
        "pan": ArraySpec(cam.pan_shape, "uint16"),
    }
    if outputs.raw:
        arrays["raw"] = ArraySpec(pipeline.mosaic_shape, "uint16")
    if outputs.clean:
        arrays["clean"] = ArraySpec((cfg.height, cfg.width, 25), "float32")
    if outputs.mask:
        arrays["mask"] = ArraySpec((cfg.height, cfg.width), "uint8")
    if outputs.hires:
        arrays["hires"] = ArraySpec((*cam.pan_shape, 25), "float32")
    meta = {
        **pipeline.meta(),
        **meta,
        "seed": seed,
        "render": {"quality": r.quality.model_dump()},
        "world": world.describe(),
    }
    timing = FrameTiming()
    elec = pipeline.electronics
    ae = AutoExposure(
        mode=world.spec.camera.exposure_mode,
        max_exposure_s=cfg.exposure_s,
        saturation_dn=elec.saturation_dn,
        conversion_gain=cfg.noise.conversion_gain_dn_per_e,
        fps=world.fps,
    )
    e_per_s = np.float32(cam.electrons_per_unit(1.0))  # film value -> electrons per second

    def exposure_gain(k: int) -> tuple[float, float]:
        """Frame k's exposure (s) and its signal relative to the configured exposure."""
        x = ae.exposure(world.signal_gain(k))
        return x, x / cfg.exposure_s

    rng = np.random.default_rng([seed, 0x5E9])
    state: dict = {"prev_centre": None, "first_area": None}
    n = world.n_frames
    kinds = ("cube", "pan", "hires") if outputs.hires else ("cube", "pan")
    measured: dict[str, dict] = {}  # render noise per mode ('still', 'moving'), first frame
    noise = {"sum": np.zeros((25, 25)), "n": 0}

    def finish_frame(
        k: int, exposure: tuple[float, float], cube_film, pan_film, hires_film, mask, amodal,
        silhouette, range_m, flags,
    ) -> None:  # fmt: skip
        t1 = time.perf_counter()
        exposure_s, gain = exposure
        frame = pipeline.record(cube_film, pan_film, rng, with_clean=outputs.clean, gain=gain)
        ae.record(exposure_s, saturated_fraction(frame.raw, elec.raw_clip_dn))
        row = frame_row(
            k,
            mask,
            amodal,
            silhouette,
            range_m,
            state["prev_centre"],
            state["first_area"],
            events=flags,
        )
        if frame.clean is not None:
            # the sensor's noise covariance across virtual bands (DN^2), as a camera noise
            # calibration measures it: noisy minus noise-free, pooled over the sequence
            d = (frame.virtual_dn - frame.clean).reshape(-1, 25).astype(np.float64)
            noise["sum"] += d.T @ d
            noise["n"] += d.shape[0]
        if amodal is not None:
            state["prev_centre"] = (amodal.cx, amodal.cy)
            state["first_area"] = state["first_area"] or amodal.area
        t2 = time.perf_counter()
        out = {"cube": frame.cube, "pan": frame.pan}
        if outputs.raw:
            out["raw"] = frame.raw
        if outputs.clean:
            out["clean"] = frame.clean
        if outputs.mask:
            out["mask"] = mask.astype(np.uint8)
        if outputs.hires:
            out["hires"] = pipeline.hires(hires_film, gain)
        writer.write_frame(k, row, **out)
        timing.sensor_s += t2 - t1
        timing.write_s += time.perf_counter() - t2
        timing.frames += 1
        if progress:
            progress(k + 1, n)

    wall0 = time.perf_counter()
    with (
        SequenceWriter(root, world.plan.id, meta, n, arrays) as writer,
        ThreadPoolExecutor(max_workers=1, thread_name_prefix="hsuav-sensor") as pool,
    ):
        pending: Future | None = None
        for k in range(n):
            t0 = time.perf_counter()
            times = world.subframe_times(k)
            m = len(times)
            mode = "still" if k in world.still_keys else "moving"
            masks, boxes, dboxes = [], [], []

            def truth(t: float, k=k, masks=masks, boxes=boxes, dboxes=dboxes) -> None:
                masks.append(world.truth_mask(t, k))
                boxes.append(world.truth_box(t, k))
                dboxes.append(world.distractor_boxes(t, k))

            if k == 0 and ae.mode != "fixed":
                # the AE settles on a preview of frame 0 (cube only) at the configured exposure
                ae.start(preview_cube(world, times, seed) * e_per_s)
            if k > 0 or ae.mode != "fixed":
                # rotor discs and strobes look as the exposure the camera uses lets them look
                world.set_exposure(k, exposure_gain(k)[0])
            films = render_frame(world, k, times, seed, kinds, 0, truth)
            if k == 0 and ae.mode == "fixed":
                ae.start(films["cube"][0] * e_per_s)
            exposure_k = exposure_gain(k)
            # frame k's meter sets frame k+1's exposure (frame mode) before frame k+1 renders
            ae.update(films["cube"][0] * e_per_s, exposure_k[0])
            if mode not in measured:
                measured[mode] = measure_noise(
                    world, k, times, seed, kinds, films, gain=exposure_k[1]
                )
            cube, pan, hires = (
                films[x][0] if x in films else None for x in ("cube", "pan", "hires")
            )
            mask = np.logical_or.reduce(masks)
            amodal = _union_box(boxes)
            silhouette = _union_silhouette(world, k, times)
            t_mid = world.frame_time(k)
            range_m = float(
                np.linalg.norm(world.target.traj.position(t_mid) - world.pointing.cam_pos)
            )
            mid = m // 2
            flags = world.event_flags(k, boxes[mid], dboxes[mid])
            streak = 0.0
            if m > 1 and boxes[0] is not None and boxes[-1] is not None:
                streak = float(np.hypot(boxes[-1].cx - boxes[0].cx, boxes[-1].cy - boxes[0].cy))
            flags["MB"] = streak > 1.0
            timing.render_s += time.perf_counter() - t0
            if pending is not None:
                pending.result()  # at most one frame in flight: bounded memory, errors surface
            pending = pool.submit(
                finish_frame, k, exposure_k, cube, pan, hires, mask, amodal, silhouette,
                range_m, flags,
            )  # fmt: skip
        if pending is not None:
            pending.result()
        counts = {
            md: sum((k in world.still_keys) == (md == "still") for k in range(n)) for md in measured
        }
        record = noise_record(r.quality, measured, counts)
        mc_cov = record.pop("mc_cov_dn2")
        writer.meta["render"].update(record)
        if world.static is not None:
            writer.meta["render"]["clean_background"] = clean_background_record(world)
        writer.meta["exposure"] = ae.meta() | {
            "preview_spp_divisor": PREVIEW_DIVISOR if ae.mode != "fixed" else None
        }
        if noise["n"]:
            # sensor noise (noisy minus noise-free, pooled over the sequence) plus the
            # rendering noise that remains in every frame (measured, frame-weighted)
            cov = noise["sum"] / noise["n"] + mc_cov
            writer.meta["cube"] = {
                **writer.meta["cube"],
                "noise_cov_dn2": cov.tolist(),  # full precision: rounding breaks PSD
                "noise_cov_includes": "sensor temporal noise + rendering (MC) noise",
            }
    timing.wall_s = time.perf_counter() - wall0
    return timing
