"""Seeded clutter of the backgrounds (issue 15 item 1): tiles that differ tile by tile, facades
with soiling, brickwork, window frames, sills and blinds."""

import numpy as np
import pytest

from hsuav.generator import backgrounds as B


def test_tiles_differ_in_soiling_and_keep_their_grout_share():
    res, t, g = 64, 0.25, 0.008  # grout 2 px of 64
    w = B._tile_weight(t, g, np.random.default_rng(1), res)
    n = B.TILE_BLOCK
    assert w.shape == (n * res, n * res)
    grout = np.zeros_like(w, bool)
    for k in range(n):
        grout[k * res : k * res + 2, :] = True
        grout[:, k * res : k * res + 2] = True
    assert (w[grout] == 1.0).all()
    faces = np.where(grout, np.nan, w).reshape(n, res, n, res)
    per_tile = np.nanmean(faces, axis=(1, 3))
    assert per_tile.min() >= 0.0 and per_tile.max() <= B.TILE_SOIL_MAX + B.TILE_STREAK
    assert per_tile.std() > 0.02  # tiles differ
    again = B._tile_weight(t, g, np.random.default_rng(1), res)
    assert np.array_equal(w, again)
    plain = B._tile_weight(t, g)  # no rng: the clean single cell
    assert plain.shape == (res, res) and plain[2:, 2:].max() == 0.0


def test_facade_soiling_streaks_below_sills_and_splashes_at_the_foot():
    from hsuav.generator import facade

    wins = [facade.Window(x=3.0 + 4.0 * c, z=4.0, w=1.4, h=1.4) for c in range(3)]
    w = facade.soiling_map(0.0, 12.0, 9.0, wins, np.random.default_rng(5))
    assert w.shape == (round(9.0 / facade.TEXEL_M), round(12.0 / facade.TEXEL_M))
    assert w.min() >= 0.0 and w.max() <= 1.0
    t = facade.TEXEL_M
    below = w[int(2.5 / t) : int(3.9 / t)]  # 0.1-1.5 m below the sills (row 0: the bottom)
    ends = [int((x + e * 0.7) / t) for x in (3.0, 7.0, 11.0) for e in (-1, 1)]
    streaked = max(below[:, c - 2 : c + 3].mean() for c in ends)
    assert streaked > 2.0 * below[:, int(5.0 / t) : int(6.0 / t)].mean()  # between windows
    assert w[: int(0.2 / t)].mean() > 2.0 * w[int(6.0 / t) :].mean()  # the splash band
    again = facade.soiling_map(0.0, 12.0, 9.0, wins, np.random.default_rng(5))
    assert np.array_equal(w, again)


def test_brickwork_is_stretcher_bond_with_mortar_joints():
    from hsuav.generator import facade

    w, (bw, bh) = facade.brick_map(np.random.default_rng(2))
    courses, bricks = facade.BRICK_BLOCK
    assert (bw, bh) == pytest.approx((bricks * facade.BRICK_M, courses * facade.COURSE_M))
    t = facade.BRICK_TEXELS
    assert (w[::t] == 1.0).all()  # a bed joint at the foot of every course
    faces = w[w < 1.0]
    assert faces.min() >= 0.0 and faces.max() <= facade.BRICK_VARIATION
    mortar = (w == 1.0).mean()  # joints' true share: 1 - (65 x 215) / (75 x 225) = 0.17
    assert mortar == pytest.approx(1 - (0.065 * 0.215) / (0.075 * 0.225), abs=0.05)
    heads = [np.flatnonzero(w[c * t + 2] == 1.0) for c in (0, 1)]
    assert heads[0][0] != heads[1][0]  # head joints offset course to course


def test_building_windows_have_frames_sills_and_varied_interiors():
    from hsuav.generator.plan import ScenePlan
    from hsuav.generator.specs import SequencePlan, load_background, load_dataset

    spec = load_dataset("datasets/realism.yaml")
    bg = load_background("backgrounds/building.yaml")
    plan = SequencePlan(id="b", background="building", frames=8, seed=3, uav_type="quadcopter")
    shapes = ScenePlan(plan, spec, bg).bg.shapes
    windows = {k: s for k, s in shapes.items() if k.startswith("windows")}
    bases = {s.material.base for s in windows.values()}
    assert "interior_dark" in bases and len(bases) >= 2  # dark rooms and drawn blinds
    assert all(s.material.name == "reflective_glazing" for s in windows.values())
    assert any(k.startswith("window_frames_") for k in shapes) and "sills" in shapes
    fronts = [s.material for k, s in shapes.items() if k.startswith("facade_")]
    assert all(m.weight is not None and m.weight.std() > 0.01 for m in fronts)
    again = ScenePlan(plan, spec, bg).bg.shapes
    assert np.array_equal(again["sills"].vertices, shapes["sills"].vertices)


def test_glass_mirrors_a_distant_skyline_behind_the_camera():
    # the skyline's blocks lie 600-2000 m behind the camera and, seen from it, cover most
    # azimuths within 10 degrees of the back direction (the curtain wall's mirrored view)
    from hsuav.generator.plan import ScenePlan
    from hsuav.generator.specs import SequencePlan, load_background, load_dataset

    spec = load_dataset("datasets/realism.yaml")
    plan = SequencePlan(id="g", background="glass", frames=8, seed=4, uav_type="quadcopter")
    shapes = ScenePlan(plan, spec, load_background("backgrounds/glass.yaml")).bg.shapes
    blocks = [s for k, s in shapes.items() if k.startswith("skyline_")]
    v = np.concatenate([s.vertices for s in blocks])
    assert v[:, 1].max() < -500.0 and v[:, 1].min() > -2100.0
    assert v[:, 2].max() <= B.SKYLINE_HEIGHT_M[1] + 1e-9
    covered = np.zeros(201, bool)
    az = np.radians(np.linspace(-10.0, 10.0, 201))
    for s in blocks:
        tri = s.triangles().reshape(-1, 12, 3, 3)  # 12 triangles per box
        for box in tri:
            a = np.arctan2(box[..., 0], -box[..., 1])
            covered |= (az >= a.min()) & (az <= a.max())
    assert covered.mean() > 0.8
