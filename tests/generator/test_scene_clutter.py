"""Issue 15 item 1, the rest of the static scenes: balconies and rooms behind building windows,
what curtain-wall panes show behind the coating, the wood's understorey and the sky view's
horizon (generator/facade.py, generator/backgrounds.py). Renderer-free: plans and geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh

from hsuav.generator import backgrounds as B
from hsuav.generator import facade
from hsuav.generator import material_library as lib
from hsuav.generator.plan_visibility import _any_hit_from


def _plan(background: str, seed: int):
    from hsuav.generator.plan import ScenePlan
    from hsuav.generator.specs import SequencePlan, load_background, load_dataset

    spec = load_dataset("datasets/realism.yaml")
    bg = load_background(f"backgrounds/{background}.yaml")
    plan = SequencePlan(id="c", background=background, frames=8, seed=seed, uav_type="quadcopter")
    return ScenePlan(plan, spec, bg)


@pytest.mark.parametrize(("name", "rho", "f"), [("interior_black", 0.3, 0.04),
                                                ("interior_dark", 0.51, 0.05),  # the 5 % room
                                                ("interior_bright", 0.7, 0.08)])  # fmt: skip
def test_rooms_are_cavities_of_their_walls_and_window(name, rho, f):
    # a room seen through its window: rho f / (1 - rho (1 - f)) (Goebel 1967), to the 3rd digit
    cavity = rho * f / (1 - rho * (1 - f))
    assert lib.reflectance(name) == pytest.approx(np.full_like(lib.reflectance(name), cavity),
                                                  abs=1.5e-3)  # fmt: skip


def test_balconies_stack_below_windows_with_railings_under_the_sphere_rule():
    rng = np.random.default_rng(0)
    floor_m = 3.2
    wins = [facade.Window(x, (fl + 0.55) * floor_m - 0.6, 1.2, 1.2)
            for fl in range(5) for x in (2.0, 5.0, 8.0, 11.0)]  # fmt: skip
    found = [facade.balconies(wins, floor_m, 50.0, rng) for _ in range(40)]
    assert 0 < sum(map(bool, found)) < 40  # some houses have balconies, some not
    for parts in filter(bool, found):
        boxes = [m for v in parts.values() for m in v]
        slabs = [m for m in boxes if np.isclose(m.extents[2], facade.BALCONY_SLAB_M)]
        tops = np.array([s.bounds[1, 2] for s in slabs])
        # every slab's top is a floor level above the ground floor, and in front of the wall
        assert np.allclose(tops / floor_m, np.round(tops / floor_m)) and tops.min() >= floor_m
        assert all(s.bounds[1, 1] <= 50.0 + 1e-9 for s in slabs)
        xs = {round(float(s.centroid[0]), 6) for s in slabs}
        for x in xs:  # a chosen bay has a balcony on every upper floor (stacked)
            assert sum(round(float(s.centroid[0]), 6) == x for s in slabs) == 4
        thin = [m.centroid for m in boxes if m.extents[0] < 0.03 and m.extents[1] < 0.03]
        if not thin:
            continue  # a solid parapet
        thin = np.array(thin)
        front = thin[np.isclose(thin[:, 1], thin[:, 1].min())]  # balusters of the front rail
        for x in xs:  # gaps between a balcony's balusters under the 100 mm sphere
            row = np.sort(front[np.abs(front[:, 0] - x) < 1.5, 0])
            assert len(row) > 10 and (np.diff(row) - facade.BALUSTER_M).max() < 0.1


def test_building_windows_show_rooms_of_several_depths_and_balconies():
    shapes = _plan("building", 3).bg.shapes
    bases = {s.material.base for k, s in shapes.items() if k.startswith("windows")}
    assert {"interior_black", "interior_dark", "interior_bright"} <= bases
    assert any(k.startswith("balconies_") for k in shapes)
    again = _plan("building", 3).bg.shapes
    assert all(np.array_equal(again[k].vertices, shapes[k].vertices)
               for k in shapes if k.startswith("balconies_"))  # fmt: skip


def test_curtain_wall_pane_parts_tile_each_pane_in_its_plane():
    sp = _plan("glass", 3)
    grid = sp.bg.info["panes"]
    parts = [s for k, s in sp.bg.shapes.items() if k.startswith("glazing")]
    assert len({s.material.base for s in parts}) >= 3  # rooms, blinds or spandrels
    assert len({s.material.coating for s in parts}) == 1  # one coating over the whole wall
    xe, ze = grid["x_edges"], grid["z_edges"]
    area = np.zeros((len(ze) - 1, len(xe) - 1))
    for s in parts:
        tri = s.triangles()
        c = tri.mean(axis=1)
        i, j = np.searchsorted(xe, c[:, 0]) - 1, np.searchsorted(ze, c[:, 2]) - 1
        n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        np.add.at(area, (j, i), 0.5 * np.abs(n[:, 1]))  # area seen along y (the pane grid's)
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        # each part lies in its pane's tilted plane: the reflection record's pane normals hold
        assert np.allclose(np.abs((n * grid["normals"][j, i]).sum(axis=1)), 1.0, atol=1e-9)
    pane = np.diff(ze)[:, None] * np.diff(xe)[None, :]
    assert np.allclose(area, pane, rtol=1e-6)  # no gap, no overlap


def test_understorey_stands_on_the_ground_under_the_crowns_and_in_their_shade():
    sp = _plan("wood", 2)
    crowns = [s for k, s in sp.bg.shapes.items() if k.startswith("crowns_")]
    mesh = trimesh.util.concatenate([trimesh.Trimesh(s.vertices, s.faces, process=False)
                                     for s in crowns])  # fmt: skip
    parts = mesh.split(only_watertight=False)
    low = [p for p in parts if p.bounds[1, 2] < 3.0]  # shrub clumps (crowns start higher)
    assert len(low) > 100 and all(p.bounds[0, 2] < 0.0 < p.bounds[1, 2] for p in low)  # rooted
    # shrub tops lit by a 40-degree sun: a share is in the crowns' shade (3-D occlusion)
    tops = np.array([p.vertices[np.argmax(p.vertices[:, 2])] for p in low[:150]])
    sun = np.array([0.0, -math.sin(math.radians(40)), math.cos(math.radians(40))])
    high = trimesh.util.concatenate([p for p in parts if p.bounds[1, 2] >= 3.0])
    tris = high.vertices[high.faces]
    near = np.abs(tris[:, :, 0].mean(axis=1)[None] - tops[:, :1]).min(axis=0) < 40.0
    shaded = _any_hit_from(tops + 0.05 * sun, np.tile(sun, (len(tops), 1)), tris[near])
    assert 0.05 < shaded.mean() < 0.95


@pytest.mark.parametrize(("pitch_deg", "seen"), [(2.5, True), (20.0, False)])
def test_sky_horizon_is_seen_by_low_looks_only(pitch_deg, seen):
    from hsuav.generator.specs import load_background

    spec = load_background("backgrounds/sky.yaml").model_copy(
        update={"camera_pitch_deg": (pitch_deg, pitch_deg)}
    )
    vfov, cam_h = math.radians(3.0), 1.6
    bg = B.sky(spec, np.random.default_rng(5), vfov, cam_h)
    v = np.concatenate([s.vertices for k, s in bg.shapes.items() if k.startswith("horizon_")])
    assert np.hypot(v[:, 0], v[:, 1]).min() > 250.0  # beyond every UAV range of sky.yaml
    top = np.arctan2(v[:, 2] - cam_h, np.hypot(v[:, 0], v[:, 1])).max()
    assert (top > bg.pitch0 - vfov / 2) == seen  # the view's lower edge


STREET_PARTS = ("street_", "town_", "trees_", "rainwater_")


@pytest.mark.parametrize("seed", [3, 11])
def test_street_town_and_rainwater_goods_stand_behind_the_uav_band(seed):
    bg = _plan("building", seed).bg
    new = {k: s for k, s in bg.shapes.items() if k.startswith(STREET_PARTS)}
    assert {k.split("_")[0] for k in new} >= {"street", "town", "trees", "rainwater"}
    for name, s in new.items():  # ground truth stays exact: nothing new inside the UAV's band
        assert np.hypot(s.vertices[:, 0], s.vertices[:, 1]).min() > bg.range_m[1], name
    town = np.concatenate([s.vertices for k, s in new.items() if k.startswith("town_")])
    assert town[:, 1].min() > bg.shapes["house_volumes"].vertices[:, 1].max() + 20.0  # behind


def test_new_street_parts_draw_nothing_from_the_layout_or_facade_streams(monkeypatch):
    keep = ("house_volumes", "roofs", "windows", "sills", "balconies_concrete", "ground")
    full_bg = _plan("building", 3).bg
    full = full_bg.shapes
    again = _plan("building", 3).bg.shapes  # seeded: the same parts again
    assert all(np.array_equal(again[k].vertices, full[k].vertices)
               for k in full if k.startswith(STREET_PARTS))  # fmt: skip
    monkeypatch.setattr(B, "_street", lambda *a: {})
    monkeypatch.setattr(B, "_town", lambda *a: ({}, []))
    monkeypatch.setattr(B, "_street_trees", lambda *a: {})
    bare_bg = _plan("building", 3).bg
    bare = bare_bg.shapes
    assert not any(k.startswith(("street_", "town_", "trees_")) for k in bare)
    for k in keep:
        if k in full and hasattr(full[k], "vertices"):
            assert np.array_equal(full[k].vertices, bare[k].vertices), k
    for k in (k for k in full if k.startswith("facade_")):  # the facades' weight maps too
        assert np.array_equal(full[k].material.weight, bare[k].material.weight), k
    # the layout stream's last draws come after the street parts: the ground's weight map and
    # the view's pitch (backgrounds._finish) would change if a street part drew from it
    assert np.array_equal(full["ground"].material.weight, bare["ground"].material.weight)
    assert full_bg.pitch0 == bare_bg.pitch0


def test_parked_cars_fill_bays_without_overlap_and_stand_on_the_ground():
    assert math.isclose(sum(s for _, s in B.CAR_PAINTS), 1.0)
    fronts = [(-20.0 + 12.0 * i, 11.0, 300.0 + (-1) ** i * 6.0) for i in range(4)]
    parts = B._street(fronts, 300.0, np.random.default_rng(1))
    tyres = trimesh.util.concatenate(parts["tyre"])
    assert math.isclose(tyres.bounds[0, 2], 0.0, abs_tol=1e-9)  # wheels on the ground
    cabins = trimesh.util.concatenate(parts["glazing"])  # roofs at the stated car heights
    lo, hi = B.CAR_M[2]
    assert lo - 1e-9 <= cabins.bounds[1, 2] <= hi + 1e-9
    bodies = [m for k, v in parts.items() if k in dict(B.CAR_PAINTS) for m in v
              if m.extents[0] > 3.0]  # fmt: skip
    xs = np.array(sorted((b.bounds[0, 0], b.bounds[1, 0]) for b in bodies))
    assert len(bodies) >= 3 and (xs[1:, 0] > xs[:-1, 1]).all()  # one car per bay, no overlap
    ys = np.array([b.centroid[1] for b in bodies])
    assert np.allclose(ys, 300.0 - B.STREET_SETBACK_M)
    # every boundary stands between its house's wall and the street
    for m in parts.get("red_brick", []) + parts.get("leaves_dark", []):
        assert 300.0 - B.STREET_SETBACK_M < m.centroid[1] < 306.0


def test_rainwater_goods_run_from_the_eaves_to_the_ground():
    mat, boxes = facade.rainwater_goods(0.0, 20.0, 9.0, 300.0, np.random.default_rng(4))
    assert mat in facade.RAINWATER_MATERIALS
    gutter, *pipes = boxes
    assert gutter.extents[0] > 20.0 and math.isclose(gutter.bounds[1, 2], 9.0, rel_tol=0.03)
    assert len(pipes) >= 2  # 20 m of eaves: a downpipe at each end (DOWNPIPE_SPACING_M)
    for p in pipes:
        lo, hi = facade.DOWNPIPE_M
        assert lo <= p.extents[0] <= hi and math.isclose(p.extents[2], 9.0)
        assert p.bounds[0, 2] == pytest.approx(0.0) and p.bounds[1, 1] < 300.0  # off the wall
