"""How much of the target a scene plan shows in a frame, without rendering.

The renderer's mask rule (hsuav.generator.render.SceneRenderer.render_mask: a pixel is target
when the ray through its centre first hits a target part) evaluated on the plan's plain-data
shapes: the target's silhouette (hsuav.generator.projection.PinholeProjector.silhouette_mask,
the same centre-sampling rule) clipped to the frame, minus the pixels whose ray meets another
shape (background, occluder, distractor) before the target. Ray-triangle tests are
Moller-Trumbore (J. Graphics Tools 2(1), 1997), vectorised; only triangles whose bounding
sphere meets the target's bounding cone and lies nearer than the target are tested.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

_EPS = 1e-9


@dataclass(frozen=True)
class Visibility:
    """Target pixels of one frame: `visible` (what the mask pass would mark), `in_frame` (the
    silhouette's pixels inside the frame) and `silhouette` (its pixels on the unbounded image
    plane). Pixel counts at the cube sensor's resolution."""

    visible: int
    in_frame: int
    silhouette: int

    @property
    def fraction(self) -> float:
        """visible / silhouette, as groundtruth.csv's visible_fraction."""
        return self.visible / self.silhouette if self.silhouette else 0.0


def _first_hits(
    origin: np.ndarray, dirs: np.ndarray, tris: np.ndarray, chunk: int = 500_000
) -> np.ndarray:
    """Nearest hit distance along each (unit) ray from `origin` over (T, 3, 3) triangles; inf
    where a ray meets none."""
    best = np.full(len(dirs), np.inf)
    if len(tris) == 0 or len(dirs) == 0:
        return best
    step = max(1, chunk // max(len(dirs), 1))
    for i in range(0, len(tris), step):
        t3 = tris[i : i + step]
        e1 = t3[:, 1] - t3[:, 0]
        e2 = t3[:, 2] - t3[:, 0]
        p = np.cross(dirs[:, None, :], e2[None])  # (R, T, 3)
        det = np.einsum("tk,rtk->rt", e1, p)
        ok = np.abs(det) > _EPS
        inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
        s = origin - t3[:, 0]  # (T, 3)
        u = np.einsum("tk,rtk->rt", s, p) * inv
        q = np.cross(s, e1)  # (T, 3)
        v = np.einsum("rk,tk->rt", dirs, q) * inv
        dist = np.einsum("tk,tk->t", e2, q)[None] * inv
        hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (dist > 1e-6)
        best = np.minimum(best, np.where(hit, dist, np.inf).min(axis=1))
    return best


class _Spheres:
    """Triangles with their bounding spheres, for the cone test."""

    def __init__(self, tris: np.ndarray) -> None:
        self.tris = tris
        self.centre = tris.mean(axis=1)
        self.radius = np.linalg.norm(tris - self.centre[:, None], axis=2).max(axis=1)

    def near_cone(
        self, origin: np.ndarray, axis: np.ndarray, half_angle: float, max_dist: float
    ) -> np.ndarray:
        """The triangles whose bounding sphere meets the cone (apex `origin`, unit `axis`)
        nearer than `max_dist`."""
        rel = self.centre - origin
        dist = np.linalg.norm(rel, axis=1)
        r = self.radius
        cosang = np.clip(rel @ axis / np.maximum(dist, _EPS), -1.0, 1.0)
        ang = np.arccos(cosang) - np.arcsin(np.clip(r / np.maximum(dist, _EPS), 0.0, 1.0))
        keep = (dist <= r) | ((ang <= half_angle) & (dist - r < max_dist))
        return self.tris[keep]


class TargetVisibility:
    """Visibility of a ScenePlan's (hsuav.generator.plan) target per frame; the still shapes'
    triangles are gathered once."""

    def __init__(self, plan) -> None:
        self.plan = plan
        still = [s.triangles() for s in plan.bg.shapes.values()]
        still += [s.triangles() for s in plan.occluders.values()]
        self.still = _Spheres(np.concatenate(still)) if still else None

    def __call__(self, k: int, max_rays: int | None = None) -> Visibility:
        """Target pixels of frame `k` at its frame time; with `max_rays`, the visible count is
        estimated from that many evenly spaced silhouette pixels (a quick presence test)."""
        plan = self.plan
        t = plan.frame_time(k)
        proj = plan.projector(t)
        verts, faces = plan.target_mesh(t)
        if np.isnan(proj.project(verts)).any():  # behind the camera
            return Visibility(0, 0, 0)
        mask, x0, y0 = proj.silhouette_mask(verts, faces)
        ys, xs = np.nonzero(mask)
        xs, ys = xs + x0, ys + y0
        inside = (xs >= 0) & (xs < proj.width) & (ys >= 0) & (ys < proj.height)
        xs, ys = xs[inside], ys[inside]
        n_in = len(xs)
        if n_in == 0:
            return Visibility(0, 0, int(mask.sum()))
        if max_rays is not None and n_in > max_rays:
            pick = np.unique(np.linspace(0, n_in - 1, max_rays).round().astype(int))
            xs, ys = xs[pick], ys[pick]
        dirs = proj.pixel_rays(xs, ys)
        far = float(np.max(np.linalg.norm(verts - proj.origin, axis=1)))
        t_target = _first_hits(proj.origin, dirs, verts[faces])
        t_target = np.where(np.isfinite(t_target), t_target, far)  # a centre grazing an edge
        centre = verts.mean(axis=0)
        dist = float(np.linalg.norm(centre - proj.origin))
        axis = (centre - proj.origin) / dist
        half = float(np.arcsin(min(np.max(np.linalg.norm(verts - centre, axis=1)) / dist, 1.0)))
        movers = [
            v[part.faces]
            for mover in plan.distractors
            for part, v in zip(mover.parts, mover.vertices(t))
        ]
        near = (
            [_Spheres(np.concatenate(movers)).near_cone(proj.origin, axis, half, far)]
            if movers
            else []
        )
        if self.still is not None:
            near.append(self.still.near_cone(proj.origin, axis, half, far))
        tris = np.concatenate(near) if near else np.zeros((0, 3, 3))
        hidden = _first_hits(proj.origin, dirs, tris) < t_target
        visible = int(round((~hidden).sum() * n_in / len(xs)))
        return Visibility(visible, n_in, int(mask.sum()))


def visibility(plan, k: int) -> Visibility:
    """Target pixels of frame `k` of a ScenePlan (one-off; TargetVisibility for many frames)."""
    return TargetVisibility(plan)(k)


def _any_hit_from(
    origins: np.ndarray, dirs: np.ndarray, tris: np.ndarray, chunk: int = 400_000
) -> np.ndarray:
    """Whether each ray (own origin, unit direction) meets any of the (T, 3, 3) triangles."""
    out = np.zeros(len(dirs), dtype=bool)
    if len(tris) == 0:
        return out
    e1 = tris[:, 1] - tris[:, 0]
    e2 = tris[:, 2] - tris[:, 0]
    step = max(1, chunk // len(tris))
    for i in range(0, len(dirs), step):
        d, o = dirs[i : i + step, None, :], origins[i : i + step, None, :]
        p = np.cross(d, e2[None])
        det = np.einsum("tk,rtk->rt", e1, p)
        ok = np.abs(det) > _EPS
        inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
        s = o - tris[None, :, 0]
        u = np.einsum("rtk,rtk->rt", s, p) * inv
        q = np.cross(s, e1[None])
        v = np.einsum("rtk,rtk->rt", np.broadcast_to(d, q.shape), q) * inv
        dist = np.einsum("tk,rtk->rt", e2, q) * inv
        out[i : i + step] = (ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (dist > 1e-6)).any(axis=1)
    return out


@dataclass(frozen=True)
class Reflection:
    """The UAV's mirror image on a curtain wall in one frame: `pixels` whose camera ray meets
    a pane (not a mullion, not the UAV in front) and, after the specular bounce about that
    pane's own normal, a UAV part; `allowed`: pixels of the ideal mirror image (the mean
    facade plane) inside the frame and on the facade (what the geometry allows)."""

    pixels: int
    allowed: int


def reflection(plan, k: int) -> Reflection:
    """The target's reflection in frame `k` of a glass ScenePlan (backgrounds.glass records
    its pane grid in bg.info["panes"]); Reflection(0, 0) for other backgrounds."""
    from hsuav.generator.backgrounds import PANE_TILT_RMS_RAD

    panes = plan.bg.info.get("panes")
    if panes is None:
        return Reflection(0, 0)
    xe, ze, centres, normals = (panes[n] for n in ("x_edges", "z_edges", "centres", "normals"))
    d0 = float(centres[0, 0, 1])
    t = plan.frame_time(k)
    proj = plan.projector(t)
    verts, faces = plan.target_mesh(t)
    mirrored = verts * [1.0, -1.0, 1.0] + [0.0, 2.0 * d0, 0.0]
    uv = proj.project(mirrored)
    if np.isnan(uv).any() or np.isnan(proj.project(verts)).any():
        return Reflection(0, 0)
    ideal, mx0, my0 = proj.silhouette_mask(mirrored, faces)
    # tilted panes move the image by up to ~2 x 4 sigma of the reflected direction's angle,
    # scaled by the image's depth behind the glass over its distance from the camera
    y_uav = float(verts[:, 1].mean() - proj.origin[1])
    lever = max(d0 - proj.origin[1] - y_uav, 0.0) / max(2 * (d0 - proj.origin[1]) - y_uav, 1e-6)
    margin = int(np.ceil(8 * PANE_TILT_RMS_RAD * proj.f * lever)) + 1
    lo = np.maximum(np.floor(uv.min(axis=0)).astype(int) - margin, 0)
    hi = np.minimum(np.ceil(uv.max(axis=0)).astype(int) + margin, [proj.width, proj.height])
    if (hi <= lo).any():
        return Reflection(0, 0)
    xs, ys = (g.ravel() for g in np.meshgrid(np.arange(lo[0], hi[0]), np.arange(lo[1], hi[1])))
    dirs = proj.pixel_rays(xs, ys)
    o = proj.origin
    with np.errstate(divide="ignore", invalid="ignore"):
        s = (d0 - o[1]) / dirs[:, 1]
    p = o + s[:, None] * dirs
    i = np.searchsorted(xe, p[:, 0]) - 1
    j = np.searchsorted(ze, p[:, 2]) - 1
    on = (s > 0) & (i >= 0) & (i < len(xe) - 1) & (j >= 0) & (j < len(ze) - 1)
    direct, dx0, dy0 = proj.silhouette_mask(verts, faces)
    front = _lookup(direct, dx0, dy0, xs, ys)  # the UAV itself in front of the glass
    allowed = int((on & ~front & _lookup(ideal, mx0, my0, xs, ys)).sum())
    mw = float(plan.bg.info.get("mullion_width_m", 0.0))
    ii, jj = np.clip(i, 0, len(xe) - 2), np.clip(j, 0, len(ze) - 2)
    bar = (np.minimum(p[:, 0] - xe[ii], xe[ii + 1] - p[:, 0]) < mw / 2) | (
        np.minimum(p[:, 2] - ze[jj], ze[jj + 1] - p[:, 2]) < 0.75 * mw
    )
    glass = on & ~front & ~bar
    if not glass.any():
        return Reflection(0, allowed)
    n = normals[jj[glass], ii[glass]]
    c = centres[jj[glass], ii[glass]]
    d = dirs[glass]
    hit = o + (((c - o) * n).sum(axis=1) / (d * n).sum(axis=1))[:, None] * d
    r = d - 2.0 * (d * n).sum(axis=1)[:, None] * n
    seen = _any_hit_from(hit, r, verts[faces])
    return Reflection(int(seen.sum()), allowed)


def _lookup(mask: np.ndarray, x0: int, y0: int, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    """mask (covering columns x0.. and rows y0..) at pixels (xs, ys); False outside it."""
    cx, cy = xs - x0, ys - y0
    inside = (cx >= 0) & (cx < mask.shape[1]) & (cy >= 0) & (cy < mask.shape[0])
    out = np.zeros(len(xs), dtype=bool)
    out[inside] = mask[cy[inside], cx[inside]]
    return out
