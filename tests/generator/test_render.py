"""The renderer's estimators are unbiased: light split and still-background control variate
against plain renders; sampler counts are honoured or refused; the GPU path; the noise check."""

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from hsuav.generator import material_library as materials
from hsuav.generator import mitsuba_setup
from hsuav.generator.camera.spectral_camera import CameraConfig, SpectralCamera
from hsuav.generator.radiometry import AtmosphereConfig, clear_sky
from hsuav.generator.render import (
    CameraPose,
    Lights,
    QualityError,
    RenderQuality,
    SceneRenderer,
    Surface,
    check_count,
    surface_shapes,
)
from hsuav.generator.specs import BACKGROUNDS, SequencePlan, load_background, load_dataset
from hsuav.generator.static_background import StaticBackground, pose_key
from hsuav.generator.world import World

# independent sampler: renders with different seeds are independent, so standard errors over
# seeds are honest (ldsampler's scrambling makes seeds only nearly independent)
SPLIT = RenderQuality(sampler="independent", cube_sun_spp=16, cube_sky_spp=16, pan_sun_spp=1,
                      pan_sky_spp=1)  # fmt: skip
COMBINED = RenderQuality(light="combined", sampler="independent", cube_sun_spp=64,
                         cube_sky_spp=0, pan_sun_spp=1, pan_sky_spp=0)  # fmt: skip


def _mean_and_se(render, seeds) -> tuple[np.ndarray, np.ndarray]:
    films = np.stack([render(s).sum(axis=-1) for s in seeds])  # channel sum per pixel
    return films.mean(axis=0), films.std(axis=0, ddof=1) / math.sqrt(len(seeds))


def _agree(a, sa, b, sb, region=None) -> tuple[float, float]:
    """(|mean z| over the region, fraction of region pixels with |z| > 4)."""
    z = (a - b) / np.sqrt(sa**2 + sb**2 + 1e-30)
    if region is not None:
        z = z[region]
    return float(abs(z.mean())), float((abs(z) > 4).mean())


@pytest.mark.render
@pytest.mark.parametrize("background", BACKGROUNDS)
def test_light_split_agrees_with_a_plain_high_spp_render(background):
    mi = mitsuba_setup.load()
    spec = load_dataset("tests/data/tiny.yaml")
    spec = spec.model_copy(
        update={"camera": spec.camera.model_copy(update={"width": 32, "height": 18})}
    )
    plan = SequencePlan(
        id=f"u_{background}", background=background, frames=2, seed=3, uav_type="quadcopter"
    )
    bg = load_background(f"backgrounds/{background}.yaml")
    split = World(mi, plan, spec, bg, SPLIT)
    split.apply(0.0, 0)
    plain = World(mi, plan, spec, bg, COMBINED)
    plain.apply(0.0, 0)
    a, sa = _mean_and_se(split.renderer.render_cube, range(100, 106))
    b, sb = _mean_and_se(plain.renderer.render_cube, range(200, 206))
    mean_z, tails = _agree(a, sa, b, sb)
    assert mean_z < 0.5 and tails < 0.02
    # the frame total agrees within its standard error (a bias of a light would show here)
    tot_z = (a.sum() - b.sum()) / math.sqrt((sa**2).sum() + (sb**2).sum())
    assert abs(tot_z) < 4.0
    mask = split.renderer.render_mask()
    if mask.any():
        assert abs((a[mask] - b[mask]).sum()) < 4 * math.sqrt((sa[mask] ** 2 + sb[mask] ** 2).sum())


def _shadow_mirror_scene(mi, quality, windows=None):
    """A grey wall 30 m ahead, a mirror beside it turned toward a small box that floats in
    front of the wall: the camera sees the box, its shadow on the wall (sun low in the south,
    behind the camera) and its reflection in the mirror."""
    from hsuav.generator.meshes import box, mitsuba_mesh

    T = mi.ScalarTransform4f
    cam = SpectralCamera(CameraConfig(width=48, height=24, focal_length_mm=5.0))
    sky = clear_sky(AtmosphereConfig(sun_zenith_deg=60.0, sun_azimuth_deg=180.0))
    wall = Surface("wall", {"type": "rectangle", "to_world": T().translate([-2, 30, 0])
                   .rotate([1, 0, 0], 90.0).scale([2.2, 2.2, 1])}, materials.grey(0.5))  # fmt: skip
    shapes = surface_shapes([wall])
    m = box((0.6, 0.6, 0.6), (-2.0, 28.8, 1.0))
    shapes["target"] = mitsuba_mesh(
        mi, "target", np.asarray(m.vertices), np.asarray(m.faces), materials.bsdf("abs_white")
    )
    shapes["mirror"] = {
        "type": "rectangle",
        "to_world": T().translate([2.5, 30, 0]).rotate([0, 0, 1], -41.0)
        .rotate([1, 0, 0], 90.0).scale([1.5, 2.2, 1]),
        "bsdf": {"type": "conductor", "eta": 0.0, "k": 1.0e4},
    }  # fmt: skip
    pose = CameraPose((0, 0, 0), (0, 30, 0), (0, 0, 1))
    lights = Lights(sky)
    full = SceneRenderer(mi, cam, pose, quality, lights, shapes, ["target"])
    key = pose_key(pose.origin, pose.target, pose.up)
    sb = StaticBackground(mi, full, pose, lights, shapes, ["target"], windows and {key: windows})
    return full, sb, key


@pytest.mark.render
def test_still_background_control_variate_is_unbiased_on_target_shadow_and_reflection():
    mi = mitsuba_setup.load()
    q = RenderQuality(sampler="independent", cube_sun_spp=16, cube_sky_spp=16, pan_sun_spp=1,
                      pan_sky_spp=1, static_background=True, still_divisor=4,
                      background_spp=64, background_renders=1)  # fmt: skip
    full, sb, key = _shadow_mirror_scene(mi, q)
    cv = [sb.render("cube", s, key, clean_seed=9)[0].sum(axis=-1) for s in range(10, 18)]
    plain = [full.render_cube(s).sum(axis=-1) for s in range(50, 58)]
    b_hi = sb._clean_for(key, "cube", "sun", 9)[0] + sb._clean_for(key, "cube", "sky", 9)[0]
    b_hi = b_hi.sum(axis=-1)
    a, sa = np.mean(cv, axis=0), np.std(cv, axis=0, ddof=1) / math.sqrt(len(cv))
    # B_hi is shared by every CV estimate: its noise is a common offset, not in `sa`
    d_hi = sum(sb._clean_for(key, "cube", p, 9)[1].sum(axis=-1) ** 2 for p in ("sun", "sky"))
    sa = np.sqrt(sa**2 + d_hi)
    b, sb_ = np.mean(plain, axis=0), np.std(plain, axis=0, ddof=1) / math.sqrt(len(plain))
    target = full.render_mask()
    bg_only = full.render_mask(["wall"]) | full.render_mask(["mirror"])
    moved = np.abs(cv[0] - b_hi) > 0  # pixels whose paths met the target in that draw
    shadow = full.render_mask(["wall"]) & (b < 0.7 * b_hi) & ~target
    reflection = full.render_mask(["mirror"]) & moved & ~target
    assert target.sum() >= 4 and shadow.sum() >= 4 and reflection.sum() >= 2
    for region in (target, shadow, reflection):
        diff = (a[region] - b[region]).sum()
        assert abs(diff) < 4 * math.sqrt((sa[region] ** 2 + sb_[region] ** 2).sum())
    # pixels whose paths never meet the target take the clean background exactly
    untouched = bg_only & ~moved
    assert untouched.mean() > 0.5
    np.testing.assert_array_equal(cv[0][untouched], b_hi[untouched])


def test_sample_counts_the_sampler_cannot_honour_are_refused():
    with pytest.raises(QualityError, match="cannot render exactly 32"):
        check_count("ldsampler", 32, "cube")
    assert check_count("ldsampler", 64, "cube") == 64
    assert check_count("independent", 37, "cube") == 37
    with pytest.raises(ValueError, match="ldsampler cannot render exactly 128"):
        RenderQuality(cube_sun_spp=128)
    with pytest.raises(ValueError, match="still_divisor"):
        RenderQuality(cube_sky_spp=4, pan_sky_spp=4, static_background=True, still_divisor=2)
    with pytest.raises(QualityError, match="unknown render quality"):
        RenderQuality.preset("best")
    for name in ("legacy", "draft", "default", "high"):
        RenderQuality.preset(name)


def _cuda_usable() -> bool:
    return mitsuba_setup.usable_variants().get(mitsuba_setup.GPU_VARIANT) == "ok"


FRAME_MEANS = """
import json, sys
import numpy as np
from hsuav.generator import mitsuba_setup
from hsuav.generator.render import RenderQuality
from hsuav.generator.specs import SequencePlan, load_background, load_dataset
from hsuav.generator.world import World
mi = mitsuba_setup.load(sys.argv[1])
spec = load_dataset("tests/data/tiny.yaml")
plan = SequencePlan(id="g", background="building", frames=2, seed=3, uav_type="quadcopter")
w = World(mi, plan, spec, load_background("backgrounds/building.yaml"),
          RenderQuality.preset("default"))
w.apply(0.0, 0)
films = [w.renderer.render_cube(s) for s in (1, 2)]
print(json.dumps({"variant": mi.variant(), "mean": np.mean(films, axis=(0, 1, 2)).tolist(),
                  "se": (np.abs(films[0] - films[1]).mean(axis=(0, 1)) / 2).tolist()}))
"""


@pytest.mark.render
@pytest.mark.skipif(
    not os.path.exists("/dev/nvidiactl") and not os.path.exists("/dev/nvidia0"),
    reason="no NVIDIA GPU on this machine: the cuda_ad_spectral path cannot run here",
)
def test_gpu_variant_renders_the_same_images_as_llvm():
    if not _cuda_usable():
        pytest.skip("a GPU device exists but cuda_ad_spectral cannot be activated (driver?)")
    out = {}
    for v in (mitsuba_setup.CPU_VARIANT, mitsuba_setup.GPU_VARIANT):
        proc = subprocess.run(
            [sys.executable, "-c", FRAME_MEANS, v], capture_output=True, text=True, timeout=600
        )
        assert proc.returncode == 0, proc.stderr[-2000:]
        out[v] = json.loads(proc.stdout.strip().splitlines()[-1])
    cpu, gpu = out[mitsuba_setup.CPU_VARIANT], out[mitsuba_setup.GPU_VARIANT]
    assert gpu["variant"] == mitsuba_setup.GPU_VARIANT
    # frame means per mosaic position agree within 1 % (MC noise of the frame mean is far less)
    np.testing.assert_allclose(gpu["mean"], cpu["mean"], rtol=0.01)


@pytest.mark.render
def test_sensor_check_scene_reports_mc_over_sensor_per_band_and_pan():
    proc = subprocess.run(
        [sys.executable, "-m", "hsuav.cli", "sensor", "check", "--scene", "tile",
         "--size", "40x22", "--quality", "draft", "--json"],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-2000:]
    res = json.loads(proc.stdout)
    moving = res["moving"]
    assert len(moving["band_median"]) == 25 and len(moving["band_p95"]) == 25
    assert all(p >= m > 0 for m, p in zip(moving["band_median"], moving["band_p95"]))
    assert moving["pan_p95"] >= moving["pan_median"] > 0 and moving["frame_s"] > 0
    # draft: few samples, far above the sensor noise in some band (the check can see noise)
    assert moving["bands_p95"] > 0.3
    bad = subprocess.run(
        [sys.executable, "-m", "hsuav.cli", "sensor", "check", "--scene", "lake"],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert bad.returncode == 1 and "unknown background 'lake'" in bad.stderr + bad.stdout


def test_rendered_meta_records_render_noise_and_its_covariance(rendered_demo):
    from hsuav.dataset import Dataset

    ds = Dataset(rendered_demo)
    meta = ds.sequence(ds.ids()[0]).meta
    render = meta["render"]
    assert render["quality"]["name"] == "draft"
    mode = render["noise"]["moving"]
    assert mode["frames"] == 3 and len(mode["band_p95"]) == 25 and "hires" in mode
    assert render["mc_over_sensor_p95"] == max(mode["bands_p95"], mode["pan_p95"])
    assert meta["cube"]["noise_cov_includes"].endswith("rendering (MC) noise")


def test_control_variate_frames_keep_honoured_counts_under_motion_blur():
    from hsuav.generator.static_background import still_divisor

    q = RenderQuality.preset("default")  # pan 16 spp per pass, cube 64, still_divisor 4
    assert still_divisor(q, "pan", "sun") == 4  # 16 / 4 = 4: honoured
    assert still_divisor(q, "cube", "sky") == 4  # 64 / 4 = 16
    # sub-frames of a blurred still frame follow the plain frames' rule from the sharp
    # control-variate count: never below it (a 4 x 4 split would lose the cube's strata)
    assert q.subframe_spp("cube", "sky", 4, divisor=4) == 16
    assert q.subframe_spp("pan", "sun", 4, divisor=4) == 4
    assert q.subframe_spp("cube", "sun", 1, divisor=4) == 16
    high = RenderQuality.preset("high")  # cube 256: 256 / 4 = 64 per sharp frame
    assert high.subframe_spp("cube", "sun", 4, divisor=4) == 64


def test_motion_blur_subframes_keep_the_stratified_samplers_floor():
    """Known counts of RenderQuality.subframe_spp: the independent sampler splits the pass's
    count; ldsampler splits only down to its strata floor (cube 64, pan 16)."""
    default, high, draft = (RenderQuality.preset(n) for n in ("default", "high", "draft"))
    assert default.subframe_spp("cube", "sun", 1) == 64
    assert default.subframe_spp("cube", "sun", 4) == 64  # 4 x 16 would lose the strata
    assert default.subframe_spp("pan", "sky", 4) == 16
    assert high.subframe_spp("cube", "sky", 4) == 64  # 256 / 4
    assert high.subframe_spp("hires", "sun", 2) == 64  # 128 is not a power of 4: down to 64
    assert high.subframe_spp("pan", "sun", 4) == 16
    assert draft.subframe_spp("cube", "sun", 4) == 2  # independent: 8 / 4, same total


def test_an_independent_subframe_renders_at_least_one_sample_and_zero_is_refused():
    """Fewer samples than sub-frames: each sub-frame renders 1 sample (before: 0, which
    mi.render takes as 'the sensor's own count', so every sub-frame rendered the full count);
    a pass asked to render 0 samples is refused."""
    draft = RenderQuality.preset("draft")
    one = draft.model_copy(update={"cube_sun_spp": 2, "cube_sky_spp": 1})
    assert one.subframe_spp("cube", "sun", 4) == 1
    assert one.subframe_spp("cube", "sky", 4) == 1
    assert one.subframe_spp("cube", "sun", 2) == 1
    mi = mitsuba_setup.load()
    r, _, _ = _shadow_mirror_scene(mi, draft)
    with pytest.raises(QualityError, match="0 spp"):
        r.render_pass("cube", "sun", 1, spp=0)


def test_largest_honoured_count_and_the_preview_count():
    """ldsampler honours powers of 4, independent every count: known answers."""
    from hsuav.generator.render import largest_honoured
    from hsuav.generator.sequence import _preview_count

    assert largest_honoured("ldsampler", 63) == 16
    assert largest_honoured("ldsampler", 64) == 64
    assert largest_honoured("ldsampler", 64, above=64) == 0
    assert largest_honoured("ldsampler", 15, above=4) == 0
    assert largest_honoured("independent", 7, above=3) == 7
    assert _preview_count("ldsampler", 256) == 64  # a quarter
    assert _preview_count("ldsampler", 64) == 16
    assert _preview_count("ldsampler", 16) == 4
    assert _preview_count("ldsampler", 2) == 2  # nothing below: the pass's own count
    assert _preview_count("independent", 10) == 2
