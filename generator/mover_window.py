"""Where the movers touch a control-variate frame: the boxes that render at more samples.

In a control-variate frame (hsuav.generator.static_background) F = B_hi + (F_lo - B_lo), and
F_lo - B_lo is exactly 0 on every pixel whose paths never meet a moving shape (the UAV, its
shadow, its reflection, light bounced off it). Its noise is then all on those few pixels, at the
low count spp / still_divisor: a small share of the frame, but the pixels a tracker looks at.
So the difference is rendered a second time, independently and at the pass's full count, in a
few boxes around them, and the two unbiased estimates are averaged with weights proportional
to their samples (inverse-variance weights of independent estimates of one mean).

The boxes must be chosen before a frame's own draws, or the choice would depend on the noise it
weights (a pixel picked because its low-count difference came out non-zero would be biased).
They come from what is known before the frame renders: the pixels whose difference was non-zero
in the previous control-variate frame of the pose (an independent draw) and the target's ground
truth box at this frame (geometry, no noise), each grown by `margin` pixels for motion. A
pixel the boxes miss keeps the low-count estimate: unbiased either way, only its noise differs.

Coordinates: band-grid pixels of the pose's unshifted frame ("window" coordinates: a frame at
image shift (dx, dy) has its pixel (c, r) at window (c + dx, r + dy)); boxes are half-open
(x0, y0, x1, y1) in whole pixels.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

Box = tuple[int, int, int, int]

MAX_BOXES = 3
"""Most boxes per frame: each costs a render call per light pass and scene, so nearby parts
(the UAV and its shadow) share one."""

QUANTUM = 8
"""Box sides are multiples of this many band-grid pixels: a render call's kernel is compiled
per film size, so the sizes a sequence uses stay few."""


def _area(b: Box) -> int:
    return (b[2] - b[0]) * (b[3] - b[1])


def _union(a: Box, b: Box) -> Box:
    return (min(a[0], b[0]), min(a[1], b[1]), max(a[2], b[2]), max(a[3], b[3]))


def merge_boxes(boxes: list[Box], most: int = MAX_BOXES) -> list[Box]:
    """Boxes merged while a union costs at most 1.5x its parts' areas (or overlaps), then
    the pair whose union adds least merged until `most` remain."""
    out = list(boxes)
    while len(out) > 1:
        best = None
        for i in range(len(out)):
            for j in range(i + 1, len(out)):
                u = _union(out[i], out[j])
                extra = _area(u) - _area(out[i]) - _area(out[j])
                if best is None or extra < best[0]:
                    best = (extra, i, j, u)
        extra, i, j, u = best
        if len(out) <= most and _area(u) > 1.5 * (_area(out[i]) + _area(out[j])):
            break
        out = [b for k, b in enumerate(out) if k not in (i, j)] + [u]
    return out


def quantise(box: Box, quantum: int = QUANTUM) -> Box:
    """`box` grown about its centre to sides that are multiples of `quantum`."""
    x0, y0, x1, y1 = box
    w = quantum * math.ceil((x1 - x0) / quantum)
    h = quantum * math.ceil((y1 - y0) / quantum)
    cx, cy = x0 + (x1 - x0 - w) // 2, y0 + (y1 - y0 - h) // 2
    return (cx, cy, cx + w, cy + h)


DENSE = 3
"""A touched pixel counts for the boxes when at least this many of the 5 x 5 pixels around it
(itself included) were touched: light scattered once off the UAV touches scattered single
pixels all over the frame, and boxes around each would cover it."""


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
    labels, n = ndimage.label(grown)
    boxes = []
    for sl in ndimage.find_objects(labels):
        if sl is not None:
            boxes.append((sl[1].start, sl[0].start, sl[1].stop, sl[0].stop))
    return boxes


class MoverWindow:
    """The boxes of one pose: updated from each control-variate frame's draw, read before the
    next one renders."""

    def __init__(self, width: int, height: int, margin: int) -> None:
        self.width, self.height, self.margin = int(width), int(height), int(margin)
        self._touched: list[Box] = []  # window coordinates, from the last update

    def boxes(self, shift=(0.0, 0.0), truth: list | None = None) -> list[Box]:
        """The frame's boxes in its own pixel coordinates at image shift `shift` (band-grid
        pixels): last update's touched boxes moved into this frame, and the `truth` boxes
        (hsuav.boxes.Box, frame pixels: the target's ground truth at this frame) grown by
        `margin`, merged (merge_boxes), sides quantised (quantise). Boxes may reach past the
        frame edge (the render sees the scene there; only the frame's part is used); boxes
        wholly outside are dropped."""
        dx, dy = (float(v) for v in shift)
        m = self.margin
        boxes = [
            (math.floor(x0 - dx), math.floor(y0 - dy), math.ceil(x1 - dx), math.ceil(y1 - dy))
            for x0, y0, x1, y1 in self._touched
        ]
        for b in truth or []:
            if b is not None:
                boxes.append((math.floor(b.x) - m, math.floor(b.y) - m,
                              math.ceil(b.x + b.w) + m, math.ceil(b.y + b.h) + m))  # fmt: skip
        boxes = [
            b for b in boxes if b[0] < self.width and b[1] < self.height and b[2] > 0 and b[3] > 0
        ]
        return [quantise(b) for b in merge_boxes(boxes)]

    def update(self, touched: list[tuple[np.ndarray, tuple[float, float]]]) -> None:
        """Record the pixels (H, W) whose control-variate difference was non-zero in each
        sub-frame of a frame, with the sub-frame's image shift: the next frame's boxes start
        from them."""
        self._touched = [
            (x0 + dx, y0 + dy, x1 + dx, y1 + dy)
            for mask, (dx, dy) in touched
            for x0, y0, x1, y1 in mask_boxes(mask, self.margin)
        ]
