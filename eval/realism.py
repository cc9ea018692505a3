"""The measured realism report of a dataset: how much its scenes look like real footage.

Per background, over every sequence (`hsuav realism DATASET`, benchmarks/bench_realism.py):

* amplitude-spectrum slope of the pan and of the first band principal components: the radially
  averaged amplitude spectrum |F(f)| of a Hann-windowed frame, fitted as a straight line in
  log10 |F| against log10 f over :data:`SLOPE_BAND` (f in cycles per pixel). Photographs of
  natural scenes fall about as 1/f in amplitude: Tolhurst, Tadmor & Chao, Ophthal. Physiol.
  Opt. 12:229-232 (1992) found slopes from -0.8 to -1.5 (mean -1.2) over 135 scenes; van der
  Schaaf & van Hateren, Vision Res. 36:2759-2770 (1996) a power exponent near 2 (amplitude near
  1). :data:`NATURAL_SLOPE` is Tolhurst's range. The fit band stops at a quarter of the sampling
  rate, below the flat floor that white sensor noise adds at the highest frequencies.
* clutter around the target, on the pan grid: RMS contrast (std / mean) and edge density (the
  fraction of pixels whose central-difference gradient exceeds :data:`EDGE_STEP` of the window's
  mean per pixel) in a window of 3x the visible box, the box itself left out;
* target against its surround, on the cube: spectral angle (degrees) between the mean target
  spectrum (mask pixels if stored, else the visible box) and the mean spectrum of a ring of half
  the box size around the box, and Weber contrast (I_t - I_b) / I_b of the band-mean ("grey")
  and of the pan; the fraction of frames with |Weber| < 10 % (hard cases) and with negative
  contrast (a target darker than its surround);
* saturated pixels per frame: raw mosaic values at the ADC's top code (2^bits - 1, meta.json
  camera.noise) when the raw mosaic is stored, else virtual-band values at or above the full
  scale (2^bits - 1 - black level, a proxy: the correction matrix mixes positions); also
  outside saturation events (an exposure step that lengthens the exposure, until the AE has
  corrected it: :func:`exposure_event_frames`), where issue 15 asks for under 0.5 % per frame;
* achieved UAV speed: the target centre in the camera frame from groundtruth.csv (amodal box
  centre through the pinhole model of meta.json: width, height, fov_x_deg; times range_m),
  differenced over two frame intervals (central difference, m/s). Pans and tripod jitter are
  image shifts of one pose (output version 6; meta.json world.camera.image_shift_px), which are
  added back, so their frames measure world motion exactly; sequences with camera tracking are
  left out (the boresight turns), and in datasets without recorded shifts the frames of a
  camera pan too (jitter then adds about 0.2 px / frame of noise). A sequence's cap is
  the cruise cap of the generator, times its dash factor when the sequence has a dash; it
  counts as over its cap beyond :data:`SPEED_SLACK` times the cap;
* glass: the fraction of frames in which the UAV's reflection is visible, from meta.json
  world.reflection_px: per frame, the pixels whose camera ray reaches a UAV part after a
  specular bounce on a (tilted) pane, not a mullion, not the UAV in front
  (hsuav.generator.plan_visibility.reflection, the renderer's centre-ray rule); visible at
  :data:`REFLECTION_MIN_PX` or more. "Where the geometry allows": frames in which the ideal
  mirror image (the mean facade plane) has a pixel in the frame on the facade
  (world.reflection_allowed_px). A dataset without these records says so
  (:data:`REFLECTION_NEEDS`).

Coordinates: cube pixels, 0-based, continuous (pixel i covers [i, i + 1), hsuav.boxes); the
pan grid is the cube grid times meta.json pan.grid_scale. Intensities are DN as decoded by
:class:`hsuav.dataset.SequenceReader`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from hsuav.dataset import Dataset, SequenceReader
from hsuav.errors import InputError

SLOPE_BAND = (1.0 / 64.0, 0.25)  # cycles per pixel: fit band of the amplitude-spectrum slope
NATURAL_SLOPE = (-1.5, -0.8)  # Tolhurst, Tadmor & Chao 1992: amplitude slopes of 135 scenes
MIN_CYCLES_PER_IMAGE = 4.0  # ... and from 4 cycles per image side up
MIN_BIN_SAMPLES = 8  # frequency samples a spectrum bin needs to enter the fit
N_PCS = 3  # band principal components whose spectrum slope is reported
EDGE_STEP = 0.1  # edge pixel: gradient > 10 % of the window mean per pixel
HARD_WEBER = 0.1  # hard case: |Weber contrast| below 10 %
WINDOW_FACTOR = 3.0  # clutter window: 3x the visible box
MIN_WINDOW_PX = 16  # ... and at least 16 x 16 pan pixels
SPECTRUM_FRAMES = 8  # frames per sequence whose spectra are measured (evenly spaced)
REFLECTION_MIN_PX = 2
"""Pixels of the UAV's mirror image that make its reflection count as visible in a frame."""
REFLECTION_NEEDS = (
    "meta.json world.reflection_px, which hsuav generate records for glass sequences (the "
    "pixels whose camera ray reaches a UAV part after a specular bounce on the glazing)"
)
PERCENTILES = (5, 25, 50, 75, 95)
SPEED_SLACK = 1.05
"""A sequence is over its cap when its measured maximum exceeds the cap by more than 5 %: the
measurement's own error (tripod jitter, the amodal box centre moving with the attitude) is a
few tenths of a m/s."""


class RealismError(InputError):
    """A dataset the realism report cannot measure (no frames, no usable sequence)."""


# ---------------------------------------------------------------------------------------------
# Image statistics (pure functions, known answers in tests/eval/test_realism.py)
# ---------------------------------------------------------------------------------------------


def radial_amplitude_spectrum(image: np.ndarray, n_bins: int = 24) -> tuple[np.ndarray, np.ndarray]:
    """(f, A): radially averaged amplitude spectrum of a Hann-windowed, mean-removed image.

    f in cycles per pixel (log-spaced bin centres from 1/min(H, W) to 0.5), A the mean |FFT| in
    each bin (bins of fewer than MIN_BIN_SAMPLES frequency samples are dropped: too noisy)."""
    img = np.asarray(image, dtype=np.float64)
    if img.ndim != 2 or min(img.shape) < 8:
        raise RealismError(f"spectrum needs a 2-D image of at least 8 x 8, got {img.shape}")
    h, w = img.shape
    win = np.outer(np.hanning(h), np.hanning(w))
    amp = np.abs(np.fft.fft2((img - img.mean()) * win))
    fy, fx = np.meshgrid(np.fft.fftfreq(h), np.fft.fftfreq(w), indexing="ij")
    fr = np.hypot(fx, fy)
    edges = np.geomspace(1.0 / min(h, w), 0.5, n_bins + 1)
    idx = np.digitize(fr.ravel(), edges) - 1
    ok = (idx >= 0) & (idx < n_bins)
    counts = np.bincount(idx[ok], minlength=n_bins)
    sums = np.bincount(idx[ok], weights=amp.ravel()[ok], minlength=n_bins)
    keep = counts >= MIN_BIN_SAMPLES
    centres = np.sqrt(edges[:-1] * edges[1:])
    return centres[keep], sums[keep] / counts[keep]


def spectrum_slope(image: np.ndarray, band: tuple[float, float] = SLOPE_BAND) -> float:
    """Least-squares slope of log10 A(f) against log10 f over `band` (cycles per pixel).

    A 1/f^alpha amplitude spectrum gives -alpha. NaN for a flat image (no spectrum)."""
    f, a = radial_amplitude_spectrum(image)
    # below 4 cycles per image the Hann window's main lobe mixes in the removed mean
    lo = max(band[0], MIN_CYCLES_PER_IMAGE / min(np.shape(image)))
    sel = (f >= lo) & (f <= band[1]) & (a > 0)
    if sel.sum() < 3:
        return float("nan")
    return float(np.polyfit(np.log10(f[sel]), np.log10(a[sel]), 1)[0])


def principal_components(cube: np.ndarray, n: int = N_PCS) -> np.ndarray:
    """(n, H, W) images of the first n principal components of an (H, W, B) cube (band
    covariance over the pixels, largest variance first)."""
    h, w, b = cube.shape
    x = cube.reshape(-1, b).astype(np.float64)
    x = x - x.mean(axis=0)
    vals, vecs = np.linalg.eigh(x.T @ x / max(len(x) - 1, 1))
    order = np.argsort(vals)[::-1][:n]
    return (x @ vecs[:, order]).T.reshape(n, h, w)


def weber_contrast(target: float, background: float) -> float:
    """(I_t - I_b) / I_b; NaN when the background is not positive (undefined)."""
    return float((target - background) / background) if background > 0 else float("nan")


def spectral_angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    """Angle between two spectra, degrees (Yuhas, Goetz & Boardman 1992); NaN for a zero one."""
    na, nb = np.linalg.norm(a), np.linalg.norm(b)
    if na == 0 or nb == 0:
        return float("nan")
    return float(np.degrees(np.arccos(np.clip(np.dot(a, b) / (na * nb), -1.0, 1.0))))


def clutter(image: np.ndarray, box: tuple[float, float, float, float]) -> tuple[float, float]:
    """(RMS contrast, edge density) of `image` in a window of WINDOW_FACTOR x the box (same
    centre, at least MIN_WINDOW_PX), the box itself excluded. Box in the image's pixels."""
    x, y, w, h = box
    cx, cy = x + w / 2, y + h / 2
    hw = max(WINDOW_FACTOR * w, MIN_WINDOW_PX) / 2
    hh = max(WINDOW_FACTOR * h, MIN_WINDOW_PX) / 2
    rows, cols = image.shape
    r0, r1 = max(int(math.floor(cy - hh)), 0), min(int(math.ceil(cy + hh)), rows)
    c0, c1 = max(int(math.floor(cx - hw)), 0), min(int(math.ceil(cx + hw)), cols)
    win = np.asarray(image[r0:r1, c0:c1], dtype=np.float64)
    if win.shape[0] < 3 or win.shape[1] < 3:
        return float("nan"), float("nan")
    keep = np.ones(win.shape, bool)
    keep[
        max(int(math.floor(y)) - 1 - r0, 0) : max(int(math.ceil(y + h)) + 1 - r0, 0),
        max(int(math.floor(x)) - 1 - c0, 0) : max(int(math.ceil(x + w)) + 1 - c0, 0),
    ] = False
    vals = win[keep]
    mean = vals.mean() if vals.size else 0.0
    if mean <= 0:
        return float("nan"), float("nan")
    gy, gx = np.gradient(win)
    edges = np.hypot(gx, gy)[keep] > EDGE_STEP * mean
    return float(vals.std() / mean), float(edges.mean())


def ring_mask(shape: tuple[int, int], box: tuple[float, float, float, float]) -> np.ndarray:
    """Pixels of a ring around the box (margin max(2, half the box's larger side)), box out."""
    x, y, w, h = box
    m = max(2.0, 0.5 * max(w, h))
    rows, cols = shape
    out = np.zeros(shape, bool)
    r0, r1 = max(int(math.floor(y - m)), 0), min(int(math.ceil(y + h + m)), rows)
    c0, c1 = max(int(math.floor(x - m)), 0), min(int(math.ceil(x + w + m)), cols)
    out[r0:r1, c0:c1] = True
    out[
        max(int(math.floor(y)), 0) : min(int(math.ceil(y + h)), rows),
        max(int(math.floor(x)), 0) : min(int(math.ceil(x + w)), cols),
    ] = False
    return out


def box_mask(shape: tuple[int, int], box: tuple[float, float, float, float]) -> np.ndarray:
    """Pixels whose centre lies inside the box (pixel i covers [i, i + 1))."""
    x, y, w, h = box
    rows, cols = shape
    ci = np.arange(cols) + 0.5
    ri = np.arange(rows) + 0.5
    return ((ri >= y) & (ri < y + h))[:, None] & ((ci >= x) & (ci < x + w))[None, :]


def camera_frame_positions(
    gt, width: int, height: int, fov_x_deg: float, shift_px=None
) -> np.ndarray:
    """(T, 3) target centre in the camera frame (metres; x right, y down, z along the boresight)
    from the amodal box centres and range_m; NaN rows where no amodal box was projected.
    `shift_px`: (T, 2) per-frame image shift (band-grid px, meta.json world.camera.
    image_shift_px): a point recorded at (u, v) lies at (u + dx, v + dy) on the unshifted
    image plane."""
    f_px = (width / 2.0) / math.tan(math.radians(fov_x_deg) / 2.0)
    u = gt["amodal_x"].to_numpy(float) + gt["amodal_w"].to_numpy(float) / 2.0
    v = gt["amodal_y"].to_numpy(float) + gt["amodal_h"].to_numpy(float) / 2.0
    if shift_px is not None:
        shift = np.asarray(shift_px, float).reshape(len(u), 2)
        u, v = u + shift[:, 0], v + shift[:, 1]
    d = np.stack([(u - width / 2.0) / f_px, (v - height / 2.0) / f_px, np.ones_like(u)], axis=1)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    pos = d * gt["range_m"].to_numpy(float)[:, None]
    pos[(gt["amodal_w"].to_numpy(float) <= 0) | (gt["range_m"].to_numpy(float) <= 0)] = np.nan
    return pos


def speeds_from_positions(pos: np.ndarray, fps: float, valid: np.ndarray) -> np.ndarray:
    """Central-difference speed (m/s) per frame of (T, 3) positions; NaN at the ends, where a
    neighbour is NaN, and where a neighbour or the frame is not `valid`."""
    t = len(pos)
    out = np.full(t, np.nan)
    if t < 3:
        return out
    d = (pos[2:] - pos[:-2]) * (fps / 2.0)
    ok = valid[2:] & valid[:-2] & valid[1:-1]
    out[1:-1] = np.where(ok, np.linalg.norm(d, axis=1), np.nan)
    return out


# ---------------------------------------------------------------------------------------------
# One sequence
# ---------------------------------------------------------------------------------------------


@dataclass
class SequenceRealism:
    """Per-frame measurements of one sequence (NaN where a frame gives none)."""

    id: str
    background: str
    frames: int
    slope_pan: list[float] = field(default_factory=list)
    slope_pcs: list[list[float]] = field(default_factory=list)  # [frame][pc]
    rms_contrast: list[float] = field(default_factory=list)
    edge_density: list[float] = field(default_factory=list)
    spectral_angle_deg: list[float] = field(default_factory=list)
    weber_grey: list[float] = field(default_factory=list)
    weber_pan: list[float] = field(default_factory=list)
    saturated_fraction: list[float] = field(default_factory=list)
    saturation_source: str = "raw"
    in_saturation_event: list[bool] = field(default_factory=list)  # exposure_event_frames
    speeds_mps: list[float] = field(default_factory=list)
    speed_cap_mps: float | None = None
    speed_note: str = ""
    reflection_px: list[int] | None = None  # glass: per frame (meta.json world)
    reflection_allowed_px: list[int] | None = None


def _events(meta: dict) -> list[dict]:
    return list(meta.get("world", {}).get("plan", {}).get("events", []))


def _speed_cap(meta: dict) -> float:
    from hsuav.generator.trajectory import DASH_FACTOR, MAX_SPEED_MPS

    dash = any(e.get("type") == "dash" for e in _events(meta))
    return MAX_SPEED_MPS * (DASH_FACTOR if dash else 1.0)


SETTLED = 1.05
"""An exposure step has settled once the AE has brought the exposure within 5 % of its own."""


def _fps(meta: dict) -> float | None:
    return meta.get("world", {}).get("camera", {}).get("fps") or meta.get("camera", {}).get("fps")


def exposure_event_frames(meta: dict, n_frames: int) -> np.ndarray:
    """Per frame, True inside a saturation event: the sequence's exposure step (generator/plan.py
    applies the first ``exposure_step`` event, exposure times `factor` from its frame on) when it
    lengthens the exposure by more than SETTLED, for as long as it lasts: to the sequence's end
    under ``fixed`` and ``sequence`` AE (it persists), under ``frame`` AE while the exposure is
    more than SETTLED off the AE's own. The step's frame records the full log error ln f and
    each AE update removes alpha of it (hsuav.generator.camera.exposure.lag_alpha), so
    frame start + m is off by (1 - alpha)^m ln f: the event
    is frames start ... start + ceil(n) - 1, n = ln(ln SETTLED / ln f) / ln(1 - alpha).
    Saturation in these frames is the event's, not the AE's failure."""
    out = np.zeros(n_frames, bool)
    from hsuav.generator.plan import EXPOSURE_STEP_FACTOR  # the generator's own default

    step = next((e for e in _events(meta) if e.get("type") == "exposure_step"), None)
    f = float(step.get("params", {}).get("factor", EXPOSURE_STEP_FACTOR)) if step else 1.0
    if f <= SETTLED:
        return out
    exposure = meta.get("exposure", {})
    start, end = int(step["start"]), n_frames
    fps, settling = _fps(meta), exposure.get("settling_s")
    if exposure.get("mode") == "frame" and fps and settling:
        from hsuav.generator.camera.exposure import lag_alpha

        alpha = lag_alpha(float(fps), float(settling))
        n = math.log(math.log(SETTLED) / math.log(f)) / math.log(1.0 - alpha)
        end = min(start + math.ceil(n), n_frames)
    out[start:end] = True
    return out


def _sequence_speeds(seq: SequenceReader) -> tuple[list[float], str]:
    meta, gt = seq.meta, seq.groundtruth
    events = _events(meta)
    if any(e.get("type") == "camera_track" for e in events):
        return [], "camera tracks the target: pixel motion is not world motion"
    fov = meta.get("fov_x_deg")
    fps = _fps(meta)
    if fov is None or fps is None:
        return [], "meta.json has no fov_x_deg / fps"
    valid = np.ones(seq.n_frames, bool)
    shift = meta.get("world", {}).get("camera", {}).get("image_shift_px")
    if shift is None:  # before output version 6 a pan turned the boresight
        for e in events:
            if e.get("type") == "camera_pan":
                valid[max(int(e["start"]) - 1, 0) : int(e["end"]) + 2] = False
    pos = camera_frame_positions(gt, seq.width, seq.height, float(fov), shift)
    return speeds_from_positions(pos, float(fps), valid).tolist(), ""


def _saturation(seq: SequenceReader, t: int) -> tuple[float, str]:
    noise = seq.meta.get("camera", {}).get("noise", {})
    bits = int(noise.get("bit_depth", 10))
    top = float(2**bits - 1)
    if seq.has("raw"):
        return float((seq.read("raw", t) >= top).mean()), "raw"
    full = top - float(noise.get("black_level_dn", 0.0))
    return float((seq.cube_dn(t) >= full).mean()), "cube"


TARGET_MEASURES = ("rms_contrast", "edge_density", "spectral_angle_deg", "weber_grey", "weber_pan")


def _target_measures(
    seq: SequenceReader, t: int, cube: np.ndarray, pan: np.ndarray, box: tuple
) -> tuple[float, ...]:
    """TARGET_MEASURES of frame t (NaN where the target or its ring has no pixel)."""
    s = seq.pan_scale
    rc, ed = clutter(pan, tuple(v * s for v in box))
    grid = (seq.height, seq.width)
    tmask = seq.read("mask", t) > 0 if seq.has("mask") else box_mask(grid, box)
    if not tmask.any():
        tmask = box_mask(grid, box)
    ring = ring_mask(grid, box) & ~tmask
    if not tmask.any() or not ring.any():
        return rc, ed, math.nan, math.nan, math.nan
    t_spec, b_spec = cube[tmask].mean(axis=0), cube[ring].mean(axis=0)
    block = np.ones((s, s), bool)
    pt, pr = np.kron(tmask, block), np.kron(ring, block)
    return (
        rc,
        ed,
        spectral_angle_deg(t_spec, b_spec),
        weber_contrast(float(t_spec.mean()), float(b_spec.mean())),
        weber_contrast(float(pan[pt].mean()), float(pan[pr].mean())),
    )


def measure_sequence(
    seq: SequenceReader, spectrum_frames: int = SPECTRUM_FRAMES
) -> SequenceRealism:
    """Every measurement of the report on one sequence (reads each frame once)."""
    res = SequenceRealism(seq.id, str(seq.meta.get("background", "unknown")), seq.n_frames)
    gt = seq.groundtruth
    step = max(1, math.ceil(seq.n_frames / max(spectrum_frames, 1)))
    for t in range(seq.n_frames):
        cube = seq.cube_dn(t)
        pan = seq.pan_dn(t)
        if t % step == 0:
            res.slope_pan.append(spectrum_slope(pan))
            res.slope_pcs.append([spectrum_slope(pc) for pc in principal_components(cube)])
        frac, res.saturation_source = _saturation(seq, t)
        res.saturated_fraction.append(frac)
        row = gt.iloc[t]
        box = (float(row.x), float(row.y), float(row.w), float(row.h))
        present = not int(row.absent) and box[2] > 0 and box[3] > 0
        values = _target_measures(seq, t, cube, pan, box) if present else (math.nan,) * 5
        for name, v in zip(TARGET_MEASURES, values):
            getattr(res, name).append(v)
    res.in_saturation_event = exposure_event_frames(seq.meta, seq.n_frames).tolist()
    world = seq.meta.get("world", {})
    if "reflection_px" in world:
        res.reflection_px = [int(v) for v in world["reflection_px"]]
        res.reflection_allowed_px = [int(v) for v in world["reflection_allowed_px"]]
    res.speeds_mps, res.speed_note = _sequence_speeds(seq)
    res.speed_cap_mps = _speed_cap(seq.meta)
    return res


# ---------------------------------------------------------------------------------------------
# Aggregation per background
# ---------------------------------------------------------------------------------------------


def _pct(values: Iterable[float]) -> dict[str, float] | None:
    v = np.asarray([x for x in values if np.isfinite(x)], float)
    if v.size == 0:
        return None
    return {f"p{p}": float(np.percentile(v, p)) for p in PERCENTILES} | {"n": int(v.size)}


def _frac(values: Iterable[float], pred: Callable[[np.ndarray], np.ndarray]) -> float | None:
    v = np.asarray([x for x in values if np.isfinite(x)], float)
    return float(pred(v).mean()) if v.size else None


@dataclass
class BackgroundRealism:
    background: str
    sequences: int
    frames: int
    slope_pan: dict | None
    slope_pcs: list[dict | None]
    slope_pan_natural_fraction: float | None
    rms_contrast: dict | None
    edge_density: dict | None
    spectral_angle_deg: dict | None
    weber_grey: dict | None
    weber_pan: dict | None
    hard_fraction_grey: float | None  # |Weber| < HARD_WEBER
    negative_fraction_grey: float | None
    saturated_mean: float | None
    saturated_max: float | None
    frames_over_half_percent_saturated: float | None
    saturation_source: str
    saturated_max_outside_events: float | None  # frames outside exposure_event_frames
    frames_over_half_percent_saturated_outside_events: float | None
    speed_max_per_sequence: list[float | None]
    speed_caps: list[float | None]
    sequences_over_cap: int | None
    speed_notes: list[str]
    reflection_visible_fraction: float | None  # of the frames where the geometry allows
    reflection_note: str
    reflection_allowed_fraction: float | None = None  # of all frames


def summarise(background: str, seqs: list[SequenceRealism]) -> BackgroundRealism:
    cat = lambda name: [v for s in seqs for v in getattr(s, name)]  # noqa: E731
    pcs = [[row[k] for s in seqs for row in s.slope_pcs if k < len(row)] for k in range(N_PCS)]
    lo, hi = NATURAL_SLOPE
    sat = cat("saturated_fraction")
    events = [
        e for s in seqs for e in (s.in_saturation_event or [False] * len(s.saturated_fraction))
    ]
    quiet = [v for v, event in zip(sat, events, strict=True) if not event]
    maxima, over = [], 0
    for s in seqs:
        v = np.asarray(s.speeds_mps, float)
        m = float(np.nanmax(v)) if v.size and np.isfinite(v).any() else None
        maxima.append(m)
        if m is not None and s.speed_cap_mps is not None and m > s.speed_cap_mps * SPEED_SLACK:
            over += 1
    caps_known = any(s.speed_cap_mps is not None for s in seqs)
    glass = background == "glass"
    return BackgroundRealism(
        background=background,
        sequences=len(seqs),
        frames=sum(s.frames for s in seqs),
        slope_pan=_pct(cat("slope_pan")),
        slope_pcs=[_pct(p) for p in pcs],
        slope_pan_natural_fraction=_frac(cat("slope_pan"), lambda v: (v >= lo) & (v <= hi)),
        rms_contrast=_pct(cat("rms_contrast")),
        edge_density=_pct(cat("edge_density")),
        spectral_angle_deg=_pct(cat("spectral_angle_deg")),
        weber_grey=_pct(cat("weber_grey")),
        weber_pan=_pct(cat("weber_pan")),
        hard_fraction_grey=_frac(cat("weber_grey"), lambda v: np.abs(v) < HARD_WEBER),
        negative_fraction_grey=_frac(cat("weber_grey"), lambda v: v < 0),
        saturated_mean=float(np.mean(sat)) if sat else None,
        saturated_max=float(np.max(sat)) if sat else None,
        frames_over_half_percent_saturated=_frac(sat, lambda v: v > 0.005),
        saturation_source=",".join(sorted({s.saturation_source for s in seqs})),
        saturated_max_outside_events=float(np.max(quiet)) if quiet else None,
        frames_over_half_percent_saturated_outside_events=_frac(quiet, lambda v: v > 0.005),
        speed_max_per_sequence=maxima,
        speed_caps=[s.speed_cap_mps for s in seqs],
        sequences_over_cap=over if caps_known else None,
        speed_notes=sorted({f"{s.id}: {s.speed_note}" for s in seqs if s.speed_note}),
        **_reflections(seqs, glass),
    )


def _reflections(seqs: list[SequenceRealism], glass: bool) -> dict:
    """The reflection fields of BackgroundRealism."""
    recorded = [s for s in seqs if s.reflection_px is not None]
    if not glass:
        return {"reflection_visible_fraction": None, "reflection_note": ""}
    if not recorded:
        return {
            "reflection_visible_fraction": None,
            "reflection_note": "not measurable: the dataset has no reflection record; needs "
            + REFLECTION_NEEDS,
        }
    px = np.concatenate([s.reflection_px for s in recorded])
    seen = px >= REFLECTION_MIN_PX
    ideal = np.concatenate([s.reflection_allowed_px for s in recorded]) >= REFLECTION_MIN_PX
    allowed = ideal | seen  # a pane's tilt can bring into view an image the ideal plane does not
    return {
        "reflection_visible_fraction": float(seen[allowed].mean()) if allowed.any() else None,
        "reflection_note": f"{int(allowed.sum())} of {len(px)} frames allow a reflection",
        "reflection_allowed_fraction": float(allowed.mean()),
    }


@dataclass
class RealismReport:
    dataset: str
    natural_slope: tuple[float, float]
    backgrounds: dict[str, BackgroundRealism]
    sequences: list[SequenceRealism]

    def to_json(self) -> dict:
        """JSON-ready dict; NaN (a frame that gives no measurement) becomes null."""
        return _finite(
            {
                "dataset": self.dataset,
                "natural_slope": list(self.natural_slope),
                "slope_band_cycles_per_px": list(SLOPE_BAND),
                "hard_weber": HARD_WEBER,
                "backgrounds": {k: asdict(v) for k, v in self.backgrounds.items()},
                "sequences": [asdict(s) for s in self.sequences],
            }
        )


def _finite(obj):
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_finite(v) for v in obj]
    return obj


def measure(
    root: Path,
    progress: Callable[[str], None] | None = None,
    spectrum_frames: int = SPECTRUM_FRAMES,
) -> RealismReport:
    """The realism report of the dataset at `root` (every sequence, every frame)."""
    ds = Dataset(Path(root))
    if not ds.ids():
        raise RealismError(f"{root}: the dataset has no sequences")
    seqs = []
    for seq in ds:
        seqs.append(measure_sequence(seq, spectrum_frames))
        if progress is not None:
            progress(seq.id)
    by_bg: dict[str, list[SequenceRealism]] = {}
    for s in seqs:
        by_bg.setdefault(s.background, []).append(s)
    return RealismReport(
        ds.name,
        NATURAL_SLOPE,
        {bg: summarise(bg, by_bg[bg]) for bg in sorted(by_bg)},
        seqs,
    )


# ---------------------------------------------------------------------------------------------
# Table
# ---------------------------------------------------------------------------------------------


def _fmt_pct(d: dict | None, key: str = "p50", digits: int = 2, scale: float = 1.0) -> str:
    return "-" if d is None else f"{d[key] * scale:.{digits}f}"


def _fmt_range(d: dict | None, digits: int = 2, scale: float = 1.0) -> str:
    if d is None:
        return "-"
    return (
        f"{d['p50'] * scale:.{digits}f} [{d['p5'] * scale:.{digits}f}, "
        f"{d['p95'] * scale:.{digits}f}]"
    )


def _fmt_frac(v: float | None) -> str:
    return "-" if v is None else f"{100 * v:.1f} %"


def table_rows(report: RealismReport) -> list[tuple[str, list[str]]]:
    """(metric, [value per background]) rows: medians with [5th, 95th] percentiles."""
    bgs = list(report.backgrounds.values())

    def row(name: str, fn: Callable[[BackgroundRealism], str]) -> tuple[str, list[str]]:
        return name, [fn(b) for b in bgs]

    def speeds(b: BackgroundRealism) -> str:
        v = [m for m in b.speed_max_per_sequence if m is not None]
        return "-" if not v else f"{np.median(v):.1f} / {max(v):.1f}"

    rows = [
        row("sequences / frames", lambda b: f"{b.sequences} / {b.frames}"),
        row("pan spectrum slope", lambda b: _fmt_range(b.slope_pan)),
        row("pan slope in natural range", lambda b: _fmt_frac(b.slope_pan_natural_fraction)),
    ]
    for k in range(N_PCS):
        rows.append(
            row(
                f"PC{k + 1} spectrum slope",
                lambda b, k=k: _fmt_range(b.slope_pcs[k] if k < len(b.slope_pcs) else None),
            )
        )
    rows += [
        row("RMS contrast near target", lambda b: _fmt_range(b.rms_contrast)),
        row("edge density near target", lambda b: _fmt_range(b.edge_density)),
        row("spectral angle (deg)", lambda b: _fmt_range(b.spectral_angle_deg, 1)),
        row("Weber contrast, grey", lambda b: _fmt_range(b.weber_grey)),
        row("Weber contrast, pan", lambda b: _fmt_range(b.weber_pan)),
        row("frames abs(Weber) < 10 %", lambda b: _fmt_frac(b.hard_fraction_grey)),
        row("frames Weber < 0", lambda b: _fmt_frac(b.negative_fraction_grey)),
        row("saturated px, mean / max", lambda b: _sat(b)),
        row("frames > 0.5 % saturated", lambda b: _fmt_frac(b.frames_over_half_percent_saturated)),
        row("... outside exposure steps, max / > 0.5 %", lambda b: _sat_quiet(b)),
        row("max speed m/s, median / max", speeds),
        row(
            "sequences over speed cap",
            lambda b: "-" if b.sequences_over_cap is None else f"{b.sequences_over_cap}",
        ),
        row("UAV reflection visible", lambda b: _reflection(b)),
    ]
    return rows


def _sat(b: BackgroundRealism) -> str:
    if b.saturated_mean is None:
        return "-"
    return f"{100 * b.saturated_mean:.2f} / {100 * b.saturated_max:.2f} % ({b.saturation_source})"


def _sat_quiet(b: BackgroundRealism) -> str:
    if b.saturated_max_outside_events is None:
        return "-"
    share = _fmt_frac(b.frames_over_half_percent_saturated_outside_events)
    return f"{100 * b.saturated_max_outside_events:.2f} % / {share}"


def _reflection(b: BackgroundRealism) -> str:
    if b.reflection_allowed_fraction is not None:
        seen = (
            _fmt_frac(b.reflection_visible_fraction)
            if b.reflection_visible_fraction is not None
            else "-"
        )
        return f"{seen} of frames allowing it ({_fmt_frac(b.reflection_allowed_fraction)} allow)"
    return "not measurable (no record)" if b.reflection_note else "n/a"


def markdown_table(report: RealismReport) -> str:
    """The table as GitHub markdown (docs/realism.md)."""
    names = list(report.backgrounds)
    lines = [
        "| metric | " + " | ".join(names) + " |",
        "| --- | " + " | ".join("---" for _ in names) + " |",
    ]
    for name, vals in table_rows(report):
        lines.append(f"| {name} | " + " | ".join(vals) + " |")
    return "\n".join(lines)
