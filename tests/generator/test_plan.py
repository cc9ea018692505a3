"""The renderer-free scene plan (hsuav.generator.plan) and the planner's check that every
sequence shows its target (hsuav.generator.planner.check_shown)."""

import pickle
import subprocess
import sys

import numpy as np
import pytest

from hsuav.generator import planner
from hsuav.generator.specs import Event, SequencePlan, load_background, load_dataset

PLAN_WITHOUT_MITSUBA = """
import pickle, sys
from hsuav.generator.plan import ScenePlan
from hsuav.generator.plan_visibility import TargetVisibility
from hsuav.generator.specs import SequencePlan, load_background, load_dataset
spec = load_dataset("tests/data/tiny.yaml")
for bg in ("building", "tile", "glass", "sky", "wood"):
    plan = SequencePlan(id="p_" + bg, background=bg, frames=3, seed=3)
    sp = ScenePlan(plan, spec, load_background(f"backgrounds/{bg}.yaml"))
    again = pickle.loads(pickle.dumps(sp))
    assert (again.target_mesh(0.04)[0] == sp.target_mesh(0.04)[0]).all()
    TargetVisibility(sp)(0)
print(sorted(m for m in ("mitsuba", "drjit") if m in sys.modules))
"""


def test_the_scene_plan_builds_and_pickles_without_mitsuba():
    out = subprocess.run(
        [sys.executable, "-c", PLAN_WITHOUT_MITSUBA], capture_output=True, text=True, check=True
    )
    assert out.stdout.strip() == "[]"


def _sky_only(config: str):
    spec = load_dataset(config)
    return spec.model_copy(update={"backgrounds": {"sky": spec.backgrounds["sky"]}})


def test_an_invisible_start_is_redrawn_with_a_seeded_next_draw():
    """Known answer: datasets/ci.yaml's sky_test_001 (draw 0) has its target absent in every
    rendered frame (results/ci before this check); the checked planner redraws it, the same
    way every time, and the redrawn sequence shows its target."""
    spec = _sky_only("datasets/ci.yaml")
    bg = {"sky": load_background(spec.background_specs["sky"])}
    unchecked = {p.id: p for p in planner.plan_dataset(spec)}
    assert planner.check_shown(unchecked["sky_test_001"], spec, bg["sky"]).startswith("frame 0")
    checked = {p.id: p for p in planner.shown_plans(spec, bg)}
    again = {p.id: p for p in planner.shown_plans(spec, bg)}
    assert checked == again
    redrawn = checked["sky_test_001"]
    assert redrawn.seed != unchecked["sky_test_001"].seed
    assert redrawn.seed in {planner.seed_for(spec.seed, "sky_test_001", d) for d in range(8)}
    assert planner.check_shown(redrawn, spec, bg["sky"]) == ""
    assert checked["sky_test_000"] == unchecked["sky_test_000"]  # shown: left as drawn


def test_an_explicit_sequence_that_hides_its_target_is_refused():
    spec = load_dataset("tests/data/tiny.yaml")
    # the trajectory starts near the view's edge and leaves it: only frame 0 shows the target
    wps = [[0.0, 0.49, 0.0, 60.0], [0.08, 0.9, 0.0, 60.0]]
    seq = SequencePlan(id="edge", background="building", frames=3, seed=1, waypoints=wps)
    spec = spec.model_copy(update={"sequences": [seq]})
    bg = {"building": load_background("backgrounds/building.yaml")}
    with pytest.raises(planner.SpecError, match="sequence edge: the target is visible in 33%"):
        list(planner.shown_plans(spec, bg))


def test_shown_plans_check_only_what_is_taken_and_a_hand_built_plan_keeps_its_fields(monkeypatch):
    """The check runs as each plan is taken (a benchmark rendering one sequence of a big config
    ray-casts one); a plan built by hand that hides its target gets another seed and keeps its
    other fields (redraw "seed": a benchmark's, a noise check's), or is refused ("never")."""
    spec = _sky_only("datasets/ci.yaml")
    bg = {"sky": load_background(spec.background_specs["sky"])}
    checked = []
    real = planner.check_shown
    monkeypatch.setattr(planner, "check_shown", lambda p, *a: checked.append(p.id) or real(p, *a))
    first = next(planner.shown_plans(spec, bg))
    assert checked == [first.id] == ["sky_test_000"]
    hidden = next(p for p in planner.plan_dataset(spec) if p.id == "sky_test_001")  # draw 0
    with pytest.raises(planner.SpecError, match="sequence sky_test_001: frame 0 shows"):
        planner.shown(hidden, spec, bg["sky"], redraw="never")
    drawn = planner.shown(hidden, spec, bg["sky"])  # a drawn plan: the next draw
    assert drawn.seed != hidden.seed and planner.check_shown(drawn, spec, bg["sky"]) == ""
    again = planner.shown(hidden, spec, bg["sky"], redraw="seed")  # as if built by hand
    assert again.seed != hidden.seed and planner.check_shown(again, spec, bg["sky"]) == ""
    assert again.model_copy(update={"seed": hidden.seed}) == hidden  # nothing else changed


@pytest.mark.render
def test_plan_visibility_equals_the_rendered_mask():
    """The planner's visible-pixel count is the renderer's mask pass, pixel for pixel, with an
    occluder on the line of sight and the target partly out of view (the planner counts the
    whole disc geometry: threshold 0)."""
    from hsuav.generator import mitsuba_setup
    from hsuav.generator.plan_visibility import TargetVisibility
    from hsuav.generator.render import RenderQuality
    from hsuav.generator.world import World

    mi = mitsuba_setup.load()
    spec = load_dataset("tests/data/tiny.yaml")
    checked = 0
    for kind, bg_name in (("pole", "building"), ("branch", "wood"), ("building_edge", "glass")):
        occ = Event(type="occlusion", start=2, end=4, params={"kind": kind, "coverage": "partial"})
        plan = SequencePlan(id=f"v_{kind}", background=bg_name, frames=7, seed=4, events=[occ])
        w = World(mi, plan, spec, load_background(f"backgrounds/{bg_name}.yaml"),
                  RenderQuality.preset("draft"))  # fmt: skip
        vis = TargetVisibility(w)
        for k in range(plan.frames):
            w.apply(w.frame_time(k), k)
            rendered = int(w.truth_mask(w.frame_time(k), k, threshold=0.0).sum())
            assert vis(k).visible == rendered, (kind, k)
            checked += rendered
    assert checked > 0


def test_a_plan_is_plain_data_with_the_worlds_choices():
    """Same plan, same choices: the ScenePlan pickles to the same bytes twice, and its
    describe() is what World records in meta.json."""
    from hsuav.generator.plan import ScenePlan

    spec = load_dataset("tests/data/tiny.yaml")
    plan = SequencePlan(id="d", background="glass", frames=4, seed=9)
    bg = load_background("backgrounds/glass.yaml")
    a, b = ScenePlan(plan, spec, bg), ScenePlan(plan, spec, bg)
    assert a.describe() == b.describe()
    assert pickle.dumps(a.describe()) == pickle.dumps(b.describe())
    assert np.array_equal(a.target_mesh(0.1)[0], b.target_mesh(0.1)[0])
    assert set(a.bg.shapes) >= {"glazing", "mullions", "ground"}
