"""The image the detector sees: one view of a frame, normalised to about [0, 1].

Views (the model card names the one a model was trained on):

- ``pseudo_colour``: bands (p, p/2, 1) as R, G, B on the cube grid (Sun et al. 2024, sec. 2.1);
- ``fused``: the same three bands of the PCA pan-sharpened cube (hsuav.trackers.preprocess.fusion,
  method "detail"), on the pan grid, i.e. ``pan_scale`` times the cube grid (a frame without a
  pan image is its own fusion: pseudo-colour on the cube grid);
- ``pcaK`` (e.g. ``pca3``): the first K principal-component scores of the cube, fitted per frame,
  each component's sign fixed so its loadings sum to a positive number (PCA signs are arbitrary).

Normalisation, per frame (so that exposure and illumination steps do not change the scale the
network sees): colour views are divided by the 99.5th percentile of all their values; PCA scores
are standardised per component and mapped to 0.5 + score / (8 std), so +-4 std fills [0, 1].
Images are (H, W, C) float32; ``grid_scale`` gives view pixels per cube pixel.
"""

from __future__ import annotations

import re

import numpy as np

from hsuav.trackers.detector import DetectorError

COLOUR_VIEWS = ("fused", "pseudo_colour")
WHITE_PERCENTILE = 99.5


def check_view(view: str) -> str:
    if view in COLOUR_VIEWS or re.fullmatch(r"pca[1-9][0-9]?", view):
        return view
    raise DetectorError(f"unknown detector view {view!r} (fused, pseudo_colour or pcaK, e.g. pca3)")


def view_channels(view: str) -> int:
    """Input channels of a model on this view."""
    check_view(view)
    return 3 if view in COLOUR_VIEWS else int(view[3:])


def grid_scale(view: str, pan_scale: int) -> int:
    """View pixels per cube pixel."""
    return int(pan_scale) if check_view(view) == "fused" else 1


def normalise(img: np.ndarray, view: str) -> np.ndarray:
    """(H, W, C) view in DN (or PCA scores) -> float32 about [0, 1] (module docstring)."""
    img = np.asarray(img, np.float32)
    if view in COLOUR_VIEWS:
        white = float(np.percentile(img[::2, ::2], WHITE_PERCENTILE))
        return img / np.float32(white if white > 0 and np.isfinite(white) else 1.0)
    mean = img.reshape(-1, img.shape[2]).mean(axis=0)
    std = img.reshape(-1, img.shape[2]).std(axis=0)
    return (0.5 + (img - mean) / (8.0 * np.maximum(std, 1e-6))).astype(np.float32)


def raw_view(cube: np.ndarray, pan: np.ndarray | None, pan_scale: int, view: str) -> np.ndarray:
    """The un-normalised view of one frame (cube (H, W, B) DN, pan (sH, sW) DN)."""
    from hsuav.views import pseudo_colour

    check_view(view)
    if view == "pseudo_colour":
        return pseudo_colour(cube)
    if view == "fused":
        from hsuav.trackers.preprocess.fusion import pca_pansharpen

        if pan is None:  # nothing to fuse with: the cube is its own fusion (grid scale 1)
            return pseudo_colour(cube)
        return pseudo_colour(pca_pansharpen(cube, pan, pan_scale, nan_policy="fill"))
    from hsuav.trackers.preprocess.pca import fit_pca, sanitize_cube

    k = view_channels(view)
    cube, _ = sanitize_cube(cube, "fill")
    if k > cube.shape[2]:
        raise DetectorError(f"view {view}: the cube has only {cube.shape[2]} bands")
    basis = fit_pca(cube)
    scores = basis.transform(cube, k)
    signs = np.sign(basis.vectors[:, :k].sum(axis=0))
    return scores * np.where(signs == 0, 1.0, signs).astype(np.float32)


def frame_grid_scale(frame, view: str) -> int:
    """View pixels per cube pixel of a Frame (1 for a fused view of a frame without pan)."""
    return grid_scale(view, frame.pan_scale) if frame.pan is not None else 1


def frame_view_hw(frame, view: str) -> tuple[int, int]:
    """(height, width) in pixels of a Frame's view image (the cube grid times the grid scale)."""
    g = frame_grid_scale(frame, view)
    return int(frame.cube.shape[0]) * g, int(frame.cube.shape[1]) * g


def frame_view(frame, view: str) -> np.ndarray:
    """Normalised view of a hsuav.trackers.base.Frame."""
    return normalise(raw_view(frame.cube, frame.pan, frame.pan_scale, view), view)


PAD_VALUE = 114.0 / 255.0  # YOLOv5's grey border
STRIDE = 32  # the largest stride of the detection heads: input sides are multiples of it


def rect_shape(h0: int, w0: int, long_side: int, stride: int = STRIDE) -> tuple[int, int]:
    """(H, W) input of a rectangular letterbox (YOLOv5's rectangular inference, detect.py's
    ``letterbox(auto=True)``): the image resized so its long side is `long_side` (aspect kept,
    sides rounded as letterbox rounds them), each side then rounded up to a multiple of
    `stride`. A 512x272 fused frame at 512 gives 288 x 512 (16 rows of padding, not 240)."""
    r = long_side / max(h0, w0)
    h, w = max(round(h0 * r), 1), max(round(w0 * r), 1)
    return -(-h // stride) * stride, -(-w // stride) * stride


def letterbox(
    img: np.ndarray, size: int | tuple[int, int]
) -> tuple[np.ndarray, float, tuple[float, float]]:
    """Resize (H, W, C) by the largest r that fits the canvas (aspect kept), pad, centred.

    `size` is the canvas side (square, size x size) or its (height, width). Returns the canvas,
    the scale r and the padding (dx, dy): canvas = image * r + (dx, dy)."""
    import cv2

    ch, cw = (size, size) if isinstance(size, int) else (int(size[0]), int(size[1]))
    h0, w0 = img.shape[:2]
    r = min(ch / h0, cw / w0)
    w, h = max(round(w0 * r), 1), max(round(h0 * r), 1)
    interp = cv2.INTER_AREA if r < 1 else cv2.INTER_LINEAR
    resized = cv2.resize(img, (w, h), interpolation=interp) if (w, h) != (w0, h0) else img
    if resized.ndim == 2:
        resized = resized[..., None]
    canvas = np.full((ch, cw, img.shape[2]), PAD_VALUE, np.float32)
    dx, dy = (cw - w) // 2, (ch - h) // 2
    canvas[dy : dy + h, dx : dx + w] = resized
    return canvas, r, (float(dx), float(dy))
