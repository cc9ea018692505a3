"""PCA+BM3D denoising (trackers/preprocess/denoise.py) on synthetic and rendered cubes."""

from __future__ import annotations

import numpy as np
import pytest

from hsuav.eval.quality import mpsnr
from hsuav.testing.spectral import scene
from hsuav.trackers.preprocess import PreprocessError
from hsuav.trackers.preprocess.denoise import DenoiseParams, denoise_cube
from hsuav.trackers.preprocess.pca import fit_pca


def _noisy(cube: np.ndarray, sigma: float, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return (cube + rng.standard_normal(cube.shape) * sigma).astype(np.float32)


def test_pca_bm3d_synthetic_gain() -> None:
    _, clean, _ = scene(64, 96)
    noisy = _noisy(clean, 20.0)
    p0 = mpsnr(clean, noisy)
    shrink, _ = denoise_cube(noisy, DenoiseParams(max_bm3d=0))
    full, rep = denoise_cube(noisy)
    assert rep.bm3d_components == [0, 1, 2]  # the three signal components of the scene
    assert mpsnr(clean, shrink) > p0 + 5.0  # dropping noise-only components
    assert mpsnr(clean, full) > mpsnr(clean, shrink) + 3.0  # BM3D on the signal components
    np.testing.assert_allclose(rep.sigma[3:], 20.0, rtol=0.12)  # noise-only components


def test_sigma_override_and_basis() -> None:
    _, clean, _ = scene(32, 48)
    noisy = _noisy(clean, 10.0)
    basis = fit_pca(noisy)
    out, rep = denoise_cube(noisy, DenoiseParams(sigma=10.0), basis=basis)
    assert np.allclose(rep.sigma, 10.0)
    assert mpsnr(clean, out) > mpsnr(clean, noisy) + 3
    same, _ = denoise_cube(noisy, DenoiseParams(sigma=0.0))
    np.testing.assert_allclose(same, noisy, atol=1e-3)  # sigma 0: nothing removed, exact inverse


def test_keep_components_by_count_or_variance() -> None:
    _, clean, _ = scene(64, 96)
    noisy = _noisy(clean, 20.0)
    out3, rep3 = denoise_cube(noisy, DenoiseParams(n_components=3))
    basis = fit_pca(noisy)
    assert np.abs(basis.transform(out3)[..., 3:]).max() < 1e-2  # dropped exactly
    assert (rep3.gains[3:] == 0).all()
    out1, rep1 = denoise_cube(noisy, DenoiseParams(n_components=1))
    assert rep1.bm3d_components == [0]
    assert mpsnr(clean, out3) > mpsnr(clean, out1) + 3
    outv, _ = denoise_cube(noisy, DenoiseParams(variance=0.5))
    assert np.isfinite(outv).all()
    with pytest.raises(PreprocessError, match="at most 25"):
        denoise_cube(noisy, DenoiseParams(n_components=40))


def test_denoise_bad_input() -> None:
    _, clean, _ = scene(32, 48)
    noisy = _noisy(clean, 10.0)
    with pytest.raises(PreprocessError, match="sigmas given"):
        denoise_cube(noisy, DenoiseParams(sigma=(1.0, 2.0)))
    with pytest.raises(PreprocessError, match="smaller than one 8x8"):
        denoise_cube(noisy[:6])
    with pytest.raises(PreprocessError, match="expected an"):
        denoise_cube(noisy[..., 0])
    bad = noisy.copy()
    bad[2, 3, :] = np.nan
    with pytest.raises(PreprocessError, match="25 NaN/inf values in 1 pixels"):
        denoise_cube(bad)
    out, rep = denoise_cube(bad, DenoiseParams(nan_policy="fill"))
    assert rep.nan_filled == 25 and np.isfinite(out).all()
    const = noisy.copy()
    const[..., 4] = 50.0
    out, _ = denoise_cube(const)
    assert np.isfinite(out).all()
    assert np.abs(out[..., 4] - 50.0).max() < 1.0


RENDER_CONFIG = """\
name: preprocess-test
seed: 11
backgrounds:
  building: {frames: {test: 2}, sequence_frames: 2}
  tile: {frames: {test: 2}, sequence_frames: 2}
  glass: {frames: {test: 2}, sequence_frames: 2}
  sky: {frames: {test: 2}, sequence_frames: 2}
  wood: {frames: {test: 2}, sequence_frames: 2}
camera:
  width: 160
  height: 88
  focal_length_mm: [12, 24]
  quality: default
outputs: {raw: false, clean: true, mask: true}
"""


@pytest.fixture(scope="module")
def rendered_backgrounds(tmp_path_factory):
    """One 2-frame 160x88 sequence per background, rendered at the *default* quality (~40 s).

    Not conftest's draft `rendered_demo`: draft renders (independent sampler, 16 spp) leave
    Monte Carlo noise of ~13 % CV in the 'clean' cube itself, larger than the sensor noise, so
    a denoiser cannot be scored against it (docs/preprocessing.md)."""
    from hsuav.generator.generate import generate

    base = tmp_path_factory.mktemp("pp_render")
    cfg = base / "preprocess-test.yaml"
    cfg.write_text(RENDER_CONFIG)
    summary = generate(cfg, base / "dataset", workers=2)
    assert not summary.failures, summary.failures
    return base / "dataset"


@pytest.mark.render
@pytest.mark.parametrize(
    "background",
    [
        "building",
        "tile",
        "glass",
        "sky",
        "wood",
    ],
)
def test_pca_bm3d_on_rendered_cubes(rendered_backgrounds, background) -> None:
    """Rendered noisy cubes against their noise-free ('clean') cubes, per background."""
    from hsuav.dataset import Dataset

    seqs = [s for s in Dataset(rendered_backgrounds) if s.meta.get("background") == background]
    assert seqs, background
    for seq in seqs:
        for t in range(seq.n_frames):
            noisy, clean = seq.cube_dn(t), seq.read("clean", t)
            out, _ = denoise_cube(noisy)
            gain = mpsnr(clean, out) - mpsnr(clean, noisy)
            print(f"{background} frame {t}: MPSNR gain {gain:+.2f} dB")
            # must raise PSNR; the smallest measured gain (tile, textured) is ~+0.4 dB because
            # the MAD sigma overestimates there (docs/preprocessing.md, "Noise level")
            assert gain > 0.1, (seq.id, background, t, gain)


@pytest.mark.render
def test_pca_fusion_on_rendered_cubes(rendered_backgrounds) -> None:
    """Wald's protocol on rendered frames: fusion beats bicubic on ERGAS and PSNR, SAM <= +1 deg."""
    from hsuav.dataset import Dataset
    from hsuav.eval import quality as Q
    from hsuav.trackers.preprocess.fusion import pca_pansharpen, upsample_cube

    for seq in Dataset(rendered_backgrounds):
        f = seq.frame(0)
        ref, low, pan_low = Q.wald_inputs(f.cube, f.pan, f.pan_scale)
        fused = pca_pansharpen(low, pan_low, f.pan_scale)
        bic = upsample_cube(low, f.pan_scale)
        bg = seq.meta.get("background")
        assert Q.ergas(ref, fused, 2) < Q.ergas(ref, bic, 2), bg
        assert Q.mpsnr(ref, fused) > Q.mpsnr(ref, bic), bg
        assert Q.sam(ref, fused) <= Q.sam(ref, bic) + 1.0, bg


def test_noise_covariance_gives_component_sigmas() -> None:
    """Anisotropic band noise: sigmas from the known covariance beat the MAD estimate's
    over-smoothing, and match the empirical component noise."""
    _, clean, _ = scene(64, 96)
    band_sigma = np.linspace(5.0, 30.0, 25)
    rng = np.random.default_rng(4)
    noisy = (clean + rng.standard_normal(clean.shape) * band_sigma).astype(np.float32)
    cov = tuple(map(tuple, np.diag(band_sigma**2)))
    basis = fit_pca(noisy)
    out, rep = denoise_cube(noisy, DenoiseParams(noise_cov=cov), basis=basis)
    true = (basis.transform(noisy) - basis.transform(clean)).std(axis=(0, 1))
    np.testing.assert_allclose(rep.sigma, true, rtol=0.1)
    assert mpsnr(clean, out) > mpsnr(clean, noisy) + 5
    with pytest.raises(PreprocessError, match="25x25"):
        denoise_cube(noisy, DenoiseParams(noise_cov=((1.0,),)))
