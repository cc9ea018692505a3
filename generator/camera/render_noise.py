"""Monte Carlo noise of a rendered frame against the camera's own noise (`hsuav sensor check
--scene`, benchmarks/bench_noise_budget.py).

Method (DESIGN.md "Sensor and radiometry"): the same frame is rendered twice with different
seeds, A and B. Both films go through the noise-free camera chain (electrons, K DN/e-, the
vendor correction matrix for the virtual bands), so the difference D = A - B carries only
rendering noise, propagated exactly like the sensor noise is. Per pixel and band:

    MC std     = sqrt(mean over a 5x5 window of D^2 / 2)          (window: a local estimate;
                                                                   1 pixel has one d.o.f.)
    sensor std = sqrt(C^2 @ (K^2 (e + e_dark + sigma_read^2) + 1/12))   (positions -> bands)

with e the mean signal electrons of the pixel's mosaic positions, C the correction matrix, K the
conversion gain (EMVA 1288 release 4.0 temporal noise model; PRNU and DSNU are fixed patterns,
not temporal noise). The pan uses its own sensor's K, dark signal and read noise. Reported per
virtual band and for the pan: the median and 95th percentile over pixels of MC std / sensor std.
The window estimate has about 50 degrees of freedom, so its own scatter (about 10 %) inflates
the 95th percentile slightly: the budget check is conservative. The MC variance that remains
(`mc_cov_dn2`, pooled over pixels, bands x bands) is what meta.json's noise_cov_dn2 adds to the
sensor's covariance.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from hsuav.generator.camera.spectral_camera import NoiseConfig, SpectralCamera

WINDOW = 5


@dataclass
class NoiseRatio:
    """MC std / sensor std: per virtual band (ascending wavelength) and for the pan."""

    band_median: list[float]
    band_p95: list[float]
    pan_median: float
    pan_p95: float
    mc_cov_dn2: list[list[float]]  # (25, 25) pooled MC covariance of the virtual bands, DN^2

    @property
    def bands_median(self) -> float:
        """Median over bands of the per-band median."""
        return float(np.median(self.band_median))

    @property
    def bands_p95(self) -> float:
        """The worst band's 95th percentile (the budget figure)."""
        return float(np.max(self.band_p95))

    @property
    def worst_p95(self) -> float:
        return max(self.bands_p95, self.pan_p95)

    def to_dict(self) -> dict:
        d = asdict(self)
        d.update(bands_median=self.bands_median, bands_p95=self.bands_p95)
        return d


def _window_mean(x: np.ndarray, k: int = WINDOW) -> np.ndarray:
    """Mean over a k x k pixel window of an (H, W) or (H, W, C) array (edges mirrored)."""
    from scipy.ndimage import uniform_filter

    size = (k, k) if x.ndim == 2 else (k, k, 1)
    return np.maximum(uniform_filter(x, size=size, mode="reflect"), 0.0)


def sensor_variance_dn2(noise: NoiseConfig, exposure_s: float, electrons: np.ndarray) -> np.ndarray:
    """Temporal variance (DN^2) of a dark-subtracted pixel with mean signal `electrons`."""
    k = noise.conversion_gain_dn_per_e
    dark = noise.dark_current_e_per_s * exposure_s if noise.enabled else 0.0
    read = noise.read_noise_e**2 if noise.enabled else 0.0
    return k**2 * (np.maximum(electrons, 0.0) + dark + read) + 1.0 / 12.0


def ratio(
    cam: SpectralCamera,
    cube_a: np.ndarray,
    cube_b: np.ndarray,
    pan_a: np.ndarray,
    pan_b: np.ndarray,
    gain: float = 1.0,
) -> NoiseRatio:
    """MC std / sensor std of two independent renders (films: (H, W, 25) positions and
    (Hp, Wp) pan)."""
    return ratio_of_differences(
        cam, (cube_a + cube_b) / 2, [cube_a - cube_b], (pan_a + pan_b) / 2, [pan_a - pan_b], gain
    )


def ratio_of_differences(
    cam: SpectralCamera,
    cube_mean: np.ndarray,
    cube_diffs: list[np.ndarray],
    pan_mean: np.ndarray | None,
    pan_diffs: list[np.ndarray],
    gain: float = 1.0,
) -> NoiseRatio:
    """MC std / sensor std from films of independent noise parts, each given as a difference
    D whose variance is twice that part's variance (D = A - B of two renders); the parts'
    variances add. Without a pan (None) its figures are NaN (the hires cube uses this)."""
    r, d_virtual = _band_ratio(cam, cube_mean, cube_diffs, gain)
    r = r.reshape(-1, 25)
    if pan_mean is None:
        pr = np.array([np.nan])
    else:
        pr = _pan_ratio(cam, pan_mean, pan_diffs, gain)
    cov = sum(d.reshape(-1, 25).T @ d.reshape(-1, 25) for d in d_virtual) / (2.0 * r.shape[0])
    return NoiseRatio(
        band_median=[float(v) for v in np.median(r, axis=0)],
        band_p95=[float(v) for v in np.percentile(r, 95, axis=0)],
        pan_median=float(np.median(pr)),
        pan_p95=float(np.percentile(pr, 95)),
        mc_cov_dn2=np.asarray(cov).tolist(),
    )


def film_quantile(
    cam: SpectralCamera,
    kind: str,
    mean: np.ndarray,
    diffs: list[np.ndarray],
    gain: float = 1.0,
    q: float = 95.0,
) -> float:
    """The budget figure of one sensor's film at percentile `q` from the same inputs as
    ratio_of_differences: the worst virtual band's q-th percentile over pixels of MC std /
    sensor std for 'cube' or 'hires' ((H, W, 25) positions), the pan's for 'pan' ((Hp, Wp)
    or (Hp, Wp, 1)). At q = 95 it is NoiseRatio.bands_p95 / pan_p95."""
    if kind == "pan":
        return float(np.percentile(_pan_ratio(cam, mean, diffs, gain), q))
    r = _band_ratio(cam, mean, diffs, gain)[0].reshape(-1, 25)
    return float(np.percentile(r, q, axis=0).max())


def band_ratio_map(
    cam: SpectralCamera, cube_mean: np.ndarray, cube_diffs: list[np.ndarray], gain: float = 1.0
) -> np.ndarray:
    """(H, W, 25) per-pixel MC std / sensor std of the virtual bands (ascending wavelength),
    from the same inputs as ratio_of_differences."""
    return _band_ratio(cam, cube_mean, cube_diffs, gain)[0]


def _band_ratio(cam: SpectralCamera, cube_mean, cube_diffs, gain: float):
    cfg = cam.config
    k = cfg.noise.conversion_gain_dn_per_e
    e_unit = cam.electrons_per_unit() * gain
    corr = cam.correction.astype(np.float64)
    d_virtual = [(d.astype(np.float64) * (e_unit * k)) @ corr.T for d in cube_diffs]
    mc_var = _window_mean(sum(d**2 for d in d_virtual)) / 2.0
    pos_var = sensor_variance_dn2(cfg.noise, cfg.exposure_s, cube_mean.astype(np.float64) * e_unit)
    return np.sqrt(mc_var / (pos_var @ (corr**2).T)), d_virtual


def _pan_ratio(cam: SpectralCamera, pan_mean, pan_diffs, gain: float) -> np.ndarray:
    cfg = cam.config
    pk = cfg.pan_noise.conversion_gain_dn_per_e
    pe = cam.pan_electrons_per_unit() * gain
    pan_mc = _window_mean(sum((d.astype(np.float64) * (pe * pk)) ** 2 for d in pan_diffs)) / 2.0
    pan_sensor = sensor_variance_dn2(
        cfg.pan_noise, cfg.pan_exposure_s, pan_mean.astype(np.float64) * pe
    )
    return np.sqrt(pan_mc / pan_sensor).ravel()
