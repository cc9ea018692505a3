"""A spectral path tracer that evaluates many wavelengths along each path (ours).

Mitsuba 3's `path` integrator carries one quad of 4 wavelengths per path. Over 25 narrow sensor
channels that leaves most channels without a wavelength on most paths: a channel's relative MC
variance is 5-31x that of the channel sum on facades (docs/generator.md, "Where the noise and
the time go"). This integrator, registered as ``spectral_path``, traces each path's geometry
once and evaluates ``quads`` (K) wavelength quads along it, 4K wavelengths per path, so every
path contributes to every channel (hero-wavelength spectral sampling: Wilkie, Nawaz, Droske,
Weidlich and Hanika, "Hero Wavelength Spectral Sampling", EGSR 2014).

Wavelengths. The hero quad is the sensor's own draw (Sensor.sample_wavelengths: the film's
summed response, Mitsuba's ``math::sample_shifted`` for the 4 members). Quad q uses the same
draw shifted by q / (4K) in the response CDF (Wilkie et al., section 4: deterministic shifts of
the hero's sample), so the 4K wavelengths are evenly spaced in the CDF and each quad alone is a
uniform draw: each quad's estimate is the stock estimator's, and their mean is unbiased.

Directions. A path is sampled once, with the hero quad. Reusing its directions for the other
quads is exact when every sampling density on the path is wavelength-independent; then Wilkie
et al.'s spectral MIS weights are all 1 / K and each quad's weight is its own f / p. This holds
for the scenes' BSDFs, whose lobe choices and densities depend only on scalar indices, scalar
roughness and float opacity (SmoothDiffuse: cosine; SmoothPlastic: Fresnel of a scalar index
times a constant specular sampling weight; SmoothDielectric: Fresnel of a scalar index;
RoughConductor: GGX visible normals of a scalar alpha; SmoothConductor: a delta; Mask: a float
opacity; TwoSided: its nested BSDF), and for the emitters' direction sampling (directional: a
delta; constant: cosine / uniform; area: by area). Each quad's BSDF weight is the BSDF's
``sample`` re-run with the same random numbers and that quad's wavelengths: with
wavelength-independent sampling it returns the same direction and lobe (delta lobes included)
and the quad's own f / p (tests/generator/test_spectral_path.py checks the directions agree for
every allowed BSDF). A scene holding any other BSDF is refused (SpectralPathError).

One shadow ray per vertex serves all quads (visibility does not depend on wavelength). No
Russian roulette: the presets' path lengths (max_depth <= 4) stay below the stock integrator's
rr_depth of 5, so stock `path` does not roulette either; a path stops when every quad's
throughput is zero (the hero's alone would cut paths that still carry light in another quad).

The render loop (`render`) replaces SamplingIntegrator.render (which takes one 4-wavelength
spectrum per sample): the sensor's sampler seeded per wavefront as Mitsuba's own Python
integrators do (mitsuba/ad/integrators/common.py), the film's ``prepare_sample`` turning each
quad's radiance into channel values, the K quads averaged and put into the film's image block
at the integer pixel (box filter), so normalisation is the stock `path` + specfilm one. The
bounce loop is unrolled in Python (max_depth iterations; one fused kernel per render), and the
K quads of a vertex share one dr.dispatch per BSDF and emitter call site. Films with a single
channel (the pan) use ``mono_quads`` (default 1): a broad channel gains nothing from more
wavelengths (building 96x51: pan p95 1.58 at 1 quad, 1.59 at 4).

Cost, measured (benchmarks/bench_noise_budget.py, docs/generator.md): at 4 quads a cube render
takes about 2-2.5x the stock one (the quads' BSDF and emitter evaluations, not the rays), and its
kernel is about 3.5x larger: compiling it takes 4-12 s on this machine, twice per new scene and
sensor (the scene's first move changes the kernel's call-data layout), then it is cached.
"""

from __future__ import annotations

import re

from hsuav.errors import InputError

NAME = "spectral_path"

# BSDF classes (Mitsuba 3.9.1 class names, as str(bsdf) prints them) whose direction sampling is
# wavelength-independent; see the module docstring for why each qualifies.
SAFE_BSDFS = frozenset(
    {"SmoothDiffuse", "SmoothPlastic", "SmoothDielectric", "RoughConductor", "SmoothConductor",
     "Mask", "TwoSided"}
)  # fmt: skip
# Classes that appear in a BSDF's string form but are not BSDFs (textures, spectra, their
# parts): everything else found there counts as a BSDF and must be in SAFE_BSDFS (fail closed:
# an unknown class, a Python-defined BSDF included, is refused rather than trusted).
NON_BSDF_CLASSES = frozenset(
    {"ContinuousDistribution", "MeshAttribute", "RegularSpectrum", "UniformSpectrum",
     "IrregularSpectrum", "SRGBReflectanceSpectrum", "BitmapTexture", "Bitmap", "Transform",
     "MicrofacetDistribution"}
)  # fmt: skip
# Emitters whose direction sampling is wavelength-independent (directional: a delta; constant:
# by direction; area: by area); any other emitter is refused.
SAFE_EMITTERS = frozenset({"DirectionalEmitter", "ConstantBackgroundEmitter", "AreaLight"})

_REGISTERED: set[str] = set()


class SpectralPathError(InputError):
    """A scene or parameter the spectral path tracer cannot render exactly."""


def register(mi) -> None:
    """Register ``spectral_path`` with Mitsuba for the current variant (idempotent)."""
    if mi.variant() in _REGISTERED:
        return
    cls = _integrator_class(mi)
    mi.register_integrator(NAME, lambda props: cls(props))
    _REGISTERED.add(mi.variant())


def _top_class(obj) -> str:
    """The class name a Mitsuba object's string form starts with ("SmoothDiffuse[...")."""
    return str(obj).split("[", 1)[0].strip()


def bsdf_classes(bsdf) -> set[str]:
    """Class names of `bsdf` and its nested BSDFs (from its string form): its own class and
    every other class printed in it except NON_BSDF_CLASSES."""
    names = set(re.findall(r"\b([A-Z][A-Za-z]+)\[", str(bsdf))) - NON_BSDF_CLASSES
    return names | {_top_class(bsdf)}


def check_scene(scene) -> None:
    """SpectralPathError unless every shape's BSDF and every emitter samples
    wavelength-independently."""
    for shape in scene.shapes():
        bad = bsdf_classes(shape.bsdf()) - SAFE_BSDFS
        if bad:
            raise SpectralPathError(
                f"spectral_path: shape '{shape.id()}' uses {sorted(bad)}, whose direction "
                f"sampling is not known to be wavelength-independent (allowed: "
                f"{sorted(SAFE_BSDFS)}); render it with the stock 'path' integrator"
            )
    for em in scene.emitters():
        if _top_class(em) not in SAFE_EMITTERS:
            raise SpectralPathError(
                f"spectral_path: emitter {_top_class(em)!r} is not one whose sampling is known "
                f"to be wavelength-independent (allowed: {sorted(SAFE_EMITTERS)}); render it "
                f"with the stock 'path' integrator"
            )


def quad_samples(u, quads: int) -> list:
    """The K wavelength samples of a path: the hero's u and u + q / (4K) mod 1 (Wilkie et al.
    2014's shifts, scaled so that the 4K wavelengths of sample_shifted are evenly spaced)."""
    import drjit as dr

    out = []
    for q in range(quads):
        v = u + q / (4.0 * quads)
        out.append(v - dr.floor(v))
    return out


def _mis(pdf_a, pdf_b):
    """Power heuristic (Veach 1997, eq. 9.13), as the stock path integrator uses."""
    import drjit as dr

    a2, b2 = dr.square(pdf_a), dr.square(pdf_b)
    w = a2 / (a2 + b2)
    return dr.select(dr.isfinite(w), w, 0.0)


def _integrator_class(mi):
    import drjit as dr

    class SpectralPathIntegrator(mi.SamplingIntegrator):
        """Path tracer over K wavelength quads per path (see the module docstring).

        Properties: ``max_depth`` (as `path`: 1 = emitters seen directly, 2 = direct light,
        4 = direct + 2 bounces), ``quads`` (K >= 1; K = 1 is the stock estimator) and
        ``mono_quads`` (K of one-channel films)."""

        def __init__(self, props) -> None:
            super().__init__(props)
            self.max_depth = int(props.get("max_depth", 4))
            self.quads = int(props.get("quads", 4))
            # a film with one broad channel (the pan) gains nothing from more wavelengths per
            # path (building 96x51, pan p95 1.58 at 1 quad, 1.59 at 4) and pays for them
            self.mono_quads = int(props.get("mono_quads", 1))
            if min(self.max_depth, self.quads, self.mono_quads) < 1:
                raise SpectralPathError(
                    f"spectral_path: max_depth {self.max_depth}, quads {self.quads} and "
                    f"mono_quads {self.mono_quads} must be >= 1"
                )

        def to_string(self) -> str:
            return (
                f"SpectralPathIntegrator[max_depth={self.max_depth}, quads={self.quads}, "
                f"mono_quads={self.mono_quads}]"
            )

        def render(self, scene, sensor=0, seed=0, spp=0, develop=True, evaluate=True):
            if isinstance(sensor, int):
                sensor = scene.sensors()[sensor]
            # every call (about 1 ms on the backgrounds' scenes): a cache keyed by id(scene)
            # could pass a new scene that reuses a freed one's address
            check_scene(scene)
            # flush pending work (a moved shape's vertices) so it does not fuse into, and
            # change the hash of, the path kernel: one compiled kernel per scene and sensor
            dr.eval()
            film = sensor.film()
            if not film.rfilter().is_box_filter():
                # samples are put at their integer pixel: exact for a box filter only
                raise SpectralPathError(
                    "spectral_path: the film's reconstruction filter must be 'box'"
                )
            sampler = sensor.sampler().clone()
            if spp:
                sampler.set_sample_count(spp)
            spp = sampler.sample_count()
            sampler.set_samples_per_wavefront(spp)
            size = film.crop_size()
            n = int(dr.prod(size)) * spp
            if n > 2**32:
                raise SpectralPathError(f"spectral_path: {n} samples per render exceed 2^32")
            # an opaque seed: one compiled kernel serves every seed (as Mitsuba's C++ render)
            sampler.seed(dr.opaque(mi.UInt32, int(seed) & 0xFFFFFFFF), n)
            film.prepare([])

            idx = dr.arange(mi.UInt32, n) // dr.opaque(mi.UInt32, spp)
            pix = mi.Vector2u(idx % int(size[0]), idx // int(size[0]))
            pix = pix + mi.Vector2u(film.crop_offset())
            pos_f = mi.Vector2f(pix) + sampler.next_2d()
            scale = dr.rcp(mi.ScalarVector2f(film.crop_size()))
            offset = -mi.ScalarVector2f(film.crop_offset()) * scale
            aperture = sampler.next_2d() if sensor.needs_aperture_sample() else mi.Point2f(0.5)
            time = mi.Float(sensor.shutter_open())
            if sensor.shutter_open_time() > 0:
                time += sampler.next_1d() * sensor.shutter_open_time()
            u = sampler.next_1d()
            ray, _ = sensor.sample_ray(time, u, dr.fma(pos_f, scale, offset), aperture)
            block = film.create_block()
            block.set_coalesce(block.coalesce() and spp >= 4)
            quads = self.quads if block.channel_count() > 2 else self.mono_quads
            wls, wl_weights = [], []
            for uq in quad_samples(u, quads):
                wl, w = sensor.sample_wavelengths(dr.zeros(mi.SurfaceInteraction3f), uq)
                wls.append(wl)
                wl_weights.append(w)
            radiance, valid = self.trace(scene, sampler, ray, wls)

            channels = None
            for spec, wl, w in zip(radiance, wls, wl_weights, strict=True):
                vals = film.prepare_sample(
                    dr.select(valid, spec * w, 0.0), wl, block.channel_count(),
                    weight=1.0, alpha=dr.select(valid, 1.0, 0.0),
                )  # fmt: skip
                vals = list(vals)
                channels = vals if channels is None else [a + b for a, b in zip(channels, vals)]
            inv_k = 1.0 / quads
            # the last value is the sample weight (1 per path), the others the channel values
            block.put(mi.Vector2f(pix), [c * inv_k for c in channels])
            film.put_block(block)
            return film.develop() if develop else None

        def trace(self, scene, sampler, ray, wls):
            """Radiance per quad (list of K mi.Spectrum) along one path per lane, and the
            stock integrator's `valid_ray` mask. Each vertex makes one dispatch per BSDF and
            emitter call site for all K quads (dr.dispatch), not K virtual calls."""
            k = len(wls)
            ctx = mi.BSDFContext()
            beta = [mi.Spectrum(1.0) for _ in range(k)]
            result = [mi.Spectrum(0.0) for _ in range(k)]
            active = mi.Bool(True)
            valid = mi.Bool(scene.environment() is not None)
            prev_si = dr.zeros(mi.Interaction3f)
            prev_pdf = mi.Float(1.0)
            prev_delta = mi.Bool(True)
            ray = mi.Ray3f(ray)
            for depth in range(self.max_depth):
                si = scene.ray_intersect(
                    ray, ray_flags=mi.RayFlags.All, coherent=depth == 0, active=active
                )
                # -- emission found by the previous BSDF sample (or the camera ray)
                ds = mi.DirectionSample3f(scene, si=si, ref=prev_si)
                em_pdf = scene.pdf_emitter_direction(prev_si, ds, active & ~prev_delta)
                mis_bsdf = _mis(prev_pdf, em_pdf)
                le = dr.dispatch(ds.emitter, _emitted, si, wls, active & (prev_pdf > 0))
                for q in range(k):
                    result[q] = dr.select(active, result[q] + beta[q] * le[q] * mis_bsdf, result[q])
                active_next = active & si.is_valid() & (depth + 1 < self.max_depth)
                bsdf = si.bsdf(ray)
                if depth + 1 == self.max_depth:
                    if scene.environment() is not None:
                        break  # every path is valid (the stock rule): nothing left to decide
                    # the stock integrator samples the BSDF at the last vertex too, and only
                    # its lobe decides `valid` (a path ending after a null lobe is not valid)
                    hero, _ = bsdf.sample(ctx, si, sampler.next_1d(), sampler.next_2d(), active)
                    valid |= (
                        active & si.is_valid() & ~mi.has_flag(hero.sampled_type, mi.BSDFFlags.Null)
                    )
                    break

                # -- next-event estimation: one emitter sample, one shadow ray, K quads
                # (Scene::sample_emitter_direction, with the direction sampled once per quad
                # in one dispatch; the visibility test shared)
                active_em = active_next & mi.has_flag(bsdf.flags(), mi.BSDFFlags.Smooth)
                em_sample = mi.Point2f(sampler.next_2d())
                index, sel_weight, em_sample.x = scene.sample_emitter(em_sample.x, active_em)
                emitter = dr.gather(mi.EmitterPtr, scene.emitters_dr(), index, active_em)
                ds, em_w = dr.dispatch(emitter, _emitter_samples, si, em_sample, wls, active_em)
                ds.pdf *= scene.pdf_emitter(index, active_em)
                active_em &= ds.pdf != 0.0
                occluded = scene.ray_test(si.spawn_ray_to(ds.p), active_em)
                active_em &= ~occluded
                wo = si.to_local(ds.d)

                # -- BSDF: NEE value per quad, one sampled direction for all quads
                s1, s2 = sampler.next_1d(), sampler.next_2d()
                vals, pdf, hero, weights = dr.dispatch(
                    bsdf, _bsdf_quads, ctx, si, wo, s1, s2, wls, active_em, active, active_next
                )
                mis_em = dr.select(ds.delta, 1.0, _mis(ds.pdf, pdf))
                beta_max = mi.Float(0.0)
                for q in range(k):
                    contrib = beta[q] * vals[q] * em_w[q] * sel_weight * mis_em
                    result[q] = dr.select(active_em, result[q] + contrib, result[q])
                    beta[q] = dr.select(active_next, beta[q] * weights[q], beta[q])
                    beta_max = dr.maximum(beta_max, dr.max(mi.unpolarized_spectrum(beta[q])))
                valid |= active & si.is_valid() & ~mi.has_flag(hero.sampled_type, mi.BSDFFlags.Null)
                ray = si.spawn_ray(si.to_world(hero.wo))
                prev_si = mi.Interaction3f(si)
                prev_pdf = hero.pdf
                prev_delta = mi.has_flag(hero.sampled_type, mi.BSDFFlags.Delta)
                active = active_next & (beta_max != 0.0)
            return result, valid

    def _emitted(em, si, wls, active):
        """Radiance of emitter `em` seen at `si`, per quad."""
        out = []
        for wl in wls:
            si.wavelengths = wl
            out.append(em.eval(si, active))
        return out

    def _emitter_samples(em, si, sample, wls, active):
        """Direction sample toward emitter `em` (the hero's) and its weight per quad: the same
        random numbers give the same direction for every quad (wavelength-independent
        emitter sampling), each with its own radiance / pdf."""
        weights = []
        for q, wl in enumerate(wls):
            si.wavelengths = wl
            d, w = em.sample_direction(si, sample, active)
            if q == 0:
                ds = d
            weights.append(w)
        return ds, weights

    def _bsdf_quads(b, ctx, si, wo, s1, s2, wls, active_em, active, active_next):
        """BSDF `b` at `si` for every quad: f cos at the emitter direction `wo`, its pdf
        (wavelength-independent: the hero's), the hero's direction sample, and each quad's
        sample weight f cos / pdf for the same random numbers (same direction and lobe)."""
        vals, weights = [], []
        for q, wl in enumerate(wls):
            si.wavelengths = wl
            val, p = b.eval_pdf(ctx, si, wo, active_em)
            bs, w = b.sample(ctx, si, s1, s2, active if q == 0 else active_next)
            if q == 0:
                pdf, hero = p, bs
            vals.append(val)
            weights.append(w)
        return vals, pdf, hero, weights

    return SpectralPathIntegrator
