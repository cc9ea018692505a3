"""Auto-exposure: the exposure time the camera picks from what it sees, frame by frame.

Rule (percentile metering, as planetary and machine-vision cameras meter): the exposure is
scaled so that the `percentile` of the noise-free raw mosaic signal (dark-subtracted DN of all
25 mosaic positions of every super-pixel) sits at `target` x the sensor's saturation DN:

    e* = e_ref * target * DN_sat / P_q(DN at e_ref)

MESSENGER MDIS counts the pixels above a target brightness and scales the exposure by the ratio
target / measured level (PDS4 MESSENGER dictionary, `aex_tgtb`, `aex_sthr`); the MER and MSL
engineering cameras scale it so that a given pixel fraction reaches a target DN ("data cut",
Maki et al. 2003, J. Geophys. Res. 108(E12), 8071, doi:10.1029/2003JE002077). Defaults here:
q = 99.5 % and target = 0.8, so at the metered frame at most 0.5 % of the mosaic values lie
above 80 % of saturation and only those 1.25x brighter than the 99.5th percentile clip (a
specular glint may clip; it cannot drive the whole frame dark).

Limits: the exposure never exceeds the configured `exposure_s` (the AE's maximum limit, as
XIMEA's xiAPI `XI_PRM_AE_MAX_LIMIT` sets it): the renderer draws one instant per frame outside
motion-blur events, and a longer exposure would need motion blur it does not render (12 m/s at
50 m through 150 mm is ~1 px per 0.8 ms). Dark scenes therefore keep the configured exposure,
bright ones get a shorter one. Floor: MIN_EXPOSURE_S.

Modes: ``fixed`` (the configured exposure, the behaviour before auto-exposure), ``sequence``
(metered once on the first frame, as a camera whose AE settled in preview and was then locked),
``frame`` (metered on every frame; the exposure of frame k+1 moves toward frame k's ideal with
a first-order lag of time constant `settling_s`, in log exposure:
log x_{k+1} = log x_k + (1 - exp(-dt / settling_s)) (log e*_k - log x_k)).

The exposure-step event multiplies the exposure by its factor from its frame on (world
.signal_gain); under ``frame`` AE this is a disturbance the AE then corrects with its settling
time (the frames right after it are over- or under-exposed, and may saturate), under the other
modes it persists, as before.

The meter reads the rendered radiance before the sensor model (no shot or read noise), not the
clipped raw frame: a real AE that sees a clipped frame must iterate, which the lag hides.

Monte Carlo noise: a rendered film is the noise-free signal only up to the renderer's MC noise
(draft: ~30 % per position value in the 4-spp sky pass), and a high percentile of a noisy film
is the percentile of signal + noise: measured at 128x68, draft sky frames metered 1.03-1.58x
too bright against the `high` preset's film of the same frame (a third short in exposure),
tile 1.29x, building 1.14x. So the meter reads a smoothed film (:func:`metering_film`): each
position channel binned 2x2 (mean; MC noise std / 2) and then 3x3 median-filtered (rejects the
isolated outliers, "fireflies", that a mean spreads; keeps step edges and smooth gradients
exactly). Its footprint (6x6 px) is small against a frame, and the rule stays MDIS's / MER's:
a percentile of the frame put at a target level. The same draft frames then meter within
0.92-1.05x of `high` (sky seeds 1, 2, 3, 5, 7; building and tile seed 2; docs/realism.md), and
`high` films themselves meter within 0.95-1.0x of their unfiltered percentile (the smallest
bright features, a 1-3 px highlight, no longer count; they may clip, as a glint may). A flat
film is the worst case (its whole top tail is noise): 10 % noise meters ~5 % bright.
Known answers: tests/generator/test_exposure.py (analytic films with added MC-like noise).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

ExposureMode = Literal["fixed", "sequence", "frame"]
PERCENTILE = 99.5
TARGET_FRACTION = 0.8
SETTLING_S = 0.2
MIN_EXPOSURE_S = 2e-5
SATURATED_FLAG_FRACTION = 0.005  # a frame with more saturated raw values is flagged


METER_BIN = 2  # px: the film is averaged over METER_BIN x METER_BIN blocks...
METER_MEDIAN = 3  # ...then median-filtered over METER_MEDIAN x METER_MEDIAN blocks


def metering_film(film: np.ndarray) -> np.ndarray:
    """What the meter reads: `film` (H, W) or (H, W, C), each channel binned METER_BIN x
    METER_BIN (mean; a trailing odd row or column is left out) and median-filtered METER_MEDIAN
    x METER_MEDIAN (edges: nearest); a film too small to bin is only median-filtered."""
    from scipy import ndimage

    f = film if film.ndim == 3 else film[..., None]
    b = METER_BIN
    h, w = (f.shape[0] // b) * b, (f.shape[1] // b) * b
    if h and w:
        f = f[:h, :w].reshape(h // b, b, w // b, b, f.shape[2]).mean(axis=(1, 3))
    return ndimage.median_filter(f, size=(METER_MEDIAN, METER_MEDIAN, 1), mode="nearest")


def metered_level(electrons: np.ndarray, conversion_gain: float, percentile: float) -> float:
    """The `percentile` of the position DN (K x mean electrons) of the metering film (the
    rendered film smoothed against its MC noise: :func:`metering_film`), DN."""
    return float(np.percentile(metering_film(electrons), percentile)) * conversion_gain


def ideal_exposure(
    level_dn: float,
    exposure_s: float,
    saturation_dn: float,
    limits_s: tuple[float, float],
    target: float = TARGET_FRACTION,
) -> float:
    """The exposure (s) that moves `level_dn`, metered at `exposure_s`, to target x saturation,
    within `limits_s`. A black frame (level 0) gets the maximum."""
    lo, hi = limits_s
    if level_dn <= 0.0:
        return hi
    return float(min(max(exposure_s * target * saturation_dn / level_dn, lo), hi))


def lag_alpha(fps: float, settling_s: float) -> float:
    """Fraction of the log-exposure error the ``frame`` AE corrects per frame: the first-order
    lag of time constant `settling_s` sampled at `fps` (module docstring)."""
    return 1.0 - math.exp(-1.0 / (fps * settling_s))


@dataclass
class AutoExposure:
    """The AE loop of one sequence. Exposures are actual exposure times in seconds; the
    disturbance factor of frame k (the exposure-step event) multiplies them."""

    mode: ExposureMode
    max_exposure_s: float
    saturation_dn: float
    conversion_gain: float
    fps: float
    percentile: float = PERCENTILE
    target: float = TARGET_FRACTION
    settling_s: float = SETTLING_S
    min_exposure_s: float = MIN_EXPOSURE_S
    exposures_s: list[float] = field(default_factory=list)
    saturated_fraction: list[float] = field(default_factory=list)
    _base: float | None = None  # the AE's own exposure (before the disturbance)

    @property
    def alpha(self) -> float:
        """Fraction of the log-exposure error corrected per frame."""
        return lag_alpha(self.fps, self.settling_s)

    def _ideal(self, electrons_per_s: np.ndarray) -> float:
        """Ideal exposure from electrons per second of exposure (noise-free, per position)."""
        level = metered_level(electrons_per_s, self.conversion_gain, self.percentile)
        return ideal_exposure(
            level, 1.0, self.saturation_dn, (self.min_exposure_s, self.max_exposure_s), self.target
        )

    def start(self, electrons_per_s: np.ndarray) -> None:
        """Meter the first frame (the AE has settled before recording starts)."""
        self._base = self.max_exposure_s if self.mode == "fixed" else self._ideal(electrons_per_s)

    def exposure(self, disturbance: float = 1.0) -> float:
        """Actual exposure of the next frame to record, s."""
        if self._base is None:
            raise RuntimeError("AutoExposure.start must meter the first frame first")
        return self._base * disturbance

    def update(self, electrons_per_s: np.ndarray, exposure_s: float) -> None:
        """After recording a frame at `exposure_s`: the AE's base exposure for the next one."""
        if self.mode != "frame":
            return
        # the lag acts on the actual exposure (log domain); the base is what the AE commands
        self._base *= (self._ideal(electrons_per_s) / exposure_s) ** self.alpha

    def record(self, exposure_s: float, saturated_fraction: float) -> None:
        self.exposures_s.append(float(exposure_s))
        self.saturated_fraction.append(float(saturated_fraction))

    def meta(self) -> dict:
        """meta.json's `exposure` record."""
        sat = self.saturated_fraction
        return {
            "mode": self.mode,
            "rule": f"P{self.percentile:g} of raw mosaic DN before sensor noise, each position "
            f"binned {METER_BIN}x{METER_BIN} and {METER_MEDIAN}x{METER_MEDIAN} median-filtered "
            f"against MC noise, at {self.target:g} x saturation (generator/camera/exposure.py)",
            "percentile": self.percentile,
            "target_fraction_of_saturation": self.target,
            "settling_s": self.settling_s if self.mode == "frame" else None,
            "limits_s": [self.min_exposure_s, self.max_exposure_s],
            "exposure_s": self.exposures_s,
            "saturated_fraction": sat,
            "saturated_flag_fraction": SATURATED_FLAG_FRACTION,
            "saturated_frames": [k for k, v in enumerate(sat) if v > SATURATED_FLAG_FRACTION],
        }


def saturated_fraction(raw: np.ndarray, clip_dn: float) -> float:
    """Fraction of raw mosaic values at the clip code (SensorElectronics.raw_clip_dn)."""
    return float(np.count_nonzero(raw >= clip_dn) / raw.size)
