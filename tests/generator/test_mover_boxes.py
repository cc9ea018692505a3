"""Mover boxes (hsuav.generator.mover_window): control-variate frames render the difference
again at the full count around the movers, and stay unbiased."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hsuav.boxes import Box
from hsuav.generator import mitsuba_setup
from hsuav.generator.mover_window import MAX_SHARE, MAX_TILES, MoverWindow, tile_side, tile_size
from hsuav.generator.render import CameraPose, RenderQuality, window_sensor
from tests.generator.test_image_shift import _ray_direction
from tests.generator.test_render import _shadow_mirror_scene

Q = RenderQuality(sampler="independent", cube_sun_spp=16, cube_sky_spp=16, pan_sun_spp=4,
                  pan_sky_spp=4, static_background=True, still_divisor=4, background_spp=64,
                  background_renders=1, mover_boxes=True, mover_margin_px=1)  # fmt: skip


def test_tiles_follow_the_image_shift_and_the_truth_box():
    assert (tile_size(409), tile_size(204), tile_size(96)) == (32, 16, 8)
    mw = MoverWindow(48, 24, margin=2, tile=8)
    touched = np.zeros((24, 48), bool)
    touched[10:12, 20:23] = True  # grown by 2: (18, 8, 25, 14) at shift (1, -1)
    mw.update(0, [(touched, (1.0, -1.0))])
    assert mw.tiles(0) == []  # frame 0's other draws see what frame 0's first draw saw
    # window (19, 7, 26, 13); at shift (2.5, 0.5) the frame sees it at (16, 6, 24, 13): one
    # tile centred on it
    assert mw.tiles(1, (2.5, 0.5)) == [(16, 5, 24, 13)]
    # the truth box first: (40, 1, 2, 2) grown by 2 and clipped to the frame is (38, 0, 44, 5),
    # a tile centred on it; one outside the frame adds none; then the touched box, at shift
    # (1, -1) at (18, 8, 25, 14)
    got = mw.tiles(1, (1.0, -1.0), [Box(40.0, 1.0, 2.0, 2.0), Box(60.0, 1.0, 2.0, 2.0)])
    assert got == [(37, -2, 45, 6), (17, 7, 25, 15)]
    # a box the tiles already cover adds none
    assert mw.tiles(1, (1.0, -1.0), [Box(20.0, 10.0, 3.0, 2.0)]) == [(17, 7, 25, 15)]
    # at most MAX_TILES and a quarter of the frame
    got = mw.tiles(2, (1.0, -1.0), [Box(0.0, 0.0, 48.0, 24.0)])
    assert len(got) == min(MAX_TILES, math.floor(MAX_SHARE * 48 * 24 / 64)) == 4
    # the side follows the target: its largest box side plus the margin twice, in 8-px steps
    assert tile_side(409, 20.3, 4) == 32 and tile_side(96, 10.0, 4) == 24
    assert tile_side(96, 200.0, 4) == 96


@pytest.mark.render
def test_a_moved_box_sensor_sees_the_frames_pixels():
    mi = mitsuba_setup.load()
    full, sb, key = _shadow_mirror_scene(mi, Q)
    cfg = full.cam.config
    for kind, scale in (("cube", 1), ("pan", cfg.pan_scale)):
        for box, shift in (((8, 4, 24, 12), (0.0, 0.0)), ((30, 10, 46, 18), (-1.5, 0.5))):
            full.set_camera(key[:3], key[3:6], key[6:], shift)
            full.commit()
            frame = full.sensors["sun"][kind]
            sensor = sb._box_sensor(key, kind, box, shift)  # the same sensor, moved
            cols, rows = sensor.film().size()
            assert (cols, rows) == (16 * scale, 8 * scale)
            for i, j in ((0, 0), (5, 3), (16, 8)):  # box pixel corners, band-grid pixels
                a = _ray_direction(mi, frame, (box[0] + i) / cfg.width, (box[1] + j) / cfg.height)
                b = _ray_direction(mi, sensor, i / 16, j / 8)
                np.testing.assert_allclose(a, b, atol=2e-6)
        # moved back by its principal point, it renders what a new sensor there renders
        box = (8, 4, 24, 12)
        moved = sb._box_sensor(key, kind, box, (0.0, 0.0))
        pose = CameraPose(key[:3], key[3:6], key[6:])
        fresh = mi.load_dict(window_sensor(mi, full.cam, pose, kind, box, scale, "independent", 4))
        scene = sb.background.scenes["sun"]
        a = np.array(mi.render(scene, sensor=moved, seed=5, spp=4))
        b = np.array(mi.render(scene, sensor=fresh, seed=5, spp=4))
        np.testing.assert_array_equal(a, b)


@pytest.mark.render
def test_mover_boxes_keep_the_control_variate_unbiased_and_cut_its_noise():
    mi = mitsuba_setup.load()
    full, sb, key = _shadow_mirror_scene(mi, Q)
    _, _, hit = sb.render("cube", 3, key, clean_seed=9)  # a pilot draw: where the target acts
    mw = sb.mover_window(key)
    mw.update(0, [(hit, (0.0, 0.0))])
    boxes = mw.tiles(1)
    assert boxes and sum((b[2] - b[0]) * (b[3] - b[1]) for b in boxes) < 48 * 24
    seeds = range(10, 22)
    boxed = [sb.render("cube", s, key, clean_seed=9, boxes=boxes)[0].sum(-1) for s in seeds]
    bare = [sb.render("cube", s, key, clean_seed=9)[0].sum(-1) for s in seeds]
    plain = [full.render_cube(s).sum(axis=-1) for s in range(50, 62)]

    def mean_se(x):
        return np.mean(x, axis=0), np.std(x, axis=0, ddof=1) / math.sqrt(len(x))

    a, sa = mean_se(boxed)
    b, sp = mean_se(plain)
    d_hi = sum(sb._clean_for(key, "cube", p, 9)[1].sum(axis=-1) ** 2 for p in ("sun", "sky"))
    sa = np.sqrt(sa**2 + d_hi)  # B_hi's noise is common to every draw
    b_hi = sum(sb._clean_for(key, "cube", p, 9)[0].sum(axis=-1) for p in ("sun", "sky"))
    target = full.render_mask()
    shadow = full.render_mask(["wall"]) & (b < 0.7 * b_hi) & ~target
    reflection = full.render_mask(["mirror"]) & hit & ~target
    assert target.sum() >= 4 and shadow.sum() >= 4 and reflection.sum() >= 2
    for region in (target, shadow, reflection):
        diff = (a[region] - b[region]).sum()
        assert abs(diff) < 4 * math.sqrt((sa[region] ** 2 + sp[region] ** 2).sum())
    # inside the boxes the difference has 4 + 16 samples instead of 4: variance about 1/5
    inside = np.zeros_like(target)
    for x0, y0, x1, y1 in boxes:
        inside[max(y0, 0) : y1, max(x0, 0) : x1] = True
    region = target & inside
    assert region.sum() >= 4
    ratio = np.var(boxed, axis=0, ddof=1)[region].sum() / np.var(bare, axis=0, ddof=1)[region].sum()
    assert 0.08 < ratio < 0.45
