"""The clean background's render count is measured against the noise budget
(StaticBackground.clean_renders): a pilot, then as many renders as its measured noise says."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hsuav.generator import mitsuba_setup
from hsuav.generator.render import RenderQuality
from hsuav.generator.static_background import CLEAN_SHARE
from tests.generator.test_image_shift import WINDOW
from tests.generator.test_render import _shadow_mirror_scene


def _quality(budget: float | None, renders: int, pilot: int = 1) -> RenderQuality:
    return RenderQuality(sampler="independent", cube_sun_spp=16, cube_sky_spp=16, pan_sun_spp=1,
                         pan_sky_spp=1, static_background=True, still_divisor=4,
                         background_spp=16, background_renders=renders, background_pilot=pilot,
                         budget_p95=budget)  # fmt: skip


def _clean(mi, q: RenderQuality, windows=None):
    _, sb, key = _shadow_mirror_scene(mi, q, windows)
    films = {p: sb._clean_for(key, "cube", p, 9) for p in ("sun", "sky")}
    return films, sb.records[key]["cube"]


@pytest.mark.render
def test_the_count_is_measured_on_a_half_pixel_window():
    # the cube on a 2 x 2 sub-pixel grid over a window whose edges sit on half pixels (101 x
    # 53 film pixels): its frame pixels are the whole blocks
    mi = mitsuba_setup.load()
    films, rec = _clean(mi, _quality(budget=100.0, renders=4), WINDOW)
    assert films["sun"][0].shape[:2] == (53, 101)
    assert rec["renders_per_half"] == 1 and rec["pilot"] > 0


@pytest.mark.render
def test_the_count_follows_the_pilot_and_the_inverse_square_root_law():
    mi = mitsuba_setup.load()
    _, pilot = _clean(mi, _quality(budget=100.0, renders=64))
    assert pilot["renders_per_half"] == 1  # far under a loose budget: the pilot alone
    p0 = pilot["pilot"]
    budget = p0 / (CLEAN_SHARE * math.sqrt(6.5))  # asks for about 6.5 renders per half
    films, rec = _clean(mi, _quality(budget=budget, renders=64))
    assert rec["pilot"] == p0  # the same pilot (its seeds do not depend on the count)
    n = rec["renders_per_half"]
    assert n == math.ceil((p0 / (CLEAN_SHARE * budget)) ** 2) == 7 and not rec["capped"]
    # MC std over independent renders falls as 1 / sqrt(n): the achieved percentile says so
    assert rec["achieved"] == pytest.approx(p0 / math.sqrt(n), rel=0.2)
    assert rec["achieved"] <= rec["target"] * 1.1
    # the count is a prefix of one seed stream: a fixed count of n renders the same B_hi
    fixed, frec = _clean(mi, _quality(budget=None, renders=n))
    assert frec == {"renders_per_half": n}
    for p in ("sun", "sky"):
        for a, b in zip(films[p], fixed[p]):
            np.testing.assert_allclose(a, b, rtol=1e-6, atol=1e-7)


@pytest.mark.render
def test_the_count_stops_at_background_renders_and_says_so():
    mi = mitsuba_setup.load()
    _, rec = _clean(mi, _quality(budget=1e-3, renders=3, pilot=2))
    assert rec["renders_per_half"] == 3 and rec["capped"]
    assert rec["achieved"] > rec["target"]


def test_a_pilot_above_the_most_renders_is_refused():
    with pytest.raises(ValueError, match="background_pilot"):
        _quality(budget=0.3, renders=2, pilot=4)
    _quality(budget=None, renders=1, pilot=2)  # no budget: the pilot is not used


@pytest.mark.render
def test_a_rendered_sequence_records_its_clean_background_and_mover_boxes(tmp_path):
    import json

    from hsuav.generator.plan import MIN_STILL
    from hsuav.generator.sequence import render_world
    from hsuav.generator.specs import Event, SequencePlan, load_background, load_dataset
    from hsuav.generator.world import World

    mi = mitsuba_setup.load()
    spec = load_dataset("tests/data/tiny.yaml")
    spec = spec.model_copy(
        update={"camera": spec.camera.model_copy(update={"width": 32, "height": 18})}
    )
    plan = SequencePlan(
        id="cv", background="sky", frames=MIN_STILL, seed=3, uav_type="quadcopter",
        waypoints=[(0.0, -0.1, 0.0, 60.0), (0.12, 0.1, 0.0, 60.0)],
        events=[Event(type="exposure_step", start=1, end=1, params={"factor": 2.0})],
    )  # fmt: skip
    q = _quality(budget=1.0, renders=8).model_copy(update={"mover_boxes": True})
    world = World(mi, plan, spec, load_background("backgrounds/sky.yaml"), q)
    (key,) = set(world.still_keys.values())
    # the count is measured at the pose's brightest frame: the exposure step's
    assert world.pose_exposure() == {key: (2.0, 1.0)}
    render_world(
        tmp_path, world, {"background": "sky"}, spec.outputs.model_copy(update={"hires": False})
    )
    meta = json.loads((tmp_path / "sequences" / "cv" / "meta.json").read_text())
    (pose,) = meta["render"]["clean_background"]
    assert pose["frames"] == MIN_STILL and pose["window_area"] == 1.0
    for kind in ("cube", "pan"):
        rec = pose[kind]
        assert 1 <= rec["renders_per_half"] <= 8 and rec["target"] == pytest.approx(0.9)
        assert rec["achieved"] <= rec["target"] * 1.1 or rec["capped"]
    assert meta["render"]["noise"]["still"]["frames"] == MIN_STILL
