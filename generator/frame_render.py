"""One frame's films from a World: plain or through the still-background control variate,
and the measurement of the rendering noise that remains (meta.json, `hsuav sensor check
--scene`, benchmarks/bench_noise_budget.py).

Seeds: frame k, sub-frame j of a sequence with seed S renders with s = S * 1000003 + 4096 k +
4 j (uint32, multiple of 4): cube s, pan s + 1, hires s + 3; the independent second draw of
the noise measurement adds 2^30, the noise check's box-steering draw 2^31. Light passes render
with s itself (RenderQuality.pass_seeds "common") or derive their own (render.pass_seed); a
mover box i adds 0x2545F491 (i + 1) to its sensor's s (StaticBackground.render).
"""

from __future__ import annotations

import numpy as np

from hsuav.generator.camera import render_noise
from hsuav.generator.plan import MIN_STILL
from hsuav.generator.static_background import pose_key


def render_frame(
    world,
    k: int,
    times: list[float],
    seed: int,
    kinds,
    draw: int,
    on_subframe=None,
    still: bool | None = None,
    steer: bool | None = None,
) -> dict:
    """{kind: (film, clean-background half difference or None)} of frame k, averaged over
    its sub-frames. `draw` 0 is the recorded estimate, 1 an independent one (noise check);
    `steer`: whether this draw's touched pixels choose later frames' mover tiles
    (mover_window; default: draw 0 does).
    on_subframe(t) runs after the world has moved to each sub-frame time (ground truth).
    `still` forces the mode (False: plain even on a still pose; True: the control variate at
    frame k's pose); None: the world's choice (World.still_keys)."""
    r = world.renderer
    m = len(times)
    key = world.still_keys.get(k)
    if still is False:
        key = None
    elif still and key is None:
        key = pose_key(*world.pointing.look_at(times[0]))
    out: dict[str, list] = {}
    movers = None
    if key is not None and r.quality.mover_boxes:
        movers = world.static.mover_window(key)
    touched = []  # (cube pixels the movers touched, shift) per sub-frame
    for j, t in enumerate(times):
        world.apply(t, k)
        if on_subframe is not None:
            on_subframe(t)
        # seeds differ per frame, sub-frame, sequence and draw: MC noise is not frozen
        s = (seed * 1000003 + 4096 * k + 4 * j + 0x40000000 * draw) & 0xFFFFFFFC
        shift = world.pointing.image_shift(t)
        # chosen before this draw: an earlier frame's touched pixels and the target's ground
        # truth box (mover_window: the choice must not depend on this draw's noise)
        boxes = movers.tiles(k, shift, [world.truth_box(t, k)]) if movers is not None else None
        for i, kind in enumerate(kinds):
            si = (s + (0, 1, 3)[i]) & 0xFFFFFFFF  # cube s, pan s + 1, hires s + 3
            if key is None:
                film, diff = r.render(kind, si, m), None
            else:
                film, diff, hit = world.static.render(
                    kind, si, key, m, clean_seed=seed, shift=shift, boxes=boxes
                )
                if kind == "cube":
                    touched.append((hit, shift))
            if kind == "pan":
                film = film[..., 0]
                diff = diff[..., 0] if diff is not None else None
            acc = out.setdefault(kind, [None, None])
            acc[0] = film if acc[0] is None else acc[0] + film
            if diff is not None:  # sub-frames at different shifts see different clean blocks
                acc[1] = diff if acc[1] is None else acc[1] + diff
    if movers is not None and (draw == 0 if steer is None else steer):
        movers.update(k, touched)
    inv = np.float32(1.0 / m)
    return {k: (v[0] * inv, None if v[1] is None else v[1] * inv) for k, v in out.items()}


def measure_noise(
    world,
    k: int,
    times: list[float],
    seed: int,
    kinds,
    films: dict,
    still: bool | None = None,
    other: dict | None = None,
    gain: float | None = None,
) -> dict:
    """Render noise of frame k: a second, independent estimate against the recorded one
    (`films`, from render_frame with the same `still`), plus the clean background's own
    noise (hsuav.generator.camera.render_noise). `gain`: the frame's signal relative to the
    configured exposure (default world.signal_gain(k); auto-exposure passes its own)."""
    if other is None:
        other = render_frame(world, k, times, seed, kinds, 1, still=still)
    gain = world.signal_gain(k) if gain is None else gain

    def parts(kind):
        a, d_hi = films[kind]
        diffs = [a - other[kind][0]]
        if d_hi is not None:
            diffs.append(d_hi * np.float32(np.sqrt(2.0)))  # var(D) = 2 var(B_hi)
        return (a + other[kind][0]) / 2, diffs

    cube_mean, cube_d = parts("cube")
    pan_mean, pan_d = parts("pan")
    res = {
        "frame": k,
        **render_noise.ratio_of_differences(
            world.cam, cube_mean, cube_d, pan_mean, pan_d, gain
        ).to_dict(),
    }
    if "hires" in films:
        hm, hd = parts("hires")
        h = render_noise.ratio_of_differences(world.cam, hm, hd, None, [], gain)
        res["hires"] = {"bands_median": h.bands_median, "bands_p95": h.bands_p95}
    return res


def noise_record(quality, measured: dict[str, dict], counts: dict[str, int]) -> dict:
    """meta.json's account of the rendering noise: per camera mode (still: clean background
    control variate; moving: plain) the measured MC std / sensor std and its frame count, the
    worst 95th percentile against the preset's budget, and the frame-weighted MC covariance."""
    total = max(sum(counts.values()), 1)
    cov = sum(np.asarray(v["mc_cov_dn2"]) * counts[m] / total for m, v in measured.items())
    modes = {
        m: {kk: vv for kk, vv in v.items() if kk != "mc_cov_dn2"} | {"frames": counts[m]}
        for m, v in measured.items()
    }
    worst = max(max(v["bands_p95"], v["pan_p95"]) for v in measured.values())
    return {
        "noise": modes,
        "mc_over_sensor_p95": worst,
        "budget_p95": quality.budget_p95,
        "within_budget": None if quality.budget_p95 is None else bool(worst <= quality.budget_p95),
        "mc_cov_dn2": np.asarray(cov),
        "clean_and_hires": "noise-free sensor chain on the rendered films: they carry the "
        "rendering noise above (noise.*: bands_*, hires)",
    }


SHIFTED_EVENTS = (
    {"type": "camera_pan", "start": 0, "end": 7, "params": {"yaw_fov": 0.3, "pitch_fov": 0.1}},
    {"type": "camera_jitter", "start": 0, "end": 7},
)
"""The 'shifted' noise check's camera: a pan by 0.3 x 0.1 fields of view over the MIN_STILL
frames with tripod shake (the planner draws pans of 0.2-0.5 x up to 0.15 fields of view)."""


def noise_world(
    mi,
    background: str,
    quality,
    width: int = 409,
    height: int = 217,
    seed: int = 7,
    events: tuple[dict, ...] = (),
):
    """The World of the noise checks: one MIN_STILL-frame sequence of a packaged background
    spec at width x height (focal lengths scaled so the field of view is the full-size one),
    `events` only (default none), a quadcopter in view (planner.shown: a seed whose scene hides
    it, as seed 7 does at 40x22 on tile, is replaced by the next seed that shows it)."""
    from hsuav.generator.planner import shown
    from hsuav.generator.specs import (
        CameraSpec,
        DatasetSpec,
        Event,
        SequencePlan,
        load_background,
    )
    from hsuav.generator.world import World

    spec = DatasetSpec(
        name="noise-check",
        sequences=[],
        camera=CameraSpec(
            width=width,
            height=height,
            focal_length_mm=(75.0 * width / 409, 150.0 * width / 409),
        ),
        backgrounds={background: {"frames": {"test": MIN_STILL}, "sequence_frames": MIN_STILL}},
    )
    plan = SequencePlan(
        id=f"noise_{background}", background=background, frames=MIN_STILL, seed=seed,
        uav_type="quadcopter", events=[Event(**e) for e in events],
    )  # fmt: skip
    bg_spec = load_background(f"backgrounds/{background}.yaml")
    return World(mi, shown(plan, spec, bg_spec, redraw="seed"), spec, bg_spec, quality)


def scene_noise(
    mi,
    background: str,
    quality,
    width: int = 409,
    height: int = 217,
    seed: int = 7,
    modes: tuple[str, ...] | None = None,
) -> dict[str, dict]:
    """Render noise and cost of one lit frame of `background` (noise_world) at `quality`, per
    mode: 'moving' (plain, as every frame of a preset without the control variate renders) and,
    for presets with a
    still-background control variate, 'still' (a still camera) and 'shifted' (a frame in the
    middle of a pan with tripod shake, SHIFTED_EVENTS: the control variate at an image shift,
    its clean background over the pan's whole window). Each entry: NoiseRatio.to_dict() plus
    'frame_s' (seconds per frame, kernels compiled), 'shift_px' (the frame's image shift) and
    for 'still' and 'shifted' 'clean_background_s' (the once-per-pose clean render),
    'window_area' (its window in frame areas: its cost scales with it) and 'clean_renders'
    ({sensor: renders per half}, StaticBackground.clean_renders)."""
    import time

    world = noise_world(mi, background, quality, width, height, seed)
    if modes is None:
        modes = ("moving", "still", "shifted") if world.static is not None else ("moving",)
    out: dict[str, dict] = {}
    for mode in modes:
        still = mode != "moving"
        w, k = world, 0
        if mode == "shifted":
            w = noise_world(mi, background, quality, width, height, seed, SHIFTED_EVENTS)
            k = MIN_STILL // 2
        elif mode == "still" and quality.mover_boxes:
            k = 1  # frame 0 steers its mover tiles, as a sequence's previous frame does
        times = w.subframe_times(k)
        extra = {"shift_px": list(w.pointing.image_shift(times[0]))}
        if still:
            t0 = time.perf_counter()
            w.apply(times[0], k)
            w.static.prepare(w.still_keys[k], ("cube", "pan"), seed)
            extra["clean_background_s"] = time.perf_counter() - t0
            extra["window_area"] = w.static.window(w.still_keys[k]).area(width, height)
            extra["clean_renders"] = {
                kind: rec["renders_per_half"]
                for kind, rec in w.static.records[w.still_keys[k]].items()
            }
            if quality.mover_boxes:  # the frame before it steers its tiles, as in a sequence
                before = w.subframe_times(k - 1)
                render_frame(w, k - 1, before, seed, ("cube", "pan"), 2, still=True, steer=True)
        films = render_frame(w, k, times, seed, ("cube", "pan"), 0, still=still)
        t0 = time.perf_counter()
        other = render_frame(w, k, times, seed, ("cube", "pan"), 1, still=still)
        frame_s = time.perf_counter() - t0  # the second draw: kernels already compiled
        res = measure_noise(w, k, times, seed, ("cube", "pan"), films, still, other)
        res["frame_s"] = frame_s
        out[mode] = {**res, **extra}
    return out
