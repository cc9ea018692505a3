"""Rotor discs that follow rotor speed x exposure, and position lights (issue 15 item 5): known
answers of the coverage integral and the strobe, tiny real renders of both, ground truth and
determinism of a World with them."""

import math

import numpy as np
import pytest

from hsuav.generator import disc_truth, uav
from hsuav.generator import material_library as lib
from hsuav.generator import position_lights as pl
from hsuav.generator.spectra import GRID_NM, integrate


def _rotor(blades=2, chord=0.15, rpm=6000.0, phase=0.3, direction=1) -> uav.Rotor:
    return uav.Rotor(np.zeros(3), np.array([0.0, 0.0, 1.0]), 0.1, blades, chord, rpm,
                     direction, phase)  # fmt: skip


def _brute(r: uav.Rotor, t0: float, t1: float, n: int = 120, k: int = 400) -> np.ndarray:
    """Face coverage by dense sampling of angle and time (midpoint rule)."""
    phi = (np.arange(n * k) + 0.5) * 2 * math.pi / (n * k)
    out = np.zeros(n * k)
    ts = t0 + (np.arange(200) + 0.5) / 200 * (t1 - t0)
    for t in ts:
        rel = (phi - r.phase_rad - r.direction * r.omega * t) % (2 * math.pi / r.blades)
        out += rel < r.blade_width_rad
    return (out / len(ts)).reshape(n, k).mean(axis=1)


def test_disc_opacity_known_answers_at_both_limits_and_between():
    r = _rotor()
    assert r.solidity == pytest.approx(2 * 0.15 / math.pi)
    spacing_s = (2 * math.pi / r.blades) / r.omega
    for t0 in (0.0, 0.37, 12.3):
        # blades sweeping whole blade spacings: a uniform disc of opacity = solidity
        for m in (1, 3):
            assert r.opacity(t0, t0 + m * spacing_s) == pytest.approx(r.solidity, abs=1e-9)
        # an instant: frozen blades, faces 0 or 1 except the two edge faces of each blade
        frozen = r.opacity(t0, t0)
        assert np.sum((frozen > 1e-12) & (frozen < 1 - 1e-12)) <= 2 * r.blades
        # the disc's mean is the solidity at every exposure
        for dt in (0.0, 2e-5, 8e-4, 0.3 * spacing_s, 0.015):
            assert r.opacity(t0, t0 + dt).mean() == pytest.approx(r.solidity, abs=1e-9)
    # between: the exact double integral against dense sampling, both senses of rotation
    for direction, blades in ((1, 2), (-1, 3)):
        r = _rotor(blades=blades, direction=direction, rpm=9000.0)
        np.testing.assert_allclose(r.opacity(0.01, 0.01 + 8e-4), _brute(r, 0.01, 0.01 + 8e-4),
                                   atol=3e-3)  # fmt: skip
    # a longer smear lowers the peak: plateau at most beta / sweep
    sweep = r.omega * 8e-4
    assert r.opacity(0.0, 8e-4).max() <= r.blade_width_rad / sweep + 1e-9


def test_rotor_draws_are_plausible_and_do_not_shift_the_callers_stream(monkeypatch):
    for kind, span in (("quadcopter", 0.35), ("hexacopter", 0.65), ("fixed_wing", 1.5)):
        for seed in range(5):
            parts = uav.build(uav.UAVSpec(type=kind, span_m=span), np.random.default_rng(seed))
            (props,) = [p for p in parts if p.rotors]
            assert len(props.faces) == uav.ROTOR_SEGMENTS * len(props.rotors)
            for r in props.rotors:
                tip = r.omega * r.radius_m
                lo, hi = (
                    uav.FIXED_WING_TIP_SPEED if kind == "fixed_wing" else uav.MULTIROTOR_TIP_SPEED
                )
                assert lo <= tip <= hi and r.blades in (2, 3) and 0.06 < r.solidity < 0.2
            if kind != "fixed_wing":  # neighbours counter-rotate
                dirs = [r.direction for r in props.rotors]
                assert all(a == -b for a, b in zip(dirs, dirs[1:]))
    # a quadcopter of span 0.35 m (0.077 m rotors): 7,400-9,900 rpm
    (props,) = [p for p in uav.build(uav.UAVSpec(), np.random.default_rng(0)) if p.rotors]
    assert 7000 < props.rotors[0].rpm < 10000

    def after_build(draw):
        monkeypatch.setattr(uav, "draw_lights", draw)
        rng = np.random.default_rng(11)
        shapes = [p.vertices for p in uav.build(uav.UAVSpec(), rng) if p.light is None]
        return rng.random(), shapes

    def greedy(rng):  # draws far more than draw_lights does
        rng.random(1000)
        return pl.draw_lights(rng)

    a, sa = after_build(pl.draw_lights)
    b, sb = after_build(greedy)
    assert a == b and all(np.array_equal(x, y) for x, y in zip(sa, sb))


def test_lights_per_unit_follow_aviation_colours_and_the_strobe_blinks_at_its_rate():
    kinds = set()
    for seed in range(40):
        parts = uav.build(uav.UAVSpec(), np.random.default_rng(seed))
        for p in parts:
            if p.light is None:
                continue
            kinds.add(p.light.kind)
            y = p.vertices.mean(axis=0)[1]
            if p.light.kind == "nav_red":
                assert y > 0  # port = left = +y (body frame)
            if p.light.kind == "nav_green":
                assert y < 0
            if p.light.kind.startswith("strobe"):
                flashes_per_min = 60.0 / p.light.period_s
                assert 40 <= flashes_per_min <= 100
            lib.check(p.material)
    assert kinds == set(pl.LED_KINDS)
    s = pl.Light("strobe_white", 1.0, period_s=1.0, on_s=0.1, phase_s=0.25)
    assert s.on_fraction(0.3, 0.3) == 1.0 and s.on_fraction(0.5, 0.5) == 0.0
    assert s.on_fraction(0.0, 10.0) == pytest.approx(0.1)  # a whole number of periods
    assert s.on_fraction(0.3, 0.4) == pytest.approx(0.5)  # the flash ends at 0.35
    assert s.on_fraction(1.2, 1.3) == pytest.approx(0.5)  # the next one starts at 1.25
    assert pl.Light("nav_red", 0.1).on_fraction(0.0, 1e-3) == 1.0


def test_led_spectra_have_unit_integral_and_their_stated_widths():
    for kind in pl.LED_KINDS:
        full = pl.led_spectrum(kind, pl._FULL_NM)
        assert integrate_full(full) == pytest.approx(1.0, rel=1e-6)
    red = pl.led_spectrum("nav_red", np.arange(500.0, 750.0, 0.01))
    above = np.arange(500.0, 750.0, 0.01)[red >= red.max() / 2]
    assert above[-1] - above[0] == pytest.approx(18.0, rel=0.01)


def integrate_full(values):
    return float(np.sum(values) * (pl._FULL_NM[1] - pl._FULL_NM[0]))


# -- tiny real renders ---------------------------------------------------------------------------
def _quality(spp: int):
    from hsuav.generator.render import RenderQuality

    return RenderQuality(sampler="independent", cube_sun_spp=spp, cube_sky_spp=spp,
                         pan_sun_spp=1, pan_sky_spp=1, max_depth=3)  # fmt: skip


def _sky():
    from hsuav.generator.radiometry import AtmosphereConfig, clear_sky

    return clear_sky(AtmosphereConfig(sun_zenith_deg=30.0, sun_azimuth_deg=0.0))


@pytest.mark.render
def test_rendered_disc_follows_rpm_times_exposure():
    from hsuav.generator import mitsuba_setup
    from hsuav.generator.camera.spectral_camera import CameraConfig, SpectralCamera
    from hsuav.generator.meshes import mitsuba_mesh
    from hsuav.generator.render import CameraPose, Lights, SceneRenderer

    mi = mitsuba_setup.load()
    cam = SpectralCamera(CameraConfig(width=24, height=24, focal_length_mm=60.0))
    r = uav.Rotor(np.zeros(3), np.array([0.0, 0.0, 1.0]), 0.4, 2, 0.2, 6000.0, 1, 0.0)
    disc = r.disc()
    pose = CameraPose((0.0, 0.0, -3.0), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0))  # from below
    spacing_s = (2 * math.pi / r.blades) / r.omega

    def film(opacity):
        shapes = {} if opacity is None else {
            "disc": mitsuba_mesh(mi, "disc", disc.vertices, disc.faces,
                                 lib.bsdf("propeller_disc_white"),
                                 face_attributes={lib.PROPELLER_OPACITY_ATTRIBUTE: opacity})
        }  # fmt: skip
        rr = SceneRenderer(mi, cam, pose, _quality(256), Lights(_sky()), shapes, [])
        return rr, rr.render_cube(3).sum(axis=2)

    _, sky_only = film(None)
    _, opaque = film(np.ones(len(disc.faces)))
    rend, long = film(r.opacity(0.0, spacing_s).astype(np.float32))
    _, instant = film(r.opacity(0.0, 0.0).astype(np.float32))
    # which face each pixel's centre and corners see (same rays as the ground-truth mask)
    import drjit as dr

    w = h = 24
    faces = []
    sensor = rend.sensors["sun"]["cube"]
    for dx, dy in ((0.5, 0.5), (0.05, 0.05), (0.95, 0.05), (0.05, 0.95), (0.95, 0.95)):
        idx = dr.arange(mi.UInt32, w * h)
        pos = mi.Point2f((mi.Float(idx % w) + dx) / w, (mi.Float(idx // w) + dy) / h)
        ray, _ = sensor.sample_ray(0.0, 0.5, pos, mi.Point2f(0.5, 0.5))
        si = rend.scene.ray_intersect(ray)
        f = np.array(si.prim_index).astype(int)
        f[~np.array(si.is_valid())] = -1
        faces.append(f.reshape(h, w))
    faces = np.stack(faces)
    on_disc = (faces >= 0).all(axis=0)
    frozen = r.opacity(0.0, 0.0)
    blade = on_disc & (frozen[faces] == 1.0).all(axis=0)
    gap = on_disc & (frozen[faces] == 0.0).all(axis=0)
    assert blade.sum() >= 8 and gap.sum() >= 8
    # long exposure: a uniform disc, sky seen through 1 - solidity of it
    expect = (1 - r.solidity) * sky_only + r.solidity * opaque
    assert long[on_disc].mean() == pytest.approx(expect[on_disc].mean(), rel=0.03)
    # an instant: the blade is opaque plastic, the gap between blades is clear sky
    assert instant[blade].mean() == pytest.approx(opaque[blade].mean(), rel=0.03)
    assert instant[gap].mean() == pytest.approx(sky_only[gap].mean(), rel=0.03)


@pytest.mark.render
def test_a_lit_led_adds_its_spectrum_in_the_channels_it_reaches_only():
    import trimesh

    from hsuav.generator import mitsuba_setup
    from hsuav.generator.camera.spectral_camera import CameraConfig, SpectralCamera
    from hsuav.generator.render import CameraPose, Lights, SceneRenderer

    mi = mitsuba_setup.load()
    cam = SpectralCamera(CameraConfig(width=12, height=12, focal_length_mm=60.0))
    dist = 5.0
    radius = 5 * dist * cam.ifov_rad  # 5 pixels: the centre pixels lie wholly on the LED
    ball = trimesh.creation.icosphere(subdivisions=1, radius=radius)
    pose = CameraPose((0.0, -dist, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 1.0))
    lens = lib.bsdf(uav.LIGHT_MATERIAL)
    channels = cam.position_channels()
    centre = (slice(5, 7), slice(5, 7))
    added, expected = {}, {}
    for kind in pl.LED_KINDS:
        light = pl.Light(kind, 1.0)
        films = {}
        for lit in (True, False):
            emitting, plain = pl.twins(mi, "led", ball.vertices, ball.faces, light, lens)
            glow = {"led": (emitting if lit else plain, plain)}
            rr = SceneRenderer(mi, cam, pose, _quality(256), Lights(_sky(), glow=glow), {}, [])
            films[lit] = rr.render_cube(5)[centre].mean(axis=(0, 1))
        added[kind] = films[True] - films[False]
        expected[kind] = integrate(channels * light.radiance(ball.area)[None, :], axis=1)
    # in-band LEDs: every position channel gains the LED's radiance times its response
    for kind in ("strobe_ir", "strobe_white"):
        np.testing.assert_allclose(added[kind], expected[kind], rtol=0.06)
    # out-of-band LEDs at the same intensity: the red's tail above 600 nm gives under 0.1 %
    # of the infrared strobe's signal (rendered 0.7-0.9x of it: the wavelength sampler, drawn
    # by the channels' responses, rarely lands on the tail), the green nothing to see
    ir = expected["strobe_ir"]
    for kind, reach in (("nav_red", 1e-3), ("nav_green", 1e-7)):
        assert np.all(expected[kind] < reach * ir) and np.all(added[kind] < reach * ir)
        assert np.all(added[kind] > 0.5 * expected[kind])
    assert np.all(GRID_NM >= 600)


@pytest.mark.render
def test_world_with_lights_and_rotors_is_deterministic_and_its_truth_ignores_emission(
    monkeypatch,
):
    from hsuav.generator import mitsuba_setup
    from hsuav.generator.frame_render import render_frame
    from hsuav.generator.render import RenderQuality
    from hsuav.generator.specs import CameraSpec, DatasetSpec, SequencePlan, load_background
    from hsuav.generator.world import World

    mi = mitsuba_setup.load()
    spec = DatasetSpec(
        name="lights", sequences=[],
        camera=CameraSpec(width=48, height=26, focal_length_mm=(20.0, 20.0), target_px=(8, 15)),
        backgrounds={"sky": {"frames": {"test": 2}, "sequence_frames": 2}},
    )  # fmt: skip
    plan = SequencePlan(id="l", background="sky", frames=2, seed=3, uav_type="quadcopter")
    bg = load_background("backgrounds/sky.yaml")
    q = RenderQuality.preset("draft")

    def frame(world, k=0):
        times = world.subframe_times(k)
        world.set_exposure(k, 4e-4)
        world.apply(times[0], k)
        return render_frame(world, k, times, 3, ("cube",), 0)["cube"][0], world.truth_mask(
            times[-1], k
        )

    def every_light(rng):
        _, strobe, nav = pl.draw_lights(rng)
        return True, strobe or pl.Light("strobe_ir", 0.5, 1.0, 0.05, 0.0), nav

    monkeypatch.setattr(uav, "draw_lights", every_light)
    a = World(mi, plan, spec, bg, q)
    b = World(mi, plan, spec, bg, q)
    fa, ma = frame(a)
    fb, mb = frame(b)
    assert np.array_equal(fa, fb) and np.array_equal(ma, mb)  # same seed, same frame
    assert ma.any()
    # every LED of the target, switched off and on: ground truth unchanged
    leds = [n for n, p in zip(a.target.names, a.target.parts) if p.light is not None]
    for n in leds:
        a._set_led(n, 0.0)
    t0 = a.subframe_times(0)[-1]
    a.renderer.commit()
    assert np.array_equal(a.truth_mask(t0, 0), ma)
    for n in leds:
        a._set_led(n, 1.0)
    a.renderer.commit()
    assert np.array_equal(a.truth_mask(t0, 0), ma)
    # the exposure changes which disc faces count: at 15 ms every face is near the solidity
    # (< 0.5), so the discs drop out of the truth and only the rest of the airframe counts;
    # the truth pass leaves the rendered geometry as apply set it
    a.set_exposure(0, 0.015)
    a.apply(t0, 0)
    rendered = a.renderer.render_mask()
    m15 = a.truth_mask(t0, 0)
    assert np.array_equal(a.renderer.render_mask(), rendered)
    assert m15.any() and not (m15 & ~ma).any() and m15.sum() < ma.sum()
    props = [p for p in a.target.parts if p.rotors]
    t_mid, x = a.frame_time(0), a.exposure_s(0)
    assert all((disc_truth.frame_opacity(p, t_mid, x) < uav.TRUTH_OPACITY).all() for p in props)
    # every disc face dropped: the amodal box is the airframe's without its discs (the
    # collapsed faces' point, the disc centre above the motor, stretches no box)
    airframe = np.concatenate(
        [v for p, v in zip(a.target.parts, a.target.vertices(t0)) if not p.rotors]
    )
    assert a.truth_box(t0, 0) == a.projector(t0).amodal_box(airframe)
    assert a.truth_box(t0, 0) != a.projector(t0).amodal_box(a.truth_mesh(t0, 0)[0])
    # the still camera's background scenes hold no position light (nor any part of the UAV)
    from hsuav.generator.render import CameraPose
    from hsuav.generator.static_background import StaticBackground

    assert len(leds) == 5
    record = a.describe()["uav"]  # meta.json: the unit's rotors and lights
    assert len(record["rotors"]) == 4 and len(record["lights"]) == 5
    names = {s.id() for sc in a.renderer.scenes.values() for s in sc.shapes()}
    assert set(leds) <= names
    pose = CameraPose(*(tuple(v) for v in a.pointing.look_at(0.0)))
    static = StaticBackground(mi, a.renderer, pose, a.lights, a.shapes, a.moving_names)
    bg_names = {s.id() for sc in static.background.scenes.values() for s in sc.shapes()}
    assert bg_names and not bg_names & set(a.target.names)


def _frozen_and_uniform(r: uav.Rotor) -> tuple[np.ndarray, np.ndarray]:
    """(instant, whole-blade-spacing) face opacities of `r`: frozen blades, a uniform disc."""
    spacing_s = (2 * math.pi / r.blades) / r.omega
    return r.opacity(0.0, 0.0), r.opacity(0.0, spacing_s)


def test_dropped_faces_are_degenerate_and_kept_faces_are_intact():
    r = _rotor()
    disc = r.disc()
    assert len(disc.vertices) == 3 * uav.ROTOR_SEGMENTS  # every face owns its vertices
    part = uav.Part("props", np.asarray(disc.vertices), np.asarray(disc.faces), "x", rotors=(r,))
    instant, _ = _frozen_and_uniform(r)
    keep = instant >= uav.DROP_OPACITY
    v = uav.drop_faces(part, part.vertices + [1.0, 2.0, 3.0], keep)
    tri = v[part.faces]
    area = np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1) / 2
    full = (part.vertices + [1.0, 2.0, 3.0])[part.faces]
    assert np.all(area[~keep] == 0.0) and np.allclose(tri[~keep], [1.0, 2.0, 3.0])
    assert np.array_equal(tri[keep], full[keep]) and np.all(area[keep] > 0)
    assert 0 < keep.sum() < len(keep)
    # the silhouette (visible_fraction's denominator) skips the collapsed faces
    from hsuav.generator.projection import PinholeProjector

    proj = PinholeProjector((1.0, 2.0, -1.0), (1.0, 2.0, 3.0), (0.0, 1.0, 0.0), 8.0, 64, 64)
    moved = part.vertices + [1.0, 2.0, 3.0]
    dropped = proj.silhouette_pixels(v, part.faces)
    assert dropped == proj.silhouette_pixels(moved, part.faces[keep]) > 0
    assert dropped < proj.silhouette_pixels(moved, part.faces)


@pytest.mark.render
@pytest.mark.parametrize("integrator", ["path", "spectral_path"])
def test_a_see_through_disc_face_casts_no_shadow(integrator):
    """Sun on a grey ground plane through a disc 3 m above it, the camera looking straight
    down beside the disc at its shadow. Shadow rays ignore the mask's opacity, so only the
    faces kept as geometry shade: none when every face is dropped, the kept faces' share of
    the shadow at a frozen-blade instant (not the whole disc)."""
    import drjit as dr

    from hsuav.generator import mitsuba_setup
    from hsuav.generator.camera.spectral_camera import CameraConfig, SpectralCamera
    from hsuav.generator.meshes import mitsuba_mesh
    from hsuav.generator.render import CameraPose, Lights, SceneRenderer

    mi = mitsuba_setup.load()
    sky = _sky()
    to_sun = -np.asarray(sky.sun_direction)
    height, radius = 3.0, 0.4
    centre = to_sun * height / to_sun[2]  # the disc's shadow falls around the origin
    r = uav.Rotor(centre, np.array([0.0, 0.0, 1.0]), radius, 2, 0.2, 6000.0, 1, 0.0)
    disc = r.disc()
    part = uav.Part("disc", np.asarray(disc.vertices), np.asarray(disc.faces), "x", rotors=(r,))
    cam = SpectralCamera(CameraConfig(width=24, height=24, focal_length_mm=12.0))  # 1.6 m
    pose = CameraPose((0.0, 0.0, 30.0), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0))  # not via the disc
    grey = {"type": "diffuse", "reflectance": {"type": "uniform", "value": 0.5}}
    ground = {"type": "rectangle", "to_world": mi.ScalarTransform4f().scale(5.0), "bsdf": grey}
    q = _quality(64).model_copy(update={"integrator": integrator})

    def sun_film(keep):
        shapes = {"ground": ground}
        if keep is not None:
            v = uav.drop_faces(part, part.vertices, keep)
            attrs = {lib.PROPELLER_OPACITY_ATTRIBUTE: np.ones(len(keep), np.float32)}
            blade = lib.bsdf("propeller_disc")
            shapes["disc"] = mitsuba_mesh(mi, "disc", v, part.faces, blade, face_attributes=attrs)
        rr = SceneRenderer(mi, cam, pose, q, Lights(sky), shapes, [])
        return rr, rr.render_pass("cube", "sun", 5).sum(axis=2)

    rend, bare = sun_film(None)
    # the ground point each pixel centre sees, and whether the disc lies towards the sun
    w = h = 24
    idx = dr.arange(mi.UInt32, w * h)
    pos = mi.Point2f((mi.Float(idx % w) + 0.5) / w, (mi.Float(idx // w) + 0.5) / h)
    ray, _ = rend.sensors["sun"]["cube"].sample_ray(0.0, 0.5, pos, mi.Point2f(0.5, 0.5))
    g = np.array(rend.scene.ray_intersect(ray).p).T.reshape(h, w, 3)
    q_disc = g + to_sun * (height / to_sun[2])
    off = np.linalg.norm(q_disc - centre, axis=2)
    inside, outside = off < 0.9 * radius, off > 1.1 * radius
    assert inside.sum() >= 20 and outside.sum() >= 20
    _, solid = sun_film(np.ones(uav.ROTOR_SEGMENTS, bool))
    assert solid[inside].max() < 0.02 * bare[inside].mean()  # the opaque disc's shadow
    _, none = sun_film(np.zeros(uav.ROTOR_SEGMENTS, bool))
    assert none[inside].mean() == pytest.approx(bare[inside].mean(), rel=0.02)
    instant, _ = _frozen_and_uniform(r)
    keep = instant >= uav.DROP_OPACITY
    _, blades = sun_film(keep)
    shaded = 1.0 - blades[inside].mean() / bare[inside].mean()
    assert shaded == pytest.approx(keep.mean(), abs=0.08)  # blades shade, the gaps do not
    assert blades[outside].mean() == pytest.approx(bare[outside].mean(), rel=0.02)


@pytest.mark.render
def test_truth_counts_disc_faces_at_least_half_opaque_over_the_exposure():
    """The ground-truth rule on a disc seen from below: at a frozen-blade instant the mask is
    exactly the pixels whose centre ray meets a blade face (opacity >= 0.5); a uniform disc of
    solidity < 0.5 (an exposure of whole blade spacings) is not target at all."""
    import drjit as dr

    from hsuav.generator import mitsuba_setup
    from hsuav.generator.camera.spectral_camera import CameraConfig, SpectralCamera
    from hsuav.generator.meshes import mitsuba_mesh
    from hsuav.generator.render import CameraPose, Lights, SceneRenderer

    mi = mitsuba_setup.load()
    r = uav.Rotor(np.zeros(3), np.array([0.0, 0.0, 1.0]), 0.4, 2, 0.2, 6000.0, 1, 0.0)
    disc = r.disc()
    part = uav.Part("disc", np.asarray(disc.vertices), np.asarray(disc.faces), "x", rotors=(r,))
    cam = SpectralCamera(CameraConfig(width=24, height=24, focal_length_mm=60.0))
    pose = CameraPose((0.0, 0.0, -3.0), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0))

    def renderer(keep):
        v = uav.drop_faces(part, part.vertices, keep)
        attrs = {lib.PROPELLER_OPACITY_ATTRIBUTE: np.ones(len(keep), np.float32)}
        shapes = {"disc": mitsuba_mesh(mi, "disc", v, part.faces, lib.bsdf("propeller_disc"),
                                       face_attributes=attrs)}  # fmt: skip
        return SceneRenderer(mi, cam, pose, _quality(1), Lights(_sky()), shapes, ["disc"])

    full = renderer(np.ones(uav.ROTOR_SEGMENTS, bool))
    w = h = 24
    idx = dr.arange(mi.UInt32, w * h)
    pos = mi.Point2f((mi.Float(idx % w) + 0.5) / w, (mi.Float(idx // w) + 0.5) / h)
    ray, _ = full.sensors["sun"]["cube"].sample_ray(0.0, 0.5, pos, mi.Point2f(0.5, 0.5))
    si = full.scene.ray_intersect(ray)
    face = np.array(si.prim_index).astype(int).reshape(h, w)
    on = np.array(si.is_valid()).reshape(h, w)
    instant, uniform = _frozen_and_uniform(r)
    truth = renderer(instant >= uav.TRUTH_OPACITY).render_mask()
    assert np.array_equal(truth, on & (instant[face] >= uav.TRUTH_OPACITY))
    assert 8 <= truth.sum() < on.sum()
    assert r.solidity < uav.TRUTH_OPACITY
    assert not renderer(uniform >= uav.TRUTH_OPACITY).render_mask().any()


def _area(tri: np.ndarray) -> np.ndarray:
    """(F,) areas of triangles (F, 3, 3)."""
    return np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1) / 2


def test_motion_blur_renders_each_subframes_disc_but_truth_counts_the_whole_frames():
    """A face the blades cover in one 0.25 ms sub-frame is drawn in it, yet over the 4 ms frame
    it is covered less than half the time, so ground truth does not count it."""
    from hsuav.generator import mitsuba_setup
    from hsuav.generator.render import RenderQuality
    from hsuav.generator.specs import CameraSpec, DatasetSpec, Event, SequencePlan, load_background
    from hsuav.generator.world import World

    spec = DatasetSpec(
        name="blur", sequences=[],
        camera=CameraSpec(width=48, height=26, focal_length_mm=(20.0, 20.0), target_px=(8, 15)),
        backgrounds={"sky": {"frames": {"test": 2}, "sequence_frames": 2}},
    )  # fmt: skip
    blur = Event(type="motion_blur", start=0, end=1, params={"exposure_s": 4e-3, "subframes": 16})
    plan = SequencePlan(
        id="b", background="sky", frames=2, seed=3, uav_type="quadcopter", events=[blur]
    )
    w = World(mitsuba_setup.load(), plan, spec, load_background("backgrounds/sky.yaml"),
              RenderQuality.preset("draft"))  # fmt: skip
    times = w.subframe_times(0)
    assert len(times) == 16 and w.exposure_s(0) == 4e-3
    t, half = times[5], w.exposure_s(0) / 32
    w.apply(t, 0)
    truth = w.truth_mesh(t, 0)[0]
    seen = 0
    for name, part, verts in zip(w.target.names, w.target.parts, w.target.vertices(t)):
        if not part.rotors:
            continue
        sub = uav.disc_opacity(part, t - half, t + half)
        frame = disc_truth.frame_opacity(part, w.frame_time(0), w.exposure_s(0))
        faint = (sub >= uav.TRUTH_OPACITY) & (frame < uav.TRUTH_OPACITY)
        seen += int(faint.sum())
        drawn = np.array(next(iter(w.renderer.params.values()))[f"{name}.vertex_positions"])
        drawn = drawn.reshape(-1, 3)
        assert np.allclose(drawn, uav.drop_faces(part, verts, sub >= uav.DROP_OPACITY), atol=1e-5)
        assert (_area(drawn[part.faces[faint]]) > 0).all()  # rendered in this sub-frame
        i = w.target.parts.index(part)
        offset = sum(len(p.vertices) for p in w.target.parts[:i])
        counted = truth[offset : offset + len(part.vertices)]
        assert (_area(counted[part.faces[faint]]) == 0).all()  # not target over the frame
        assert (_area(counted[part.faces[frame >= uav.TRUTH_OPACITY]]) > 0).all()
    assert seen > 0
