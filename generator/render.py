"""The renderer: Mitsuba scenes for the spectral camera, lit by sun and sky in separate passes.

World frame: right-handed, z up, metres. The camera looks from `origin` at `target`; image x
grows to the right, y downwards.

Sensors (all share one pose and horizontal field of view): ``cube`` (`specfilm` with the 25
mosaic-position channels of hsuav.generator.camera on the band grid), ``pan`` (the pan channel
at `pan_scale` times the band resolution) and optionally ``hires`` (the 25 channels on the pan
grid). Box reconstruction filter: a pixel integrates its own footprint only.

Light passes (``light="split"``). The path integral is linear in the emitted radiance, so the
image lit by sun and sky is exactly the sum of the image lit by the sun alone and the image lit
by the sky alone. Each pass is its own Mitsuba scene sharing every shape object: the *sun*
scene holds the directional sun (and a non-emitting copy of the sky backdrop so that it
occludes exactly as before), the *sky* scene the uniform `constant` sky and the emitting
backdrop (hsuav.generator.sky). In one scene with both emitters, next-event estimation picks
sun or sky with equal probability while the sky gives about a tenth of the irradiance, so half
the shadow rays carry twice the sun or nothing: that selection noise was as large as the
camera's own noise at 256 spp (DESIGN.md). Alone, the sun pass's shadow ray is deterministic
given the hit point, and the dim sky pass needs few samples; each pass has its own sample count
(RenderQuality). The illumination event scales the sun pass's film, which is exact for the
same reason. ``light="combined"`` keeps the one-scene renderer (the published default before
the split, kept as the `legacy` preset for benchmarks).

Static-background control variate (hsuav.generator.static_background) renders the same lights
without the moving shapes; it lives there, this module only provides the scenes.

Target masks are cast directly: one primary ray per pixel centre of the cube sensor, first hit
compared with the target shapes (the `aov` shape_index values are process-global registry ids,
DESIGN.md; the ray cast is exact and needs no film).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from hsuav.errors import InputError
from hsuav.generator.camera.spectral_camera import SpectralCamera
from hsuav.generator.radiometry import SunSky
from hsuav.generator.spectra import mitsuba_spectrum


class QualityError(InputError):
    """A render quality that cannot be honoured (unknown preset, a sample count the sampler
    would silently round)."""


# Counts a sampler renders exactly, measured by loading each sampler in Mitsuba 3.9.1 and
# reading back sample_count(): ldsampler and stratified round up to a square power of two
# (ldsampler 32 -> 64, 128 -> 256), orthogonal to the square of a prime; independent honours any.
def _is_power_of_4(n: int) -> bool:
    return n >= 4 and (n & (n - 1)) == 0 and (n.bit_length() - 1) % 2 == 0


HONOURED = {
    "independent": lambda n: n >= 1,
    "ldsampler": _is_power_of_4,
    "stratified": lambda n: n >= 1 and round(n**0.5) ** 2 == n and (n & (n - 1)) == 0,
}


def check_count(sampler: str, n: int, what: str) -> int:
    """`n` if `sampler` renders exactly n samples per pixel, else a QualityError naming it."""
    if sampler not in HONOURED:
        raise QualityError(f"{what}: unknown sampler '{sampler}' (choose {sorted(HONOURED)})")
    if n == 0:
        return n
    if not HONOURED[sampler](n):
        hint = (
            " (ldsampler honours powers of 4: 4, 16, 64, 256, 1024)"
            if sampler == "ldsampler"
            else ""
        )
        raise QualityError(f"{what}: {sampler} cannot render exactly {n} spp{hint}")
    return n


def largest_honoured(sampler: str, n: int, above: int = 0) -> int:
    """The largest count k with above < k <= n that `sampler` renders exactly, 0 if none."""
    return next((k for k in range(n, above, -1) if HONOURED[sampler](k)), 0)


SPP_FIELDS = ("cube_sun_spp", "cube_sky_spp", "pan_sun_spp", "pan_sky_spp")

# Fewest samples per render call at which a stratified sampler keeps its wavelength strata
# (RenderQuality.subframe_spp has the measurement): the cube's 25 narrow position channels need
# 64, the broad pan channel 16.
STRATA_FLOOR = {"cube": 64, "pan": 16}


class RenderQuality(BaseModel):
    """Samplers and samples per pixel per sensor and light pass, and the noise budget they meet.

    `budget_p95`: the stated 95th percentile of Monte Carlo std / sensor std over the pixels of
    every virtual band and the pan (hsuav.generator.camera.render_noise), met on every
    background by the preset's counts (benchmarks/bench_noise_budget.py measures it)."""

    model_config = ConfigDict(extra="forbid")

    name: str = "custom"
    light: Literal["split", "combined"] = "split"
    sampler: str = "ldsampler"
    cube_sun_spp: int = Field(64, ge=1, description="cube, sun pass (the only pass if combined)")
    cube_sky_spp: int = Field(16, ge=0)
    pan_sun_spp: int = Field(16, ge=1)
    pan_sky_spp: int = Field(4, ge=0)
    max_depth: int = Field(4, ge=1, description="path length; 4 = direct + 2 bounces")
    static_background: bool = Field(
        False, description="still camera: clean background control variate (static_background)"
    )
    still_divisor: int = Field(
        4, ge=1, description="control-variate frames render each pass at spp / still_divisor"
    )
    background_spp: int = Field(256, ge=1, description="clean background: spp per render")
    background_renders: int = Field(
        2,
        ge=1,
        description="clean background: renders per half (two halves, their mean); with a "
        "budget_p95 the most per half (static_background.clean_renders sets the count)",
    )
    background_pilot: int = Field(
        2, ge=1, description="clean background with a budget: the pilot's renders per half"
    )
    mover_boxes: bool = Field(
        False,
        description="control-variate frames: render the difference again at spp / "
        "mover_divisor in boxes around the movers (hsuav.generator.mover_window)",
    )
    mover_divisor: int = Field(1, ge=1, description="mover boxes render each pass at spp / this")
    mover_margin_px: int = Field(
        4, ge=0, description="mover boxes: band-grid pixels around what the movers touched"
    )
    budget_p95: float | None = Field(None, gt=0, description="stated p95 of MC std / sensor std")
    pass_seeds: Literal["common", "independent"] = Field(
        "common",
        description="light passes of one render draw the same random numbers (common) or "
        "independent ones (pass_seed)",
    )
    integrator: Literal["path", "spectral_path"] = Field(
        "path",
        description="Mitsuba's stock path tracer (4 wavelengths per path) or ours, "
        "hsuav.generator.spectral_path (4 x quads wavelengths per path, one path geometry)",
    )
    quads: int = Field(
        4, ge=1, le=16, description="spectral_path: wavelength quads evaluated along each path"
    )

    @model_validator(mode="after")
    def _honoured(self) -> RenderQuality:
        if self.light == "combined" and (self.cube_sky_spp or self.pan_sky_spp):
            raise ValueError(
                "light 'combined' renders one pass: set cube_sky_spp = pan_sky_spp = 0"
            )
        if self.light == "split" and not (self.cube_sky_spp and self.pan_sky_spp):
            raise ValueError("light 'split' needs a sky pass: cube_sky_spp and pan_sky_spp >= 1")
        if self.mover_boxes and not self.static_background:
            raise ValueError("mover_boxes refine control-variate frames: set static_background")
        if self.budget_p95 is not None and self.background_pilot > self.background_renders:
            raise ValueError(
                f"background_pilot ({self.background_pilot}) exceeds background_renders "
                f"({self.background_renders}), the most renders per half"
            )
        counts = {f: getattr(self, f) for f in SPP_FIELDS}
        if self.static_background:
            counts |= {f"{f} / still_divisor": getattr(self, f) // self.still_divisor
                       for f in SPP_FIELDS if getattr(self, f)}  # fmt: skip
            counts["background_spp"] = self.background_spp
            counts["background_spp / 4 (pan; cube on a half-pixel grid)"] = self.background_spp // 4
        if self.mover_boxes:
            for f in SPP_FIELDS:
                n = getattr(self, f)
                if n and n // self.mover_divisor < 1:
                    raise ValueError(
                        f"render quality '{self.name}': mover boxes would render {f} = {n} at "
                        f"{n} / mover_divisor {self.mover_divisor} = 0 samples"
                    )
                if n:
                    counts[f"{f} / mover_divisor"] = n // self.mover_divisor
        for what, n in counts.items():
            try:
                check_count(self.sampler, n, f"render quality '{self.name}' {what}")
            except QualityError as exc:
                raise ValueError(str(exc)) from exc
        return self

    def passes(self, sensor: str) -> dict[str, int]:
        """{pass: spp} for sensor 'cube' (also 'hires') or 'pan'."""
        key = "pan" if sensor == "pan" else "cube"
        sun, sky = getattr(self, f"{key}_sun_spp"), getattr(self, f"{key}_sky_spp")
        return {"both": sun} if self.light == "combined" else {"sun": sun, "sky": sky}

    def spp(self, sensor: str) -> int:
        """Samples per pixel summed over the light passes (a cost proxy)."""
        return sum(self.passes(sensor).values())

    def subframe_spp(self, sensor: str, which: str, subframes: int, divisor: int = 1) -> int:
        """Samples per pixel of one of `subframes` motion-blur renders of pass `which`, whose
        sharp frame renders the pass's count / `divisor` (1: a plain frame; a control-variate
        frame's still divisor). One rule for every frame kind, stated below.

        The independent sampler splits the pass's count (same total spp): averaging m
        independent renders of n / m samples is one render of n; with fewer samples than
        sub-frames each sub-frame renders 1 (m in all: a count of 0 would make Mitsuba render the
        sensor's own full count in every sub-frame). A stratified sampler does not
        split without loss: each render call is its own randomised point set, and below a floor
        the ldsampler's wavelength strata break down (building 160x88 cube sun pass, MC CV of
        the 729 nm position channel: 2.1 % at 1 x 64 spp, 16 % at 4 x 16, 32 % at 1 x 16,
        1.0 % at both 1 x 256 and 4 x 64; pan 2.2 % at 1 x 16, 3.3 % at 4 x 4). So a sub-frame
        renders n / m rounded down to an honoured count, but never fewer than
        min(n, STRATA_FLOOR[sensor]): a blurred frame then costs up to m times a sharp one."""
        n = self.passes(sensor)[which] // divisor
        if subframes <= 1:
            return n
        if self.sampler == "independent":
            return max(n // subframes, 1) if n else 0
        floor = min(n, STRATA_FLOOR["pan" if sensor == "pan" else "cube"])
        return max(largest_honoured(self.sampler, n // subframes, above=floor), floor)

    @classmethod
    def preset(cls, name: str) -> RenderQuality:
        if name not in PRESETS:
            raise QualityError(f"unknown render quality '{name}' (choose {sorted(PRESETS)})")
        return cls(name=name, **PRESETS[name])


# Counts chosen from benchmarks/bench_noise_budget.py and bench_noise_sources.py (docs/generator.md
# has the tables). Moving cameras: sun and sky passes have about equal p95 at equal counts, so
# equal counts; ldsampler beats independent (3x lower MC std), multijitter and stratified at 64
# spp. Control-variate frames (every frame of a sequence whose shifts stay within
# plan.MAX_WINDOW_AREA): the p95 follows the clean background's own noise (building 128x68:
# 0.39 / 0.28 / 0.20 with 2 / 4 / 8 renders per half). A fixed count left some poses over the
# budget and spent too much on others (16 per half: tile 0.35 and glass 0.31, sky 0.01-0.1;
# 96x51, two sequences, session 8), so with a budget the count is measured per pose
# (static_background.StaticBackground.clean_renders: a pilot of background_pilot renders per
# half, then as many as its p95 says, at most background_renders).
PRESETS: dict[str, dict[str, Any]] = {
    # the published default before the light split: one scene, both emitters, ldsampler 256
    "legacy": dict(light="combined", cube_sun_spp=256, cube_sky_spp=0, pan_sun_spp=16,
                   pan_sky_spp=0),
    # for tests: cheap, independent sampler, no budget; independent pass seeds keep its frames
    # (the CI set, the test configs) as they were recorded
    "draft": dict(sampler="independent", cube_sun_spp=8, cube_sky_spp=4, pan_sun_spp=2,
                  pan_sky_spp=1, max_depth=3, pass_seeds="independent"),
    "default": dict(cube_sun_spp=64, cube_sky_spp=64, pan_sun_spp=16, pan_sky_spp=16,
                    static_background=True, still_divisor=4, background_spp=256,
                    mover_boxes=True, background_renders=64, background_pilot=2, budget_p95=0.3),
    "high": dict(cube_sun_spp=256, cube_sky_spp=256, pan_sun_spp=64, pan_sky_spp=64,
                 static_background=True, still_divisor=4, background_spp=256,
                 mover_boxes=True, background_renders=256, background_pilot=4, budget_p95=0.1),
    # ours: hsuav.generator.spectral_path, 4 wavelength quads per path on the cube (16
    # wavelengths), 1 on the pan, whose noise is path geometry: with the cube's p95 halved the
    # pan at 16 + 16 held the worst p95 of a moving frame, hence 64 + 64. The clean background
    # follows default's rule (its count measured per pose against the budget)
    "spectral": dict(cube_sun_spp=64, cube_sky_spp=64, pan_sun_spp=64, pan_sky_spp=64,
                     static_background=True, still_divisor=4, background_spp=256,
                     mover_boxes=True, background_renders=64, background_pilot=2, budget_p95=0.3,
                     integrator="spectral_path", quads=4),
}  # fmt: skip
QUALITY_NAMES = tuple(PRESETS)


@dataclass
class CameraPose:
    """Mitsuba look_at pose (world metres) and the sensor's image shift (band-grid pixels,
    +x right, +y down: hsuav.generator.trajectory.CameraPointing.image_shift)."""

    origin: tuple[float, float, float]
    target: tuple[float, float, float]
    up: tuple[float, float, float] = (0.0, 0.0, 1.0)
    shift: tuple[float, float] = (0.0, 0.0)


@dataclass
class Lights:
    """Sun and sky of a scene: the spectra, and the optional visible sky backdrop as an
    emitting mesh and a dark twin (same geometry, no emitter) for the sun pass."""

    sky: SunSky
    backdrop: Any | None = None
    backdrop_dark: Any | None = None
    # name -> (emitting, plain) twins of a shape that glows in the sky pass only, e.g. clouds'
    # transmitted light (hsuav.generator.sky.cloud_twins); the plain twin occludes in the sun pass
    glow: dict[str, tuple[Any, Any]] = field(default_factory=dict)

    def entries(self, which: str) -> dict[str, Any]:
        """Scene-dict entries for light pass 'sun', 'sky' or 'both'."""
        out: dict[str, Any] = {}
        if which in ("sun", "both") and float(np.max(self.sky.dni)) > 0:
            out["sun"] = {
                "type": "directional",
                "direction": list(self.sky.sun_direction),
                "irradiance": mitsuba_spectrum(self.sky.dni),
            }
        if which in ("sky", "both"):
            out["sky"] = {"type": "constant", "radiance": mitsuba_spectrum(self.sky.sky_radiance)}
            if self.backdrop is not None:
                out["sky_backdrop"] = self.backdrop
        elif self.backdrop_dark is not None:
            out["sky_backdrop"] = self.backdrop_dark
        for name, (emitting, plain) in self.glow.items():
            out[name] = emitting if which in ("sky", "both") else plain
        return out


def principal_point(cam: SpectralCamera, shift) -> tuple[float, float]:
    """Mitsuba's principal_point_offset (fractions of the film's width and height) of an image
    shift of (dx, dy) band-grid pixels: the film position (u, v) samples the unshifted film's
    (u + dx / W, v + dy / H). One fraction serves every film of the pose (cube, pan, hires)."""
    return float(shift[0]) / cam.config.width, float(shift[1]) / cam.config.height


def _perspective(
    mi, cam: SpectralCamera, pose: CameraPose, film: dict, sampler: dict, fov_x_deg=None
) -> dict:
    ppx, ppy = principal_point(cam, pose.shift)
    return {
        "type": "perspective",
        "fov": cam.fov_x_deg if fov_x_deg is None else fov_x_deg,
        "fov_axis": "x",
        "principal_point_offset_x": ppx,
        "principal_point_offset_y": ppy,
        "near_clip": 0.05,
        "far_clip": 1e5,
        "to_world": look_at(mi, pose.origin, pose.target, pose.up),
        "film": film,
        "sampler": sampler,
    }


def look_at(mi, origin, target, up):
    return mi.ScalarTransform4f().look_at(
        origin=[float(v) for v in origin],
        target=[float(v) for v in target],
        up=[float(v) for v in up],
    )


def cube_film(cam: SpectralCamera) -> dict:
    """specfilm with one channel per mosaic position, on the band grid."""
    cfg = cam.config
    film: dict[str, Any] = {
        "type": "specfilm",
        "width": cfg.width,
        "height": cfg.height,
        "rfilter": {"type": "box"},
        "component_format": "float32",
    }
    for k, r in enumerate(cam.position_channels()):
        film[f"p{k:02d}"] = mitsuba_spectrum(r)
    return film


def hires_film(cam: SpectralCamera) -> dict:
    """The 25 position channels on the pan grid: the high-resolution reference cube."""
    film = cube_film(cam)
    film["height"], film["width"] = cam.pan_shape
    return film


def pan_film(cam: SpectralCamera) -> dict:
    hp, wp = cam.pan_shape
    return {
        "type": "specfilm",
        "width": wp,
        "height": hp,
        "rfilter": {"type": "box"},
        "component_format": "float32",
        "pan": mitsuba_spectrum(cam.pan_channel()),
    }


FILMS = {"cube": cube_film, "pan": pan_film, "hires": hires_film}


def window_sensor(
    mi,
    cam: SpectralCamera,
    pose: CameraPose,
    kind: str,
    window: tuple[float, float, float, float],
    per_px: int,
    sampler: str,
    spp: int,
) -> dict:
    """A sensor of film `kind` that sees the band-grid pixel window (x0, y0, x1, y1) of `pose`
    (its unshifted frame's pixel coordinates; window edges times `per_px` must be integers) at
    `per_px` film pixels per band-grid pixel. Same optical axis, same image plane: its film
    pixel (i, j) covers band-grid [x0 + i / per_px, x0 + (i + 1) / per_px) x [y0 + j / per_px,
    ...), so with box reconstruction filters a block of it integrates exactly what a pixel of
    a shifted frame integrates (static_background). The fov scales by tan, the principal point
    moves to the window's centre."""
    import math

    x0, y0, x1, y1 = (float(v) for v in window)
    w, h = x1 - x0, y1 - y0
    cols, rows = round(w * per_px), round(h * per_px)
    if abs(cols - w * per_px) > 1e-9 or abs(rows - h * per_px) > 1e-9:
        raise ValueError(f"window {window} is not on a 1/{per_px}-pixel grid")
    check_count(sampler, spp, f"{kind} window sensor")
    cfg = cam.config
    fov = 2.0 * math.degrees(math.atan(math.tan(math.radians(cam.fov_x_deg) / 2.0) * w / cfg.width))
    film = FILMS[kind](cam)
    film["width"], film["height"] = cols, rows
    centre = replace(pose, shift=(0.0, 0.0))
    d = _perspective(mi, cam, centre, film, {"type": sampler, "sample_count": max(spp, 1)}, fov)
    d["principal_point_offset_x"] = ((x0 + x1) / 2.0 - cfg.width / 2.0) / w
    d["principal_point_offset_y"] = ((y0 + y1) / 2.0 - cfg.height / 2.0) / h
    return d


def sensor(mi, cam: SpectralCamera, pose: CameraPose, kind: str, sampler: str, spp: int) -> dict:
    """A perspective sensor dict for film `kind` ('cube', 'pan' or 'hires')."""
    check_count(sampler, spp, f"{kind} sensor")
    return _perspective(
        mi, cam, pose, FILMS[kind](cam), {"type": sampler, "sample_count": max(spp, 1)}
    )


def integrator_dict(mi, quality: RenderQuality) -> dict:
    """The Mitsuba integrator of a light pass (spectral_path is registered on first use)."""
    if quality.integrator == "path":
        return {"type": "path", "max_depth": quality.max_depth}
    from hsuav.generator import spectral_path

    spectral_path.register(mi)
    return {"type": spectral_path.NAME, "max_depth": quality.max_depth, "quads": quality.quads}


def scene_dict(mi, cam: SpectralCamera, pose: CameraPose, quality: RenderQuality, lights: Lights,
               shapes: dict[str, Any], which: str, sensors: tuple[str, ...] = ("cube", "pan"),
               ) -> dict:  # fmt: skip
    """One light pass's Mitsuba scene dict: integrator, sensors, lights, shapes."""
    scene: dict[str, Any] = {
        "type": "scene",
        "integrator": integrator_dict(mi, quality),
    }
    for kind in sensors:
        scene[kind] = sensor(mi, cam, pose, kind, quality.sampler, quality.passes(kind)[which])
    scene.update(lights.entries(which))
    for name, shape in shapes.items():
        if name in scene:
            raise ValueError(f"shape name '{name}' collides with a scene key")
        scene[name] = shape
    return scene


@dataclass
class Surface:
    """A Lambertian surface for small analytic test scenes: a Mitsuba shape dict (geometry
    only) and a reflectance spectrum. :func:`surface_shapes` turns them into scene shapes."""

    name: str
    shape: dict[str, Any]
    reflectance: np.ndarray
    is_target: bool = False


def surface_shapes(surfaces: list[Surface]) -> dict[str, Any]:
    out = {}
    for s in surfaces:
        shape = dict(s.shape)
        shape["bsdf"] = {"type": "diffuse", "reflectance": mitsuba_spectrum(s.reflectance)}
        out[s.name] = shape
    return out


class SceneRenderer:
    """The light passes of one scene, loaded; renders films as numpy arrays and moves things.

    `target_names` are the shapes whose pixels form the target mask (all parts of the UAV).
    `group_children` names shapes that live inside instanced shape groups: a ray that hits an
    instance reports the child mesh, so masks compare against these objects. Changes
    (`set_vertices`, `set_camera`) apply to every pass; call `commit()` after a time step.
    """

    def __init__(
        self,
        mi,
        cam: SpectralCamera,
        pose: CameraPose,
        quality: RenderQuality,
        lights: Lights,
        shapes: dict[str, Any],
        target_names: list[str],
        group_children: dict[str, object] | None = None,
        hires: bool = False,
    ) -> None:
        self.mi = mi
        self.cam = cam
        self.quality = quality
        self.sensor_kinds = ("cube", "pan", "hires") if hires else ("cube", "pan")
        names = ("both",) if quality.light == "combined" else ("sun", "sky")
        self.scenes = {
            p: mi.load_dict(
                scene_dict(mi, cam, pose, quality, lights, shapes, p, self.sensor_kinds)
            )
            for p in names
        }
        if quality.integrator == "spectral_path":
            from hsuav.generator.spectral_path import check_scene

            # refused here, as an InputError: inside mi.render Dr.Jit wraps it in a RuntimeError
            for sc in self.scenes.values():
                check_scene(sc)
        first = self.scenes[names[0]]
        self.scene = first
        self.sensors = {p: {s.id(): s for s in sc.sensors()} for p, sc in self.scenes.items()}
        self.shapes = {sh.id(): sh for sh in first.shapes()}
        self.shapes.update(group_children or {})
        missing = [n for n in target_names if n not in self.shapes]
        if missing:
            raise ValueError(f"target shapes {missing} not in the scene")
        self.target_names = list(target_names)
        self.params = {p: mi.traverse(sc) for p, sc in self.scenes.items()}
        self.sun_scale = 1.0

    @classmethod
    def from_surfaces(
        cls,
        mi,
        cam: SpectralCamera,
        pose: CameraPose,
        sky: SunSky,
        surfaces: list[Surface],
        quality: RenderQuality,
    ) -> SceneRenderer:
        """A renderer of Lambertian test surfaces under a uniform sky and the sun (no
        backdrop): the same assembly as a World's scene."""
        return cls(
            mi,
            cam,
            pose,
            quality,
            Lights(sky),
            surface_shapes(surfaces),
            [s.name for s in surfaces if s.is_target],
        )

    # -- moving things -------------------------------------------------------------------------
    def set_camera(self, origin, target, up=(0.0, 0.0, 1.0), shift=(0.0, 0.0)) -> None:
        """Point every sensor of every pass; `shift`: the image shift, band-grid pixels
        (CameraPose.shift)."""
        tf = look_at(self.mi, origin, target, up)
        ppx, ppy = principal_point(self.cam, shift)
        for params in self.params.values():
            for kind in self.sensor_kinds:
                params[f"{kind}.to_world"] = tf
                params[f"{kind}.principal_point_offset_x"] = ppx
                params[f"{kind}.principal_point_offset_y"] = ppy

    def set_vertices(self, shape: str, vertices: np.ndarray) -> None:
        values = self.mi.Float(np.ascontiguousarray(vertices, dtype=np.float32).ravel())
        for params in self.params.values():
            params[f"{shape}.vertex_positions"] = values

    def set_sun_scale(self, scale: float) -> None:
        """Sun irradiance relative to nominal (a cloud): scales the sun pass's film, exact by
        linearity; in a combined scene the emitter's spectrum is scaled instead."""
        if self.quality.light == "combined":
            params = self.params["both"]
            if "sun.irradiance.values" in params:
                if not hasattr(self, "_sun_values"):
                    self._sun_values = np.array(params["sun.irradiance.values"])
                params["sun.irradiance.values"] = self.mi.Float(self._sun_values * scale)
        self.sun_scale = float(scale)

    def commit(self) -> None:
        for params in self.params.values():
            params.update()

    # -- rendering -----------------------------------------------------------------------------
    def pass_names(self) -> tuple[str, ...]:
        return tuple(self.scenes)

    def render_pass(
        self, kind: str, which: str, seed: int, spp: int | None = None, sensor=None
    ) -> np.ndarray:
        """Film of sensor `kind` lit by light pass `which` at the pass's count or at `spp`
        (motion-blur sub-frames and control-variate frames: RenderQuality.subframe_spp),
        unscaled, float32 (H, W, C). `sensor`: a loaded Mitsuba sensor of that film kind to
        use instead of the scene's own (a clean background's window_sensor)."""
        n = spp if spp is not None else self.quality.passes(kind)[which]
        if n < 1:  # mi.render(spp=0) silently renders the sensor's own count
            raise QualityError(f"{kind} {which} pass at {n} spp: a render needs >= 1 sample")
        check_count(self.quality.sampler, n, f"{kind} {which} pass at {n} spp")
        index = self.pass_names().index(which)
        return np.array(
            self.mi.render(
                self.scenes[which],
                sensor=self.sensors[which][kind] if sensor is None else sensor,
                seed=seed if self.quality.pass_seeds == "common" else pass_seed(seed, index),
                spp=n,
            ),
            dtype=np.float32,
        )

    def combine(self, films: dict[str, np.ndarray], sun_scale: float | None = None) -> np.ndarray:
        """Sum of per-pass films, the sun pass scaled by `sun_scale` (default: the current
        sun scale)."""
        scale = self.sun_scale if sun_scale is None else float(sun_scale)
        out = None
        for which, img in films.items():
            if which == "sun" and scale != 1.0:
                img = img * np.float32(scale)
            out = img if out is None else out + img
        return out

    def render(self, kind: str, seed: int, subframes: int = 1) -> np.ndarray:
        """Film of sensor `kind` summed over the light passes, float32 (H, W, C), as one of
        `subframes` motion-blur renders (RenderQuality.subframe_spp sets its count)."""
        q = self.quality
        return self.combine(
            {
                p: self.render_pass(kind, p, seed, spp=q.subframe_spp(kind, p, subframes))
                for p in self.pass_names()
            }
        )

    def render_cube(self, seed: int, subframes: int = 1) -> np.ndarray:
        """(H, W, 25) film values per mosaic position (integral of L * r_k)."""
        return self.render("cube", seed, subframes)

    def render_pan(self, seed: int, subframes: int = 1) -> np.ndarray:
        """(Hp, Wp) pan film values."""
        return self.render("pan", seed, subframes)[..., 0]

    def render_hires(self, seed: int, subframes: int = 1) -> np.ndarray:
        """(Hp, Wp, 25) position film values on the pan grid (needs hires=True)."""
        return self.render("hires", seed, subframes)

    def render_mask(self, names: list[str] | None = None) -> np.ndarray:
        """(H, W) bool: pixels whose centre ray first hits one of `names` (default: the target).
        Shapes inside instanced shape groups match by their own names."""
        import drjit as dr

        mi = self.mi
        w, h = self.cam.config.width, self.cam.config.height
        idx = dr.arange(mi.UInt32, w * h)
        pos = mi.Point2f((mi.Float(idx % w) + 0.5) / w, (mi.Float(idx // w) + 0.5) / h)
        cube = next(iter(self.sensors.values()))["cube"]
        ray, _ = cube.sample_ray(0.0, 0.5, pos, mi.Point2f(0.5, 0.5))
        si = self.scene.ray_intersect(ray)
        hit = dr.zeros(mi.Bool, w * h)
        for name in self.target_names if names is None else names:
            hit |= si.shape == mi.ShapePtr(self._shape(name))
        return np.array(hit, dtype=bool).reshape(h, w)

    def _shape(self, name: str):
        if name not in self.shapes:
            raise KeyError(f"no shape '{name}' in the scene")
        return self.shapes[name]


def pass_seed(seed: int, index: int) -> int:
    """Seed of light pass `index` of a render with `seed` under ``pass_seeds="independent"``
    (uint32; distinct passes draw independent samples, their noise does not correlate). The
    default, ``"common"``, renders every pass with `seed` itself: the sun and sky passes then
    trace the same paths, whose sun and sky contributions are anti-correlated (a bounce that
    escapes to the sky is one that finds no sunlit surface), so the summed film is less noisy
    (benchmarks/bench_noise_sources.py); each pass stays unbiased, so the sum does too."""
    return (int(seed) ^ (0x9E3779B9 * index)) & 0xFFFFFFFF
