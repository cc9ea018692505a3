"""Known-answer tracking on synthetic frames (hsuav.testing.scenes): sub-pixel motion,
growth, occlusion, a target leaving the frame, and bad initial boxes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hsuav.boxes import Box
from hsuav.testing.scenes import Scene, centre_errors, wander
from hsuav.testing.scenes import box_at as _box
from hsuav.testing.scenes import run_tracker as run
from hsuav.trackers.base import TrackerError, create

OURS = ["csk", "kcf", "kcf-subpixel", "kcf-dsst"]

# Mean centre error a tracker can reach on smooth synthetic motion: the releases move kcf and
# kcf-dsst in whole 4-px cells (up to 2 px per axis from the grid alone), CSK in whole pixels;
# kcf-subpixel (ours) refines the peak. tests/trackers/test_contract.py covers every tracker.
GRID_PX = {"csk": 1.5, "kcf": 2.5, "kcf-dsst": 2.5, "kcf-subpixel": 1.0}


@pytest.mark.parametrize("name", ["csk", "kcf", "kcf-subpixel"])
@pytest.mark.parametrize("size,seed", [((32, 28), 0), ((44, 36), 1), ((24, 24), 2)])
def test_subpixel_motion_is_tracked_within_the_grid(name, size, seed):
    """100 frames, known sub-pixel shifts (0.37, 0.23) px/frame drift plus oscillation: within a
    pixel for CSK and kcf-subpixel, within the 4-px cell grid for the release's kcf."""
    t = np.arange(100)
    cx, cy = wander(t, 80.0, 72.0)
    truth = [_box(x, y, *size) for x, y in zip(cx, cy)]
    preds = run(name, Scene(seed=seed), truth)
    err = centre_errors(preds, truth)
    assert err.mean() < GRID_PX[name], f"{name}: mean centre error {err.mean():.3f} px"
    assert err.max() < 2.5 * GRID_PX[name]
    for p in preds:  # every frame reports a response peak and PSR, and a confidence in [0, 1]
        assert math.isfinite(p.peak) and math.isfinite(p.psr) and p.psr > 5
        assert 0.0 <= p.confidence <= 1.0


def test_kcf_variants_track_too():
    t = np.arange(60)
    cx, cy = wander(t, 80.0, 72.0)
    truth = [_box(x, y, 40, 32) for x, y in zip(cx, cy)]
    scene = Scene(seed=4)
    for over in (
        {"kernel": "linear"},
        {"kernel": "polynomial"},
        {"features": "hog-colour"},
        {"features": "grey", "cell_size": 1, "interp_factor": 0.075, "sigma": 0.2},
        {"subpixel": True, "continuous_position": True},
    ):
        err = centre_errors(run("kcf", scene, truth, over), truth)
        limit = 1.0 if over.get("subpixel") or over.get("cell_size") == 1 else 2.5
        assert err.mean() < limit, f"kcf {over}: {err.mean():.3f} px"


@pytest.mark.parametrize("size", [(20, 16), (33, 27), (50, 41)])
def test_kcf_dsst_keeps_the_size_of_a_still_target(size):
    """Issue 12: a constant-size target kept its size within 2 % of area (the nearest-window
    sample centring let it shrink to 0.94-0.98 of the width)."""
    truth = [_box(120.3, 80.6, *size)] * 60
    preds = run("kcf-dsst", Scene(seed=1), truth)
    assert preds[-1].box.area / truth[0].area == pytest.approx(1.0, abs=0.02)


@pytest.mark.parametrize("seed", [0, 1])
def test_kcf_dsst_follows_a_target_growing_1_5x(seed):
    """80 frames, 40x30 growing 1.5x about a fixed centre, frames built inline (a recycled
    id(frame) once served stale scale samples, issue 12): final area within 10 %."""
    n = 80
    g = 1.5 ** (np.arange(n) / (n - 1))
    truth = [_box(120.3, 100.6, 40 * s, 30 * s) for s in g]
    preds = run("kcf-dsst", Scene(height=210, width=280, seed=seed), truth)
    assert preds[-1].box.area / truth[-1].area == pytest.approx(1.0, abs=0.10)
    assert preds[-1].extra["scale"] == pytest.approx(1.5, rel=0.05)
    # the plain KCF keeps its size: that is what the scale filter adds
    rel_kcf = run("kcf", Scene(height=210, width=280, seed=seed), truth)[-1].box.w / truth[-1].w
    assert rel_kcf == pytest.approx(1 / 1.5, rel=0.01)


def _occlusion_run(name: str, seed: int, flat: float | None):
    """Frames 40-44: a 50x44 occluder hides the 36x30 target completely (textured, or flat)."""
    n, occ = 90, range(40, 45)
    t = np.arange(n)
    cx, cy = wander(t, 80.0, 72.0)
    truth = [_box(x, y, 36, 30) for x, y in zip(cx, cy)]
    scene = Scene(seed=seed)
    if flat is not None:
        scene.occ_tex[:] = flat
    occluder = lambda k: _box(cx[k], cy[k], 50, 44) if k in occ else None
    preds = run(name, scene, truth, occluded=occluder)
    return centre_errors(preds, truth), np.array([p.confidence for p in preds]), occ


@pytest.mark.parametrize("name", ["kcf", "kcf-subpixel", "kcf-dsst"])
@pytest.mark.parametrize("seed,flat", [(5, None), (1, None), (2, 0.35), (3, 0.8)])
def test_a_five_frame_occlusion_is_survived(name, seed, flat):
    err, conf, occ = _occlusion_run(name, seed, flat)
    limit = GRID_PX[name]
    assert err[50:].mean() < limit, f"{name}: {err[50:].mean():.2f} px after the occlusion"
    # while occluded the response collapses, and the confidence with it
    assert conf[[k - 1 for k in occ]].mean() < 0.6 * conf[10:35].mean()


@pytest.mark.parametrize("seed", [5, 1])
def test_csk_flags_the_occlusion_it_may_not_survive(seed):
    """CSK (grey pixels, interp 0.075) often jumps to a sidelobe when a whole-target occluder
    appears - its known weakness, kept faithfully (not asserted either way). What it must do is
    say so: the confidence collapses when the occluder appears (then recovers as CSK learns the
    occluder), for the failure detection of the paper's tracker."""
    _, conf, occ = _occlusion_run("csk", seed, None)
    assert conf[occ[0] - 1] < 0.3 * conf[10:35].min()
    assert conf[[k - 1 for k in occ]].mean() < 0.8 * conf[10:35].min()


@pytest.mark.parametrize("name", OURS + ["hlt", "hlt-noscale"])
def test_tiny_and_border_boxes_work(name):
    """Boxes of a few pixels, or half outside the frame, are valid initial boxes."""
    scene = Scene(seed=8, height=80, width=100)
    for box in (
        Box(40.2, 30.7, 3.0, 2.5),
        Box(-10.0, -8.0, 24.0, 20.0),
        Box(90.0, 70.0, 30.0, 30.0),
    ):
        tracker = create(name)
        tracker.init(scene.frame(box), box)
        p = tracker.update(scene.frame(box))
        assert 0.0 <= p.confidence <= 1.0 and p.box.w > 0


@pytest.mark.parametrize("name,padding", [("kcf", 1.5), ("csk", 1.0)])
def test_large_targets_use_the_halved_image(name, padding):
    """sqrt(w h) >= 100: KCF and CSK work on a half-resolution window (resize_image in both
    releases' tracker.m; CSK once did not, issue 12), and move in steps of that grid."""
    t = np.arange(40)
    cx, cy = wander(t, 150.0, 120.0)
    truth = [_box(x, y, 110, 100) for x, y in zip(cx, cy)]
    tracker = create(name)
    scene = Scene(seed=9, height=260, width=330, n_blobs=120)
    tracker.init(scene.frame(truth[0]), truth[0])
    assert tracker.img_scale == 2.0
    assert tracker.win == (math.floor(55 * (1 + padding)), math.floor(50 * (1 + padding)))
    small = create(name)
    small.init(scene.frame(truth[0]), _box(cx[0], cy[0], 99, 100))  # sqrt(99 * 100) < 100
    assert small.img_scale == 1.0
    preds = [tracker.update(scene.frame(b, i)) for i, b in enumerate(truth) if i > 0]
    assert centre_errors(preds, truth).mean() < 2 * GRID_PX[name]  # steps of 2 px per cell


@pytest.mark.parametrize("name", OURS)
def test_non_finite_pixels_are_held_not_learned(name):
    """A frame with NaN around the target: the tracker holds its box with confidence 0 and does
    not learn it, then tracks on; NaN around the initial box is refused."""
    t = np.arange(40)
    cx, cy = wander(t, 80.0, 72.0)
    truth = [_box(x, y, 36, 30) for x, y in zip(cx, cy)]
    scene = Scene(seed=10)
    tracker = create(name)
    tracker.init(scene.frame(truth[0]), truth[0])
    preds = []
    for k in range(1, 40):
        frame = scene.frame(truth[k], k)
        if k in (20, 21):
            frame.cube[60:80, 70:90, :] = np.nan
        preds.append(tracker.update(frame))
    assert preds[19].confidence == 0.0 and math.isnan(preds[19].peak)
    assert centre_errors(preds, truth)[25:].mean() < GRID_PX[name]
    bad = scene.frame(truth[0])
    bad.cube[70:75, 75:80, :] = np.nan
    with pytest.raises(TrackerError, match="non-finite"):
        create(name).init(bad, truth[0])


def test_opencv_csrt_on_a_sliver_box_fails_with_a_tracker_error_not_a_cv2_crash():
    """CSRT asserts in copyMakeBorder on boxes one pixel thin (OpenCV 4.9-5.1): the wrapper must
    turn that into the sequence's TrackerError, naming the box, or track if OpenCV copes."""
    from hsuav.trackers.base import TrackerError

    scene = Scene(height=60, width=80, seed=0)
    box = Box(30.0, 20.0, 3.0, 1.0)
    tracker = create("opencv-csrt")
    try:
        tracker.init(scene.frame(box, 0), box)
    except TrackerError as exc:
        assert "cannot initialise on the 3x1 px box" in str(exc)
    else:
        assert tracker.update(scene.frame(box, 1)).box.w > 0


def test_opencv_csrt_that_asserts_inside_update_is_lost_from_then_on_not_a_crash():
    """An OpenCV assertion inside update() (CSRT's on the CI set's glass_test_000) ends the
    published tracker's run: it reports its last box with confidence 0 for that frame and every
    later one, and says why. Triggered for real here by a frame that no longer holds the box's
    region (OpenCV's ROI assertion)."""
    from hsuav.frame import Frame

    scene = Scene(height=60, width=80, seed=0)
    box = Box(50.0, 30.0, 10.0, 8.0)
    tracker = create("opencv-csrt")
    first = scene.frame(box, 0)
    tracker.init(first, box)
    small = Frame(first.cube[:8, :8].copy(), first.wavelengths_nm, index=1)
    lost = tracker.update(small)
    assert lost.confidence == 0.0 and "Assertion failed" in lost.extra["opencv_error"]
    later = tracker.update(scene.frame(box, 2))
    assert later.confidence == 0.0 and later.extra["opencv_error"] == lost.extra["opencv_error"]
