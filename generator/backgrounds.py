"""The five parametric backgrounds: building, white tile, glass curtain wall, sky, wood.

World frame: z up, metres; the camera stands near the origin on a tripod and looks roughly
along +y (north); the sun's azimuth is measured clockwise from +y. Each builder draws its layout
from `rng` (the sequence seed) within the ranges of its spec (scenes/backgrounds/*.yaml) and
returns the Mitsuba shapes, the camera's base pointing, and the UAV range band that keeps the
target in front of the background, all as plain data (hsuav.generator.plan_shapes: no
Mitsuba here; hsuav.generator.plan_mitsuba translates).

Surfaces facing the camera are `rectangle`s (they carry UVs, so endmember-mixing weight maps
texture them); volumes and many small parts are merged trimesh meshes, one per material.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import trimesh

from hsuav.generator import facade
from hsuav.generator import material_library as lib
from hsuav.generator.plan_shapes import (
    Material,
    MeshShape,
    RectShape,
    Shape,
    facing_rect,
    mesh_shape,
)
from hsuav.generator.specs import BuildingSpec, GlassSpec, SkySpec, TileSpec, WoodSpec


@dataclass
class BackgroundScene:
    """A background's plan: its shapes (plain data), the camera's base pose, the UAV's range
    band (m) and elevation span (fraction of the view), the ground's mean albedo."""

    shapes: dict[str, Shape]
    cam_pos: np.ndarray
    yaw0: float
    pitch0: float
    range_m: tuple[float, float]
    el_span: float
    ground_albedo: np.ndarray
    groups: dict[str, list[str]] = field(default_factory=dict)
    info: dict[str, Any] = field(default_factory=dict)  # layout facts (facade distance, panes)


def _u(rng: np.random.Generator, r: tuple[float, float]) -> float:
    return float(rng.uniform(r[0], r[1]))


def _ui(rng: np.random.Generator, r: tuple[float, float]) -> int:
    return int(rng.integers(int(r[0]), int(r[1]) + 1))


def _finish(
    shapes: dict[str, Shape],
    rng: np.random.Generator,
    spec,
    cam_h: float,
    pitch0: float,
    range_m: tuple[float, float],
    groups: dict[str, list[str]],
    info: dict[str, Any] | None = None,
) -> BackgroundScene:
    """Add the ground (drawn from `rng` last, as every builder does) and assemble the plan of a
    camera on a tripod at (0, 0, cam_h) looking along +y."""
    shapes["ground"], albedo = ground(rng, spec.ground)
    return BackgroundScene(
        shapes,
        np.array([0.0, 0.0, cam_h]),
        0.0,
        pitch0,
        range_m,
        spec.el_span,
        albedo,
        {**groups, "ground": ["ground"]},
        info=info or {},
    )


def ground(rng: np.random.Generator, materials: list[str]) -> tuple[RectShape, np.ndarray]:
    """An 8 km square ground with a two-endmember mixture (noise weight map, 40 m period)."""
    a = materials[0]
    b = materials[1] if len(materials) > 1 else materials[0]
    weight = lib.value_noise((128, 128), rng, cells=4)
    shape = RectShape(
        "ground", (("scale", (4000.0,)),), Material.mix(a, b, weight, repeat=(200.0, 200.0))
    )
    albedo = 0.5 * (lib.reflectance(a) + lib.reflectance(b))
    return shape, albedo


def _pitch_to_fill(top_m: float, distance_m: float, cam_h: float, vfov: float) -> float:
    """Boresight elevation that keeps the top of the view below a background of height top_m at
    distance_m (aiming at its middle when the view is small)."""
    mid = math.atan2(top_m / 2.0 - cam_h, distance_m)
    cap = math.atan2(top_m - cam_h, distance_m) - 0.55 * vfov
    return min(mid, cap)


TOWN_ROWS = (2, 4)  # rows of town blocks behind the houses
TOWN_DEPTH_M = (60.0, 900.0)  # a row's distance behind the house line
TOWN_HEIGHT_M = (8.0, 40.0)
TOWN_WIDTH_M = (15.0, 50.0)
TOWN_MATERIALS = ("plaster", "concrete", "red_brick")
TOWN_STOREY_M, TOWN_BAY_M = (2.8, 3.5), (2.5, 4.0)
TOWN_WINDOW = (0.35, 0.6)  # window share of a storey's height and of a bay's width
STREET_TREES = (4, 14)
"""What stands behind the house row (issue 15 item 1): before, the gaps between the houses and
the sky above the lower ones were open sky down to the ground's edge, the largest uniform
region of a building frame (docs/realism.md: the frame whose slope was -1.75 was mostly that
sky). A town continues behind its first row: TOWN_ROWS rows of blocks 60-900 m behind it,
8-40 m tall, their fronts with a window grid (storeys, bays and window shares of ordinary
residential and office blocks), and garden and street trees 25-80 m behind the houses (leaf
clumps with gaps, as wood's crowns). A modelling choice for an urban view, not measured; all
of it lies behind the houses, far beyond the UAV's range band."""


def _town(
    half_w: float, d0: float, rng: np.random.Generator
) -> tuple[dict[str, list[trimesh.Trimesh]], list[trimesh.Trimesh]]:
    """Town blocks behind a house row at d0 spanning +-half_w (m) across: block volumes by
    material, and their windows (thin boxes 3 cm before each front)."""
    blocks: dict[str, list[trimesh.Trimesh]] = {}
    windows: list[trimesh.Trimesh] = []
    for _ in range(_ui(rng, TOWN_ROWS)):
        r = d0 + _u(rng, TOWN_DEPTH_M)
        span = half_w * r / d0 + 30.0  # the same view angle as the house row, and some more
        x = -span + float(rng.uniform(0.0, 20.0))
        while x < span:
            bw, bh, bd = _u(rng, TOWN_WIDTH_M), _u(rng, TOWN_HEIGHT_M), float(rng.uniform(10, 25))
            y = r + float(rng.uniform(-10.0, 10.0))
            blocks.setdefault(str(rng.choice(TOWN_MATERIALS)), []).append(
                facade._box(x + bw / 2, y + bd / 2, bh / 2, bw, bd, bh)
            )
            st, bay = _u(rng, TOWN_STOREY_M), _u(rng, TOWN_BAY_M)
            fz, fx = _u(rng, TOWN_WINDOW), _u(rng, TOWN_WINDOW)
            for fl in range(int(bh // st)):
                for b in range(int(bw // bay)):
                    windows.append(
                        facade._box(
                            x + (b + 0.5) * bw / int(bw // bay),
                            y - 0.03,
                            (fl + 0.55) * st,
                            fx * bay,
                            0.02,
                            fz * st,
                        )
                    )
            x += bw + float(rng.uniform(0.0, 15.0))
    return blocks, windows


def _street_trees(
    half_w: float, d0: float, rng: np.random.Generator
) -> dict[str, list[trimesh.Trimesh]]:
    """Garden and street trees 25-80 m behind the house line at d0 (STREET_TREES): trunks
    (bark) and leaf-clump crowns (leaves, leaves_dark), by material."""
    unit = trimesh.creation.icosphere(subdivisions=1, radius=1.0)
    out: dict[str, list[trimesh.Trimesh]] = {"bark": [], "leaves": [], "leaves_dark": []}
    for _ in range(_ui(rng, STREET_TREES)):
        hgt, cr = float(rng.uniform(8.0, 20.0)), float(rng.uniform(2.5, 5.5))
        px, py = float(rng.uniform(-half_w, half_w)), d0 + float(rng.uniform(25.0, 80.0))
        semi = np.array([cr, cr, 0.35 * hgt]) * rng.uniform(0.85, 1.15, 3)
        crown = str(rng.choice(["leaves", "leaves_dark"]))
        out[crown] += _leaf_clumps(unit, np.array([px, py, 0.65 * hgt]), semi, rng)
        trunk = trimesh.creation.cylinder(radius=0.07 * cr, height=0.5 * hgt, sections=8)
        trunk.apply_translation([px, py, 0.25 * hgt])
        out["bark"].append(trunk)
    return {m: v for m, v in out.items() if v}


STREET_SETBACK_M = 15.0  # the parking lane's centre before the mean house line (d0)
CAR_M = ((4.0, 4.9), (1.7, 1.85), (1.4, 1.55))  # length, width, height of a passenger car
CAR_CLEARANCE_M = 0.2  # the body's underside above the road (wheels fill it)
CAR_BAY_M = 6.0  # a parallel-parking bay's length (UK Manual for Streets, 2007: 6 m)
CAR_OCCUPANCY = (0.4, 0.9)  # share of the bays with a car (a modelling choice)
CAR_PAINTS = (("abs_white", 0.35), ("black_plastic", 0.19), ("paint_grey", 0.27),
              ("aluminium_anodised", 0.09), ("paint_red_oxide", 0.1))  # fmt: skip
"""Car body colours and their shares, after Axalta's Global Automotive Color Popularity Report
2021 (white 35 %, black 19 %, grey 18 %, silver 9 %, blue 7 %, red 5 %, others 7 %; quoted
from memory of the report, not re-checked against it here): the
library has no blue paint, so grey takes blue's share and 2 % of the others, red oxide the
other 5 %. Passenger-car sizes span the B to D
segments (e.g. a VW Golf VIII: 4.28 x 1.79 x 1.46 m, maker's data)."""
BOUNDARIES = (("hedge", 0.35), ("wall", 0.25), ("fence", 0.2), ("open", 0.2))
BOUNDARY_HEIGHT_M = {"hedge": (0.9, 1.8), "wall": (0.6, 1.2), "fence": (0.9, 1.8)}
"""Front-garden boundaries between a house and the street (hedge, low brick wall, painted
fence or none) and their heights: modelling choices for a residential street; they and the
parked cars hide the houses' feet and break the long ground line, as in a real street view,
and all stand behind the UAV's range band (at most d0 - 25 m)."""


def _street(
    fronts: list[tuple[float, float, float]], d0: float, rng: np.random.Generator
) -> dict[str, list[trimesh.Trimesh]]:
    """Front boundaries of the houses (`fronts`: centre x, width, wall plane y, m) and cars
    parked along the street at d0 - STREET_SETBACK_M, by material ('glazing' the cabins)."""
    out: dict[str, list[trimesh.Trimesh]] = {}
    unit = trimesh.creation.icosphere(subdivisions=1, radius=1.0)
    street = d0 - STREET_SETBACK_M
    for cx, w, y in fronts:
        kinds, shares = zip(*BOUNDARIES)
        kind = str(kinds[int(rng.choice(len(kinds), p=shares))])
        if kind == "open":
            continue
        yb = street + 2.0 + float(rng.uniform(0.0, max(y - street - 3.0, 0.0)))
        hb = _u(rng, BOUNDARY_HEIGHT_M[kind])
        if kind == "hedge":  # clipped shrubs: overlapping leaf clumps along the line
            for xs in np.arange(cx - w / 2 + 0.4, cx + w / 2, 0.7):
                clump = unit.copy()
                clump.apply_scale([0.55, 0.45, hb / 2] * rng.uniform(0.85, 1.15, 3))
                clump.apply_translation([xs, yb, hb / 2])
                out.setdefault("leaves_dark", []).append(clump)
        elif kind == "wall":
            out.setdefault("red_brick", []).append(facade._box(cx, yb, hb / 2, w, 0.23, hb))
        else:  # pales 9 cm wide, 3 cm gaps, on two rails
            mat = str(rng.choice(["paint_grey", "abs_white", "bark"]))
            boxes = out.setdefault(mat, [])
            for xs in np.arange(cx - w / 2 + 0.05, cx + w / 2, 0.12):
                boxes.append(facade._box(xs, yb, hb / 2, 0.09, 0.02, hb))
    lo = min(cx - w / 2 for cx, w, _ in fronts)
    hi = max(cx + w / 2 for cx, w, _ in fronts)
    occupancy = _u(rng, CAR_OCCUPANCY)
    paints, shares = zip(*CAR_PAINTS)
    for xs in np.arange(lo, hi, CAR_BAY_M):
        if rng.random() >= occupancy:
            continue
        (ln, wd, ht) = (_u(rng, r) for r in CAR_M)
        xc, yc = xs + CAR_BAY_M / 2 + float(rng.uniform(-0.4, 0.4)), street
        paint = str(paints[int(rng.choice(len(paints), p=shares))])
        body = ht - CAR_CLEARANCE_M  # the roof at ht: body 60 %, cabin 40 % above the clearance
        z0 = CAR_CLEARANCE_M
        out.setdefault(paint, []).append(facade._box(xc, yc, z0 + 0.3 * body, ln, wd, 0.6 * body))
        cabin = facade._box(xc - 0.05 * ln, yc, z0 + 0.8 * body, 0.55 * ln, 0.9 * wd, 0.4 * body)
        out.setdefault("glazing", []).append(cabin)
        for dx in (-0.33, 0.33):  # the wheels under the body
            wheel = facade._box(xc + dx * ln, yc - 0.01, 0.3, 0.6, wd + 0.02, 0.6)
            out.setdefault("tyre", []).append(wheel)
    return out


def building(spec: BuildingSpec, rng, vfov: float, cam_h: float) -> BackgroundScene:
    d0 = _u(rng, spec.distance_m)
    n = _ui(rng, spec.houses)
    widths = [_u(rng, spec.house_width_m) for _ in range(n)]
    gaps = [float(rng.uniform(2.0, 8.0)) for _ in range(n)]
    x = -0.5 * (sum(widths) + sum(gaps))
    shapes: dict[str, Shape] = {}
    roofs, volumes, frames, sills = [], [], {}, []
    panes: dict[str, list] = {}
    balconies: dict[str, list] = {}
    top = 0.0
    win_frac = _u(rng, spec.window_fraction)
    # facade clutter draws from a child stream (spawn draws nothing from the layout stream): the
    # houses, roofs and view stay those of the same seed before the clutter (generator/facade.py)
    detail = rng.spawn(1)[0]
    # gutters, downpipes, the town and trees behind: a second child stream (detail's draws and
    # the layout stay those of the same seed before them)
    extra = rng.spawn(1)[0]
    rainwater: dict[str, list] = {}
    fronts: list[tuple[float, float, float]] = []
    for i, (w, g) in enumerate(zip(widths, gaps)):
        dep, h = _u(rng, spec.house_depth_m), _u(rng, spec.eaves_height_m)
        y = d0 + float(rng.uniform(-8.0, 8.0))
        cx = x + w / 2
        mat = str(rng.choice(spec.facade_materials))
        lib.value_noise((64, 64), rng, cells=3)  # the former weathering map's draws (layout)
        floors = max(int(h // 3.0), 1)
        cols = max(int(w // 3.0), 1)
        ww = wh = 3.0 * math.sqrt(win_frac) * 0.9
        openings = [
            facade.Window(
                cx - w / 2 + (c + 0.5) * w / cols, (fl + 0.55) * h / floors - wh / 2, ww, wh
            )
            for fl in range(floors)
            for c in range(cols)
        ]
        name = f"facade_{i:02d}"
        if mat == "red_brick":
            bricks, (bw, bh) = facade.brick_map(detail)
            front = Material.mix(mat, "concrete", bricks, repeat=(w / bw, h / bh))
        else:
            front = Material.mix(mat, facade.GRIME, facade.soiling_map(x, w, h, openings, detail))
        shapes[name] = facing_rect(name, cx, y - 0.02, h / 2, w, h, front)
        body = trimesh.creation.box(extents=(w, dep, h))
        body.apply_translation([cx, y + dep / 2, h / 2])
        volumes.append(body)
        pitch = math.radians(_u(rng, spec.roof_pitch_deg))
        rh = math.tan(pitch) * dep / 2
        verts = np.array(
            [
                [cx - w / 2, y, h],
                [cx + w / 2, y, h],
                [cx + w / 2, y + dep, h],
                [cx - w / 2, y + dep, h],
                [cx - w / 2, y + dep / 2, h + rh],
                [cx + w / 2, y + dep / 2, h + rh],
            ]
        )
        faces = np.array([[0, 1, 5], [0, 5, 4], [3, 4, 5], [3, 5, 2], [0, 4, 3], [1, 2, 5]])
        roofs.append(trimesh.Trimesh(verts, faces, process=False))
        top = max(top, h + rh)
        # a regular grid of windows covering `win_frac` of the facade, each framed, with a
        # sill, and a dark room or a blind behind the glass (generator/facade.py)
        frame_mat = str(detail.choice(facade.FRAME_MATERIALS))
        for win in openings:
            parts, sill, glass = facade.window_parts(win, y, detail)
            frames.setdefault(frame_mat, []).extend(parts)
            sills.extend(sill)
            for base, pane in glass:
                panes.setdefault(base, []).append(pane)
        for bm, boxes in facade.balconies(openings, h / floors, y, detail).items():
            balconies.setdefault(bm, []).extend(boxes)
        rm, pipes = facade.rainwater_goods(cx, w, h, y, extra)
        rainwater.setdefault(rm, []).extend(pipes)
        fronts.append((cx, w, y))
        x += w + g
    shapes["house_volumes"] = mesh_shape("house_volumes", volumes, Material("concrete"))
    roof_mat = str(rng.choice(spec.roof_materials))
    shapes["roofs"] = mesh_shape("roofs", roofs, Material(roof_mat))
    for base, boxes in sorted(panes.items()):
        key = "windows" if base == "interior_dark" else f"windows_{base}"
        shapes[key] = mesh_shape(key, boxes, Material("reflective_glazing", 0.15, base=base))
    for fm, boxes in sorted(frames.items()):
        shapes[f"window_frames_{fm}"] = mesh_shape(f"window_frames_{fm}", boxes, Material(fm))
    shapes["sills"] = mesh_shape("sills", sills, Material("concrete"))
    for bm, boxes in sorted(balconies.items()):
        shapes[f"balconies_{bm}"] = mesh_shape(f"balconies_{bm}", boxes, Material(bm))
    for rm, boxes in sorted(rainwater.items()):
        shapes[f"rainwater_{rm}"] = mesh_shape(f"rainwater_{rm}", boxes, Material(rm))
    half_row = 0.5 * (sum(widths) + sum(gaps))
    blocks, town_windows = _town(half_row, d0, extra)
    for tm, boxes in sorted(blocks.items()):
        shapes[f"town_{tm}"] = mesh_shape(f"town_{tm}", boxes, Material(tm))
    if town_windows:
        shapes["town_windows"] = mesh_shape(
            "town_windows", town_windows, Material("reflective_glazing", 0.15)
        )
    for sm, boxes in sorted(_street(fronts, d0, extra).items()):
        if sm == "glazing":
            material = Material("reflective_glazing", 0.1, base="interior_black")
        else:
            material = Material("black_plastic" if sm == "tyre" else sm)
        shapes[f"street_{sm}"] = mesh_shape(f"street_{sm}", boxes, material, sm == "leaves_dark")
    trees = _street_trees(half_row, d0, extra)
    for tm, meshes in sorted(trees.items()):
        shapes[f"trees_{tm}"] = mesh_shape(f"trees_{tm}", meshes, Material(tm), tm != "bark")
    lo, hi = spec.uav_range_m
    groups = {
        "facade": [k for k in shapes if k.startswith("facade_")],
        "roof": ["roofs"],
        "window": [k for k in shapes if k.startswith("windows")],
        "window_frame": [k for k in shapes if k.startswith("window_frames_")] + ["sills"],
        "balcony": [k for k in shapes if k.startswith("balconies_")],
        "rainwater": [k for k in shapes if k.startswith("rainwater_")],
        "town": [k for k in shapes if k.startswith("town_")],
        "trees": [k for k in shapes if k.startswith("trees_")],
        "street": [k for k in shapes if k.startswith("street_")],
    }
    pitch0 = _pitch_to_fill(top * 0.8, d0, cam_h, vfov)
    return _finish(shapes, rng, spec, cam_h, pitch0, (lo, min(hi, d0 - 25.0)), groups)


TILE_BLOCK = 8  # tiles per side of the tiled weight map (per-tile variation repeats this often)
TILE_SOIL_MAX = 0.12  # the largest per-tile share of the grout endmember (dirt, ageing)
TILE_STREAK = 0.08  # the share of run-off streaks (vertical stains) at their darkest


def _tile_weight(
    tile_m: float, grout_m: float, rng: np.random.Generator | None = None, res: int = 64
) -> np.ndarray:
    """A block of TILE_BLOCK x TILE_BLOCK tile cells (`res` px each): 1 = grout along two edges
    of every cell (its true share of the cell), tile faces 0 plus, with `rng`, a per-tile soiling
    share (uniform in [0, TILE_SOIL_MAX]: tiles differ in reflectance, as glazed tiles of one
    facade do) and vertical run-off streaks (value noise stretched 8x down the facade). Row 0
    is the bottom of the facade (Mitsuba's rectangle UV v runs up the wall, generator/facade.py)."""
    g = max(int(round(res * grout_m / tile_m)), 1)
    n = TILE_BLOCK if rng is not None else 1
    w = np.zeros((n * res, n * res), dtype=np.float32)
    if rng is not None:
        soil = rng.uniform(0.0, TILE_SOIL_MAX, (n, n)).astype(np.float32)
        w += np.kron(soil, np.ones((res, res), np.float32))
        streak = lib.value_noise((n * res // 8, n * res), rng, cells=2 * n)
        w += TILE_STREAK * np.repeat(streak, 8, axis=0).astype(np.float32) ** 2
    for k in range(n):
        w[k * res : k * res + g, :] = 1.0
        w[:, k * res : k * res + g] = 1.0
    return w


def tile(spec: TileSpec, rng, vfov: float, cam_h: float) -> BackgroundScene:
    d0 = _u(rng, spec.distance_m)
    w, h = _u(rng, spec.facade_width_m), _u(rng, spec.facade_height_m)
    t, g = _u(rng, spec.tile_size_m), _u(rng, spec.grout_width_m)
    cx = float(rng.uniform(-0.15, 0.15)) * w
    tiles = Material.mix(
        spec.tile_material,
        spec.grout_material,
        _tile_weight(t, g, rng),
        repeat=(w / (TILE_BLOCK * t), h / (TILE_BLOCK * t)),
    )
    shapes: dict[str, Shape] = {
        "tile_facade": facing_rect("tile_facade", cx, d0, h / 2, w, h, tiles)
    }
    body = trimesh.creation.box(extents=(w, 20.0, h))
    body.apply_translation([cx, d0 + 10.02, h / 2])
    shapes["tile_volume"] = mesh_shape("tile_volume", [body], Material("concrete"))
    frac = _u(rng, spec.window_fraction)
    if frac > 0.01:
        bands = []
        floors = int(h // 3.5)
        for fl in range(floors):
            if rng.random() < frac * 3:
                band = trimesh.creation.box(extents=(w * 0.9, 0.05, 1.2))
                band.apply_translation([cx, d0 - 0.05, (fl + 0.5) * 3.5])
                bands.append(band)
        if bands:
            shapes["tile_windows"] = mesh_shape(
                "tile_windows", bands, Material("reflective_glazing", 0.2)
            )
    lo, hi = spec.uav_range_m
    pitch0 = _pitch_to_fill(h, d0, cam_h, vfov)
    return _finish(
        shapes, rng, spec, cam_h, pitch0, (lo, min(hi, d0 - 20.0)), {"facade": ["tile_facade"]}
    )


PANE_TILT_RMS_RAD = 0.002
"""Per-pane tilt of a curtain wall, rms about each in-plane axis: a few mrad, the order of pane
bow and installation tolerances, enough to break the reflected scene into the offset facets of
real glass facades (a modelling choice, not a measured distribution)."""
SURROUNDING_TREES = (3, 8)
SKYLINE_DISTANCE_M = (600.0, 2000.0)
SKYLINE_HALF_SPAN_RAD = 0.35  # +-20 degrees about the camera's back direction
SKYLINE_BLOCKS = (50, 90)
SKYLINE_HEIGHT_M = (12.0, 90.0)
"""A distant skyline behind the glass background's camera (issue 15 item 1): what a curtain
wall mirrors between the near blocks and the sky, near the horizon, as a city's facades do.
Blocks 600-2000 m out within +-20 degrees of the back direction (the mirrored view of a
telephoto camera and its pans), 12-90 m tall: a modelling choice for a mid-rise city, not a
measured distribution; merged, plaster and concrete."""


def _skyline(rng: np.random.Generator) -> dict[str, list[trimesh.Trimesh]]:
    """The skyline's blocks by material (SKYLINE_* above), facing the camera's back (-y)."""
    out: dict[str, list[trimesh.Trimesh]] = {"plaster": [], "concrete": []}
    for _ in range(_ui(rng, SKYLINE_BLOCKS)):
        az = rng.uniform(-SKYLINE_HALF_SPAN_RAD, SKYLINE_HALF_SPAN_RAD)
        r = rng.uniform(*SKYLINE_DISTANCE_M)
        bw, bd, bh = (
            rng.uniform(20.0, 70.0),
            rng.uniform(15.0, 40.0),
            rng.uniform(*SKYLINE_HEIGHT_M),
        )
        b = trimesh.creation.box(extents=(bw, bd, bh))
        b.apply_translation([r * math.sin(az), -r * math.cos(az) - bd / 2, bh / 2])
        out[str(rng.choice(list(out)))].append(b)
    return out


SPANDREL_FACADES = 0.6  # share of curtain walls with an opaque spandrel band in every storey
SPANDREL_SHARE = (0.22, 0.35)  # of the storey height, at its foot (the floor-slab zone)
SPANDREL_MATERIALS = ("paint_grey", "concrete", "interior_black")
PANE_BLIND_SHARE = 0.3  # of vision panes with a blind lowered part of the way
"""What a curtain wall's panes show behind the coating (issue 15 item 1): per pane, the room
(generator/facade.py ROOMS: 1.7-15.7 % cavity reflectance) or a light blind lowered from the top,
and on a seeded share of walls the opaque spandrel band of every storey (back-painted or
shadow-box glass over the floor slab, as unitised curtain walls have). Before this every pane
was the same 5 % room: the sunlit UAV was brighter than every pane (no glass frame under 10 %
Weber contrast, docs/realism.md); a blind or a light spandrel behind the glass is as bright
as the UAV is. Shares are modelling choices, not measured distributions."""


def _pane_segments(nz: int, nx: int, rng: np.random.Generator) -> list[list[list]]:
    """Per pane (rows up, columns across): its (base, z0, z1) parts, z as fractions of the
    pane's height from its foot (SPANDREL_* and PANE_BLIND_SHARE above)."""
    spandrel = _u(rng, SPANDREL_SHARE) if rng.random() < SPANDREL_FACADES else 0.0
    sp_base = str(rng.choice(SPANDREL_MATERIALS))
    out = []
    for _ in range(nz):
        row = []
        for _ in range(nx):
            parts = [(sp_base, 0.0, spandrel)] if spandrel > 0.0 else []
            top = 1.0
            if rng.random() < PANE_BLIND_SHARE:
                cut = 1.0 - float(rng.uniform(0.15, 1.0)) * (1.0 - spandrel)
                parts.append((str(rng.choice(facade.BLIND_MATERIALS)), cut, 1.0))
                top = cut
            if top > spandrel:
                parts.append((facade.room(rng), spandrel, top))
            row.append(parts)
        out.append(row)
    return out


def _panes(
    cx: float,
    d0: float,
    w: float,
    h: float,
    sp: float,
    st: float,
    rng: np.random.Generator,
    detail: np.random.Generator,
) -> tuple[dict[str, tuple[np.ndarray, np.ndarray]], dict[str, np.ndarray]]:
    """The glazing of flat panes between the mullion lines (every `sp` m across, every `st` m
    up), each tilted by its own small seeded rotation (`rng`); faces face -y (the camera). Each
    pane is cut across into the parts of what it shows behind the coating (`detail`:
    _pane_segments), one mesh per base: {base: (vertices, faces)}; and the pane grid (edges,
    centres, unit normals), which the parts share (they lie in their pane's plane)."""
    xe = np.unique(np.append(cx - w / 2 + sp * np.arange(int(w // sp) + 1), cx + w / 2))
    ze = np.unique(np.append(st * np.arange(int(h // st) + 1), h))
    nz, nx = len(ze) - 1, len(xe) - 1
    slope = rng.normal(0.0, PANE_TILT_RMS_RAD, (nz, nx, 2))  # dy/dx, dy/dz per pane
    segments = _pane_segments(nz, nx, detail)
    meshes: dict[str, tuple[list, list]] = {}
    for j in range(nz):
        for i in range(nx):
            xm, zm = 0.5 * (xe[i] + xe[i + 1]), 0.5 * (ze[j] + ze[j + 1])
            for base, f0, f1 in segments[j][i]:
                verts, faces = meshes.setdefault(base, ([], []))
                z0, z1 = ze[j] + f0 * (ze[j + 1] - ze[j]), ze[j] + f1 * (ze[j + 1] - ze[j])
                xs, zs = (xe[i], xe[i + 1], xe[i + 1], xe[i]), (z0, z0, z1, z1)
                k = len(verts)
                for x, z in zip(xs, zs):
                    y = d0 + slope[j, i, 0] * (x - xm) + slope[j, i, 1] * (z - zm)
                    verts.append((x, y, z))
                faces += [(k, k + 1, k + 2), (k, k + 2, k + 3)]
    normals = np.stack([slope[..., 0], -np.ones((nz, nx)), slope[..., 1]], axis=-1)
    normals /= np.linalg.norm(normals, axis=-1, keepdims=True)
    xm, zm = 0.5 * (xe[:-1] + xe[1:]), 0.5 * (ze[:-1] + ze[1:])
    centres = np.stack(np.broadcast_arrays(xm[None, :], d0, zm[:, None]), axis=-1)
    grid = {"x_edges": xe, "z_edges": ze, "centres": centres, "normals": normals}
    out = {b: (np.array(v, float), np.array(f, np.int64)) for b, (v, f) in meshes.items()}
    return out, grid


def glass(spec: GlassSpec, rng, vfov: float, cam_h: float) -> BackgroundScene:
    """A curtain wall: coated glazing (Fresnel: reflectance rises to 1 at grazing angles,
    material_library) in tilted panes between mullions, in front of a dark volume, facing
    blocks and trees behind the camera that it mirrors (with the sky and the UAV)."""
    d0 = _u(rng, spec.distance_m)
    w, h = _u(rng, spec.facade_width_m), _u(rng, spec.facade_height_m)
    cx = float(rng.uniform(-0.15, 0.15)) * w
    r0 = _u(rng, spec.coating_reflectance)
    sp, st, mw = (
        _u(rng, spec.mullion_spacing_m),
        _u(rng, spec.storey_height_m),
        _u(rng, spec.mullion_width_m),
    )
    # what the panes show behind the coating draws from a child of the layout stream
    inside = rng.spawn(1)[0]
    parts, panes = _panes(cx, d0, w, h, sp, st, rng, inside)
    shapes: dict[str, Shape] = {}
    for base, (verts, faces) in sorted(parts.items()):
        key = "glazing" if base == "interior_dark" else f"glazing_{base}"
        shapes[key] = MeshShape(key, verts, faces, Material("reflective_glazing", r0, base=base))
    bars = []
    for i in range(int(w // sp) + 1):
        b = trimesh.creation.box(extents=(mw, 0.2, h))
        b.apply_translation([cx - w / 2 + i * sp, d0 - 0.1, h / 2])
        bars.append(b)
    for j in range(int(h // st) + 1):
        b = trimesh.creation.box(extents=(w, 0.2, mw * 1.5))
        b.apply_translation([cx, d0 - 0.1, j * st])
        bars.append(b)
    shapes["mullions"] = mesh_shape("mullions", bars, Material(spec.mullion_material))
    body = trimesh.creation.box(extents=(w, 25.0, h))
    body.apply_translation([cx, d0 + 12.6, h / 2])
    shapes["glass_volume"] = mesh_shape("glass_volume", [body], Material("concrete"))
    # surroundings behind the camera: what the curtain wall mirrors
    blocks = []
    for _ in range(_ui(rng, spec.surroundings)):
        bw, bd, bh = rng.uniform(15, 40), rng.uniform(10, 25), rng.uniform(10, 45)
        b = trimesh.creation.box(extents=(bw, bd, bh))
        b.apply_translation([rng.uniform(-90, 90), -rng.uniform(40, 160), bh / 2])
        blocks.append(b)
    shapes["surroundings"] = mesh_shape("surroundings", blocks, Material("plaster"))
    crowns, trunks = [], []
    for _ in range(_ui(rng, SURROUNDING_TREES)):
        hgt, cr = rng.uniform(8.0, 16.0), rng.uniform(2.5, 5.0)
        px, py = rng.uniform(-80, 80), -rng.uniform(25, 120)
        crown = trimesh.creation.icosphere(subdivisions=2, radius=1.0)
        crown.apply_scale([cr, cr, 0.35 * hgt])
        crown.apply_translation([px, py, 0.65 * hgt])
        crowns.append(crown)
        trunk = trimesh.creation.cylinder(radius=0.07 * cr, height=0.5 * hgt, sections=8)
        trunk.apply_translation([px, py, 0.25 * hgt])
        trunks.append(trunk)
    shapes["surround_crowns"] = mesh_shape("surround_crowns", crowns, Material("leaves"), True)
    shapes["surround_trunks"] = mesh_shape("surround_trunks", trunks, Material("bark"))
    # the skyline draws from a child of the layout stream: a seed's facade and view stay those
    # it had before the skyline
    for mat, boxes in _skyline(rng.spawn(1)[0]).items():
        if boxes:
            shapes[f"skyline_{mat}"] = mesh_shape(f"skyline_{mat}", boxes, Material(mat))
    lo, hi = spec.uav_range_m
    pitch0 = _pitch_to_fill(h, d0, cam_h, vfov)
    groups = {"glass": [k for k in shapes if k.startswith("glazing")], "mullion": ["mullions"]}
    info = {"facade_distance_m": d0, "facade_height_m": h, "mullion_width_m": mw, "panes": panes}
    return _finish(shapes, rng, spec, cam_h, pitch0, (lo, min(hi, d0 - 15.0)), groups, info)


HORIZON_BLOCKS = (30, 70)
HORIZON_DISTANCE_M = (300.0, 2500.0)
HORIZON_HEIGHT_M = (10.0, 90.0)
HORIZON_HALF_SPAN_FOV = 6.0  # half the horizon's azimuth span, in view heights (pans included)
"""The sky view's horizon (issue 15 item 1): town blocks 300-2500 m out in the view direction,
beyond the UAV (at most 250 m), 10-90 m tall. They enter the frame only where the view's lower
edge lies below their tops (a 90 m block at 300 m tops 16.7 degrees, a 30 m one at 1 km 1.6),
i.e. in the low looks of sky.yaml's pitch range (8-30 degrees, a 2-4 degree view); a steep look
sees open sky as before. A modelling choice for an edge-of-town horizon, not measured."""


def _horizon(rng: np.random.Generator, half_span: float) -> dict[str, list[trimesh.Trimesh]]:
    """The horizon's blocks by material within +-half_span (rad) of the view's azimuth (+y)."""
    blocks: dict[str, list[trimesh.Trimesh]] = {"plaster": [], "concrete": []}
    for _ in range(_ui(rng, HORIZON_BLOCKS)):
        az, r = rng.uniform(-half_span, half_span), _u(rng, HORIZON_DISTANCE_M)
        bw, bd, bh = rng.uniform(20.0, 70.0), rng.uniform(15.0, 40.0), _u(rng, HORIZON_HEIGHT_M)
        b = trimesh.creation.box(extents=(bw, bd, bh))
        b.apply_translation([r * math.sin(az), r * math.cos(az) + bd / 2, bh / 2])
        blocks[str(rng.choice(list(blocks)))].append(b)
    return {m: v for m, v in blocks.items() if v}


def sky(spec: SkySpec, rng, vfov: float, cam_h: float) -> BackgroundScene:
    pitch = math.radians(_u(rng, spec.camera_pitch_deg))
    shapes: dict[str, Shape] = {}
    clouds = []
    for _ in range(_ui(rng, spec.clouds)):
        r = rng.uniform(*spec.cloud_distance_m)
        az = rng.uniform(-0.6, 0.6) * vfov * 4
        el = pitch + rng.uniform(-1.0, 1.5) * vfov
        c = np.array([math.sin(az) * math.cos(el), math.cos(az) * math.cos(el), math.sin(el)]) * r
        blob = trimesh.creation.icosphere(subdivisions=2, radius=1.0)
        blob.apply_scale([rng.uniform(60, 200), rng.uniform(40, 120), rng.uniform(15, 40)])
        blob.apply_translation(c)
        clouds.append(blob)
    if clouds:
        shapes["clouds"] = mesh_shape("clouds", clouds, Material("cloud"), smooth=True)
    # the horizon draws from a child of the layout stream: clouds and pitch stay the seed's
    half = max(HORIZON_HALF_SPAN_FOV * vfov, 0.1)
    for mat, boxes in _horizon(rng.spawn(1)[0], half).items():
        shapes[f"horizon_{mat}"] = mesh_shape(f"horizon_{mat}", boxes, Material(mat))
    groups = {"clouds": ["clouds"] if clouds else []}
    return _finish(shapes, rng, spec, cam_h, pitch, spec.uav_range_m, groups)


CLUMPS_PER_CROWN = (5, 9)


def _leaf_clumps(
    unit: trimesh.Trimesh, centre: np.ndarray, semi: np.ndarray, rng: np.random.Generator
) -> list[trimesh.Trimesh]:
    """A crown as leaf clumps: CLUMPS_PER_CROWN ellipsoids of 40-65 % of the crown's semi-axes
    (`semi`, m) scattered inside its envelope, so sky and deeper foliage show through the gaps
    and clumps shade each other (the sun pass casts their shadows into the crown)."""
    out = []
    for _ in range(_ui(rng, CLUMPS_PER_CROWN)):
        d = rng.normal(size=3)
        d *= rng.uniform(0.2, 0.6) / np.linalg.norm(d)
        clump = unit.copy()
        clump.apply_scale(semi * rng.uniform(0.4, 0.65, 3))
        clump.apply_translation(centre + d * semi)
        out.append(clump)
    return out


SHRUBS_PER_TREE = (1.0, 2.0)
SHRUB_SEMI_M = ((0.6, 2.0), (0.4, 1.4))  # half-widths, half-height of a shrub clump, m
"""The wood's understorey (issue 15 item 1): shrubs and saplings of 1-3 leaf clumps, 0.7-2.5 m
tall, under and between the crowns and along the edge up to 8 m in front of it (the mantle of a
forest edge). As 3-D meshes they are shaded by the crowns above them in the sun pass (shadow
rays), as the crowns shade each other: the canopy's inner shadows come from the geometry."""


def _understorey(
    unit: trimesh.Trimesh,
    trees: int,
    half_w: float,
    d0: float,
    depth: float,
    spec: WoodSpec,
    rng: np.random.Generator,
) -> dict[str, list[trimesh.Trimesh]]:
    """The understorey's leaf clumps by crown material (SHRUB* above)."""
    out: dict[str, list[trimesh.Trimesh]] = {m: [] for m in spec.crown_materials}
    for _ in range(int(trees * _u(rng, SHRUBS_PER_TREE))):
        px, py = rng.uniform(-half_w, half_w), d0 + rng.uniform(-8.0, depth)
        mat = str(rng.choice(spec.crown_materials))
        for _ in range(_ui(rng, (1, 3))):
            semi = np.array([_u(rng, SHRUB_SEMI_M[0]), _u(rng, SHRUB_SEMI_M[0]), 0.0])
            semi[2] = _u(rng, SHRUB_SEMI_M[1])
            c = np.array([px, py, 0.0]) + [*rng.normal(0.0, 0.7, 2), 0.8 * semi[2]]
            clump = unit.copy()
            clump.apply_scale(semi)
            clump.apply_translation(c)
            out[mat].append(clump)
    return out


def wood(spec: WoodSpec, rng, vfov: float, cam_h: float) -> BackgroundScene:
    """Trees: trunk cylinders to half height, ellipsoidal crowns centred at 0.65 h.

    All trees are merged into one mesh per material rather than Mitsuba instances: measured
    here, each instance is a separate virtual-call target that Dr.Jit re-traces on every render
    call (250 instances: ~1 s per call at any resolution), while merged meshes cost nothing extra
    (250 trees are only ~80k triangles)."""
    d0, depth = _u(rng, spec.forest_distance_m), _u(rng, spec.forest_depth_m)
    n = _ui(rng, spec.trees)
    half_w = max(d0 * math.tan(vfov * 2.5), 40.0)
    crowns: dict[str, list[trimesh.Trimesh]] = {m: [] for m in spec.crown_materials}
    trunks = []
    top = 0.0
    unit_clump = trimesh.creation.icosphere(subdivisions=1, radius=1.0)
    for _ in range(n):
        hgt, cr = _u(rng, spec.tree_height_m), _u(rng, spec.crown_radius_m)
        px, py = rng.uniform(-half_w, half_w), d0 + rng.uniform(0, depth)
        semi = np.array([cr * rng.uniform(0.85, 1.15), cr * rng.uniform(0.85, 1.15), 0.35 * hgt])
        mat = str(rng.choice(spec.crown_materials))
        crowns[mat] += _leaf_clumps(unit_clump, np.array([px, py, 0.65 * hgt]), semi, rng)
        trunk = trimesh.creation.cylinder(radius=0.07 * cr, height=0.5 * hgt, sections=8)
        trunk.apply_translation([px, py, 0.25 * hgt])
        trunks.append(trunk)
        top = max(top, hgt)
    # the understorey draws from a child of the layout stream: the trees stay the seed's
    under = rng.spawn(1)[0]
    for mat, meshes in _understorey(unit_clump, n, half_w, d0, depth, spec, under).items():
        crowns[mat] += meshes
    shapes: dict[str, Shape] = {}
    crown_names = []
    for k, (mat, meshes) in enumerate(crowns.items()):
        if meshes:
            shapes[f"crowns_{k}"] = mesh_shape(f"crowns_{k}", meshes, Material(mat), smooth=True)
            crown_names.append(f"crowns_{k}")
    shapes["trunks"] = mesh_shape("trunks", trunks, Material(spec.trunk_material))
    lo, hi = spec.uav_range_m
    pitch0 = _pitch_to_fill(top * 0.7, d0, cam_h, vfov)
    groups = {"canopy": crown_names, "trunk": ["trunks"]}
    return _finish(shapes, rng, spec, cam_h, pitch0, (lo, min(hi, d0 - 20.0)), groups)


BUILDERS = {"building": building, "tile": tile, "glass": glass, "sky": sky, "wood": wood}


def build(spec, rng: np.random.Generator, vfov: float, cam_h: float) -> BackgroundScene:
    """The plan of background `spec` drawn from `rng`, for a view `vfov` (radians) high and a
    camera `cam_h` m above the ground."""
    return BUILDERS[spec.background](spec, rng, vfov, cam_h)
