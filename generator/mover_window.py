"""Where the movers touch a control-variate frame: the tiles that render at more samples.

In a control-variate frame (hsuav.generator.static_background) F = B_hi + (F_lo - B_lo), and
F_lo - B_lo is exactly 0 on every pixel whose paths never meet a moving shape (the UAV, its
shadow, its reflection, light bounced off it). Its noise is then all on those few pixels, at the
low count spp / still_divisor: a small share of the frame, but the pixels a tracker looks at.
So the difference is rendered a second time, independently and at the pass's full count, in
square tiles around them, and the two unbiased estimates are averaged with weights proportional
to their samples (any fixed weights keep the mean; these are the inverse-variance weights for
independent samples, near them for a stratified sampler).

The tiles must be chosen before a frame's own draws, or the choice would depend on the noise it
weights (a pixel picked because its low-count difference came out non-zero would be biased).
They come from what is known before the frame renders: the pixels whose difference was non-zero
in an earlier control-variate frame of the pose (the last recorded draw, independent) and the
target's ground truth box at this frame (geometry, no noise), each grown by `margin` pixels for
motion. A pixel the tiles miss keeps the low-count estimate: unbiased either way, only its noise
differs. All tiles of a sequence have one size (tile_side, from the target's size): one window
sensor per sensor kind, moved by its principal point, so its kernels compile once.

Coordinates: band-grid pixels. Touched boxes are kept in the pose's unshifted frame ("window"
coordinates: a frame at image shift (dx, dy) has its pixel (c, r) at window (c + dx, r + dy));
tiles are half-open (x0, y0, x1, y1) in the frame's own whole pixels.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

Box = tuple[int, int, int, int]

MAX_SHARE = 0.25
"""Most of a frame the tiles cover (their area against the frame's): a shadow or reflection
spread over the view would otherwise turn every frame into a plain render at the full count."""

MAX_TILES = 4
"""Most tiles per frame: each costs a render call per light pass, scene and sensor (8 calls), and
a call's fixed cost (about 15 ms here) outweighs a small tile's samples (96x51, 8-px tiles, up
to 21 tiles: 7.6 s per still frame against 1.7 s for a plain one). The tile side follows the
target instead (tile_side), so the target and its shadow fit a few."""

DENSE = 3
"""A touched pixel counts for the tiles when at least this many of the 5 x 5 pixels around it
(itself included) were touched: light scattered once off the UAV touches scattered single
pixels all over the frame, and tiles around each would cover it."""


def tile_size(width: int) -> int:
    """Side of the tiles, band-grid pixels: 32 at the full 409-px width, scaled with the frame
    (a multiple of 8, at least 8). One size per sequence: a render call's kernel compiles per
    film size, and a box per size recompiled for seconds at every new size (review, session 9:
    19 sizes in 29 frames of a paper.yaml sequence, about 10 s each)."""
    return max(8, 8 * round(4 * width / 409))


COVERED = 0.75
"""A box whose pixels the tiles chosen before it cover to this share adds no tile (its rest
keeps the low-count estimate): the UAV's touched pixels mostly lie in its truth box's tile."""


def _covered(box: Box, tiles: list[Box]) -> float:
    """The share of `box`'s pixels that lie in some tile."""
    x0, y0, x1, y1 = box
    hit = np.zeros((y1 - y0, x1 - x0), bool)
    for a0, b0, a1, b1 in tiles:
        hit[max(b0 - y0, 0) : max(b1 - y0, 0), max(a0 - x0, 0) : max(a1 - x0, 0)] = True
    return float(hit.mean())


def tile_side(width: int, target_px: float, margin: int) -> int:
    """A sequence's tile side, band-grid pixels: the largest side of the target's box over
    its frames plus the margin on both sides, rounded up to a multiple of 8, at least
    tile_size(width) and at most the frame width rounded up to a multiple of 8."""
    want = 8 * math.ceil((float(target_px) + 2 * margin) / 8)
    return min(max(tile_size(width), want), 8 * math.ceil(width / 8))


def mask_boxes(mask: np.ndarray, margin: int) -> list[Box]:
    """Boxes (frame pixels) of the connected parts of `mask` (H, W), its scattered pixels
    left out (DENSE), dilated by `margin`."""
    if not mask.any():
        return []
    near = ndimage.uniform_filter(mask.astype(np.float32), size=5, mode="constant") * 25
    mask = mask & (near >= DENSE - 0.5)
    if not mask.any():
        return []
    grown = ndimage.binary_dilation(mask, iterations=margin) if margin > 0 else mask
    labels, _ = ndimage.label(grown)
    return [
        (sl[1].start, sl[0].start, sl[1].stop, sl[0].stop)
        for sl in ndimage.find_objects(labels)
        if sl is not None
    ]


class MoverWindow:
    """The tiles of one pose: a frame's recorded draw leaves its touched pixels, and the next
    frame (any draw of it) reads its tiles from them."""

    def __init__(self, width: int, height: int, margin: int, tile: int | None = None) -> None:
        self.width, self.height, self.margin = int(width), int(height), int(margin)
        self.tile = int(tile or tile_size(width))
        self._touched: list[Box] = []  # window coordinates, from the last frame's draw
        self._pending: tuple[int, list[Box]] | None = None  # (frame, boxes) not yet read

    def tiles(self, k: int, shift=(0.0, 0.0), truth: list | None = None) -> list[Box]:
        """Frame k's tiles (tile x tile pixels, in its own pixel coordinates at image shift
        `shift`, band-grid pixels) over the `truth` boxes (hsuav.boxes.Box, frame pixels: the
        target's ground truth at frame k) and then the boxes an earlier frame's draw touched
        (moved into this frame, largest first), each grown by `margin` and covered by the
        fewest tiles centred on it; a box the tiles already cover (COVERED) adds none; at most
        MAX_TILES
        and MAX_SHARE of the frame. Tiles sit anywhere (the sensor moves by its principal
        point), may overlap (each estimate is weighted by its samples) and may reach past the
        frame (only the frame's part is used). Every draw of frame k gets the same tiles (the
        noise check's second draw is then distributed as the recorded one)."""
        if self._pending is not None and self._pending[0] != k:
            self._touched, self._pending = self._pending[1], None
        dx, dy = (float(v) for v in shift)
        m, t = self.margin, self.tile
        touched = sorted(
            (
                (math.floor(x0 - dx), math.floor(y0 - dy), math.ceil(x1 - dx), math.ceil(y1 - dy))
                for x0, y0, x1, y1 in self._touched
            ),
            key=lambda b: -(b[2] - b[0]) * (b[3] - b[1]),
        )
        targets = [
            (math.floor(b.x) - m, math.floor(b.y) - m,
             math.ceil(b.x + b.w) + m, math.ceil(b.y + b.h) + m)
            for b in truth or [] if b is not None
        ]  # fmt: skip
        most = min(MAX_TILES, max(1, math.floor(MAX_SHARE * self.width * self.height / t**2)))
        out: list[Box] = []
        for x0, y0, x1, y1 in targets + touched:
            x0, y0, x1, y1 = max(x0, 0), max(y0, 0), min(x1, self.width), min(y1, self.height)
            if x1 <= x0 or y1 <= y0 or _covered((x0, y0, x1, y1), out) >= COVERED:
                continue
            nx, ny = math.ceil((x1 - x0) / t), math.ceil((y1 - y0) / t)
            ox = (x0 + x1 - nx * t) // 2
            oy = (y0 + y1 - ny * t) // 2
            for j in range(ny):
                for i in range(nx):
                    if len(out) < most:
                        out.append((ox + i * t, oy + j * t, ox + (i + 1) * t, oy + (j + 1) * t))
        return out

    def update(self, k: int, touched: list[tuple[np.ndarray, tuple[float, float]]]) -> None:
        """Record the pixels (H, W) whose control-variate difference was non-zero in each
        sub-frame of frame k's recorded draw, with the sub-frame's image shift: frames after k
        take their tiles from them."""
        self._pending = (
            int(k),
            [
                (x0 + dx, y0 + dy, x1 + dx, y1 + dy)
                for mask, (dx, dy) in touched
                for x0, y0, x1, y1 in mask_boxes(mask, self.margin)
            ],
        )
