"""Do not re-render a still background at full cost: a control variate per camera pose.

For a camera pose that several frames share, the background scenes (the same light passes and
shapes without the moving UAV and distractors) are rendered once with many samples
(RenderQuality.background_spp x 2 halves x background_renders): B_hi. Each frame then renders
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

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from hsuav.generator.render import (
    HONOURED,
    CameraPose,
    Lights,
    QualityError,
    SceneRenderer,
    check_count,
    window_sensor,
)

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
    ) -> None:
        """`windows`: {pose key: the window its frames' image shifts cover}
        (ScenePlan.shift_windows); a pose without one covers the unshifted frame."""
        self.mi = mi
        self.full = full
        self.windows = dict(windows or {})
        self._sensors: dict[tuple, tuple[list[Any], int]] = {}
        static = {k: v for k, v in shapes.items() if k not in set(moving)}
        # the movers' own glowing parts (position lights) move with them: not background
        lights = replace(lights, glow={k: v for k, v in lights.glow.items() if k not in moving})
        self.background = SceneRenderer(
            mi, full.cam, pose, full.quality, lights, static, [],
            hires="hires" in full.sensor_kinds,
        )  # fmt: skip
        self._clean: dict[tuple, dict[tuple[str, str], tuple[np.ndarray, np.ndarray]]] = {}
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

    def _clean_for(self, key: tuple, kind: str, which: str, seed: int):
        """(B_hi, D_hi) of sensor `kind`, light pass `which`, pose `key` over its whole window
        (grid: per_px film pixels per band-grid pixel): rendered once."""
        per_pose = self._clean.setdefault(key, {})
        if (kind, which) not in per_pose:
            bg = self.background  # the window sensors carry the pose: bg's camera stays put
            sensors, spp = self._window_sensors(key, kind)
            n = self.full.quality.background_renders
            halves = []
            for h in range(2):
                acc = None
                for j in range(n):
                    s = (seed * 7919 + 0x10001 * (2 * j + h) + 0x3C6EF35F) & 0xFFFFFFFF
                    # tile i renders with its own seed: the tiles' pixel indices repeat, and
                    # one seed would repeat their noise pattern
                    tiles = [
                        bg.render_pass(kind, which, (s + 0x9E3779B1 * i) & 0xFFFFFFFF, spp, sensor)
                        for i, sensor in enumerate(sensors)
                    ]
                    img = tiles[0] if len(tiles) == 1 else np.concatenate(tiles, axis=0)
                    acc = img if acc is None else acc + img
                halves.append(acc / np.float32(n))
            per_pose[(kind, which)] = ((halves[0] + halves[1]) / 2, (halves[0] - halves[1]) / 2)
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
            block = img[r0 : r0 + h * sub, c0 : c0 + w * sub]
            if sub > 1:
                block = block.reshape(h, sub, w, sub, -1).mean(axis=(1, 3), dtype=np.float32)
            out.append(block)
        return out[0], out[1]

    def prepare(self, key: tuple, kinds: tuple[str, ...], seed: int) -> None:
        """Render the clean backgrounds of pose `key` now (before a timed frame loop)."""
        for kind in kinds:
            for which in self.full.pass_names():
                self._clean_for(key, kind, which, seed)

    def render(
        self,
        kind: str,
        seed: int,
        key: tuple,
        subframes: int = 1,
        clean_seed: int = 0,
        shift=(0.0, 0.0),
    ) -> tuple[np.ndarray, np.ndarray]:
        """(F, D_hi) of sensor `kind`: the control-variate estimate and the clean
        background's half difference (MC noise: var(D_hi) = var(B_hi)), both summed over
        the light passes with the current sun scale. The full renderer must be at `key` and
        image shift `shift` (band-grid pixels)."""
        est, diff = {}, {}
        self._point(key, shift)
        for which in self.full.pass_names():
            b_hi, d_hi = self.clean_at(key, kind, which, clean_seed, shift)
            q = self.full.quality
            n = q.subframe_spp(kind, which, subframes, still_divisor(q, kind, which))
            f_lo = self.full.render_pass(kind, which, seed, spp=n)
            b_lo = self.background.render_pass(kind, which, seed, spp=n)
            est[which] = b_hi + (f_lo - b_lo)
            diff[which] = d_hi
        return self.full.combine(est), self.full.combine(diff)
