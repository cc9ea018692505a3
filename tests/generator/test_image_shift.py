"""Pans and tripod shake as an image shift: the shifted sensor, the ground-truth projector and
the clean background's super-resolved window agree exactly, and the control variate stays
unbiased at a shift (hsuav.generator.static_background)."""

import math

import numpy as np
import pytest

from hsuav.generator import mitsuba_setup
from hsuav.generator.projection import PinholeProjector
from hsuav.generator.render import CameraPose, RenderQuality, window_sensor
from hsuav.generator.static_background import ShiftWindow
from hsuav.generator.trajectory import SHIFT_QUANTUM_PX, CameraPointing, direction
from tests.generator.test_render import _shadow_mirror_scene

# the 48 x 24 frame, grown to cover the shifts, which lie on the half-pixel grid
WINDOW = ShiftWindow(-1.5, -1.0, 48 + 1.0, 24 + 1.5, 0.5)
SHIFTS = [(-1.5, 0.5), (1.0, -1.0), (0.0, 0.0)]
CHEAP = RenderQuality(sampler="independent", cube_sun_spp=4, cube_sky_spp=4, pan_sun_spp=1,
                      pan_sky_spp=1)  # fmt: skip


def _ray_direction(mi, sensor, u, v):
    ray, _ = sensor.sample_ray(0.0, 0.5, mi.Point2f(u, v), mi.Point2f(0.5, 0.5))
    d = np.array([np.asarray(x).ravel()[0] for x in ray.d], dtype=float)
    return d / np.linalg.norm(d)


@pytest.mark.render
def test_window_sensor_pixel_corners_are_the_shifted_frames_corners():
    mi = mitsuba_setup.load()
    full, _, _ = _shadow_mirror_scene(mi, CHEAP)
    cam, cfg = full.cam, full.cam.config
    pose = CameraPose((0, 0, 0), (0, 30, 0), (0, 0, 1))
    win = mi.load_dict(window_sensor(mi, cam, pose, "cube", WINDOW.bounds, 2, "independent", 4))
    x0, y0 = WINDOW.x0, WINDOW.y0
    w_cols, w_rows = win.film().size()
    assert (w_cols, w_rows) == (2 * 50.5, 2 * 26.5)
    for dx, dy in SHIFTS:
        full.set_camera(pose.origin, pose.target, pose.up, (dx, dy))
        full.commit()
        sensor = full.sensors["sun"]["cube"]
        for i, j in [(0, 0), (13, 7), (48, 24), (31, 2)]:  # frame pixel corners
            a = _ray_direction(mi, sensor, i / cfg.width, j / cfg.height)
            uw = 2 * (i + dx - x0) / w_cols
            vw = 2 * (j + dy - y0) / w_rows
            b = _ray_direction(mi, win, uw, vw)
            np.testing.assert_allclose(a, b, atol=2e-6)
        # the pan film (2 px per band-grid px): its pixel corner i covers band-grid i / 2
        pan = full.sensors["sun"]["pan"]
        win_pan = mi.load_dict(
            window_sensor(mi, cam, pose, "pan", WINDOW.bounds, 2, "independent", 4)
        )
        assert tuple(win_pan.film().size()) == (w_cols, w_rows)
        hp, wp = cam.pan_shape
        for i, j in [(0, 0), (27, 13), (96, 48)]:
            a = _ray_direction(mi, pan, i / wp, j / hp)
            b = _ray_direction(
                mi, win_pan, (i + 2 * (dx - x0)) / w_cols, (j + 2 * (dy - y0)) / w_rows
            )
            np.testing.assert_allclose(a, b, atol=2e-6)


@pytest.mark.render
def test_projector_with_shift_matches_the_shifted_mask_pass():
    mi = mitsuba_setup.load()
    full, _, _ = _shadow_mirror_scene(mi, CHEAP)
    from hsuav.generator.meshes import box

    m = box((0.6, 0.6, 0.6), (-2.0, 28.8, 1.0))
    base = None
    for shift in [(0.0, 0.0), (3.5, -2.0), (-4.0, 1.5)]:
        full.set_camera((0, 0, 0), (0, 30, 0), (0, 0, 1), shift)
        full.commit()
        mask = full.render_mask()
        proj = PinholeProjector((0, 0, 0), (0, 30, 0), (0, 0, 1), full.cam.fov_x_deg, 48, 24, shift)
        sil, x0, y0 = proj.silhouette_mask(np.asarray(m.vertices), np.asarray(m.faces))
        ys, xs = np.nonzero(sil)
        drawn = np.zeros_like(mask)
        keep = (xs + x0 >= 0) & (xs + x0 < 48) & (ys + y0 >= 0) & (ys + y0 < 24)
        drawn[ys[keep] + y0, xs[keep] + x0] = True
        assert mask.sum() >= 4
        # the box's front faces: every centre the projected silhouette covers is a target hit
        assert (drawn != mask).sum() <= 0.1 * mask.sum()
        cx = np.nonzero(mask)[1].mean()
        if base is None:
            base = cx
        else:  # the content moves opposite to the shift, by the shift (on whole pixels here)
            assert abs((base - cx) - shift[0]) <= 0.5


def test_image_shift_follows_the_turn_and_is_quantised():
    f = 1000.0
    p = CameraPointing(np.zeros(3), 0.3, 0.05, pans=[(0.0, 1.0, 0.02, -0.01)], focal_px=f)
    assert p.image_shift(0.0) == (0.0, 0.0)
    dx, dy = p.image_shift(1.0)
    # the turned boresight's pixel on the unturned image plane, to the quantum
    d, turned = direction(0.3, 0.05), direction(0.32, 0.04)
    left = np.cross([0, 0, 1.0], d)
    left /= np.linalg.norm(left)
    up = np.cross(d, left)
    u = -f * (turned @ left) / (turned @ d)
    v = -f * (turned @ up) / (turned @ d)
    assert abs(dx - u) <= SHIFT_QUANTUM_PX / 2 and abs(dy - v) <= SHIFT_QUANTUM_PX / 2
    assert dx > 19 and dy > 9  # yaw toward +x moves the window right, pitch down moves it down
    assert (dx / SHIFT_QUANTUM_PX).is_integer() and (dy / SHIFT_QUANTUM_PX).is_integer()
    assert p.look_at(1.0)[1].tolist() == (direction(0.3, 0.05)).tolist()  # pose unchanged
    assert p.moving(0.5, 0.04, 0.5) and not p.moving(1.5, 0.04, 0.5)
    shake = CameraPointing(np.zeros(3), 0.0, 0.0, jitter_rad=0.3 / f, seed=4, focal_px=f)
    s = np.array([shake.image_shift(k / 25.0) for k in range(400)])
    assert 0.2 < s.std() < 0.45 and set(np.unique(s)) <= {-1.5, -1.0, -0.5, 0.0, 0.5, 1.0, 1.5}


@pytest.mark.render
def test_control_variate_is_unbiased_at_an_image_shift():
    mi = mitsuba_setup.load()
    q = RenderQuality(sampler="independent", cube_sun_spp=16, cube_sky_spp=16, pan_sun_spp=1,
                      pan_sky_spp=1, static_background=True, still_divisor=4,
                      background_spp=64, background_renders=1)  # fmt: skip
    full, sb, key = _shadow_mirror_scene(mi, q, WINDOW)
    pose = CameraPose((0, 0, 0), (0, 30, 0), (0, 0, 1))
    assert sb.grid(key, "cube") == (2, 2) and sb.grid(key, "pan") == (2, 1)
    shift = (-1.5, 0.5)
    full.set_camera(pose.origin, pose.target, pose.up, shift)
    full.commit()
    cv = [sb.render("cube", s, key, clean_seed=9, shift=shift)[0].sum(-1) for s in range(10, 18)]
    plain = [full.render_cube(s).sum(axis=-1) for s in range(50, 58)]
    parts = [sb.clean_at(key, "cube", p, 9, shift) for p in ("sun", "sky")]
    b_hi = sum(b for b, _ in parts).sum(axis=-1)
    d_hi = sum((d.sum(axis=-1)) ** 2 for _, d in parts)
    a = np.mean(cv, axis=0)
    sa = np.sqrt(np.var(cv, axis=0, ddof=1) / len(cv) + d_hi)
    b, sb_ = np.mean(plain, axis=0), np.std(plain, axis=0, ddof=1) / math.sqrt(len(plain))
    target = full.render_mask()
    wall = full.render_mask(["wall"])
    moved = np.abs(cv[0] - b_hi) > 0
    shadow = wall & (b < 0.7 * b_hi) & ~target
    assert target.sum() >= 4 and shadow.sum() >= 4
    for region in (target, shadow, wall & ~target, np.ones_like(target)):
        diff = (a[region] - b[region]).sum()
        assert abs(diff) < 4 * math.sqrt((sa[region] ** 2 + sb_[region] ** 2).sum())
    # pixels whose paths never meet the target take the clean block exactly: most of them
    untouched = (wall | full.render_mask(["mirror"])) & ~moved
    assert untouched.mean() > 0.5
    # the block is the shifted pixel, not its neighbour: against an independent render of the
    # background at the shift, the block at clean_at's offset fits better than the blocks one
    # sub-pixel (half a pixel) off in x or y (measured: SSE 1.7 against 2.1-88)
    bg = sb.background
    bg.set_camera(pose.origin, pose.target, pose.up, shift)
    bg.commit()
    sb._at = None
    ref = np.mean([bg.render("cube", s).sum(-1) for s in range(300, 316)], axis=0)
    clean = sum(sb._clean_for(key, "cube", p, 9)[0] for p in ("sun", "sky")).sum(-1)
    c0, r0 = round((shift[0] - WINDOW.x0) * 2), round((shift[1] - WINDOW.y0) * 2)

    def sse(dr: int, dc: int) -> float:
        blk = clean[r0 + dr : r0 + dr + 48, c0 + dc : c0 + dc + 96]
        return float(((blk.reshape(24, 2, 48, 2).mean(axis=(1, 3)) - ref) ** 2).sum())

    np.testing.assert_allclose(
        clean[r0 : r0 + 48, c0 : c0 + 96].reshape(24, 2, 48, 2).mean(axis=(1, 3)), b_hi,
        rtol=1e-5, atol=1e-6,
    )  # fmt: skip
    assert sse(0, 0) < 0.9 * min(sse(1, 0), sse(-1, 0), sse(0, 1))
    with pytest.raises(ValueError, match="leaves the clean background's window"):
        sb.clean_at(key, "cube", "sun", 9, (2.0, 0.0))


@pytest.mark.render
def test_pan_and_jitter_world_masks_follow_the_shifted_ground_truth():
    from hsuav.generator.specs import Event, SequencePlan, load_background, load_dataset
    from hsuav.generator.world import World

    mi = mitsuba_setup.load()
    spec = load_dataset("tests/data/tiny.yaml")
    spec = spec.model_copy(
        update={"camera": spec.camera.model_copy(update={"width": 64, "height": 34})}
    )
    plan = SequencePlan(
        id="pan", background="sky", frames=12, seed=5, uav_type="quadcopter",
        waypoints=[(0.0, -0.1, 0.0, 40.0), (0.44, 0.1, 0.0, 40.0)],
        events=[Event(type="camera_pan", start=2, end=9, params={"yaw_fov": 0.3}),
                Event(type="camera_jitter", start=0, end=11)],
    )  # fmt: skip
    world = World(mi, plan, spec, load_background("backgrounds/sky.yaml"),
                  RenderQuality.preset("default"))  # fmt: skip
    # one pose for the whole sequence: every frame takes the control variate
    assert sorted(world.still_keys) == list(range(12)) and len(set(world.still_keys.values())) == 1
    shifts = [world.pointing.image_shift(world.frame_time(k)) for k in range(12)]
    assert shifts[11][0] - shifts[0][0] > 15  # the pan moved the window by 0.3 x 64 px
    x0, y0, x1, y1 = next(iter(world.shift_windows().values())).bounds
    assert x0 <= min(s[0] for s in shifts) and x1 >= 64 + max(s[0] for s in shifts)
    for k in (0, 6, 11):
        t = world.frame_time(k)
        world.apply(t, k)
        mask = world.truth_mask(t, k)  # the ray-cast ground-truth mask, at the frame's shift
        v, f = world.truth_mesh(t, k)
        sil, sx, sy = world.projector(t).silhouette_mask(v, f)
        drawn = np.zeros_like(mask)
        ys, xs = np.nonzero(sil)
        keep = (xs + sx >= 0) & (xs + sx < 64) & (ys + sy >= 0) & (ys + sy < 34)
        drawn[ys[keep] + sy, xs[keep] + sx] = True
        # open sky, nothing in front: same centre-sampling rule, so the same pixels
        assert mask.sum() >= 3 and (drawn != mask).sum() <= 1


def test_tracking_is_an_image_shift_and_oversized_windows_render_plain():
    from hsuav.generator.plan import MAX_WINDOW_AREA, ScenePlan
    from hsuav.generator.specs import Event, SequencePlan, load_background, load_dataset

    spec = load_dataset("tests/data/tiny.yaml")
    spec = spec.model_copy(
        update={"camera": spec.camera.model_copy(update={"width": 64, "height": 34})}
    )
    bg = load_background("backgrounds/sky.yaml")
    default = RenderQuality.preset("default")

    def plan(events):
        return SequencePlan(
            id="cam", background="sky", frames=40, seed=5, uav_type="quadcopter",
            waypoints=[(0.0, -0.35, 0.0, 40.0), (1.56, 0.35, 0.0, 40.0)], events=events,
        )  # fmt: skip

    track = ScenePlan(plan([Event(type="camera_track", start=0, end=39)]), spec, bg, default)
    assert sorted(track.still_keys) == list(range(40))  # one pose: all through the control variate
    # the window centre sits where the target was 0.4 s before (the operator's lag), on the
    # unshifted image plane, to the shift quantum; the content moves by the shift
    fixed = ScenePlan(plan([]), spec, bg, default)
    for k in (15, 39):
        t = track.frame_time(k)
        dx, dy = track.pointing.image_shift(t)
        lagged = fixed.projector(t).project(track.target.traj.position(max(t - 0.4, 0.0))[None])
        assert abs(lagged[0, 0] - (32 + dx)) <= SHIFT_QUANTUM_PX / 2 + 1e-9
        assert abs(lagged[0, 1] - (17 + dy)) <= SHIFT_QUANTUM_PX / 2 + 1e-9
        p = track.target.traj.position(t)[None]
        shifted, unshifted = track.projector(t).project(p)[0], fixed.projector(t).project(p)[0]
        np.testing.assert_allclose(shifted, unshifted - (dx, dy), atol=1e-9)
    (w,) = track.shift_windows().values()
    assert 1.0 < w.area(64, 34) <= MAX_WINDOW_AREA
    # a pan by 2 x 1 fields of view: its window exceeds MAX_WINDOW_AREA, its frames render plain
    pan = Event(type="camera_pan", start=5, end=30, params={"yaw_fov": 2.0, "pitch_fov": 1.0})
    wide = ScenePlan(plan([pan]), spec, bg, default)
    assert wide.still_keys == {} and wide.shift_windows() == {}


@pytest.mark.render
def test_pan_without_jitter_takes_half_pixel_shifts_inside_whole_pixel_edges():
    """A pan's window can have whole-pixel edges while frames pass through half-pixel shifts:
    the grid follows the shifts (ShiftWindow.step), every frame renders, and agrees with a
    plain render of the same frame."""
    from hsuav.generator.frame_render import render_frame
    from hsuav.generator.specs import Event, SequencePlan, load_background, load_dataset
    from hsuav.generator.world import World

    mi = mitsuba_setup.load()
    spec = load_dataset("tests/data/tiny.yaml")
    spec = spec.model_copy(
        update={"camera": spec.camera.model_copy(update={"width": 64, "height": 34})}
    )
    q = RenderQuality(sampler="independent", cube_sun_spp=16, cube_sky_spp=16, pan_sun_spp=4,
                      pan_sky_spp=4, static_background=True, still_divisor=4,
                      background_spp=64, background_renders=1)  # fmt: skip
    plan = SequencePlan(
        id="pan", background="sky", frames=12, seed=5, uav_type="quadcopter",
        waypoints=[(0.0, -0.1, 0.0, 40.0), (0.44, 0.1, 0.0, 40.0)],
        events=[Event(type="camera_pan", start=2, end=9, params={"yaw_fov": 0.3})],
    )  # fmt: skip
    world = World(mi, plan, spec, load_background("backgrounds/sky.yaml"), q)
    (w,) = world.shift_windows().values()
    shifts = [world.pointing.image_shift(world.frame_time(k)) for k in range(12)]
    half = [k for k, (dx, _) in enumerate(shifts) if not float(dx).is_integer()]
    assert half and w.step == 0.5 and world.static.grid(next(iter(world.still_keys.values())),
                                                        "cube") == (2, 2)  # fmt: skip
    k = half[0]
    times = world.subframe_times(k)
    cv = [render_frame(world, k, times, s, ("cube",), 0)["cube"][0].sum(-1) for s in (1, 2, 3)]
    plain = [
        render_frame(world, k, times, s, ("cube",), 0, still=False)["cube"][0].sum(-1)
        for s in range(10, 16)
    ]
    a, b = np.mean(cv, axis=0), np.mean(plain, axis=0)
    se = np.std(plain, axis=0, ddof=1) / math.sqrt(len(plain))
    assert abs((a - b).sum()) < 4 * math.sqrt((se**2).sum() * (1 + len(plain) / len(cv)))
