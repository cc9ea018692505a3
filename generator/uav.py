"""UAV models built with trimesh, to scale in metres, one mesh per material.

Body frame: origin at the centre of mass, x forward, y left, z up. `span` is the motor-to-motor
diagonal of a multirotor (DJI Mavic ~0.35 m, Phantom ~0.35 m, Matrice 100 ~0.65 m) or the
wing span of a fixed wing. Each model returns `Part`s (vertices, faces, material); the sequence
generator moves all parts rigidly and treats them together as the target.

Materials: the body's comes from the dataset config; arms (with the landing gear) and propeller
discs are drawn per unit from :data:`ARM_MATERIALS` and :data:`PROPELLER_MATERIALS` unless the
spec names them. Many real airframes and propellers are not carbon black (5-6 %, flat) but dyed
or painted plastics, several of them bright in the NIR (material library, scenes/materials/).
The weights are a plausible mix, not a market survey.

Rotors (:class:`Rotor`): each propeller is a flat disc (a fan of ROTOR_SEGMENTS triangles
around its motor axis) whose per-face opacity is the blade coverage averaged over the exposure
(:func:`disc_opacity`, a Mitsuba `mask` reading the `face_opacity` mesh attribute). Blades are
angular sectors of width beta = 2 c / R rad, so the disc's solidity (blade area / disc area,
sigma = B c / (pi R), Leishman, Principles of Helicopter Aerodynamics, 2nd ed., 2006, eq. 2.117)
is B beta / (2 pi); they turn rigidly at the unit's rotor speed during a global-shutter
exposure (the CMV2000 under the xiSpec mosaic is a global-shutter sensor). The face value is
the exact average of the coverage over the face's angle and the exposure: a double integral of
the periodic blade indicator (:func:`_coverage`). A blade sweeping whole multiples of the blade
spacing 2 pi / B gives a uniform disc of opacity sigma; an instant (exposure -> 0) gives
frozen blades (faces 0 or 1); the disc's mean is sigma at every exposure. At this camera's
exposures (0.02-0.8 ms) and hover speeds, blades turn 1-50 degrees per exposure: the camera
sees smeared blades, not a disc; only motion-blur frames (15 ms) see discs.
Rotor speed: hover tip speeds of small multirotors are 65-72 m/s (DJI Spark 10,980 rpm on
4.7 in props, Mavic Pro 6,090 rpm on 8.3 in, Phantom 4 Pro 5,550 rpm on 9.45 in: blade-passage
frequencies of hover recordings, blog.manuel-aka-mdk.net/?p=2993; 8-12 in rotors, Tinney &
Sirohi, AIAA J. 56(7), 2018): drawn as 60-80 m/s (hover to manoeuvre); small electric fixed
wings cruise faster (assumed 90-140 m/s tip speed). Chord ratio c/R 0.10-0.20 (small
propellers at 0.75 R, Brandt & Selig, AIAA 2011-1255), 2 blades (3 on a fifth of multirotors).
Shadows and see-through faces: Mitsuba's shadow rays (scene.ray_test, in the stock `path`
integrator and in hsuav.generator.spectral_path) ignore the mask's opacity, so a disc face
shadows as a solid one. Faces below DROP_OPACITY in a (sub-)frame are collapsed to degenerate
triangles (:func:`drop_faces`, World.apply), so they neither show nor shadow; a partial face
keeps an opaque shadow, which misses its transmission 1 - opacity of the direct sun: in a
15 ms motion-blur frame every face is near the solidity sigma (0.06-0.19), so the arms and
motors below the disc get no direct sun instead of 81-94 % of it; at the 0.02-0.8 ms
exposures of sharp frames most faces are 0 (dropped) or opaque over most of the exposure,
and only the smeared blade edges shadow too much.
Ground truth: a disc face counts as target where its opacity over the frame's exposure is at
least TRUTH_OPACITY (0.5); fainter faces are dropped from the target's (and distractors')
mask, box and silhouette (World.truth_mask, truth_mesh, truth_box, distractor_boxes;
hsuav.generator.disc_truth), and the pixel is whatever lies behind them. The box spans only
the counted faces' vertices, not the disc centre the dropped faces collapse onto.

Position lights (hsuav.generator.position_lights): red (left) and green (right) navigation
LEDs under the motors or at the wing tips, and a white or infrared anti-collision strobe under
the body (on a fixed wing's fin), drawn per unit; each LED is a small sphere part of the
target, with a white lens whether it is lit or not (ground truth does not depend on the light).
Per-unit draws beyond the proportions and materials come from a child stream (rng.spawn) so
they never shift the draws that follow in the caller's stream.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
import trimesh
from pydantic import BaseModel, ConfigDict, Field

from hsuav.generator.position_lights import Light, draw_lights

UAVType = Literal["quadcopter", "hexacopter", "fixed_wing"]


class UAVSpec(BaseModel):
    model_config = ConfigDict(extra="forbid")

    type: UAVType = "quadcopter"
    span_m: float = Field(0.35, gt=0.1, le=3.0)
    body_material: str = "abs_white"
    arm_material: str | None = None  # None: drawn per unit from ARM_MATERIALS
    prop_material: str | None = None  # None: drawn per unit from PROPELLER_MATERIALS


ARM_MATERIALS = {
    "carbon_fibre": 0.30,
    "nir_black_plastic": 0.25,
    "abs_grey": 0.15,
    "paint_grey": 0.15,
    "abs_white": 0.10,
    "red_plastic": 0.05,
}
"""Arm / landing-gear materials and their probabilities per unit."""
PROPELLER_MATERIALS = {
    "propeller_disc": 0.40,
    "propeller_disc_nir_black": 0.35,
    "propeller_disc_red": 0.15,
    "propeller_disc_white": 0.10,
}
"""Propeller discs (by blade plastic, hsuav.generator.material_library) and their probabilities."""


def _draw(rng: np.random.Generator, weights: dict[str, float]) -> str:
    names = list(weights)
    p = np.array([weights[n] for n in names])
    return names[int(rng.choice(len(names), p=p / p.sum()))]


ROTOR_SEGMENTS = 120  # faces per rotor disc (3 degrees: a blade of c/R 0.1 spans 4 faces)
MULTIROTOR_TIP_SPEED = (60.0, 80.0)  # m/s
FIXED_WING_TIP_SPEED = (90.0, 140.0)  # m/s
CHORD_RATIO = (0.10, 0.20)  # c / R
THREE_BLADE_P = 0.2  # multirotors with 3-blade propellers


@dataclass(frozen=True)
class Rotor:
    """One propeller: `centre` and unit `axis` in the body frame (m), blades turning at `rpm`
    in the sense `direction` (+1: counter-clockwise about `axis`), blade 0's leading edge at
    angle `phase_rad` at t = 0 (angles about `axis` from `basis()[0]`)."""

    centre: np.ndarray
    axis: np.ndarray
    radius_m: float
    blades: int
    chord_ratio: float
    rpm: float
    direction: int
    phase_rad: float

    @property
    def blade_width_rad(self) -> float:
        return 2.0 * self.chord_ratio

    @property
    def solidity(self) -> float:
        """Blade area / disc area, B c / (pi R)."""
        return self.blades * self.chord_ratio / math.pi

    @property
    def omega(self) -> float:
        """rad/s."""
        return 2.0 * math.pi * self.rpm / 60.0

    def basis(self) -> tuple[np.ndarray, np.ndarray]:
        """(e1, e2): the disc plane, e2 = axis x e1 (angles grow counter-clockwise)."""
        a = np.asarray(self.axis, float)
        helper = np.array([1.0, 0.0, 0.0]) if abs(a[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        e1 = helper - a * float(helper @ a)
        e1 /= np.linalg.norm(e1)
        return e1, np.cross(a, e1)

    def disc(self, segments: int = ROTOR_SEGMENTS) -> trimesh.Trimesh:
        """The flat disc: a fan of `segments` triangles, face j spanning angles
        [2 pi j / segments, 2 pi (j + 1) / segments]. Every face has its own three vertices
        (centre, rim j, rim j + 1: vertices 3 j .. 3 j + 2), so one face can be collapsed onto
        the centre without touching its neighbours (:func:`drop_faces`)."""
        e1, e2 = self.basis()
        ang = 2.0 * math.pi * np.arange(segments + 1) / segments
        rim = self.centre + self.radius_m * (np.cos(ang)[:, None] * e1 + np.sin(ang)[:, None] * e2)
        centre = np.broadcast_to(self.centre, (segments, 3))
        verts = np.stack([centre, rim[:-1], rim[1:]], axis=1).reshape(-1, 3)
        faces = np.arange(3 * segments).reshape(segments, 3)
        return trimesh.Trimesh(verts, faces, process=False)

    def opacity(self, t0: float, t1: float, segments: int = ROTOR_SEGMENTS) -> np.ndarray:
        """(segments,) blade coverage of each face averaged over the exposure [t0, t1] s."""
        edges = 2.0 * math.pi * np.arange(segments + 1) / segments
        u0 = self.phase_rad + self.direction * self.omega * t0
        u1 = self.phase_rad + self.direction * self.omega * t1
        return _coverage(edges[:-1], edges[1:], min(u0, u1), max(u0, u1),
                         self.blade_width_rad, 2.0 * math.pi / self.blades)  # fmt: skip


def _coverage(a, b, c: float, d: float, beta: float, p: float) -> np.ndarray:
    """Mean of g(phi - u) over phi in [a, b] and u in [c, d], g the indicator of [0, beta)
    repeated with period p: (1 / ((b - a)(d - c))) [G(b-c) - G(a-c) - G(b-d) + G(a-d)] with
    G'' = g (G below, closed form; F = G'); d == c: [F(b-c) - F(a-c)] / (b - a)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    shift = math.floor(c / p) * p  # g has period p: keep the arguments small
    c, d = c - shift, d - shift

    def split(x):
        n = np.floor(x / p)
        return n, x - n * p

    def big_f(x):
        n, r = split(x)
        return n * beta + np.minimum(r, beta)

    def big_g(x):
        n, r = split(x)
        part = np.where(r < beta, r * r / 2.0, beta * beta / 2.0 + beta * (r - beta))
        return (
            beta * p * n * (n - 1) / 2.0 + n * (beta * p - beta * beta / 2.0) + n * beta * r + part
        )

    if d - c < 1e-9:
        out = (big_f(b - c) - big_f(a - c)) / (b - a)
    else:
        out = (big_g(b - c) - big_g(a - c) - big_g(b - d) + big_g(a - d)) / ((b - a) * (d - c))
    return np.clip(out, 0.0, 1.0)


@dataclass
class Part:
    """`rotors`: a rotor-disc part's propellers (its faces are theirs, ROTOR_SEGMENTS each,
    in order); `light`: a position-light part's LED."""

    name: str
    vertices: np.ndarray  # (N, 3) body frame, metres
    faces: np.ndarray  # (F, 3)
    material: str
    rotors: tuple[Rotor, ...] = ()
    light: Light | None = None


def disc_opacity(part: Part, t0: float, t1: float) -> np.ndarray:
    """(F,) float32 face opacities of a rotor-disc part over the exposure [t0, t1] s."""
    return np.concatenate([r.opacity(t0, t1) for r in part.rotors]).astype(np.float32)


DROP_OPACITY = 1e-4
"""Disc faces with a (sub-)frame opacity below this are see-through: they leave the geometry
(:func:`drop_faces`), so no camera, shadow or mask ray meets them. A kept face's mask passes
a fraction 1 - opacity of the camera rays, but its shadow is opaque (Mitsuba's shadow rays,
scene.ray_test, ignore a mask's opacity)."""
TRUTH_OPACITY = 0.5
"""Ground truth: a disc face counts as target where its opacity over the frame's exposure is at
least this (the blades cover it at least half the time); below, the pixel is what lies behind."""


def drop_faces(part: Part, vertices: np.ndarray, keep: np.ndarray) -> np.ndarray:
    """`vertices` (N, 3) of a rotor-disc part (any frame) with each face not in `keep` (F,)
    collapsed onto its first vertex, the motor centre: a degenerate triangle (zero area) that
    no ray intersects. The faces own their vertices (Rotor.disc), so kept faces are intact."""
    out = np.array(vertices, dtype=float, copy=True)
    gone = part.faces[~np.asarray(keep, bool)]
    out[gone[:, 1]] = out[gone[:, 0]]
    out[gone[:, 2]] = out[gone[:, 0]]
    return out


LIGHT_MATERIAL = "abs_white"  # the LED's diffuser lens


def describe(parts: list[Part]) -> dict:
    """meta.json's account of a unit's rotors and position lights, and the disc-face rules
    (see-through below DROP_OPACITY, target from TRUTH_OPACITY over the frame's exposure)."""
    rotors = [r for p in parts for r in p.rotors]
    return {
        "disc_drop_opacity": DROP_OPACITY,
        "disc_truth_opacity": TRUTH_OPACITY,
        "rotors": [
            {"blades": r.blades, "solidity": round(r.solidity, 4), "rpm": round(r.rpm, 1),
             "radius_m": round(r.radius_m, 4), "direction": r.direction}
            for r in rotors
        ],
        "lights": [
            {"part": p.name, "kind": p.light.kind, "intensity_w_sr": p.light.intensity_w_sr,
             "period_s": p.light.period_s, "on_s": p.light.on_s}
            for p in parts if p.light is not None
        ],
    }  # fmt: skip


def _rotor_draws(rng: np.random.Generator, fixed_wing: bool) -> tuple[int, float, float]:
    """(blades, chord ratio, tip speed m/s) of one unit."""
    blades = 2 if fixed_wing or rng.random() >= THREE_BLADE_P else 3
    tip = FIXED_WING_TIP_SPEED if fixed_wing else MULTIROTOR_TIP_SPEED
    return blades, float(rng.uniform(*CHORD_RATIO)), float(rng.uniform(*tip))


def _rotor(centre, axis, radius, draws, direction, rng) -> Rotor:
    blades, chord, tip = draws
    rpm = 60.0 * tip / (2.0 * math.pi * radius)
    return Rotor(np.asarray(centre, float), np.asarray(axis, float), float(radius), blades,
                 chord, rpm, direction, float(rng.uniform(0.0, 2.0 * math.pi)))  # fmt: skip


def _led_parts(spots: dict[str, np.ndarray], radius: float, rng: np.random.Generator) -> list:
    """Position-light parts at body-frame `spots` ('left', 'right': lists of centres of the
    red and green nav lights; 'strobe': one centre), lit as drawn."""
    nav_on, strobe, (red, green) = draw_lights(rng)
    parts = []
    for side, light in (("left", red), ("right", green)):
        if nav_on:
            for i, c in enumerate(spots[side]):
                parts.append((f"nav_{side}{i}", c, light))
    if strobe is not None:
        parts.append(("strobe", spots["strobe"], strobe))
    out = []
    for name, c, light in parts:
        m = trimesh.creation.icosphere(subdivisions=1, radius=radius)
        m.apply_translation(c)
        out.append(Part(name, np.asarray(m.vertices), np.asarray(m.faces), LIGHT_MATERIAL,
                        light=light))  # fmt: skip
    return out


def _merge(meshes: list[trimesh.Trimesh]) -> trimesh.Trimesh:
    return trimesh.util.concatenate(meshes)


def _cylinder(
    radius: float, length: float, axis: np.ndarray, centre: np.ndarray, sections: int = 10
) -> trimesh.Trimesh:
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    m = trimesh.creation.cylinder(radius=radius, height=length, sections=sections)
    m.apply_transform(trimesh.geometry.align_vectors([0, 0, 1], axis))
    m.apply_translation(centre)
    return m


def _materials(spec: UAVSpec, rng: np.random.Generator) -> tuple[str, str]:
    """(arm material, propeller disc material) of one unit: the spec's, else drawn. Drawn after
    the unit's proportions, so adding materials does not change the shapes a seed gives."""
    arm = spec.arm_material or _draw(rng, ARM_MATERIALS)
    prop = spec.prop_material or _draw(rng, PROPELLER_MATERIALS)
    return arm, prop


def multirotor(spec: UAVSpec, n_arms: int, rng: np.random.Generator) -> list[Part]:
    """Quad/hexacopter: body, arms, motors, propeller discs, landing gear."""
    r = spec.span_m / 2.0  # centre to motor
    body = spec.span_m * rng.uniform(0.30, 0.40)  # body length
    body_h = body * rng.uniform(0.35, 0.5)
    arm_r = spec.span_m * 0.018
    motor_r, motor_h = spec.span_m * 0.045, spec.span_m * 0.06
    prop_r = min(r * math.sin(math.pi / n_arms) * 0.95, spec.span_m * 0.22)
    offset = math.pi / n_arms if n_arms == 4 else 0.0  # X layout for quads
    arms, motors, hubs = [], [], []
    for i in range(n_arms):
        a = offset + 2 * math.pi * i / n_arms
        d = np.array([math.cos(a), math.sin(a), 0.0])
        arms.append(_cylinder(arm_r, r, d, d * r / 2, 8))
        motors.append(_cylinder(motor_r, motor_h, [0, 0, 1], d * r + [0, 0, motor_h / 2], 12))
        hubs.append(d * r + [0, 0, motor_h + 0.01])
    body_mesh = trimesh.creation.box(extents=(body, body * 0.6, body_h))
    gear = []
    for side in (-1, 1):
        y = side * body * 0.35
        gear.append(_cylinder(arm_r * 0.8, body_h * 1.2, [0, 0, 1], [0.0, y, -body_h * 1.1], 6))
        gear.append(_cylinder(arm_r * 0.8, body * 1.1, [1, 0, 0], [0.0, y, -body_h * 1.7], 6))
    arm_material, prop_material = _materials(spec, rng)
    unit = rng.spawn(1)[0]
    draws = _rotor_draws(unit, fixed_wing=False)
    # neighbouring rotors turn in opposite senses (torque balance)
    rotors = tuple(_rotor(h, [0, 0, 1], prop_r, draws, 1 - 2 * (i % 2), unit)
                   for i, h in enumerate(hubs))  # fmt: skip
    parts = [
        ("body", [body_mesh], spec.body_material),
        ("arms", arms + gear, arm_material),
        ("motors", motors, "aluminium"),
    ]
    out = [
        Part(n, np.asarray(_merge(ms).vertices), np.asarray(_merge(ms).faces), mat)
        for n, ms, mat in parts
    ]
    out.append(_props(rotors, prop_material))
    led_r = spec.span_m * 0.012
    below = [c - [0, 0, arm_r] for c in (np.asarray(h) - [0, 0, motor_h + 0.01] for h in hubs)]
    spots = {
        "left": [c for c in below if c[1] > 1e-9],
        "right": [c for c in below if c[1] < -1e-9],
        "strobe": np.array([0.0, 0.0, -body_h / 2]),
    }
    return out + _led_parts(spots, led_r, unit)


def _props(rotors: tuple[Rotor, ...], material: str) -> Part:
    m = _merge([r.disc() for r in rotors])
    return Part("props", np.asarray(m.vertices), np.asarray(m.faces), material, rotors=rotors)


def fixed_wing(spec: UAVSpec, rng: np.random.Generator) -> list[Part]:
    """Small fixed wing: fuselage, wing, horizontal and vertical tail, propeller disc."""
    b = spec.span_m
    length = b * rng.uniform(0.55, 0.7)
    fus = _cylinder(b * 0.045, length, [1, 0, 0], [0, 0, 0], 12)
    wing = trimesh.creation.box(extents=(b * 0.16, b, b * 0.015))
    wing.apply_translation([length * 0.1, 0, b * 0.03])
    htail = trimesh.creation.box(extents=(b * 0.09, b * 0.32, b * 0.01))
    htail.apply_translation([-length * 0.45, 0, 0.0])
    vtail = trimesh.creation.box(extents=(b * 0.09, b * 0.01, b * 0.12))
    vtail.apply_translation([-length * 0.45, 0, b * 0.06])
    prop_material = _materials(spec, rng)[1]
    unit = rng.spawn(1)[0]
    rotor = _rotor([length / 2 + 0.01, 0, 0], [1, 0, 0], b * 0.09,
                   _rotor_draws(unit, fixed_wing=True), 1, unit)  # fmt: skip
    tip = [length * 0.1, b / 2, b * 0.03]
    spots = {
        "left": [np.array(tip)],
        "right": [np.array(tip) * [1, -1, 1]],
        "strobe": np.array([-length * 0.45, 0.0, b * 0.12]),
    }
    return [
        Part(
            "body",
            np.asarray(_merge([fus, wing, htail, vtail]).vertices),
            np.asarray(_merge([fus, wing, htail, vtail]).faces),
            spec.body_material,
        ),
        _props((rotor,), prop_material),
        *_led_parts(spots, max(b * 0.006, 0.004), unit),
    ]


def build(spec: UAVSpec, rng: np.random.Generator) -> list[Part]:
    """The parts of one UAV; `rng` adds small per-unit variations of proportions."""
    if spec.type == "quadcopter":
        return multirotor(spec, 4, rng)
    if spec.type == "hexacopter":
        return multirotor(spec, 6, rng)
    return fixed_wing(spec, rng)


def extent(parts: list[Part]) -> np.ndarray:
    """Axis-aligned size (3,) of the assembled UAV, metres."""
    v = np.concatenate([p.vertices for p in parts])
    return v.max(axis=0) - v.min(axis=0)
