"""Mover boxes (hsuav.generator.mover_window): control-variate frames render the difference
again at the full count around the movers, and stay unbiased."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hsuav.boxes import Box
from hsuav.generator import mitsuba_setup
from hsuav.generator.mover_window import MoverWindow, merge_boxes, quantise
from hsuav.generator.render import RenderQuality
from tests.generator.test_image_shift import _ray_direction
from tests.generator.test_render import _shadow_mirror_scene

Q = RenderQuality(sampler="independent", cube_sun_spp=16, cube_sky_spp=16, pan_sun_spp=4,
                  pan_sky_spp=4, static_background=True, still_divisor=4, background_spp=64,
                  background_renders=1, mover_boxes=True, mover_margin_px=1)  # fmt: skip


def test_boxes_follow_the_image_shift_and_merge_when_near():
    mw = MoverWindow(48, 24, margin=2)
    touched = np.zeros((24, 48), bool)
    touched[10:12, 20:23] = True  # grown by 2: (18, 8, 25, 14) at shift (1, -1)
    mw.update([(touched, (1.0, -1.0))])
    # window (19, 7, 26, 13); at shift (2.5, 0.5) the frame sees it at (16.5, 6.5, 23.5, 12.5)
    assert mw.boxes((2.5, 0.5)) == [quantise((16, 6, 24, 13))] == [(16, 5, 24, 13)]
    assert quantise((0, 0, 9, 3)) == (-4, -3, 12, 5)
    # a truth box next to it joins it, one far away stays apart, one outside the frame drops
    near, far = Box(20.0, 12.0, 2.0, 2.0), Box(40.0, 1.0, 2.0, 2.0)
    got = mw.boxes((1.0, -1.0), [near, far, Box(60.0, 1.0, 2.0, 2.0)])
    assert len(got) == 2 and all((b[2] - b[0]) % 8 == 0 and (b[3] - b[1]) % 8 == 0 for b in got)
    # four boxes, three at most: the pair whose union adds least area joins (36 px, the two
    # in the top row), then no union is within 1.5x its parts
    assert merge_boxes([(0, 0, 2, 2), (10, 10, 12, 12), (20, 0, 22, 2), (30, 30, 31, 31)], 3) \
        == [(10, 10, 12, 12), (30, 30, 31, 31), (0, 0, 22, 2)]  # fmt: skip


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


@pytest.mark.render
def test_mover_boxes_keep_the_control_variate_unbiased_and_cut_its_noise():
    mi = mitsuba_setup.load()
    full, sb, key = _shadow_mirror_scene(mi, Q)
    _, _, hit = sb.render("cube", 3, key, clean_seed=9)  # a pilot draw: where the target acts
    mw = sb.mover_window(key)
    mw.update([(hit, (0.0, 0.0))])
    boxes = mw.boxes()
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
