"""Auto-exposure: percentile metering on an analytic scene, the first-order settling, the
exposure-step event under each mode, and the per-frame record in meta.json."""

import json
import math

import numpy as np
import pytest

from hsuav.generator import mitsuba_setup
from hsuav.generator.camera.electronics import SensorElectronics
from hsuav.generator.camera.exposure import (
    PERCENTILE,
    TARGET_FRACTION,
    AutoExposure,
    metered_level,
    metering_film,
    saturated_fraction,
)
from hsuav.generator.camera.spectral_camera import CameraConfig, SpectralCamera
from hsuav.generator.radiometry import SunSky
from hsuav.generator.render import CameraPose, RenderQuality, SceneRenderer
from hsuav.generator.sequence import render_world
from hsuav.generator.specs import Event, SequencePlan, load_background, load_dataset
from hsuav.generator.spectra import GRID_NM
from hsuav.generator.world import World


def _ae(cam: SpectralCamera, mode="frame", fps=25.0) -> AutoExposure:
    cfg = cam.config
    elec = SensorElectronics(cfg.noise, (5, 5), cfg.exposure_s)
    return AutoExposure(
        mode=mode,
        max_exposure_s=cfg.exposure_s,
        saturation_dn=elec.saturation_dn,
        conversion_gain=cfg.noise.conversion_gain_dn_per_e,
        fps=fps,
    )


def test_metering_a_uniform_emitter_puts_the_percentile_at_the_target():
    # the camera sees only a uniform environment of known radiance: every pixel's position
    # signal is the analytic integral, so the metered percentile is the brightest position's
    # (at the default preset's 64 spp; the meter's smoothing takes out most of the MC noise
    # left, test_metering_a_noisy_film_gives_the_noise_free_answer)
    mi = mitsuba_setup.load()
    cam = SpectralCamera(CameraConfig(width=24, height=16))
    radiance = np.full(GRID_NM.shape, 0.4)  # ~1.6x a sunlit white panel: AE must shorten
    zero = np.zeros_like(radiance)
    sky = SunSky(dni=zero, sky_radiance=radiance, extraterrestrial=zero, sun_direction=(0, 0, -1))
    pose = CameraPose((0, 0, 0), (0, 1, 0), (0, 0, 1))
    r = SceneRenderer.from_surfaces(mi, cam, pose, sky, [], RenderQuality.preset("default"))
    film = r.render_cube(0)
    ae = _ae(cam)
    ae.start(film * np.float32(cam.electrons_per_unit(1.0)))
    x = ae.exposure()
    k = cam.config.noise.conversion_gain_dn_per_e
    brightest_dn = cam.analytic_position_electrons(radiance).max() * x / cam.config.exposure_s * k
    assert x < cam.config.exposure_s
    assert brightest_dn == pytest.approx(TARGET_FRACTION * ae.saturation_dn, rel=0.02)
    # a dim emitter is not pushed past the maximum exposure (the AE's upper limit)
    ae.start(film * np.float32(cam.electrons_per_unit(1.0) * 1e-3))
    assert ae.exposure() == cam.config.exposure_s


def _sky_like_film() -> np.ndarray:
    """A noise-free analytic film: a vertical gradient (0.5-1.0) with a per-position spectral
    slope (0.6-1.0) and a 20x24 px block 1.4x brighter (a sunlit cloud), 68x128x25."""
    rows = np.linspace(0.5, 1.0, 68, dtype=np.float32)[:, None, None]
    film = np.broadcast_to(rows * np.linspace(0.6, 1.0, 25, dtype=np.float32), (68, 128, 25))
    film = film.copy()
    film[10:30, 20:44] *= np.float32(1.4)
    return film


def _with_mc_noise(film: np.ndarray, cv: float, seed: int) -> np.ndarray:
    """`film` with Monte Carlo-like noise: Gaussian of std cv x value, and 0.1 % fireflies
    (values 10x too bright, the rare high-throughput paths of a low-spp render)."""
    rng = np.random.default_rng(seed)
    noisy = film * (1.0 + cv * rng.standard_normal(film.shape)).astype(np.float32)
    noisy[rng.random(film.shape) < 0.001] *= np.float32(10.0)
    return noisy


def test_metering_a_noise_free_film_keeps_its_percentile():
    # binning and the median keep gradients and step edges: a noise-free film meters as its
    # own percentile (within 0.5 %: the block's edge pixels are what the 6x6 footprint moves)
    film = _sky_like_film()
    assert metered_level(film, 2.0, PERCENTILE) == pytest.approx(
        2.0 * np.percentile(film, PERCENTILE), rel=0.005
    )
    assert metering_film(film[:5, :7, 0]).shape == (2, 3, 1)  # odd edge rows/columns left out


@pytest.mark.parametrize(
    ("cv", "tolerance", "raw_at_least"), [(0.1, 0.015, 1.08), (0.3, 0.06, 1.35)]
)
def test_metering_a_noisy_film_gives_the_noise_free_answer(cv, tolerance, raw_at_least):
    # cv 0.3 is draft's MC noise per position value in the 4-spp sky pass; the percentile of
    # the noisy film itself is 1.08x (cv 0.1) and 1.43x (cv 0.3) too bright, the exposure that
    # much too short: the meter's answer is the noise-free one within `tolerance`
    clean = np.percentile(_sky_like_film(), PERCENTILE)
    for seed in range(3):
        noisy = _with_mc_noise(_sky_like_film(), cv, seed)
        assert np.percentile(noisy, PERCENTILE) > raw_at_least * clean  # the failure it fixes
        assert metered_level(noisy, 1.0, PERCENTILE) == pytest.approx(clean, rel=tolerance)


def test_metering_a_noisy_flat_film_worst_case():
    # a flat film is the meter's worst case (its whole top tail is noise): at cv 0.1 the
    # metered level is within 6 % of the flat value, the raw percentile 1.26x
    flat = np.ones((68, 128, 25), np.float32)
    noisy = _with_mc_noise(flat, 0.1, 0)
    assert np.percentile(noisy, PERCENTILE) > 1.2
    assert metered_level(noisy, 1.0, PERCENTILE) == pytest.approx(1.0, abs=0.06)


def test_frame_mode_settles_with_its_first_order_lag():
    cam = SpectralCamera()
    ae = _ae(cam)
    rng = np.random.default_rng(0)
    scene = rng.uniform(0.5, 1.0, (20, 30, 25)).astype(np.float32)
    per_s = scene * np.float32(2e7)  # electrons per second of exposure: bright

    def ideal(e):
        level = metered_level(e, cam.config.noise.conversion_gain_dn_per_e, PERCENTILE)
        return TARGET_FRACTION * ae.saturation_dn / level

    ae.start(per_s)
    assert ae.exposure() == pytest.approx(ideal(per_s), rel=1e-6)
    brighter = per_s * 3.0  # the scene brightens 3x from the next frame on
    errs = []
    for _ in range(6):
        x = ae.exposure()
        errs.append(math.log(x / ideal(brighter)))
        ae.update(brighter, x)
    assert errs[0] == pytest.approx(math.log(3.0), rel=1e-6)
    ratios = np.array(errs[1:]) / np.array(errs[:-1])
    assert np.allclose(ratios, math.exp(-1.0 / (25.0 * 0.2)), rtol=1e-5)
    # sequence mode meters once and holds
    held = _ae(cam, mode="sequence")
    held.start(per_s)
    held.update(brighter, held.exposure())
    assert held.exposure() == pytest.approx(ideal(per_s), rel=1e-6)
    # fixed mode: the configured exposure, the step's factor on top (the behaviour before AE)
    fixed = _ae(cam, mode="fixed")
    fixed.start(per_s)
    fixed.update(brighter, fixed.exposure())
    assert fixed.exposure(2.0) == 2.0 * cam.config.exposure_s


def test_saturated_fraction_counts_clipped_raw_values():
    el = SensorElectronics(CameraConfig().noise, (10, 10), 1e-3)
    e = np.full((10, 10), 100.0)
    e[0, :3] = 1e6
    raw = el.expose(e, np.random.default_rng(0))
    assert saturated_fraction(raw, el.raw_clip_dn) == pytest.approx(0.03)


@pytest.mark.render
def test_exposure_step_event_under_auto_exposure(tmp_path):
    mode = "frame"
    mi = mitsuba_setup.load()
    spec = load_dataset("tests/data/tiny.yaml")
    spec = spec.model_copy(
        update={
            "camera": spec.camera.model_copy(
                update={"exposure_mode": mode, "width": 48, "height": 28}
            )
        }
    )
    plan = SequencePlan(
        id=f"step_{mode}",
        background="sky",
        frames=5,
        seed=3,
        uav_type="quadcopter",
        waypoints=[(0.0, -0.1, 0.0, 60.0), (0.16, 0.1, 0.0, 60.0)],
        events=[Event(type="exposure_step", start=2, end=2, params={"factor": 2.0})],
    )
    world = World(mi, plan, spec, load_background("backgrounds/sky.yaml"))
    spec_outputs = spec.outputs.model_copy(update={"hires": False})
    render_world(tmp_path, world, {"background": "sky"}, spec_outputs)
    meta = json.loads((tmp_path / "sequences" / plan.id / "meta.json").read_text())
    ex = meta["exposure"]
    x = np.array(ex["exposure_s"])
    assert ex["mode"] == mode and len(x) == 5 and len(ex["saturated_fraction"]) == 5
    assert x[2] / x[1] == pytest.approx(2.0, rel=0.05)  # the step itself
    # the AE corrects the step over its settling time: back toward its limit, 1/alpha lag
    assert x[1] <= 8e-4 * (1 + 1e-9) and x[3] < x[2] and x[4] < x[3]
    alpha = 1.0 - math.exp(-1.0 / (25.0 * 0.2))
    assert math.log(x[3] / x[1]) == pytest.approx((1 - alpha) * math.log(x[2] / x[1]), rel=0.1)
