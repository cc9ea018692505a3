"""One sequence's scene plan: everything sampled (camera, atmosphere, background, UAV, path,
events, occluders, distractors) as plain data, without Mitsuba.

hsuav.generator.world translates a plan into Mitsuba scenes (hsuav.generator.plan_mitsuba) and
renders it; a plan alone is picklable and testable without importing Mitsuba.

Random streams are derived from the sequence seed per concern ([seed, k] for layout, UAV,
trajectory, events, atmosphere), so changing one event does not move the buildings.
Time t is seconds from the first frame (frame k at t = k / fps); world frame z up, metres.

Events (hsuav.generator.specs.Event) and how they act:
  occlusion       a pole, branch or building edge placed on the line of sight at the window's
                  middle, 25-55 % of the way to the target ('full': wider than the target)
  illumination    the sun's irradiance dips smoothly to `min_factor` over the window (a cloud)
  exposure_step   exposure times `factor` from the event frame on (auto-exposure reacting)
  motion_blur     around the fastest stretch of the trajectory the exposure becomes
                  `exposure_s` behind an ND filter that keeps the signal level; each frame is the
                  average of `subframes` renders spread over the exposure (each at
                  RenderQuality.subframe_spp samples)
  leave_view      the path leaves the frame during the window and comes back
  distractor      a second UAV near the target's path, or a few birds crossing near it
  camera_pan      the view turns by (yaw_fov, pitch_fov) fields of view over the window, as an
                  image shift (hsuav.generator.trajectory.CameraPointing)
  camera_track    the operator follows the target with a 0.4 s lag, as an image shift
  camera_jitter   tripod shake, 0.3 px rms per frame, an image shift in 0.5-px steps
  hover, dash, approach   shape the trajectory (hsuav.generator.trajectory.plan_waypoints)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import trimesh

from hsuav.generator import backgrounds, uav
from hsuav.generator import material_library as lib
from hsuav.generator.camera.spectral_camera import CameraConfig, SpectralCamera
from hsuav.generator.meshes import rotation_xyz
from hsuav.generator.plan_shapes import Material, Shape, mesh_shape
from hsuav.generator.projection import PinholeProjector
from hsuav.generator.radiometry import AtmosphereConfig, clear_sky
from hsuav.generator.render import RenderQuality
from hsuav.generator.specs import DatasetSpec, Event, SequencePlan
from hsuav.generator.static_background import ShiftWindow, pose_key
from hsuav.generator.trajectory import (
    SHIFT_QUANTUM_PX,
    CameraPointing,
    Trajectory,
    Waypoint,
    plan_waypoints,
    waypoints_to_world,
)

EXPOSURE_STEP_FACTOR = 2.0  # an exposure_step event's factor when its params give none
MIN_STILL = 8  # frames a camera pose must hold to get a clean background of its own
MAX_WINDOW_AREA = 4.0
"""Largest clean-background window, in frame areas (a tracking sequence's shifts can sweep far):
beyond it the pose's frames render plain. Its clean background costs the window's area in
samples (at 4 frames, about 4 x 16 x 256 cube spp per frame pixel, once per sequence) and
holds 2 x 2 x 25 float32 channels per sub-pixel per light pass in memory."""


@dataclass
class Mover:
    """A rigid object that follows a trajectory: its parts' body-frame meshes."""

    names: list[str]
    parts: list[uav.Part]
    traj: Trajectory
    yaws: np.ndarray  # heading per frame (kept while hovering)
    fps: float

    def vertices(self, t: float) -> list[np.ndarray]:
        k = int(np.clip(round(t * self.fps), 0, len(self.yaws) - 1))
        roll, pitch, _ = self.traj.attitude(t, float(self.yaws[k]))
        rot = rotation_xyz(roll, pitch, float(self.yaws[k]))
        pos = self.traj.position(t)
        return [p.vertices @ rot.T + pos for p in self.parts]


def _headings(traj: Trajectory, times: np.ndarray) -> np.ndarray:
    yaws, last = [], 0.0
    for t in times:
        last = traj.attitude(float(t), last)[2]
        yaws.append(last)
    return np.array(yaws)


def _event(events: list[Event], kind: str) -> Event | None:
    return next((e for e in events if e.type == kind), None)


class ScenePlan:
    """Everything one sequence samples, as plain data (numpy, trimesh-free shapes, no Mitsuba):
    camera, atmosphere and sky spectra, background shapes, UAV parts and path, camera pointing,
    per-frame exposure, sun and sub-frame schedules, occluders and distractors. Times t are
    seconds from frame 0; world frame z up, metres."""

    def __init__(
        self,
        plan: SequencePlan,
        spec: DatasetSpec,
        bg_spec,
        quality: RenderQuality | None = None,
    ) -> None:
        self.plan, self.spec = plan, spec
        cs = spec.camera
        self.fps = cs.fps
        self.n_frames = plan.frames
        seed = plan.seed

        def rng(k: int) -> np.random.Generator:
            return np.random.default_rng([seed, k])

        r_layout, r_uav, r_traj, r_event, r_atm = (rng(k) for k in range(1, 6))
        focal = plan.focal_length_mm or float(r_uav.uniform(*cs.focal_length_mm))
        self.cam = SpectralCamera(
            CameraConfig(
                width=cs.width,
                height=cs.height,
                focal_length_mm=focal,
                f_number=cs.f_number,
                exposure_s=cs.exposure_s,
            )
        )
        cfg = self.cam.config
        self.hfov = math.radians(self.cam.fov_x_deg)
        self.vfov = 2.0 * math.atan(cfg.height * self.cam.cell_pitch_m / (2 * focal * 1e-3))
        cam_h = float(r_layout.uniform(*bg_spec.camera_height_m))
        self.atmosphere = AtmosphereConfig(
            sun_zenith_deg=float(r_atm.uniform(*bg_spec.sun_zenith_deg)),
            sun_azimuth_deg=float(r_atm.uniform(*bg_spec.sun_azimuth_deg)),
            aerosol_turbidity_500nm=float(r_atm.uniform(0.05, 0.3)),
            precipitable_water_cm=float(r_atm.uniform(0.5, 3.0)),
            day_of_year=int(r_atm.integers(100, 260)),
        )
        self.sky = clear_sky(self.atmosphere)
        self.bg = backgrounds.build(bg_spec, r_layout, self.vfov, cam_h)

        # --- the UAV and its path -------------------------------------------------------------
        choice = spec.uav
        utype = plan.uav_type or str(r_uav.choice(choice.types))
        span_range = choice.fixed_wing_span_m if utype == "fixed_wing" else choice.multirotor_span_m
        self.uav_spec = uav.UAVSpec(
            type=utype,
            span_m=float(r_uav.uniform(*span_range)),
            body_material=str(r_uav.choice(choice.body_materials)),
        )
        parts = uav.build(self.uav_spec, r_uav)
        size = float(np.max(uav.extent(parts)[:2]))
        ifov = self.cam.ifov_rad
        lo = max(self.bg.range_m[0], size / (cs.target_px[1] * ifov))
        hi = min(self.bg.range_m[1], size / (cs.target_px[0] * ifov))
        if lo > hi:  # the background band and the size band do not meet: honour the background
            lo, hi = self.bg.range_m[0], max(self.bg.range_m[1], self.bg.range_m[0] * 1.2)
        self.range_band = (lo, hi)
        ev = plan.events
        times = np.arange(self.n_frames) / self.fps
        duration = float(times[-1])
        if plan.waypoints is not None:
            wps = [Waypoint(*w) for w in sorted(plan.waypoints)]
        else:
            lv = _event(ev, "leave_view")
            wps = plan_waypoints(
                r_traj,
                duration,
                (lo, hi),
                hover=_event(ev, "hover") is not None and utype != "fixed_wing",
                dash=_event(ev, "dash") is not None,
                approach=_event(ev, "approach") is not None,
                leave_view=(lv.start / self.fps, lv.end / self.fps) if lv else None,
                el_span=self.bg.el_span,
                hfov=self.hfov,
                vfov=self.vfov,
            )
        self.waypoints = wps
        pts = waypoints_to_world(
            wps, self.bg.cam_pos, self.bg.yaw0, self.bg.pitch0, self.hfov, self.vfov
        )
        traj = Trajectory.through(wps, pts)  # per-segment caps: dashes fly faster
        names = [f"uav_{p.name}" for p in parts]
        self.target = Mover(names, parts, traj, _headings(traj, times), self.fps)

        # --- camera ---------------------------------------------------------------------------
        pans = []
        pan = _event(ev, "camera_pan")
        if pan is not None:
            pans.append(
                (
                    pan.start / self.fps,
                    pan.end / self.fps,
                    float(pan.params.get("yaw_fov", 0.3)) * self.hfov,
                    float(pan.params.get("pitch_fov", 0.0)) * self.vfov,
                )
            )
        self.pointing = CameraPointing(
            self.bg.cam_pos,
            self.bg.yaw0,
            self.bg.pitch0,
            pans,
            jitter_rad=0.3 * ifov if _event(ev, "camera_jitter") else 0.0,
            seed=seed,
            fps=self.fps,
            track_traj=traj if _event(ev, "camera_track") else None,
            focal_px=(cs.width / 2.0) / math.tan(self.hfov / 2.0),
        )

        # --- exposure, illumination, blur -----------------------------------------------------
        self.exposure_factor = np.ones(self.n_frames)
        step = _event(ev, "exposure_step")
        if step is not None:
            self.exposure_factor[step.start :] = float(
                step.params.get("factor", EXPOSURE_STEP_FACTOR)
            )
        self.sun_factor = np.ones(self.n_frames)
        ill = _event(ev, "illumination")
        if ill is not None:
            k = np.arange(ill.start, ill.end + 1)
            s = (k - ill.start) / max(ill.end - ill.start, 1)
            self.sun_factor[k] = (
                1.0 - (1.0 - float(ill.params.get("min_factor", 0.4))) * np.sin(np.pi * s) ** 2
            )
        self.subframes = np.ones(self.n_frames, dtype=int)
        self.blur_exposure = np.full(self.n_frames, cs.exposure_s)
        mb = _event(ev, "motion_blur")
        self.blur_window: tuple[int, int] | None = None
        if mb is not None:
            speed = np.array([np.linalg.norm(traj.velocity(t)) for t in times])
            centre = int(np.argmax(speed))
            half = max(2, self.n_frames // 8)
            a, b = max(0, centre - half), min(self.n_frames - 1, centre + half)
            self.blur_window = (a, b)
            self.subframes[a : b + 1] = int(mb.params.get("subframes", 4))
            self.blur_exposure[a : b + 1] = float(mb.params.get("exposure_s", 0.015))

        # --- occluders and distractors --------------------------------------------------------
        self.occluders: dict[str, Shape] = {}
        occ = _event(ev, "occlusion")
        if occ is not None:
            self.occluders = self._occluder(occ, r_event, size)
        self.distractors: list[Mover] = []
        dis = _event(ev, "distractor")
        if dis is not None:
            self._distractors(dis, r_event, wps, times)

        self.quality = quality or RenderQuality.preset(cs.quality)
        self.moving_names = names + [n for m in self.distractors for n in m.names]
        self.still_keys = self._still_poses(self.quality)
        self._faces = np.concatenate(
            [
                p.faces + off
                for p, off in zip(parts, np.cumsum([0] + [len(p.vertices) for p in parts[:-1]]))
            ]
        )

    # ------------------------------------------------------------------------------------------
    def _occluder(self, occ: Event, rng: np.random.Generator, size: float) -> dict[str, Shape]:
        """The occlusion event's occluder, placed on the line of sight at the window's middle."""
        t = 0.5 * (occ.start + occ.end) / self.fps
        cam = self.pointing.look_at(t)[0]
        p = self.target.traj.position(t)
        dist = float(np.linalg.norm(p - cam))
        u = (p - cam) / dist
        d_occ = max(dist * float(rng.uniform(0.25, 0.55)), 8.0)
        o = cam + d_occ * u
        full = occ.params.get("coverage", "full") == "full"
        half_w = 0.5 * size * d_occ / dist * (float(rng.uniform(1.6, 2.5)) if full else 0.45)
        kind = occ.params.get("kind", "pole")
        side = np.array([u[1], -u[0], 0.0]) / max(math.hypot(u[0], u[1]), 1e-9)
        if kind == "pole":
            m = trimesh.creation.cylinder(radius=half_w, height=o[2] + 6.0, sections=16)
            m.apply_translation([o[0], o[1], (o[2] + 6.0) / 2])
            return {"occluder": mesh_shape("occluder", [m], Material("concrete"))}
        if kind == "branch":
            length = float(rng.uniform(3.0, 6.0)) * max(half_w * 4, 0.3)
            m = trimesh.creation.cylinder(radius=half_w, height=length, sections=10)
            m.apply_transform(trimesh.geometry.align_vectors([0, 0, 1], side + [0, 0, 0.15]))
            m.apply_translation(o)
            # a cluster of foliage clumps near the branch tip
            clumps = []
            for _ in range(int(rng.integers(4, 8))):
                c = trimesh.creation.icosphere(
                    subdivisions=2, radius=half_w * float(rng.uniform(0.8, 1.6))
                )
                c.apply_translation(
                    o
                    + side * length * float(rng.uniform(0.25, 0.5))
                    + rng.normal(0.0, half_w * 1.2, 3)
                )
                clumps.append(c)
            return {
                "occluder": mesh_shape("occluder", [m], Material("bark")),
                "occluder_leaves": mesh_shape(
                    "occluder_leaves", clumps, Material("leaves"), smooth=True
                ),
            }
        # building edge: a wall whose vertical edge sits on the line of sight
        width = 30.0
        shift = 0.0 if full else half_w * 1.2
        centre = o + side * (width / 2 + shift) + u * 3.0
        m = trimesh.creation.box(extents=(width, 6.0, o[2] + 20.0))
        yaw = math.atan2(side[1], side[0])
        m.apply_transform(trimesh.transformations.rotation_matrix(yaw, [0, 0, 1]))
        m.apply_translation([centre[0], centre[1], (o[2] + 20.0) / 2])
        return {"occluder": mesh_shape("occluder", [m], Material("plaster"))}

    def _distractors(
        self, dis: Event, rng: np.random.Generator, wps: list[Waypoint], times: np.ndarray
    ) -> None:
        """A second UAV near the target's path, or a few birds crossing (self.distractors)."""
        movers = []
        if dis.params.get("kind", "uav") == "uav":
            spec2 = uav.UAVSpec(
                type=str(rng.choice(["quadcopter", "hexacopter"])),
                span_m=float(rng.uniform(*self.spec.uav.multirotor_span_m)),
                body_material=str(rng.choice(self.spec.uav.body_materials)),
            )
            daz = float(rng.choice([-1, 1]) * rng.uniform(0.08, 0.2))
            fr = float(rng.uniform(1.1, 1.5))
            w2 = [Waypoint(w.t, w.az_frac + daz, w.el_frac * 0.8, w.range_m * fr) for w in wps]
            movers.append(("dis_uav", uav.build(spec2, rng), w2))
        else:
            for b in range(int(rng.integers(2, 5))):
                span = float(rng.uniform(0.4, 0.9))
                body = trimesh.creation.icosphere(subdivisions=1, radius=1.0)
                body.apply_scale([span * 0.3, span * 0.1, span * 0.1])
                wing = trimesh.creation.box(extents=(span * 0.2, span, span * 0.02))
                bird = trimesh.util.concatenate([body, wing])
                part = uav.Part(
                    "bird", np.asarray(bird.vertices), np.asarray(bird.faces), "bird_feathers"
                )
                r = float(np.mean([w.range_m for w in wps]) * rng.uniform(0.8, 1.2))
                side = float(rng.choice([-1, 1]))
                el = float(rng.uniform(-0.3, 0.3))
                t_end = float(times[-1])
                w2 = [
                    Waypoint(0.0, -0.7 * side, el, r),
                    Waypoint(t_end / 2, 0.0, el + float(rng.uniform(-0.1, 0.1)), r),
                    Waypoint(t_end, 0.7 * side, el, r),
                ]
                movers.append((f"dis_bird{b}", [part], w2))
        for prefix, parts, w2 in movers:
            pts = waypoints_to_world(
                w2, self.bg.cam_pos, self.bg.yaw0, self.bg.pitch0, self.hfov, self.vfov
            )
            traj = Trajectory.through(w2, pts)
            names = [f"{prefix}_{p.name}" for p in parts]
            self.distractors.append(Mover(names, parts, traj, _headings(traj, times), self.fps))

    # ------------------------------------------------------------------------------------------
    def _still_poses(self, quality: RenderQuality) -> dict[int, tuple]:
        """{frame: pose key} for frames whose camera holds a pose that at least MIN_STILL
        frames share (their background is rendered once per pose: static_background), while
        the window their image shifts cover stays within MAX_WINDOW_AREA frames."""
        self._shift_windows: dict[tuple, ShiftWindow] = {}
        if not quality.static_background:
            return {}
        keys = {}
        for k in range(self.n_frames):
            ks = {pose_key(*self.pointing.look_at(t)) for t in self.subframe_times(k)}
            if len(ks) == 1:
                keys[k] = ks.pop()
        counts: dict[tuple, int] = {}
        for key in keys.values():
            counts[key] = counts.get(key, 0) + 1
        keys = {k: key for k, key in keys.items() if counts[key] >= MIN_STILL}
        cfg = self.cam.config
        self._shift_windows = {
            key: w
            for key, w in self._windows(keys).items()
            if w.area(cfg.width, cfg.height) <= MAX_WINDOW_AREA
        }
        return {k: key for k, key in keys.items() if key in self._shift_windows}

    def _windows(self, keys: dict[int, tuple]) -> dict[tuple, ShiftWindow]:
        cfg = self.cam.config
        shifts: dict[tuple, set[tuple[float, float]]] = {}
        for k, key in keys.items():
            shifts.setdefault(key, set()).update(
                self.pointing.image_shift(t) for t in self.subframe_times(k)
            )
        out = {}
        for key, ss in shifts.items():
            xs, ys = [dx for dx, _ in ss], [dy for _, dy in ss]
            whole = all(float(v).is_integer() for v in xs + ys)
            out[key] = ShiftWindow(
                min(0.0, *xs), min(0.0, *ys), max(cfg.width, cfg.width + max(xs)),
                max(cfg.height, cfg.height + max(ys)), 1.0 if whole else SHIFT_QUANTUM_PX,
            )  # fmt: skip
        return out

    def shift_windows(self) -> dict[tuple, ShiftWindow]:
        """{still pose key: window}: the band-grid pixel window that covers the frame at every
        image shift its frames take (every sub-frame), in the unshifted frame's pixel
        coordinates (x0 <= 0, x1 >= width), and the grid the shifts lie on: what its clean
        background must cover (computed with still_keys)."""
        return dict(self._shift_windows)

    def pose_exposure(self) -> dict[tuple, tuple[float, float]]:
        """{still pose key: (signal gain, sun scale)}, each the largest over the pose's frames
        (signal_gain, sun_factor): the brightest frame a clean background serves, where its
        noise against the sensor's is largest (the clean-background count measures there)."""
        out: dict[tuple, tuple[float, float]] = {}
        for k, key in self.still_keys.items():
            g, s = out.get(key, (0.0, 0.0))
            out[key] = (max(g, self.signal_gain(k)), max(s, float(self.sun_factor[k])))
        return out

    def frame_time(self, k: int) -> float:
        return k / self.fps

    def subframe_times(self, k: int) -> list[float]:
        n = int(self.subframes[k])
        t_exp = float(self.blur_exposure[k])
        t_mid = self.frame_time(k)
        return [t_mid + ((j + 0.5) / n - 0.5) * t_exp for j in range(n)]

    def signal_gain(self, k: int) -> float:
        """Electrons relative to the configured exposure: exposure steps change it; the blur
        exposure does not (its ND filter compensates)."""
        return float(self.exposure_factor[k])

    def target_mesh(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        return np.concatenate(self.target.vertices(t)), self._faces

    def projector(self, t: float) -> PinholeProjector:
        origin, target, up = self.pointing.look_at(t)
        cfg = self.cam.config
        return PinholeProjector(
            origin, target, up, self.cam.fov_x_deg, cfg.width, cfg.height,
            self.pointing.image_shift(t),
        )  # fmt: skip

    def event_flags(self, k: int, target_box, distractor_boxes) -> dict[str, bool]:
        """IV, CM and BC for frame k by the rules in hsuav.generator.frame_truth."""
        iv = self.sun_factor[k] < 0.9 or any(
            0 <= k - s < 10 for s in np.flatnonzero(np.diff(self.exposure_factor)) + 1
        )
        cm = self.pointing.moving(self.frame_time(k), 1.0 / self.fps, 0.5)
        bc = False
        if target_box is not None:
            reach = 3.0 * max(target_box.w, target_box.h, 1.0)
            for b in distractor_boxes:
                if b is not None and math.hypot(b.cx - target_box.cx, b.cy - target_box.cy) < reach:
                    bc = True
        return {"IV": bool(iv), "CM": bool(cm), "BC": bool(bc)}

    def describe(self) -> dict:
        """The resolved choices, for meta.json."""
        return {
            "plan": self.plan.model_dump(),
            "camera": {
                "focal_length_mm": self.cam.config.focal_length_mm,
                "fov_x_deg": self.cam.fov_x_deg,
                "position_m": self.bg.cam_pos.tolist(),
                "yaw0_rad": self.bg.yaw0,
                "pitch0_rad": self.bg.pitch0,
                "fps": self.fps,
                # pans and jitter: the sensor's shift per frame (band-grid px, +x right, +y
                # down; a point at (u, v) unshifted is recorded at (u - dx, v - dy))
                "image_shift_px": [
                    list(self.pointing.image_shift(self.frame_time(k)))
                    for k in range(self.n_frames)
                ],
            },
            "atmosphere": self.atmosphere.model_dump(),
            "uav": self.uav_spec.model_dump() | uav.describe(self.target.parts),
            "range_band_m": list(self.range_band),
            "waypoints": [[w.t, w.az_frac, w.el_frac, w.range_m] for w in self.waypoints],
            "motion_blur_window": list(self.blur_window) if self.blur_window else None,
            "materials": {p.name: lib.source(p.material) for p in self.target.parts},
            **self._reflections(),
        }

    def _reflections(self) -> dict:
        """Glass: per frame, the pixels of the UAV's reflection on the panes and those the
        geometry allows (hsuav.generator.plan_visibility.reflection); nothing elsewhere."""
        from hsuav.generator.plan_visibility import reflection

        if "panes" not in self.bg.info:
            return {}
        found = [reflection(self, k) for k in range(self.n_frames)]
        return {
            "reflection_px": [r.pixels for r in found],
            "reflection_allowed_px": [r.allowed for r in found],
        }
