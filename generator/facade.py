"""Facade clutter of the building background (issue 15 item 1): weathering, brickwork, window
frames, sills and what is behind the glass, all seeded and all cheap (weight maps and a few
merged meshes; docs/generator.md "Deviations").

Before this, a house front was one material mixed with concrete by three-cell value noise
(16-34 cm texels) with bare glazing boxes on it: at 250-400 m the pan saw large uniform walls
and a grid of identical dark panes, a spectrum steeper than natural (slope -1.63 to -1.69,
none of the frames in Tolhurst, Tadmor & Chao's 1992 range, docs/realism.md). Real facades
carry structure at every scale down to centimetres; what is modelled here, and why:

* **Soiling** (plaster and concrete fronts): dust and soot deposits mixed toward a dark, flat
  grime endmember (GRIME, aged asphalt: carbonaceous and dark in the NIR as soot is). Three
  parts, after the staining patterns of Chew & Tan (Constr. Build. Mater. 17:181-187, 2003,
  "Facade staining arising from design features"): a diffuse fractal stain field (value noise
  from 3 cells down to ~16 cm, octave amplitudes halving: weathering has no preferred scale),
  run-off streaks washed down from the ends of every window sill (they collect dirt from the
  sill and deposit it below), and a rain-splash band at the foot of the wall.
* **Brickwork** (brick fronts): stretcher bond of 215 x 65 mm bricks with 10 mm joints (work
  size of BS EN 771-1 / the UK standard brick), the mortar as the concrete endmember, each
  brick's reflectance drawn toward it by 0-BRICK_VARIATION (fired bricks of one wall differ).
* **Window frames, mullions, transoms and sills**: painted or anodised frames (6-10 cm) around
  every pane, a mullion in panes wider than 1 m, a transom in some, and a concrete sill below.
* **What is behind the glass**: each pane shows a room or, in a seeded share of windows, a
  blind or curtain drawn down part of the way (a light fabric as the glazing's diffuse base,
  seen through the coated glass; hsuav.generator.material_library `reflective_glazing`).
  Rooms differ: a room seen through its window is a cavity whose effective reflectance is
  rho f / (1 - rho (1 - f)) for mean wall reflectance rho and window share f of its inner
  surface (the integrating-sphere relation, Goebel, Appl. Opt. 6:125-128, 1967): 1.7 % for a
  deep furnished room (rho 0.3, f 0.04), 5 % for a typical office (rho 0.5, f 0.05), 15.7 % for a
  shallow white room (rho 0.7, f 0.08); ROOMS draws one per window.
* **Balconies** (columns of stacked balconies on a seeded share of houses): a concrete slab at
  every upper floor of a chosen bay, 0.9-1.6 m deep, with a 1 m railing, either a solid
  parapet or a bar railing of 2 cm balusters every 11 cm (the 100 mm sphere rule of building
  codes, e.g. UK Approved Document K); the slabs shade the wall and windows below them in the
  sun pass.
* **Rainwater goods** (every house, session 6): an eaves gutter of 100-150 mm (BS EN 607 /
  BS EN 612 nominal sizes) and downpipes of 68-100 mm (BS EN 12200-1 PVC-U; metal pipes up to
  100 mm) 4 cm off the wall, one per DOWNPIPE_SPACING_M of eaves and at least one: fine
  vertical and horizontal lines on every front (the street, parked cars and the town behind
  the houses are in generator/backgrounds.py).

Weight maps: row 0 is the bottom of the facade (Mitsuba's rectangle UV v runs up the wall, as
the mixed bitmap reads it), column 0 its left end seen from the camera.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import trimesh

from hsuav.generator import material_library as lib

GRIME = "asphalt"  # the soiling endmember (dark, spectrally flat: soot and dust deposits)
TEXEL_M = 0.04  # soiling-map texel, m (a pan pixel is 3-14 cm at 250-400 m)
MAX_TEXELS = 768  # per side of a soiling map
STAIN_MAX = 0.18  # the diffuse stain field's largest grime share
STAIN_FINEST_M = 0.16  # cell size of the stain field's finest octave, m
STREAK_MAX = (0.25, 0.55)  # a run-off streak's grime share at the sill, range
SPLASH_M = (0.3, 0.8)  # height of the rain-splash band, m
SPLASH_MAX = 0.3
BRICK_M, COURSE_M, JOINT_M = 0.225, 0.075, 0.01  # brick + joint, course + joint, joint, m
BRICK_TEXELS = 6  # texels per course (one of them the bed joint: 1.25 cm)
BRICK_BLOCK = (32, 16)  # courses, bricks per course of the tiled brick map
BRICK_VARIATION = 0.18  # a brick's largest share of the mortar endmember
FRAME_M = (0.06, 0.1)  # frame width, m
FRAME_MATERIALS = ("abs_white", "paint_grey", "aluminium_anodised")
BLIND_MATERIALS = ("abs_white", "plaster", "paint_grey")
BLIND_SHARE = 0.45  # of windows with a blind or curtain drawn
ROOMS = (("interior_black", 0.25), ("interior_dark", 0.5), ("interior_bright", 0.25))
"""Room bases behind the glass and their shares (module docstring: the cavity reflectance)."""
BALCONY_HOUSES = 0.5  # share of houses with balconies
BALCONY_BAYS = 0.5  # share of a balcony house's bays (window columns) with stacked balconies
BALCONY_DEPTH_M = (0.9, 1.6)
BALCONY_SLAB_M = 0.18  # slab thickness
RAIL_M = 1.0  # railing height above the slab
BALUSTER_M, BALUSTER_STEP_M = 0.02, 0.11
PARAPET_MATERIALS = ("concrete", "plaster", "paint_grey")
RAIL_MATERIALS = ("aluminium_anodised", "paint_grey", "abs_white")
GUTTER_M = (0.1, 0.15)  # eaves gutter width (BS EN 607 / BS EN 612 nominal sizes 100-150 mm)
DOWNPIPE_M = (0.068, 0.1)  # downpipe diameter (BS EN 12200-1 PVC-U: 68 mm; metal up to 100 mm)
DOWNPIPE_SPACING_M = 12.0  # at most this much eaves length per downpipe (modelling choice)
RAINWATER_MATERIALS = ("abs_white", "paint_grey", "black_plastic")


@dataclass(frozen=True)
class Window:
    """A window opening on a facade: centre x (world, m), sill height and size (m)."""

    x: float
    z: float
    w: float
    h: float


def soiling_map(
    x0: float, width_m: float, height_m: float, windows: list[Window], rng: np.random.Generator
) -> np.ndarray:
    """Grime share (0-1) over a facade whose left end is at world x0: stains, sill streaks and
    the splash band (module docstring). Shape (rows up the wall, columns left to right)."""
    texel = max(TEXEL_M, max(width_m, height_m) / MAX_TEXELS)
    nx, nz = max(int(round(width_m / texel)), 8), max(int(round(height_m / texel)), 8)
    # octaves from 3 cells across the facade's long side down to cells of ~STAIN_FINEST_M
    octaves = max(int(math.ceil(math.log2(max(width_m, height_m) / STAIN_FINEST_M / 3))) + 1, 1)
    w = STAIN_MAX * lib.value_noise((nz, nx), rng, cells=3, octaves=octaves) ** 2
    cols = (np.arange(nx) + 0.5) * texel + x0
    rows = (np.arange(nz) + 0.5) * texel
    for win in windows:
        for end in (-0.5, 0.5):
            if rng.random() < 0.25:
                continue  # not every sill end streaks
            xs = win.x + end * win.w + float(rng.uniform(-0.05, 0.05))
            sigma = float(rng.uniform(0.04, 0.12))
            length = float(rng.uniform(0.6, 2.5))
            amp = float(rng.uniform(*STREAK_MAX))
            c0, c1 = np.searchsorted(cols, [xs - 4 * sigma, xs + 4 * sigma])
            r0, r1 = np.searchsorted(rows, [win.z - length, win.z])
            across = np.exp(-0.5 * ((cols[c0:c1] - xs) / sigma) ** 2)
            along = 1.0 - (win.z - rows[r0:r1]) / length  # 1 at the sill, 0 at its end
            patch = w[r0:r1, c0:c1]
            w[r0:r1, c0:c1] = np.maximum(patch, amp * along[:, None] * across[None, :])
    splash = float(rng.uniform(*SPLASH_M))
    band = SPLASH_MAX * np.clip(1.0 - rows / splash, 0.0, 1.0) ** 2
    w = np.maximum(w, band[:, None] * (0.6 + 0.4 * lib.value_noise((nz, nx), rng, cells=24)))
    return np.clip(w, 0.0, 1.0).astype(np.float32)


def brick_map(rng: np.random.Generator) -> tuple[np.ndarray, tuple[float, float]]:
    """A tiled block of stretcher-bond brickwork: mortar 1, each brick 0-BRICK_VARIATION; and
    the block's size in m (width, height) for the facade's repeat."""
    courses, bricks = BRICK_BLOCK
    t = BRICK_TEXELS
    per_brick = int(round(t * BRICK_M / COURSE_M))  # texels per brick + its head joint
    joint = max(int(round(t * JOINT_M / COURSE_M)), 1)
    w = np.empty((courses * t, bricks * per_brick), np.float32)
    shade = rng.uniform(0.0, BRICK_VARIATION, (courses, bricks)).astype(np.float32)
    for c in range(courses):
        row = np.repeat(shade[c], per_brick)
        row = np.roll(row, (per_brick // 2) * (c % 2))  # half-brick offset every other course
        heads = (np.arange(row.size) + (per_brick // 2) * (c % 2)) % per_brick < joint
        row = np.where(heads, 1.0, row)
        w[c * t : (c + 1) * t] = row
        w[c * t : c * t + joint] = 1.0  # bed joint
    return w, (bricks * BRICK_M, courses * COURSE_M)


_UNIT_BOX = trimesh.creation.box(extents=(1.0, 1.0, 1.0))


def _box(cx: float, cy: float, cz: float, ex: float, ey: float, ez: float) -> trimesh.Trimesh:
    """An axis-aligned box (centre, extents; m) from one template: ~20x cheaper than
    trimesh.creation.box, and a house front has ~1,000 of them."""
    verts = _UNIT_BOX.vertices * (ex, ey, ez) + (cx, cy, cz)
    return trimesh.Trimesh(verts, _UNIT_BOX.faces, process=False)


def room(rng: np.random.Generator) -> str:
    """The room behind one window: a ROOMS base drawn by its share."""
    names, shares = zip(*ROOMS)
    return str(names[int(rng.choice(len(names), p=shares))])


def balconies(
    windows: list[Window], floor_m: float, y: float, rng: np.random.Generator
) -> dict[str, list[trimesh.Trimesh]]:
    """The balconies of one house front on the wall plane y (facing -y), by material: in a
    BALCONY_BAYS share of its window columns, one below every window above the ground floor
    (floor height `floor_m`), the slab's top at the floor level. Empty for a house without."""
    out: dict[str, list[trimesh.Trimesh]] = {}
    if not windows or rng.random() >= BALCONY_HOUSES:
        return out
    depth = float(rng.uniform(*BALCONY_DEPTH_M))
    extra = float(rng.uniform(0.6, 1.4))  # slab width beyond the window
    parapet = bool(rng.random() < 0.5)
    rail = str(rng.choice(PARAPET_MATERIALS if parapet else RAIL_MATERIALS))
    bays = sorted({w.x for w in windows})
    chosen = {x for x in bays if rng.random() < BALCONY_BAYS}
    slabs, rails = out.setdefault("concrete", []), out.setdefault(rail, [])
    for win in windows:
        floor = int(win.z // floor_m)
        if floor < 1 or win.x not in chosen:
            continue
        z0, bw, front = floor * floor_m, win.w + extra, y - depth
        slabs.append(_box(win.x, y - depth / 2, z0 - BALCONY_SLAB_M / 2, bw, depth, BALCONY_SLAB_M))
        zr = z0 + RAIL_M / 2
        if parapet:
            rails.append(_box(win.x, front + 0.03, zr, bw, 0.06, RAIL_M))
            for side in (-0.5, 0.5):
                rails.append(
                    _box(win.x + side * (bw - 0.06), y - depth / 2, zr, 0.06, depth, RAIL_M)
                )
            continue
        rails.append(_box(win.x, front + 0.025, z0 + RAIL_M - 0.025, bw, 0.05, 0.05))  # top rail
        for side in (-0.5, 0.5):
            xs = win.x + side * (bw - 0.05)
            rails.append(_box(xs, y - depth / 2, z0 + RAIL_M - 0.025, 0.05, depth, 0.05))
            for yb in np.arange(front + BALUSTER_STEP_M, y - 0.05, BALUSTER_STEP_M):
                rails.append(_box(xs, yb, zr, BALUSTER_M, BALUSTER_M, RAIL_M))
        for xb in np.arange(win.x - bw / 2 + 0.05, win.x + bw / 2 - 0.04, BALUSTER_STEP_M):
            rails.append(_box(xb, front + 0.025, zr, BALUSTER_M, BALUSTER_M, RAIL_M))
    return {k: v for k, v in out.items() if v}


def rainwater_goods(
    cx: float, width_m: float, height_m: float, y: float, rng: np.random.Generator
) -> tuple[str, list[trimesh.Trimesh]]:
    """The eaves gutter and downpipes of one house front (centre x `cx`, wall plane y facing -y,
    eaves at `height_m`): a gutter along the whole eaves, and a downpipe from it to the ground
    at one or both ends (more on long fronts, DOWNPIPE_SPACING_M), standing 4 cm off the wall
    (pipe clips). Returns their material (one per house: PVC-U white/black or painted metal)
    and boxes. Fine vertical and horizontal lines at every house, as every pitched-roof house
    has them (roof drainage, BS EN 12056-3)."""
    mat = str(rng.choice(RAINWATER_MATERIALS))
    gw, d = float(rng.uniform(*GUTTER_M)), float(rng.uniform(*DOWNPIPE_M))
    boxes = [_box(cx, y - 0.02 - gw / 2, height_m - gw / 3, width_m + 0.1, gw, gw * 0.75)]
    n = max(int(math.ceil(width_m / DOWNPIPE_SPACING_M)), 1)
    if n == 1 and rng.random() < 0.5:
        ends = [float(rng.choice([-1.0, 1.0]))]
    else:
        ends = list(np.linspace(-1.0, 1.0, max(n, 2)))
    inset = float(rng.uniform(0.15, 0.6))
    for e in ends:
        xs = cx + e * (width_m / 2 - inset)
        boxes.append(_box(xs, y - 0.04 - d / 2, height_m / 2, d, d, height_m))
    return mat, boxes


def window_parts(
    win: Window, y: float, rng: np.random.Generator
) -> tuple[list[trimesh.Trimesh], list[trimesh.Trimesh], list[tuple[str, trimesh.Trimesh]]]:
    """The boxes of one window on the wall plane y (the facade faces -y): frame members, the
    sill, and the glazing panes with the base each shows ('interior_dark' or a blind's
    material). Frames stand 2 cm proud of the glass, the sill 8 cm; the room is drawn (ROOMS)."""
    fw = float(rng.uniform(*FRAME_M))
    zc = win.z + win.h / 2
    fy = y - 0.07  # frame depth 0.08: its front at y - 0.11, the glass front at y - 0.085
    frame = [
        _box(win.x, fy, win.z + win.h - fw / 2, win.w, 0.08, fw),
        _box(win.x, fy, win.z + fw / 2, win.w, 0.08, fw),
        _box(win.x - win.w / 2 + fw / 2, fy, zc, fw, 0.08, win.h),
        _box(win.x + win.w / 2 - fw / 2, fy, zc, fw, 0.08, win.h),
    ]
    if win.w > 1.0:
        frame.append(_box(win.x, fy, zc, fw * 0.8, 0.08, win.h))  # mullion
    if rng.random() < 0.4:
        frame.append(_box(win.x, fy, win.z + 0.7 * win.h, win.w, 0.08, fw * 0.8))  # transom
    sill = [_box(win.x, y - 0.08, win.z - 0.02, win.w + 0.12, 0.16, 0.04)]
    gw, gh = win.w - 2 * fw, win.h - 2 * fw
    panes: list[tuple[str, trimesh.Trimesh]] = []
    drawn = float(rng.uniform(0.15, 1.0)) if rng.random() < BLIND_SHARE else 0.0
    blind = str(rng.choice(BLIND_MATERIALS))
    behind = room(rng)
    top = win.z + fw + gh
    if drawn > 0.0:
        panes.append((blind, _box(win.x, y - 0.06, top - drawn * gh / 2, gw, 0.05, drawn * gh)))
    if drawn < 1.0:
        rest = (1.0 - drawn) * gh
        panes.append((behind, _box(win.x, y - 0.06, win.z + fw + rest / 2, gw, 0.05, rest)))
    return frame, sill, panes
