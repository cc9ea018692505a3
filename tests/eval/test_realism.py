"""The realism report against known answers: synthetic 1/f^alpha images give their slope back,
a painted target gives its Weber contrast and spectral angle, a raw mosaic with known clipped
pixels its saturated fraction, a target at known ranges and pixel positions its speed; and the
`hsuav realism` command on a written dataset."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from hsuav import groundtruth as gtmod
from hsuav.dataset import ArraySpec, SequenceReader, SequenceWriter, write_index
from hsuav.eval import realism as rl
from hsuav.generator.trajectory import MAX_SPEED_MPS


def power_law_image(alpha: float, shape: tuple[int, int], seed: int = 0) -> np.ndarray:
    """Random-phase image whose amplitude spectrum falls as 1/f^alpha (f in cycles/pixel)."""
    rng = np.random.default_rng(seed)
    h, w = shape
    fy, fx = np.meshgrid(np.fft.fftfreq(h), np.fft.fftfreq(w), indexing="ij")
    f = np.hypot(fx, fy)
    f[0, 0] = 1.0
    spec = f**-alpha * np.exp(2j * np.pi * rng.random(shape))
    spec[0, 0] = 0.0
    return np.real(np.fft.ifft2(spec))


@pytest.mark.parametrize("alpha", [0.6, 1.0, 1.5])
def test_power_law_image_gives_its_slope_back(alpha):
    slopes = [rl.spectrum_slope(power_law_image(alpha, (216, 408), s)) for s in range(3)]
    assert np.mean(slopes) == pytest.approx(-alpha, abs=0.06)


def test_white_noise_is_flat_and_a_flat_image_has_no_slope():
    noise = [np.random.default_rng(s).standard_normal((216, 408)) for s in range(3)]
    assert np.mean([rl.spectrum_slope(n) for n in noise]) == pytest.approx(0.0, abs=0.05)
    assert math.isnan(rl.spectrum_slope(np.full((64, 64), 7.0)))


def test_principal_components_order_by_variance():
    rng = np.random.default_rng(2)
    a, b = rng.standard_normal((2, 32, 40))
    cube = np.stack([3 * a + 0.1 * b, 3 * a - 0.1 * b, 0.5 * b], axis=-1)
    pcs = rl.principal_components(cube, 2)
    assert pcs.shape == (2, 32, 40)
    assert abs(np.corrcoef(pcs[0].ravel(), a.ravel())[0, 1]) > 0.99
    assert pcs[0].var() > pcs[1].var()


def test_contrast_and_angle_known_answers():
    assert rl.weber_contrast(150.0, 100.0) == pytest.approx(0.5)
    assert rl.weber_contrast(80.0, 100.0) == pytest.approx(-0.2)
    assert math.isnan(rl.weber_contrast(1.0, 0.0))
    assert rl.spectral_angle_deg(np.array([1.0, 0.0]), np.array([1.0, 1.0])) == pytest.approx(45)
    assert rl.spectral_angle_deg(np.array([2.0, 4.0]), np.array([1.0, 2.0])) == pytest.approx(
        0, abs=1e-5
    )


def test_clutter_of_a_flat_surround_is_zero_and_of_stripes_is_counted():
    flat = np.full((60, 60), 100.0)
    flat[25:35, 25:35] = 10.0  # the target itself is left out
    rc, ed = rl.clutter(flat, (25, 25, 10, 10))
    assert rc == pytest.approx(0.0) and ed == pytest.approx(0.0)
    stripes = np.where((np.arange(60) // 2) % 2 == 0, 100.0, 150.0)[None, :].repeat(60, 0)
    rc, ed = rl.clutter(stripes, (25, 25, 10, 10))
    assert rc == pytest.approx(25.0 / 125.0, rel=0.02)  # std / mean of a 100/150 square wave
    assert ed == pytest.approx(1.0)  # every pixel is next to a 50 % step


def test_speed_of_a_target_at_known_positions():
    w, h, fov = 200, 100, 10.0
    f_px = (w / 2) / math.tan(math.radians(fov) / 2)
    fps = 25.0
    # radial: centred, range grows by 0.4 m a frame -> 10 m/s
    gt = pd.DataFrame(
        {
            "amodal_x": [95.0] * 5,
            "amodal_y": [45.0] * 5,
            "amodal_w": [10.0] * 5,
            "amodal_h": [10.0] * 5,
            "range_m": 100.0 + 0.4 * np.arange(5),
        }
    )
    v = rl.speeds_from_positions(rl.camera_frame_positions(gt, w, h, fov), fps, np.ones(5, bool))
    assert np.isnan(v[0]) and np.isnan(v[-1])
    assert v[1:-1] == pytest.approx(10.0)
    # transverse: the centre crosses the principal point by delta px a frame at 80 m
    delta = 6.0
    gt2 = gt.assign(amodal_x=95.0 + delta * np.arange(-2, 3), range_m=80.0)
    v2 = rl.speeds_from_positions(rl.camera_frame_positions(gt2, w, h, fov), fps, np.ones(5, bool))
    expect = 2 * 80.0 * math.sin(math.atan(delta / f_px)) * fps / 2
    assert v2[2] == pytest.approx(expect, rel=1e-9)
    valid = np.array([True, True, False, True, True])
    assert np.isnan(
        rl.speeds_from_positions(rl.camera_frame_positions(gt2, w, h, fov), fps, valid)
    ).all()
    # a pan as an image shift: the window follows the target, the box stays put in the frame;
    # the recorded shift puts it back on the unshifted image plane
    shift = np.stack([delta * np.arange(-2, 3), np.zeros(5)], axis=1)
    panned = gt2.assign(amodal_x=95.0 + 0 * np.arange(5))
    pos = rl.camera_frame_positions(panned, w, h, fov, shift.tolist())
    v3 = rl.speeds_from_positions(pos, fps, np.ones(5, bool))
    assert v3[2] == pytest.approx(expect, rel=1e-9)


# ---------------------------------------------------------------------------------------------
# A written dataset with a painted target
# ---------------------------------------------------------------------------------------------

H, W, S = 24, 32, 2
BOX = (12.0, 8.0, 6.0, 6.0)  # x, y, w, h
B_SPEC = np.linspace(100.0, 140.0, 25)  # background DN per band
T_SPEC = B_SPEC * 0.5  # half as bright, same spectral shape: Weber -0.5, angle 0
SATURATED_PX = 30  # raw pixels at the ADC's top code per frame


def _write_painted(
    root: Path, n_frames: int = 4, events: list | None = None, world: dict | None = None
) -> Path:
    cube_dn = np.broadcast_to(B_SPEC, (H, W, 25)).copy()
    mask = rl.box_mask((H, W), BOX)
    cube_dn[mask] = T_SPEC
    pan_dn = np.full((H * S, W * S), 200.0)
    pan_dn[np.kron(mask, np.ones((S, S), bool))] = 300.0  # pan Weber +0.5
    raw = np.full((H * 5, W * 5), 100, np.uint16)
    raw.ravel()[:SATURATED_PX] = 1023
    meta = {
        "wavelengths_nm": list(np.linspace(688, 953, 25)),
        "cube": {"scale": 8.0, "offset": 4096.0},
        "pan": {"grid_scale": S, "scale": 8.0, "offset": 4096.0},
        "camera": {"noise": {"bit_depth": 10, "black_level_dn": 32.0}},
        "fov_x_deg": 10.0,
        "background": "glass",
        "split": "test",
        "world": {"camera": {"fps": 25.0}, "plan": {"events": events or []}, **(world or {})},
    }
    arrays = {
        "cube": ArraySpec((H, W, 25), "uint16"),
        "pan": ArraySpec((H * S, W * S), "uint16"),
        "raw": ArraySpec((H * 5, W * 5), "uint16"),
        "mask": ArraySpec((H, W), "uint8"),
    }
    with SequenceWriter(root, "painted", meta, n_frames, arrays) as wr:
        for t in range(n_frames):
            row = gtmod.empty_row(t)
            x, y, w, h = BOX
            row.update(x=x, y=y, w=w, h=h, absent=0, visible_fraction=1.0)
            row.update(amodal_x=x, amodal_y=y, amodal_w=w, amodal_h=h, range_m=50.0 + 2.0 * t)
            wr.write_frame(
                t,
                row,
                cube=np.rint(cube_dn * 8 + 4096).astype(np.uint16),
                pan=np.rint(pan_dn * 8 + 4096).astype(np.uint16),
                raw=raw,
                mask=mask.astype(np.uint8),
            )
    write_index(root, "painted", generator_version="test", config_hash="0", sensor={})
    return root


def test_painted_sequence_measures_its_known_contrast_angle_saturation_and_speed(tmp_path):
    root = _write_painted(tmp_path / "ds")
    res = rl.measure_sequence(SequenceReader(root / "sequences" / "painted"))
    assert res.weber_grey == pytest.approx([-0.5] * 4, abs=1e-3)
    assert res.weber_pan == pytest.approx([0.5] * 4, abs=1e-3)
    assert res.spectral_angle_deg == pytest.approx([0.0] * 4, abs=0.05)
    assert res.saturated_fraction == pytest.approx([SATURATED_PX / (H * 5 * W * 5)] * 4)
    assert res.saturation_source == "raw"
    # range grows 2 m a frame at the frame centre's azimuth offset: about 50 m/s radially
    assert np.nanmax(res.speeds_mps) == pytest.approx(50.0, rel=0.01)
    assert res.speed_cap_mps == MAX_SPEED_MPS


def test_camera_tracking_leaves_speeds_out(tmp_path):
    root = _write_painted(tmp_path / "ds", events=[{"type": "camera_track", "start": 0, "end": 3}])
    res = rl.measure_sequence(SequenceReader(root / "sequences" / "painted"))
    assert res.speeds_mps == [] and "tracks" in res.speed_note


def test_realism_command_writes_json_and_markdown(tmp_path):
    root = _write_painted(tmp_path / "ds")
    out = subprocess.run(
        [sys.executable, "-m", "hsuav.cli", "realism", str(root), "--json", "--out",
         str(tmp_path / "rep")],
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "COLUMNS": "200"},
    )  # fmt: skip
    assert out.returncode == 0, out.stdout + out.stderr
    doc = json.loads(out.stdout)
    glass = doc["backgrounds"]["glass"]
    assert glass["weber_grey"]["p50"] == pytest.approx(-0.5, abs=1e-3)
    assert glass["hard_fraction_grey"] == 0.0 and glass["negative_fraction_grey"] == 1.0
    assert glass["sequences_over_cap"] == 1  # 50 m/s against the 12 m/s cruise cap
    assert glass["reflection_visible_fraction"] is None
    assert "reflection record" in glass["reflection_note"]
    assert json.loads((tmp_path / "rep" / "realism.json").read_text()) == doc
    md = (tmp_path / "rep" / "realism.md").read_text()
    assert md.startswith("| metric | glass |") and "Weber contrast, grey" in md


def test_realism_command_on_a_missing_dataset_is_one_error_line(tmp_path):
    out = subprocess.run(
        [sys.executable, "-m", "hsuav.cli", "realism", str(tmp_path / "nope")],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 1 and "no such dataset folder" in out.stderr
    assert "Traceback" not in out.stderr


def test_over_cap_counts_only_beyond_the_measurement_slack():
    def seq(i: int, top: float) -> rl.SequenceRealism:
        return rl.SequenceRealism(f"s{i}", "sky", 3, speeds_mps=[top], speed_cap_mps=12.0)

    b = rl.summarise("sky", [seq(0, 12.0 * rl.SPEED_SLACK * 0.99), seq(1, 13.0), seq(2, 40.0)])
    assert b.sequences_over_cap == 2
    assert b.speed_max_per_sequence == pytest.approx([12.0 * rl.SPEED_SLACK * 0.99, 13.0, 40.0])


def test_glass_reflections_count_over_the_frames_that_allow_them(tmp_path):
    """meta.json world.reflection_px / reflection_allowed_px (generator: plan_visibility):
    frames 0-1 show a 5-px reflection, frame 2 allows one that is hidden, frame 3 none."""
    world = {"reflection_px": [5, 5, 0, 0], "reflection_allowed_px": [6, 0, 4, 0]}
    root = _write_painted(tmp_path / "ds", world=world)
    res = rl.measure_sequence(SequenceReader(root / "sequences" / "painted"))
    b = rl.summarise("glass", [res])
    assert b.reflection_visible_fraction == pytest.approx(2 / 3)  # frame 1: tilt brings it in
    assert b.reflection_allowed_fraction == pytest.approx(3 / 4)


def _step_meta(mode: str, factor: float, start: int = 2) -> dict:
    return {
        "world": {
            "camera": {"fps": 25.0},
            "plan": {
                "events": [
                    {
                        "type": "exposure_step",
                        "start": start,
                        "end": start,
                        "params": {"factor": factor},
                    }
                ]
            },
        },
        "exposure": {"mode": mode, "settling_s": 0.2},
    }


def _ae_off_frames(factor: float, start: int, n_frames: int) -> list[bool]:
    """Frames whose exposure the real AE loop (frame mode, 25 fps, 0.2 s settling) leaves more
    than 5 % off its ideal after an exposure step of `factor` at frame `start` (a constant
    scene, so the ideal never changes)."""
    from hsuav.generator.camera.exposure import AutoExposure

    film = np.full((8, 8), 1e6)  # electrons per second of exposure, every position
    ae = AutoExposure("frame", 1e-2, 1000.0, 1.0, fps=25.0, settling_s=0.2)
    ae.start(film)
    ideal = ae.exposure()
    off = []
    for k in range(n_frames):
        x = ae.exposure(factor if k >= start else 1.0)
        off.append(abs(math.log(x / ideal)) > math.log(1.05))
        ae.update(film, x)
    return off


def test_exposure_step_frames_are_the_saturation_event_until_the_ae_has_corrected_it():
    """The event is exactly the frames the AE loop itself leaves more than 5 % off: a 1.5x step
    at frame 2 at 25 fps and 0.2 s settling, frames 2-12 (11 frames)."""
    ev = rl.exposure_event_frames(_step_meta("frame", 1.5), 20)
    assert ev.tolist() == _ae_off_frames(1.5, 2, 20)
    assert ev.tolist() == [False, False] + [True] * 11 + [False] * 7
    assert rl.exposure_event_frames(_step_meta("frame", 4.0), 40).tolist() == _ae_off_frames(
        4.0, 2, 40
    )
    # a step that persists (fixed or sequence AE) lasts to the end; a darkening one is none
    assert (
        rl.exposure_event_frames(_step_meta("sequence", 1.5), 8).tolist()
        == [False] * 2 + [True] * 6
    )
    assert not rl.exposure_event_frames(_step_meta("frame", 0.5), 8).any()
    assert not rl.exposure_event_frames({"world": {"plan": {"events": []}}}, 8).any()
    # only the first step counts, as generator/plan.py applies only the first
    two = _step_meta("sequence", 1.5, start=5)
    two["world"]["plan"]["events"].append(
        _step_meta("sequence", 3.0, 1)["world"]["plan"]["events"][0]
    )
    assert rl.exposure_event_frames(two, 8).tolist() == [False] * 5 + [True] * 3


def test_saturation_outside_events_leaves_the_step_frames_out(tmp_path):
    events = [{"type": "exposure_step", "start": 2, "end": 2, "params": {"factor": 3.0}}]
    root = _write_painted(tmp_path / "ds", events=events)
    seq = rl.measure_sequence(SequenceReader(root / "sequences" / "painted"))
    assert seq.in_saturation_event == [False, False, True, True]  # no AE record: it persists
    seq.saturated_fraction = [0.001, 0.002, 0.03, 0.02]
    b = rl.summarise("glass", [seq])
    assert b.saturated_max == pytest.approx(0.03)
    assert b.frames_over_half_percent_saturated == pytest.approx(0.5)
    assert b.saturated_max_outside_events == pytest.approx(0.002)
    assert b.frames_over_half_percent_saturated_outside_events == 0.0
