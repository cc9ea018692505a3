"""One planned sequence as Mitsuba scenes that move: the plan (hsuav.generator.plan) translated
and loaded.

`World` is a ScenePlan (everything sampled, plain data) plus its renderer: the shapes through
the one translator (hsuav.generator.plan_mitsuba), the sky backdrop, the light passes
(hsuav.generator.render.SceneRenderer) and, for still cameras, the clean-background control
variate (hsuav.generator.static_background).
"""

from __future__ import annotations

import numpy as np

from hsuav.boxes import Box
from hsuav.generator import disc_truth, mover_window, plan_mitsuba, uav
from hsuav.generator import material_library as lib
from hsuav.generator.plan import MIN_STILL, Mover, ScenePlan
from hsuav.generator.render import CameraPose, Lights, RenderQuality, SceneRenderer
from hsuav.generator.sky import sky_backdrop
from hsuav.generator.specs import DatasetSpec, SequencePlan
from hsuav.generator.static_background import StaticBackground

__all__ = ["MIN_STILL", "Mover", "World"]


class World(ScenePlan):
    """Scene, motion and events of one sequence; `renderer` draws it at any time t."""

    def __init__(
        self,
        mi,
        plan: SequencePlan,
        spec: DatasetSpec,
        bg_spec,
        quality: RenderQuality | None = None,
    ) -> None:
        super().__init__(plan, spec, bg_spec, quality)
        self.mi = mi
        origin, target, up = self.pointing.look_at(0.0)
        pose = CameraPose(tuple(origin), tuple(target), tuple(up), self.pointing.image_shift(0.0))
        self.shapes = plan_mitsuba.scene_shapes(mi, self)
        backdrop = sky_backdrop(mi, self.sky, self.bg.cam_pos, self.bg.yaw0)
        glow = plan_mitsuba.cloud_glow(mi, self) | plan_mitsuba.light_glow(mi, self)
        self.lights = Lights(self.sky, *backdrop, glow=glow)
        self.renderer = SceneRenderer(
            mi,
            self.cam,
            pose,
            self.quality,
            self.lights,
            self.shapes,
            self.target.names,
            hires=spec.outputs.hires,
        )
        self._exposure: dict[int, float] = {}
        self._led_values: dict[str, np.ndarray] = {}
        self._rendered: dict[str, np.ndarray] = {}  # each disc's vertices as apply drew them
        self.static = (
            StaticBackground(
                mi,
                self.renderer,
                pose,
                self.lights,
                self.shapes,
                self.moving_names,
                self.shift_windows(),
                self.pose_exposure(),
                self._mover_tile() if self.quality.mover_boxes else None,
            )  # fmt: skip
            if self.still_keys
            else None
        )

    def _mover_tile(self) -> int:
        """The mover tiles' side for this sequence (mover_window.tile_side): from the largest
        side of the target's ground-truth box over its control-variate frames (mid-frame)."""
        side = 0.0
        for k in self.still_keys:
            b = self.truth_box(self.frame_time(k), k)
            if b is not None:
                side = max(side, b.w, b.h)
        cfg = self.cam.config
        return mover_window.tile_side(cfg.width, side, self.quality.mover_margin_px)

    def set_exposure(self, k: int, exposure_s: float) -> None:
        """The exposure the camera uses for frame k (auto-exposure, hsuav.generator.sequence);
        it sets how frame k's rotor discs and strobes look."""
        self._exposure[k] = float(exposure_s)

    def exposure_s(self, k: int) -> float:
        """Frame k's exposure time, s: a motion-blur frame's blur exposure, else the one set
        by set_exposure (default: the configured exposure times the exposure-step factor)."""
        if self.subframes[k] > 1:
            return float(self.blur_exposure[k])
        return self._exposure.get(k, self.cam.config.exposure_s * float(self.exposure_factor[k]))

    def apply(self, t: float, k: int) -> None:
        """Move everything to time t (within frame k) and commit. Rotor discs and position
        lights take their time average over the sub-frame's share of frame k's exposure,
        centred on t."""
        r = self.renderer
        half = self.exposure_s(k) / (2 * int(self.subframes[k]))
        for mover in (self.target, *self.distractors):
            for name, part, verts in zip(mover.names, mover.parts, mover.vertices(t)):
                if part.rotors:
                    opacity = uav.disc_opacity(part, t - half, t + half)
                    # see-through faces leave the geometry: shadow rays ignore the mask
                    verts = uav.drop_faces(part, verts, opacity >= uav.DROP_OPACITY)
                    self._rendered[name] = verts  # truth_mask restores this geometry
                    values = self.mi.Float(opacity)
                    for params in r.params.values():
                        params[f"{name}.{lib.PROPELLER_OPACITY_ATTRIBUTE}"] = values
                r.set_vertices(name, verts)
                if part.light is not None and part.light.period_s is not None:
                    self._set_led(name, part.light.on_fraction(t - half, t + half))
        origin, target, up = self.pointing.look_at(t)
        r.set_camera(origin, target, up, self.pointing.image_shift(t))
        r.set_sun_scale(float(self.sun_factor[k]))
        r.commit()

    def _counted(
        self, mover: Mover, t: float, k: int, threshold: float = uav.TRUTH_OPACITY
    ) -> list[tuple[np.ndarray, np.ndarray | None]]:
        """The mover's parts at t as ground truth counts them over frame k's exposure
        (hsuav.generator.disc_truth.counted). Kept for the latest (t, k, exposure): a
        sub-frame's mask, boxes, silhouette and mover tiles all ask for the same parts."""
        at = (float(t), int(k), self.exposure_s(k))
        if getattr(self, "_counted_at", None) != at:
            self._counted_at, self._counted_memo = at, {}
        key = (id(mover), float(threshold))
        if key not in self._counted_memo:
            self._counted_memo[key] = disc_truth.counted(
                mover, t, self.frame_time(k), self.exposure_s(k), threshold
            )
        return self._counted_memo[key]

    def _truth_box(self, mover: Mover, t: float, k: int, proj) -> Box | None:
        return proj.amodal_box(disc_truth.box_points(mover, self._counted(mover, t, k)))

    def truth_mesh(self, t: float, k: int) -> tuple[np.ndarray, np.ndarray]:
        """The target's mesh at t (within frame k) as ground truth counts it: target_mesh
        with the disc faces below uav.TRUTH_OPACITY over frame k's exposure collapsed to
        degenerate triangles at their disc centre (hsuav.generator.disc_truth); the
        silhouette skips them (zero area)."""
        return np.concatenate([v for v, _ in self._counted(self.target, t, k)]), self._faces

    def truth_box(self, t: float, k: int) -> Box | None:
        """The target's amodal box at t (within frame k): the vertices of the faces ground
        truth counts (disc_truth.box_points; a dropped disc's centre lies outside the
        airframe, so it is left out)."""
        return self._truth_box(self.target, t, k, self.projector(t))

    def distractor_boxes(self, t: float, k: int) -> list[Box | None]:
        """Each distractor's amodal box at t by the target's truth rule (truth_box), for BC."""
        proj = self.projector(t)
        return [self._truth_box(m, t, k, proj) for m in self.distractors]

    def truth_mask(self, t: float, k: int, threshold: float = uav.TRUTH_OPACITY) -> np.ndarray:
        """(H, W) bool target mask at t, after apply(t, k): the renderer's mask rule with every
        mover's discs as ground truth counts them (truth_mesh), then the discs restored to the
        rendered geometry. A ray through a dropped face goes on to whatever lies behind.
        `threshold` 0 counts the whole disc geometry (the planner's rule, plan_visibility)."""
        discs = [
            (mover, i, name)
            for mover in (self.target, *self.distractors)
            for i, (name, part) in enumerate(zip(mover.names, mover.parts))
            if part.rotors
        ]
        if not discs:
            return self.renderer.render_mask()
        r = self.renderer
        truth = {id(m): self._counted(m, t, k, threshold) for m, _, _ in discs}
        for mover, i, name in discs:
            r.set_vertices(name, truth[id(mover)][i][0])
        r.commit()
        mask = r.render_mask()
        for _, _, name in discs:
            r.set_vertices(name, self._rendered[name])
        r.commit()
        return mask

    def _set_led(self, name: str, scale: float) -> None:
        """Scale a strobe's emitted radiance (the emitting twin's passes) to `scale`. Off is
        1e-20 of the radiance, not 0: a `regular` spectrum of no mass fails to load its
        sampling distribution; 1e-20 vanishes in float32 against any lit film value."""
        scale = max(scale, 1e-20)
        key = f"{name}.emitter.radiance.values"
        for params in self.renderer.params.values():
            if key in params:
                if name not in self._led_values:
                    self._led_values[name] = np.array(params[key])
                params[key] = self.mi.Float(self._led_values[name] * np.float32(scale))
