"""Do not re-render a still background at full cost: a control variate per camera pose.

For a camera pose that several frames share, the background scenes (the same light passes and
shapes without the moving UAV and distractors) are rendered once with many samples
(RenderQuality.background_spp x 2 halves x a count that meets the preset's noise budget,
StaticBackground.clean_renders): B_hi. Each frame then renders
the full scene F_lo and the background scene B_lo at the frame's counts / still_divisor with
the same seed, and takes, per light pass,

    F = B_hi + (F_lo - B_lo)

E[F] = E[B_hi] + E[F_lo] - E[B_lo] = E[F_lo]: unbiased for every pixel. Same seed, sampler and
geometry make F_lo and B_lo trace identical paths until one meets a moving shape (a camera ray
hitting the UAV, a shadow ray it blocks, a glass reflection of it, a bounce off it), so pixels
whose paths never meet it have F_lo - B_lo = 0 exactly and take the clean B_hi; target, shadow
and reflection pixels keep the low-sample difference (tests/generator/test_render.py). This is
the control variate with coefficient 1 by common random numbers (Kalos & Whitlock, Monte Carlo
Methods, 2nd ed., 2008, section 4.3).

Pans and tripod shake keep the pose and shift the sensor in the image plane
(hsuav.generator.trajectory.CameraPointing.image_shift, multiples of SHIFT_QUANTUM_PX). The
clean background of a pose is therefore rendered once over the window that every shift of its
frames covers (plan.ScenePlan.shift_windows), on a grid fine enough that each shifted frame
pixel is a whole block of it (render.window_sensor: `per_px` film pixels per band-grid pixel,
with F x F sub-pixels per pixel of the sensor kind, F = 2 only when a shift is a half pixel of
that kind's grid). With box reconstruction filters a film pixel is the mean over its footprint,
so the mean of a block is an unbiased estimate of exactly the shifted pixel: B_hi(shift) and
B_lo(shift) estimate the same value and the control variate stays unbiased. The samples per
block are the samples per pixel of an unshifted clean background (background_spp / F^2 per
sub-pixel; ldsampler keeps its wavelength strata at 64 per cube sub-pixel: building 160x88,
729 nm position channel MC CV 1.0 % at 4 x 64 and at 1 x 256, RenderQuality.subframe_spp).

B_hi is rendered as two halves with different seeds, so its remaining noise is known: the half
difference D_hi = (h1 - h2) / 2 has the variance of B_hi.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from hsuav.generator.camera import render_noise
from hsuav.generator.mover_window import Box, MoverWindow
from hsuav.generator.render import (
    HONOURED,
    CameraPose,
    Lights,
    QualityError,
    SceneRenderer,
    check_count,
    window_sensor,
)

CLEAN_QUANTILE = 99.0
CLEAN_SHARE = 0.9
"""The clean background's own CLEAN_QUANTILE-th percentile of MC std / sensor std (worst band)
is aimed at CLEAN_SHARE x the preset's budget (a 95th percentile over the frame's pixels):
then at most 1 % of a frame's pixels exceed the budget through the clean background, and the
other 4 % are left to the pixels the movers touch, whose low-sample difference F_lo - B_lo is
far noisier (tile 96x51, default, session 9: the UAV and the 5 x 5 window of the noise
estimate around it were 3.5 % of the frame; a clean background aimed at 0.8 x budget at the
95th percentile left 4 % of other pixels over, and the frame at 0.32)."""

MAX_LANES = 24 * 2**20
"""Most samples one clean-background render call traces at once (pixels x spp): a full-size
409x217 frame at 256 spp is 22.7 M. Larger windows render in row tiles, each its own
window_sensor (the same image plane, so the tiles join exactly) and seed, keeping the
wavefront, and so the peak memory, of a still frame's clean render."""


@dataclass(frozen=True)
class ShiftWindow:
    """The band-grid pixel window (x0, y0)-(x1, y1) a pose's clean background covers, in the
    unshifted frame's pixel coordinates, and `step`: the grid every shift of its frames lies on
    (1.0 when all are whole pixels, else SHIFT_QUANTUM_PX)."""

    x0: float
    y0: float
    x1: float
    y1: float
    step: float = 1.0

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        return self.x0, self.y0, self.x1, self.y1

    def area(self, width: int, height: int) -> float:
        """Window area in frames of width x height."""
        return (self.x1 - self.x0) * (self.y1 - self.y0) / (width * height)

    def sub(self, scale: int) -> int:
        """Sub-pixels per axis per pixel of a sensor kind with `scale` pixels per band-grid
        pixel, such that every shift is a whole number of sub-pixels."""
        return next(n for n in (1, 2, 4, 8) if float(self.step * scale * n).is_integer())


def block_mean(img: np.ndarray, sub: int) -> np.ndarray:
    """(rows // sub, cols // sub, C) means of the sub x sub blocks of a film (H, W, C), float32
    (`img` itself when sub is 1). A window edge may sit on a half pixel: a last odd row or
    column is left out."""
    if sub <= 1:
        return img
    rows, cols = img.shape[0] // sub, img.shape[1] // sub
    block = img[: rows * sub, : cols * sub].reshape(rows, sub, cols, sub, -1)
    return block.mean(axis=(1, 3), dtype=np.float32)


def background_spp(quality, kind: str) -> int:
    """Samples per clean-background render: background_spp for the cube grid, a quarter for
    the pan (its pixels are pan_scale^2 = 4 times as many and it is one broad band)."""
    return quality.background_spp // 4 if kind == "pan" else quality.background_spp


def still_divisor(quality, kind: str, which: str) -> int:
    """The largest divisor <= quality.still_divisor (stepping by 4) at which the pass's count
    of a sharp control-variate frame is still one the sampler honours. Motion-blur sub-frames
    then follow RenderQuality.subframe_spp from that count, as plain frames do."""
    n = quality.passes(kind)[which]
    d = quality.still_divisor
    while d > 1 and not HONOURED[quality.sampler](n // d):
        d //= 4
    return max(d, 1)


def pose_key(origin, target, up) -> tuple[float, ...]:
    """Hashable camera pose (exact floats: poses repeat bit for bit on a still camera)."""
    return tuple(float(v) for v in (*origin, *target, *up))


class StaticBackground:
    """Background scenes and per-pose clean backgrounds for one full SceneRenderer."""

    def __init__(
        self,
        mi,
        full: SceneRenderer,
        pose: CameraPose,
        lights: Lights,
        shapes: dict[str, Any],
        moving: list[str],
        windows: dict[tuple, ShiftWindow] | None = None,
        exposure: dict[tuple, tuple[float, float]] | None = None,
        mover_tile: int | None = None,
    ) -> None:
        """`windows`: {pose key: the window its frames' image shifts cover}
        (ScenePlan.shift_windows); a pose without one covers the unshifted frame.
        `exposure`: {pose key: (signal gain, sun scale)}, the largest of its frames
        (ScenePlan.signal_gain, sun_factor; default (1, 1)): the budget count measures there.
        `mover_tile`: the side of the mover tiles, band-grid pixels (mover_window.tile_side)."""
        self.mi = mi
        self.full = full
        self.windows = dict(windows or {})
        self.exposure = dict(exposure or {})
        self.mover_tile = mover_tile  # mover tile side (mover_window.tile_side; None: default)
        self.records: dict[tuple, dict[str, dict]] = {}  # clean_renders' record per pose, kind
        self._sensors: dict[tuple, tuple[list[Any], int]] = {}
        static = {k: v for k, v in shapes.items() if k not in set(moving)}
        # the movers' own glowing parts (position lights) move with them: not background
        lights = replace(lights, glow={k: v for k, v in lights.glow.items() if k not in moving})
        self.background = SceneRenderer(
            mi, full.cam, pose, full.quality, lights, static, [],
            hires="hires" in full.sensor_kinds,
        )  # fmt: skip
        self._clean: dict[tuple, dict[tuple[str, str], tuple[np.ndarray, np.ndarray]]] = {}
        self._box_sensors: dict[tuple, tuple[Any, Any]] = {}
        self._movers: dict[tuple, MoverWindow] = {}
        self._at: tuple | None = None  # (pose key, shift) the background renderer is at

    def _point(self, key: tuple, shift=(0.0, 0.0)) -> None:
        at = (key, tuple(float(v) for v in shift))
        if self._at != at:
            self.background.set_camera(key[:3], key[3:6], key[6:], shift)
            self.background.commit()
            self._at = at

    def window(self, key: tuple) -> ShiftWindow:
        """The window pose `key`'s clean background covers (default: the unshifted frame)."""
        cfg = self.full.cam.config
        return self.windows.get(key, ShiftWindow(0.0, 0.0, float(cfg.width), float(cfg.height)))

    def grid(self, key: tuple, kind: str) -> tuple[int, int]:
        """(per_px, F): film pixels per band-grid pixel of pose `key`'s clean background of
        `kind`, and sub-pixels per axis per pixel of that kind (1, or 2 when some shift of the
        pose's frames is a half pixel of the kind's grid: ShiftWindow.sub)."""
        scale = 1 if kind == "cube" else self.full.cam.config.pan_scale
        sub = self.window(key).sub(scale)
        return scale * sub, sub

    def _window_sensors(self, key: tuple, kind: str) -> tuple[list[Any], int]:
        """The row tiles' window sensors of pose `key`'s clean background of `kind` (MAX_LANES
        samples per render call at most) and their samples per film pixel."""
        if (key, kind) not in self._sensors:
            per_px, sub = self.grid(key, kind)
            q = self.full.quality
            spp = background_spp(q, kind) // sub**2
            what = f"clean background of {kind} on a 1/{sub}-pixel grid"
            if spp < 1 or not HONOURED[q.sampler](spp):
                raise QualityError(
                    f"render quality '{q.name}': {what} needs background_spp / {sub**2} "
                    f"samples per sub-pixel, {spp} is not a count {q.sampler} renders exactly"
                )
            check_count(q.sampler, spp, what)
            pose = CameraPose(key[:3], key[3:6], key[6:])
            w = self.window(key)
            cols, rows = round((w.x1 - w.x0) * per_px), round((w.y1 - w.y0) * per_px)
            per_tile = max(1, MAX_LANES // (cols * spp))
            sensors = []
            for r0 in range(0, rows, per_tile):
                r1 = min(r0 + per_tile, rows)
                tile = (w.x0, w.y0 + r0 / per_px, w.x1, w.y0 + r1 / per_px)
                d = window_sensor(self.mi, self.full.cam, pose, kind, tile, per_px, q.sampler, spp)
                sensors.append(self.mi.load_dict(d))
            self._sensors[(key, kind)] = (sensors, spp)
        return self._sensors[(key, kind)]

    def _render_into(self, key, kind, seed, sums, start: int, stop: int) -> None:
        """Add renders start..stop-1 of each half and light pass of pose `key`'s clean
        background of `kind` to `sums` ({pass: [half 0 sum, half 1 sum]}). Render j of half
        h has its own seed, whatever the count it ends at: a count is a prefix of one stream."""
        sensors, spp = self._window_sensors(key, kind)
        bg = self.background  # the window sensors carry the pose: bg's camera stays put
        for which in self.full.pass_names():
            for h in range(2):
                for j in range(start, stop):
                    s = (seed * 7919 + 0x10001 * (2 * j + h) + 0x3C6EF35F) & 0xFFFFFFFF
                    # tile i renders with its own seed: the tiles' pixel indices repeat, and
                    # one seed would repeat their noise pattern
                    tiles = [
                        bg.render_pass(kind, which, (s + 0x9E3779B1 * i) & 0xFFFFFFFF, spp, sensor)
                        for i, sensor in enumerate(sensors)
                    ]
                    img = tiles[0] if len(tiles) == 1 else np.concatenate(tiles, axis=0)
                    acc = sums.setdefault(which, [None, None])
                    acc[h] = img if acc[h] is None else acc[h] + img

    def _quantile(self, key: tuple, kind: str, sums, n: int) -> float:
        """The CLEAN_QUANTILE-th percentile of MC std / sensor std (render_noise.film_quantile)
        of B_hi at n renders per half on the pixels of `kind`, at the brightest exposure and
        sun of the pose's frames (MC std / sensor std grows with the signal as about its
        square root)."""
        gain, sun = self.exposure.get(key, (1.0, 1.0))
        _, sub = self.grid(key, kind)
        half = np.float32(0.5 / n)
        mean = self.full.combine({p: (h0 + h1) * half for p, (h0, h1) in sums.items()}, sun)
        diff = self.full.combine({p: (h0 - h1) * half for p, (h0, h1) in sums.items()}, sun)
        # a frame pixel is a sub x sub block of the window's grid
        mean, diff = block_mean(mean, sub), block_mean(diff, sub)
        if kind == "pan":
            mean, diff = mean[..., 0], diff[..., 0]
        # var(D_hi) = var(B_hi); render_noise takes differences of twice the variance
        d = diff * np.float32(np.sqrt(2.0))
        return render_noise.film_quantile(self.full.cam, kind, mean, [d], gain, CLEAN_QUANTILE)

    def clean_renders(self, key: tuple, kind: str, seed: int, sums) -> dict:
        """Render pose `key`'s clean background of `kind` into `sums` and return its record.

        Without a budget (RenderQuality.budget_p95 None): background_renders per half. With
        one, a two-stage count (Stein 1945, Ann. Math. Stat. 16, 243: a pilot sets the sample
        size that reaches a stated precision): background_pilot renders per half n0, their
        measured percentile p0 through the sensor model (_quantile), then n = ceil(n0 (p0 /
        target)^2) renders per half in all (MC std falls as 1/sqrt(n) over independent
        renders), at least the pilot's and at most background_renders, with target =
        CLEAN_SHARE x budget. The pilot's renders are kept. The count is a function of one
        frame-wide statistic over every pixel, so any one pixel's own noise barely moves it;
        it is set once, never re-tested, so no stopping rule chases a lucky draw."""
        q = self.full.quality
        if q.budget_p95 is None:
            self._render_into(key, kind, seed, sums, 0, q.background_renders)
            return {"renders_per_half": q.background_renders}
        n0 = q.background_pilot
        self._render_into(key, kind, seed, sums, 0, n0)
        p0 = self._quantile(key, kind, sums, n0)
        target = CLEAN_SHARE * q.budget_p95
        n = min(max(math.ceil(n0 * (p0 / target) ** 2), n0), q.background_renders)
        self._render_into(key, kind, seed, sums, n0, n)
        return {
            "renders_per_half": n,
            "percentile": CLEAN_QUANTILE,
            "pilot": round(p0, 4),
            "achieved": round(self._quantile(key, kind, sums, n) if n > n0 else p0, 4),
            "target": round(target, 4),
            "capped": bool(n == q.background_renders and n0 * (p0 / target) ** 2 > n),
        }

    def _clean_for(self, key: tuple, kind: str, which: str, seed: int):
        """(B_hi, D_hi) of sensor `kind`, light pass `which`, pose `key` over its whole window
        (grid: per_px film pixels per band-grid pixel): rendered once, for every pass."""
        per_pose = self._clean.setdefault(key, {})
        if (kind, which) not in per_pose:
            sums: dict[str, list] = {}
            record = self.clean_renders(key, kind, seed, sums)
            self.records.setdefault(key, {})[kind] = record
            inv = np.float32(1.0 / record["renders_per_half"])
            for w, (h0, h1) in sums.items():
                h0, h1 = h0 * inv, h1 * inv
                per_pose[(kind, w)] = ((h0 + h1) / 2, (h0 - h1) / 2)
        return per_pose[(kind, which)]

    def clean_at(self, key: tuple, kind: str, which: str, seed: int, shift=(0.0, 0.0)):
        """(B_hi, D_hi) of the frame at image shift `shift` (band-grid pixels): the block mean
        of the window's clean background over the shifted frame's pixels."""
        per_px, sub = self.grid(key, kind)
        x0, y0, x1, y1 = self.window(key).bounds
        dx, dy = (float(v) for v in shift)
        cfg = self.full.cam.config
        if dx < x0 or dy < y0 or dx + cfg.width > x1 or dy + cfg.height > y1:
            raise ValueError(
                f"image shift ({dx}, {dy}) px leaves the clean background's window "
                f"({x0}, {y0}, {x1}, {y1})"
            )
        c0, r0 = round((dx - x0) * per_px), round((dy - y0) * per_px)
        if abs(c0 - (dx - x0) * per_px) > 1e-9 or abs(r0 - (dy - y0) * per_px) > 1e-9:
            raise ValueError(f"image shift ({dx}, {dy}) px is off the 1/{per_px}-pixel grid")
        b_hi, d_hi = self._clean_for(key, kind, which, seed)
        h, w = (cfg.height, cfg.width) if kind == "cube" else self.full.cam.pan_shape
        out = []
        for img in (b_hi, d_hi):
            out.append(block_mean(img[r0 : r0 + h * sub, c0 : c0 + w * sub], sub))
        return out[0], out[1]

    def prepare(self, key: tuple, kinds: tuple[str, ...], seed: int) -> None:
        """Render the clean backgrounds of pose `key` now (before a timed frame loop)."""
        for kind in kinds:
            for which in self.full.pass_names():
                self._clean_for(key, kind, which, seed)

    def mover_window(self, key: tuple) -> MoverWindow:
        """Pose `key`'s mover tiles (hsuav.generator.mover_window), kept across its frames."""
        if key not in self._movers:
            cfg = self.full.cam.config
            self._movers[key] = MoverWindow(
                cfg.width, cfg.height, self.full.quality.mover_margin_px, self.mover_tile
            )
        return self._movers[key]

    def _box_sensor(self, key: tuple, kind: str, box: Box, shift):
        """A loaded window sensor of pose `key` that sees frame box `box` (band-grid pixels of
        the frame at image shift `shift`) at the kind's resolution, at the pass count it is
        used with: one sensor per film size, moved by its principal point (its kernel stays
        compiled)."""
        cfg = self.full.cam.config
        w, h = box[2] - box[0], box[3] - box[1]
        if (key, kind, w, h) not in self._box_sensors:
            scale = 1 if kind == "cube" else cfg.pan_scale
            pose = CameraPose(key[:3], key[3:6], key[6:])
            q = self.full.quality
            spp = q.passes(kind)[self.full.pass_names()[0]] // q.mover_divisor
            d = window_sensor(self.mi, self.full.cam, pose, kind, (0, 0, w, h), scale,
                              q.sampler, max(spp, 1))  # fmt: skip
            sensor = self.mi.load_dict(d)
            self._box_sensors[(key, kind, w, h)] = (sensor, self.mi.traverse(sensor))
        sensor, params = self._box_sensors[(key, kind, w, h)]
        x0, y0 = box[0] + float(shift[0]), box[1] + float(shift[1])
        # window_sensor's principal point: the window's centre against the frame's, in window
        # widths
        params["principal_point_offset_x"] = (x0 + w / 2.0 - cfg.width / 2.0) / w
        params["principal_point_offset_y"] = (y0 + h / 2.0 - cfg.height / 2.0) / h
        params.update()
        return sensor

    def render(
        self,
        kind: str,
        seed: int,
        key: tuple,
        subframes: int = 1,
        clean_seed: int = 0,
        shift=(0.0, 0.0),
        boxes: list[Box] | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(F, D_hi, touched) of sensor `kind`: the control-variate estimate and the clean
        background's half difference (MC noise: var(D_hi) = var(B_hi)), both summed over
        the light passes with the current sun scale, and for the cube the (H, W) pixels whose
        difference F_lo - B_lo was non-zero in some pass (None for other sensors: the tiles
        steer by the cube). The full renderer must be at `key` and image
        shift `shift` (band-grid pixels). `boxes` (the mover tiles, band-grid pixels of this
        frame, hsuav.generator.mover_window, chosen before this draw): the difference is
        rendered again in each at the pass's count / mover_divisor with its own seed, and each
        pixel takes the sample-weighted mean of its estimates (both unbiased, independent)."""
        est, diff = {}, {}
        self._point(key, shift)
        q = self.full.quality
        scale = 1 if kind == "cube" else self.full.cam.config.pan_scale
        touched = None
        for which in self.full.pass_names():
            b_hi, d_hi = self.clean_at(key, kind, which, clean_seed, shift)
            n = q.subframe_spp(kind, which, subframes, still_divisor(q, kind, which))
            f_lo = self.full.render_pass(kind, which, seed, spp=n)
            b_lo = self.background.render_pass(kind, which, seed, spp=n)
            d = f_lo - b_lo
            hit = np.any(d != 0, axis=-1) if kind == "cube" else None  # tiles steer by cube
            if boxes:
                nb = q.subframe_spp(kind, which, subframes, q.mover_divisor)
                acc, weight = d * np.float32(n), np.full(d.shape[:2], float(n), np.float32)
                for i, box in enumerate(boxes):
                    sensor = self._box_sensor(key, kind, box, shift)
                    sb = (seed + 0x2545F491 * (i + 1)) & 0xFFFFFFFF
                    db = self.full.render_pass(kind, which, sb, nb, sensor)
                    db -= self.background.render_pass(kind, which, sb, nb, sensor)
                    # the box's part inside the frame, in the kind's pixels
                    c0, r0, c1, r1 = (v * scale for v in box)
                    fr = (
                        slice(max(r0, 0), min(r1, d.shape[0])),
                        slice(max(c0, 0), min(c1, d.shape[1])),
                    )
                    br = (
                        slice(fr[0].start - r0, fr[0].stop - r0),
                        slice(fr[1].start - c0, fr[1].stop - c0),
                    )
                    acc[fr] += db[br] * np.float32(nb)
                    weight[fr] += nb
                    if hit is not None:
                        hit[fr] |= np.any(db[br] != 0, axis=-1)
                d = acc / weight[..., None]
            if hit is not None:
                touched = hit if touched is None else touched | hit
            est[which] = b_hi + d
            diff[which] = d_hi
        return self.full.combine(est), self.full.combine(diff), touched
