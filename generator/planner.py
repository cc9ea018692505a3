"""Turn a dataset spec into per-sequence plans, deterministically, and check them before rendering.

Each background's frames per split are cut into sequences of about `sequence_frames`; each
sequence gets an id ``<background>_<split>_<NNN>``, a seed derived from the dataset seed and the
id (SHA-256, so adding a background does not reshuffle the others), and events drawn from the
event rates with that seed. Explicit `sequences:` entries are taken as written.
"""

from __future__ import annotations

import hashlib
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from hsuav.generator.specs import DatasetSpec, Event, SequencePlan, SpecError
from hsuav.generator.trajectory import Trajectory


def sequence_seed(dataset_seed: int, seq_id: str) -> int:
    return int.from_bytes(
        hashlib.sha256(f"{dataset_seed}:{seq_id}".encode()).digest()[:4], "little"
    )


def split_lengths(total: int, target: int) -> list[int]:
    """Cut `total` frames into near-equal sequences of about `target` frames (each >= 2)."""
    if total <= 0:
        return []
    k = max(1, round(total / target))
    while k > 1 and total // k < 2:
        k -= 1
    base, rem = divmod(total, k)
    return [base + (1 if i < rem else 0) for i in range(k)]


def _window(
    rng: np.random.Generator,
    n: int,
    lo: float = 0.15,
    hi: float = 0.6,
    dur: tuple[float, float] = (0.12, 0.3),
) -> tuple[int, int]:
    """An event window [start, end] inside 1..n-1: never frame 0, which must show the target."""
    start = int(rng.uniform(lo, hi) * n)
    length = max(2, int(rng.uniform(*dur) * n))
    start = max(1, min(start, n - 2))
    return start, max(start, min(start + length, n - 1))


def draw_events(spec: DatasetSpec, n: int, rng: np.random.Generator) -> list[Event]:
    r = spec.events
    ev: list[Event] = []
    whole = (0, n - 1)

    def maybe(p: float) -> bool:
        return bool(rng.random() < p)

    for name in ("hover", "dash", "approach", "camera_jitter"):
        if maybe(getattr(r, name)):
            ev.append(Event(type=name, start=whole[0], end=whole[1]))
    if maybe(r.camera_track):
        ev.append(Event(type="camera_track", start=whole[0], end=whole[1]))
    elif maybe(r.camera_pan):
        a, b = _window(rng, n)
        ev.append(
            Event(
                type="camera_pan",
                start=a,
                end=b,
                params={
                    "yaw_fov": float(rng.choice([-1, 1]) * rng.uniform(0.2, 0.5)),
                    "pitch_fov": float(rng.uniform(-0.15, 0.15)),
                },
            )
        )
    if maybe(r.occlusion):
        a, b = _window(rng, n, dur=(0.05, 0.2))
        ev.append(
            Event(
                type="occlusion",
                start=a,
                end=b,
                params={
                    "kind": str(rng.choice(["pole", "branch", "building_edge"])),
                    "coverage": str(rng.choice(["partial", "full"])),
                },
            )
        )
    if maybe(r.illumination):
        a, b = _window(rng, n, dur=(0.2, 0.45))
        ev.append(
            Event(
                type="illumination",
                start=a,
                end=b,
                params={"min_factor": float(rng.uniform(0.25, 0.6))},
            )
        )
    if maybe(r.exposure_step):
        a = int(rng.uniform(0.3, 0.8) * n)
        ev.append(
            Event(
                type="exposure_step",
                start=min(a, n - 1),
                end=min(a, n - 1),
                params={"factor": float(rng.choice([0.5, 0.7, 1.5, 2.0]))},
            )
        )
    if maybe(r.motion_blur):
        if not any(e.type == "dash" for e in ev):
            ev.append(Event(type="dash", start=whole[0], end=whole[1]))
        ev.append(
            Event(
                type="motion_blur",
                start=whole[0],
                end=whole[1],
                params={"exposure_s": float(rng.uniform(0.008, 0.02)), "subframes": 4.0},
            )
        )
    if maybe(r.leave_view) and n >= 20:
        a, b = _window(rng, n, lo=0.3, hi=0.6, dur=(0.15, 0.3))
        ev.append(Event(type="leave_view", start=a, end=b))
    if maybe(r.distractor):
        ev.append(
            Event(
                type="distractor",
                start=whole[0],
                end=whole[1],
                params={"kind": str(rng.choice(["uav", "birds"]))},
            )
        )
    return ev


def plan_dataset(spec: DatasetSpec) -> list[SequencePlan]:
    """Every sequence's plan as drawn: ids, frames, seeds and events (no scene is sampled, no
    visibility check). What renders a plan renders :func:`shown` of it: generate's worker per
    sequence just before rendering it, :func:`shown_plans` for other callers (lazily)."""
    plans: list[SequencePlan] = []
    for bg, alloc in spec.backgrounds.items():
        for split, total in alloc.frames.items():
            for i, n in enumerate(split_lengths(total, alloc.sequence_frames)):
                sid = f"{bg}_{split}_{i:03d}"
                plans.append(draw_plan(spec, sid, bg, split, n))
    plans.extend(spec.sequences)
    dup = sorted(i for i, n in Counter(p.id for p in plans).items() if n > 1)
    if dup:
        raise SpecError(f"sequence ids {dup} appear more than once")
    for p in plans:
        validate_plan(p, spec)
    return plans


def shown_plans(spec: DatasetSpec, bg_specs: dict) -> Iterator[SequencePlan]:
    """plan_dataset's plans, each passed through :func:`shown` as it is taken (`bg_specs`:
    {background: spec}). Lazy, because the check ray-casts up to PRESENT_SAMPLES frames of a
    scene plan (0.05-1 s a sequence): a caller that renders a few sequences checks those only,
    and a big config is not checked serially before anything renders."""
    for p in plan_dataset(spec):
        yield shown(p, spec, bg_specs[p.background])


def draw_plan(
    spec: DatasetSpec, sid: str, background: str, split: str, frames: int, draw: int = 0
) -> SequencePlan:
    """Draw `draw` of a sequence: its seed (seed_for) and the events drawn from it."""
    seed = seed_for(spec.seed, sid, draw)
    rng = np.random.default_rng([seed, 0xE7])
    events = draw_events(spec, frames, rng)
    return SequencePlan(
        id=sid, background=background, split=split, frames=frames, seed=seed, events=events
    )


def shown(
    plan: SequencePlan,
    spec: DatasetSpec,
    bg_spec,
    redraw: Literal["draw", "seed", "never"] | None = None,
) -> SequencePlan:
    """The plan to render for `plan`: itself if its scene shows the target (check_shown), else
    a redraw, up to MAX_DRAWS, deterministic. `redraw` "draw" (the default for a sequence
    plan_dataset drew): the next draw of its id (seed and events, draw_plan); "seed": the plan as
    built with the next seed of its id (a scene built by hand, a benchmark's or a noise check's:
    its other fields kept); "never" (the default for an explicit sequence, spec.sequences, taken
    as written): a SpecError naming the problem. Every caller that renders a plan goes through
    here: generate's worker, shown_plans, frame_render.noise_world, the benchmarks."""
    if redraw is None:
        redraw = "never" if any(p.id == plan.id for p in spec.sequences) else "draw"
    problem = check_shown(plan, spec, bg_spec)
    if not problem:
        return plan
    if redraw == "never":
        raise SpecError(f"sequence {plan.id}: {problem}")
    for draw in range(1, MAX_DRAWS):
        if redraw == "seed":
            again = plan.model_copy(update={"seed": seed_for(plan.seed, plan.id, draw)})
        else:
            again = draw_plan(spec, plan.id, plan.background, plan.split, plan.frames, draw)
        validate_plan(again, spec)
        if not (problem := check_shown(again, spec, bg_spec)):
            return again
    raise SpecError(
        f"sequence {plan.id}: no draw of {MAX_DRAWS} shows the target ({problem}); the "
        "camera's target_px and the background's uav_range_m may not meet"
    )


def seed_for(dataset_seed: int, seq_id: str, draw: int = 0) -> int:
    """The seed of draw `draw` of sequence `seq_id` (draw 0: sequence_seed)."""
    return sequence_seed(dataset_seed, seq_id if draw == 0 else f"{seq_id}#{draw}")


# The target must be shown: in frame 0 (the initialisation frame) at least FIRST_MIN_PX pixels
# and FIRST_MIN_FRACTION of its silhouette visible (inside the frame, nothing in front), and
# visible at all in at least PRESENT_MIN_FRACTION of the frames (checked on at most
# PRESENT_SAMPLES evenly spaced frames). Pixels on the cube grid, by the mask pass's rule.
FIRST_MIN_PX = 2
FIRST_MIN_FRACTION = 0.5
PRESENT_MIN_FRACTION = 0.5
PRESENT_SAMPLES = 24
MAX_DRAWS = 8


def check_shown(plan: SequencePlan, spec: DatasetSpec, bg_spec) -> str:
    """Why `plan` does not show its target ('' when it does), from its scene plan
    (hsuav.generator.plan, no rendering)."""
    from hsuav.generator.plan import ScenePlan
    from hsuav.generator.plan_visibility import TargetVisibility

    vis = TargetVisibility(ScenePlan(plan, spec, bg_spec))
    first = vis(0)
    if first.visible < FIRST_MIN_PX or first.fraction < FIRST_MIN_FRACTION:
        return (
            f"frame 0 shows {first.visible} target px ({first.fraction:.0%} of its silhouette); "
            f"needs {FIRST_MIN_PX} px and {FIRST_MIN_FRACTION:.0%}"
        )
    frames = np.unique(np.linspace(0, plan.frames - 1, min(plan.frames, PRESENT_SAMPLES)).round())
    shown = np.mean([vis(int(k), max_rays=64).visible > 0 for k in frames])
    if shown < PRESENT_MIN_FRACTION:
        return (
            f"the target is visible in {shown:.0%} of the checked frames; needs "
            f"{PRESENT_MIN_FRACTION:.0%}"
        )
    return ""


# Events that hide the target while active: none may include frame 0 (the initialisation frame)
HIDING_EVENTS = ("leave_view", "occlusion")


def validate_plan(plan: SequencePlan, spec: DatasetSpec) -> None:
    """Checks that need neither the scene nor rendering. The first frame must show the target:
    no hiding event may include it, and an explicit trajectory must start inside the view.
    check_shown checks what needs the scene (occluders, background, frame edges)."""
    for e in plan.events:
        if e.type in HIDING_EVENTS and e.start == 0:
            raise SpecError(
                f"sequence {plan.id}: event {e.type} starts at frame 0; the first frame must "
                "show the target (start it at frame 1 or later)"
            )
    if plan.waypoints is None:
        return
    wps = sorted(plan.waypoints)
    if len(wps) < 2:
        raise SpecError(f"sequence {plan.id}: needs at least 2 waypoints")
    duration = (plan.frames - 1) / spec.camera.fps
    if wps[0][0] > 0 or wps[-1][0] < duration - 1e-9:
        raise SpecError(
            f"sequence {plan.id}: waypoints cover {wps[0][0]}-{wps[-1][0]} s, the "
            f"sequence lasts 0-{duration:.3f} s"
        )
    if any(w[3] <= 0 for w in wps):
        raise SpecError(f"sequence {plan.id}: waypoint ranges must be positive")
    try:
        ang = Trajectory(np.array([w[0] for w in wps]), np.array([[w[1], w[2], 0.0] for w in wps]))
    except ValueError as exc:
        raise SpecError(f"sequence {plan.id}: {exc}") from exc
    az0, el0 = (abs(float(v)) for v in ang.position(0.0)[:2])
    if az0 >= 0.5 or el0 >= 0.5:
        raise SpecError(
            f"sequence {plan.id}: the trajectory starts outside the view (az_frac {az0:.3f}, "
            f"el_frac {el0:.3f}); the first frame must show the target (|az_frac| and |el_frac| "
            "< 0.5 at t = 0)"
        )


def total_frames(plans: list[SequencePlan]) -> int:
    return sum(p.frames for p in plans)


def describe(plans: list[SequencePlan]) -> dict[str, dict[str, int]]:
    """{background: {split: frames}} for a summary table."""
    out: dict[str, dict[str, int]] = {}
    for p in plans:
        out.setdefault(p.background, {}).setdefault(p.split, 0)
        out[p.background][p.split] += p.frames
    return out


def select(
    plans: list[SequencePlan],
    splits: list[str] | None = None,
    backgrounds: list[str] | None = None,
) -> list[SequencePlan]:
    """The plans of the given splits and backgrounds (None: all). A name the config does not
    have is an error listing the ones it has."""
    from hsuav.generator.specs import BACKGROUNDS

    have_splits = sorted({p.split for p in plans})
    have_bgs = sorted({p.background for p in plans})
    for name in splits or []:
        if name not in have_splits:
            raise SpecError(
                f"--split {name!r}: the config has no such split (has: {', '.join(have_splits)})"
            )
    for name in backgrounds or []:
        if name not in BACKGROUNDS:
            raise SpecError(
                f"--backgrounds {name!r}: unknown background (known: {', '.join(BACKGROUNDS)})"
            )
        if name not in have_bgs:
            raise SpecError(
                f"--backgrounds {name!r}: the config has no sequences over it "
                f"(has: {', '.join(have_bgs)})"
            )
    return [
        p
        for p in plans
        if (not splits or p.split in splits) and (not backgrounds or p.background in backgrounds)
    ]


def limit_frames(plans: list[SequencePlan], limit: int | None) -> list[SequencePlan]:
    """Whole sequences, in plan order, while their frames add up to at most `limit` (None: all).

    A sequence is never cut (a later run then adds the rest without re-rendering anything); a
    limit smaller than the first sequence is an error naming it."""
    if limit is None:
        return list(plans)
    if limit < 1:
        raise SpecError(f"--limit-frames {limit}: must be at least 1")
    out, total = [], 0
    for p in plans:
        if total + p.frames > limit:
            break
        out.append(p)
        total += p.frames
    if plans and not out:
        raise SpecError(
            f"--limit-frames {limit}: the next sequence ({plans[0].id}) has {plans[0].frames} "
            "frames and sequences are never cut; give at least that many"
        )
    return out


# Stored bytes per element after zstd + bitshuffle, measured on a rendered draft sequence
# (tests/data/tiny.yaml: cube 0.82, pan 0.73, raw 0.59, clean and hires 0.82, mask 0.05); used to
# estimate disk use before rendering.
COMPRESSED_FRACTION = {
    "cube": 0.82,
    "pan": 0.75,
    "raw": 0.6,
    "clean": 0.85,
    "hires": 0.85,
    "mask": 0.05,
}
# Resident memory of one render worker: the interpreter with Mitsuba/Dr.Jit loaded, plus a
# multiple of one frame's float32 films and sensor-model temporaries (measured peak RSS).
WORKER_BASE_BYTES = 600 * 2**20
WORKER_FRAME_FACTOR = 12


@dataclass
class Estimate:
    """What rendering `frames` frames needs: bytes on disk, and resident memory per worker."""

    frames: int
    sequences: int
    disk_bytes: int
    worker_bytes: int

    def problems(self, out: Path, workers: int) -> list[str]:
        """What does not fit on this machine: free disk under `out`, and the memory of `workers`
        local workers (0: they run elsewhere, on a Dask cluster)."""
        import shutil

        found = []
        probe = Path(out)
        while not probe.exists() and probe != probe.parent:
            probe = probe.parent
        free = shutil.disk_usage(probe).free
        if self.disk_bytes > free:
            found.append(
                f"needs about {_gb(self.disk_bytes)} on disk, {probe} has {_gb(free)} free"
            )
        avail = available_memory()
        if workers and avail is not None and self.worker_bytes * workers > avail:
            found.append(
                f"{workers} workers need about {_gb(self.worker_bytes * workers)} of memory "
                f"({_gb(self.worker_bytes)} each), {_gb(avail)} is available"
            )
        return found


def _gb(n: float) -> str:
    return f"{n / 1e9:.1f} GB" if n >= 1e8 else f"{n / 1e6:.1f} MB"


def available_memory() -> int | None:
    """MemAvailable from /proc/meminfo in bytes (Linux), else None."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return None


def estimate(spec: DatasetSpec, plans: list[SequencePlan], pan_scale: int = 2) -> Estimate:
    """Disk and memory needed to render `plans` with `spec`'s camera and outputs."""
    h, w, b = spec.camera.height, spec.camera.width, 25
    hp, wp = h * pan_scale, w * pan_scale
    elements = {"cube": (h * w * b, 2), "pan": (hp * wp, 2)}
    o = spec.outputs
    if o.raw:
        elements["raw"] = (25 * h * w, 2)
    if o.clean:
        elements["clean"] = (h * w * b, 4)
    if o.hires:
        elements["hires"] = (hp * wp * b, 4)
    if o.mask:
        elements["mask"] = (h * w, 1)
    per_frame = sum(n * size * COMPRESSED_FRACTION[k] for k, (n, size) in elements.items())
    frames = total_frames(plans)
    film = (h * w * b + hp * wp + (hp * wp * b if o.hires else 0)) * 4
    return Estimate(
        frames,
        len(plans),
        int(per_frame * frames),
        int(WORKER_BASE_BYTES + WORKER_FRAME_FACTOR * film),
    )
