"""UAV trajectories that respect speed and acceleration caps, and camera pointing over a sequence.

Time t is in seconds from the start of the sequence (frame k is exposed around k / fps).
Positions are world metres (z up). Camera angles: yaw is the azimuth of the boresight measured
from +y toward +x (north toward east), pitch its elevation above the horizon, radians.

Waypoints are drawn in the camera's angular frame (azimuth / elevation offsets from the
boresight, as fractions of the field of view, and a range), so a planned path stays in (or
deliberately leaves) the view. Repeated waypoints make hovers, short gaps make dashes.

A path is flown in two steps (:class:`Trajectory`):
  1. the reference: a shape-preserving monotone cubic (PCHIP, Fritsch & Carlson, SIAM J. Numer.
     Anal. 17:238-246, 1980) through the waypoints, per world axis: no overshoot beyond a
     waypoint, and a repeated waypoint is a true stop (a cubic spline swings past both);
  2. the flight: a point mass that follows the reference (feed-forward of its acceleration plus a
     critically damped correction) with its speed and acceleration clipped to the caps at every
     step of :data:`STEP_S`. Where the reference asks for more than the caps allow, the UAV lags
     and catches up; where it does not, the flight is the reference. Between steps the
     acceleration is constant and the position the exact integral, so the caps hold at every
     instant, range changes included (the cap is on the 3-D velocity).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from scipy.interpolate import PchipInterpolator

from hsuav.generator.projection import look_at_axes


def direction(yaw: float, pitch: float) -> np.ndarray:
    """Unit vector of a boresight with the given yaw (from +y toward +x) and pitch."""
    return np.array(
        [math.sin(yaw) * math.cos(pitch), math.cos(yaw) * math.cos(pitch), math.sin(pitch)]
    )


def angles_of(vec: np.ndarray) -> tuple[float, float]:
    """(yaw, pitch) of a direction vector."""
    x, y, z = vec
    return math.atan2(x, y), math.atan2(z, math.hypot(x, y))


MAX_SPEED_MPS = 12.0
"""Cruise speed cap of every UAV path (small multirotors cruise at 5-15 m/s)."""
MAX_ACCEL_MPS2 = 6.0
"""Acceleration cap at cruise: a multirotor accelerates horizontally at g tan(tilt), and small
consumer multirotors limit the tilt to about 25-35 degrees (4.6-6.9 m/s^2); 6 m/s^2 is a
31-degree tilt."""
DASH_FACTOR = 4.0
"""A dash segment's speed and acceleration caps, times the cruise caps (a racing dash: 48 m/s,
2.4 g). After the dash the UAV brakes back to cruise at the dash's acceleration cap."""
STEP_S = 0.005
"""Integration step of the capped flight, seconds (200 Hz; 8 steps per 25 fps frame)."""
FOLLOW_RATE = 6.0
"""Natural angular frequency (rad/s) of the flight's correction toward the reference: a
critically damped pull with a time constant of 1/6 s."""


@dataclass
class Waypoint:
    t: float  # s
    az_frac: float  # azimuth offset / horizontal FOV (0 = centre, +-0.5 = frame edge)
    el_frac: float  # elevation offset / vertical FOV
    range_m: float
    speed_factor: float = 1.0  # caps of the segment that starts here, times the cruise caps


def _per_segment(value, n_seg: int, name: str) -> np.ndarray:
    v = np.broadcast_to(np.asarray(value, float), (n_seg,)).astype(float)
    if np.any(~np.isfinite(v)) or np.any(v <= 0):
        raise ValueError(f"trajectory {name} must be positive and finite")
    return v


def _step_velocity(v: np.ndarray, v_want: np.ndarray, v_cap: float, dv_cap: float) -> np.ndarray:
    """The velocity nearest `v_want` that is at most `v_cap` long and within `dv_cap` of `v`.

    `v` itself may exceed `v_cap` by up to `dv_cap` (a falling cap): then the answer exists."""
    step = v_want - v
    n = math.sqrt(float(step @ step))
    if n > dv_cap:
        step *= dv_cap / n
    out = v + step
    speed = math.sqrt(float(out @ out))
    if speed > v_cap:
        out *= v_cap / speed
    d = out - v
    if float(d @ d) > (dv_cap * (1 + 1e-9)) ** 2:  # only when |v| > v_cap: brake straight
        out = v * (v_cap / math.sqrt(float(v @ v)))
    return out


class Trajectory:
    """A capped flight along a monotone cubic through world-space points at given times.

    max_speed_mps / max_accel_mps2: the caps, one value or one per segment (between consecutive
    points). :meth:`through` takes them from waypoints' speed factors. Outside [t0, t1] the
    motion is that of the nearest end (t is clipped), as sub-frames of motion blur ask."""

    def __init__(
        self,
        times: np.ndarray,
        points: np.ndarray,
        max_speed_mps: float | np.ndarray = MAX_SPEED_MPS,
        max_accel_mps2: float | np.ndarray = MAX_ACCEL_MPS2,
    ) -> None:
        times = np.asarray(times, float)
        points = np.asarray(points, float)
        if len(times) < 2 or np.any(np.diff(times) <= 0):
            raise ValueError("trajectory needs >= 2 waypoints at increasing times")
        self.times, self.points = times, points
        n_seg = len(times) - 1
        self.max_speed = _per_segment(max_speed_mps, n_seg, "speed caps")
        self.max_accel = _per_segment(max_accel_mps2, n_seg, "acceleration caps")
        self.reference = PchipInterpolator(times, points, axis=0)
        self._fly()

    @classmethod
    def through(cls, waypoints: list[Waypoint], points: np.ndarray) -> Trajectory:
        """The flight through waypoints (their world points given), capped per segment by each
        waypoint's speed factor times the cruise caps."""
        f = np.array([w.speed_factor for w in waypoints[:-1]], float)
        return cls(
            np.array([w.t for w in waypoints]), points, MAX_SPEED_MPS * f, MAX_ACCEL_MPS2 * f
        )

    def _fly(self) -> None:
        t0, t1 = float(self.times[0]), float(self.times[-1])
        n = max(1, math.ceil((t1 - t0) / STEP_S))
        self._dt = dt = (t1 - t0) / n
        self._t = t0 + dt * np.arange(n + 1)
        ref_p = self.reference(self._t)
        ref_v = self.reference.derivative(1)(self._t)
        ref_a = self.reference.derivative(2)(self._t)
        seg = np.clip(
            np.searchsorted(self.times, self._t, side="right") - 1, 0, len(self.times) - 2
        )
        v_caps, a_caps = self.max_speed[seg], self.max_accel[seg]
        w = FOLLOW_RATE
        p = np.empty_like(ref_p)
        v = np.empty_like(ref_p)
        p[0] = ref_p[0]
        v[0] = _step_velocity(np.zeros(3), ref_v[0], float(v_caps[0]), math.inf)
        a_in_use = float(a_caps[0])
        for k in range(n):
            v_cap, a_cap = float(v_caps[k + 1]), float(a_caps[k])
            speed = math.sqrt(float(v[k] @ v[k]))
            if speed > v_cap:
                # faster than this segment allows (after a dash): brake back to its cap at the
                # acceleration cap that allowed the speed
                a_cap = max(a_cap, a_in_use)
                v_cap = max(v_cap, speed - a_cap * dt)
            a_in_use = a_cap
            a_want = ref_a[k] + 2 * w * (ref_v[k] - v[k]) + w * w * (ref_p[k] - p[k])
            v[k + 1] = _step_velocity(v[k], v[k] + a_want * dt, v_cap, a_cap * dt)
            p[k + 1] = p[k] + 0.5 * dt * (v[k] + v[k + 1])
        self._p, self._v = p, v
        self._a = np.diff(v, axis=0) / dt  # constant over each step

    def _locate(self, t: float) -> tuple[int, float]:
        t = float(np.clip(t, self.times[0], self.times[-1]))
        k = int(min(max((t - self._t[0]) // self._dt, 0), len(self._a) - 1))
        return k, t - float(self._t[k])

    def position(self, t: float) -> np.ndarray:
        k, s = self._locate(t)
        return self._p[k] + self._v[k] * s + 0.5 * self._a[k] * s * s

    def velocity(self, t: float) -> np.ndarray:
        k, s = self._locate(t)
        return self._v[k] + self._a[k] * s

    def acceleration(self, t: float) -> np.ndarray:
        return self._a[self._locate(t)[0]].copy()

    def max_speed_at(self, t: float) -> float:
        """The speed cap of the segment flown at time t, m/s."""
        k = int(np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, len(self.times) - 2))
        return float(self.max_speed[k])

    def attitude(self, t: float, last_yaw: float = 0.0) -> tuple[float, float, float]:
        """(roll, pitch, yaw) of a multirotor: heading along the horizontal velocity (kept when
        hovering), body tilted into the horizontal acceleration (small-angle, tilt = a / g)."""
        v = self.velocity(t)
        yaw = math.atan2(v[1], v[0]) if math.hypot(v[0], v[1]) > 0.3 else last_yaw
        a = self.acceleration(t)
        c, s = math.cos(yaw), math.sin(yaw)
        fwd, left = a[0] * c + a[1] * s, -a[0] * s + a[1] * c
        g = 9.81
        return (math.atan(-left / g) * 0.5, math.atan(fwd / g) * 0.5, yaw)


def waypoints_to_world(
    wps: list[Waypoint], cam_pos: np.ndarray, yaw0: float, pitch0: float, hfov: float, vfov: float
) -> np.ndarray:
    """World positions of camera-relative waypoints (for a camera at yaw0, pitch0)."""
    pts = []
    for w in wps:
        d = direction(yaw0 + w.az_frac * hfov, pitch0 + w.el_frac * vfov)
        pts.append(cam_pos + w.range_m * d)
    return np.array(pts)


def plan_waypoints(
    rng: np.random.Generator,
    duration_s: float,
    range_m: tuple[float, float],
    *,
    hover: bool = False,
    dash: bool = False,
    approach: bool = False,
    leave_view: tuple[float, float] | None = None,
    el_span: float = 0.3,
    az_span: float = 0.32,
    hfov: float | None = None,
    vfov: float | None = None,
    max_speed_mps: float = MAX_SPEED_MPS,
) -> list[Waypoint]:
    """Random waypoints for one sequence.

    A waypoint every ~2 s (2-6 in all). With the fields of view given (radians), each segment's
    3-D displacement (angular offsets at the segment's mean range and the range change
    together) is capped at max_speed_mps x its duration, so short sequences do not race; the
    flight (:class:`Trajectory`) then holds the caps at every instant.
    hover: two consecutive equal waypoints (the UAV stops); dash: one segment crossed in a fifth
    of the time, with DASH_FACTOR x the cruise caps (its waypoint's speed_factor); approach: the
    range moves toward the other end of `range_m` (scale change), otherwise it stays within
    +-12 % of a base range; leave_view=(t0, t1): between t0 and t1 s the path leaves the frame
    (azimuth offset 0.85 FOV) and comes back.
    """
    n = int(np.clip(2 + int(duration_s / 2.0) + rng.integers(0, 2), 2, 6))
    if hover:
        n = max(n, 3)
    gaps = rng.uniform(0.7, 1.3, n - 1)
    fast = np.ones(n - 1)
    if dash:
        k = int(rng.integers(0, n - 1))
        gaps[k] *= 0.2
        fast[k] = DASH_FACTOR
    times = np.concatenate([[0.0], np.cumsum(gaps)])
    times *= duration_s / times[-1]
    dt = np.diff(times)
    r0, r1 = range_m
    reach = max_speed_mps * dt * fast  # metres each segment may cover
    if approach:
        start, goal = (r1, r0) if rng.random() < 0.5 else (r0, r1)
        ranges = [start]
        for d in reach:
            ranges.append(ranges[-1] + float(np.clip(goal - ranges[-1], -d, d)))
        ranges = np.array(ranges)
    else:
        # without an approach the range stays within +-12 % of a base range (area within
        # ~1.3x: no scale-variation flag from wandering alone)
        base = rng.uniform(r0, r1)
        ranges = np.clip(base * rng.uniform(0.88, 1.12, n), r0, r1)
    az = [float(rng.uniform(-az_span, az_span))]
    el = [float(rng.uniform(-el_span, el_span))]
    for k in range(n - 1):
        # angular step allowed by the speed limit, as a fraction of the field of view
        sa = reach[k] / ranges[k + 1] / hfov if hfov else 2 * az_span
        se = reach[k] / ranges[k + 1] / vfov if vfov else 2 * el_span
        az.append(
            float(np.clip(az[-1] + rng.uniform(-1, 1) * min(sa, 2 * az_span), -az_span, az_span))
        )
        el.append(
            float(np.clip(el[-1] + rng.uniform(-1, 1) * min(se, 2 * el_span), -el_span, el_span))
        )
    wps = [
        Waypoint(float(t), float(a), float(e), float(r), float(f))
        for t, a, e, r, f in zip(times, az, el, ranges, [*fast, 1.0])
    ]
    if hover:
        k = int(rng.integers(1, n - 1))
        wps[k + 1] = replace(wps[k], t=wps[k + 1].t, speed_factor=wps[k + 1].speed_factor)
    wps = _limit_steps(wps, reach, hfov, vfov)
    if leave_view is not None:
        t0, t1 = leave_view
        side = 1.0 if rng.random() < 0.5 else -1.0
        keep = [w for w in wps if w.t < t0 - 0.3 or w.t > t1 + 0.3]
        tm = 0.5 * (t0 + t1)
        out = Waypoint(tm, side * 0.85, float(rng.uniform(-0.2, 0.2)), float(np.mean(ranges)))
        edge0 = Waypoint(t0, side * 0.45, out.el_frac, out.range_m)
        edge1 = Waypoint(t1, side * 0.45, out.el_frac, out.range_m)
        wps = sorted(keep + [edge0, out, edge1], key=lambda w: w.t)
    return wps


def _limit_steps(
    wps: list[Waypoint], reach: np.ndarray, hfov: float | None, vfov: float | None
) -> list[Waypoint]:
    """Shorten each segment (toward its start) whose 3-D displacement exceeds `reach` metres:
    the angular offsets count at the segment's mean range (small angles), with the range change."""
    out = [wps[0]]
    for w, d_max in zip(wps[1:], reach):
        prev = out[-1]
        d_az, d_el, d_r = (
            w.az_frac - prev.az_frac,
            w.el_frac - prev.el_frac,
            w.range_m - prev.range_m,
        )
        r_mean = 0.5 * (w.range_m + prev.range_m)
        dist = math.sqrt(
            (d_az * (hfov or 0.0) * r_mean) ** 2 + (d_el * (vfov or 0.0) * r_mean) ** 2 + d_r**2
        )
        f = min(1.0, d_max / dist) if dist > 0 else 1.0
        out.append(
            replace(
                w,
                az_frac=prev.az_frac + f * d_az,
                el_frac=prev.el_frac + f * d_el,
                range_m=prev.range_m + f * d_r,
            )
        )
    return out


SHIFT_QUANTUM_PX = 0.5
"""Step of the image shift that models pans and tripod shake, band-grid pixels. A shift that is
a multiple of it lands on the clean background's super-resolved grid exactly
(hsuav.generator.static_background), so pan and jitter frames take the control variate."""


class CameraPointing:
    """Where the camera looks over time: the base pose and an image shift for tracking, pans
    and tripod jitter.

    pans: list of (t0, t1, d_yaw, d_pitch): smooth (cosine-eased) turns by the given radians.
    jitter_rad: rms per-frame shake (white, seeded). track: the view follows `track_traj` with
    a first-order lag of `track_lag_s`, the operator keeping the target near the centre.

    Tracking, pans and jitter are modelled as a shift of the sensor in the image plane (a
    principal-point offset, quantised to SHIFT_QUANTUM_PX), not as a rotation: the window
    centre moves to the pixel where the turned boresight would land on the unturned image plane.
    For a turn by theta a rotation moves a point at field angle phi by f (tan(phi + theta) -
    tan(phi)) against the shift's f tan(theta): for tripod shake (0.3 px) that differs by
    0.002 px at the frame's edge, for the planner's largest pan (0.5 of an 8.6-degree field at
    75 mm, 409 px) by up to 2.3 px at the far edge (1.1 % of its 205-px sweep); tracking turns
    as far as the target's path, which waypoints draw within about +-0.5 of the field (0.85 when
    it leaves the view). In exchange every frame of a sequence sees one radiance field on one
    image plane, so its background is rendered once, clean (hsuav.generator.static_background).

    `focal_px`: the band grid's focal length in pixels (PinholeProjector.f). Shifts are in
    band-grid pixels, +x right, +y down; a world point that projects to (u, v) without the
    shift projects to (u - dx, v - dy) with it.
    """

    def __init__(
        self,
        cam_pos: np.ndarray,
        yaw0: float,
        pitch0: float,
        pans: list[tuple[float, float, float, float]] | None = None,
        jitter_rad: float = 0.0,
        seed: int = 0,
        fps: float = 25.0,
        track_traj: Trajectory | None = None,
        track_lag_s: float = 0.4,
        *,
        focal_px: float,
    ) -> None:
        self.cam_pos = np.asarray(cam_pos, float)
        self.yaw0, self.pitch0 = yaw0, pitch0
        self.pans = pans or []
        self.jitter_rad = jitter_rad
        self.seed = seed
        self.fps = fps
        self.track_traj = track_traj
        self.track_lag_s = track_lag_s
        self.focal_px = float(focal_px)
        self._axes = look_at_axes(self.cam_pos, self.cam_pos + direction(yaw0, pitch0), (0, 0, 1))

    def _eased(self, t: float) -> tuple[float, float]:
        dy = dp = 0.0
        for t0, t1, a, b in self.pans:
            s = min(max((t - t0) / max(t1 - t0, 1e-6), 0.0), 1.0)
            e = 0.5 - 0.5 * math.cos(math.pi * s)
            dy, dp = dy + a * e, dp + b * e
        return dy, dp

    def turn(self, t: float) -> tuple[float, float]:
        """(d_yaw, d_pitch) of tracking, pans and jitter at t, radians, from the base pose
        (what image_shift turns into px). Tracking: the lagged line of sight to the target."""
        dy, dp = self._eased(t)
        if self.track_traj is not None:
            lagged = max(t - self.track_lag_s, 0.0)
            yaw, pitch = angles_of(self.track_traj.position(lagged) - self.cam_pos)
            dy, dp = dy + yaw - self.yaw0, dp + pitch - self.pitch0
        if self.jitter_rad > 0:
            k = int(round(t * self.fps))
            j = np.random.default_rng([self.seed, k, 0x71]).standard_normal(2) * self.jitter_rad
            dy, dp = dy + j[0], dp + j[1]
        return dy, dp

    def image_shift(self, t: float) -> tuple[float, float]:
        """(dx, dy) band-grid pixels: where the turned boresight lands on the image plane of the
        unturned one, relative to the centre (projection.look_at_axes, as PinholeProjector),
        rounded to SHIFT_QUANTUM_PX."""
        dy, dp = self.turn(t)
        if dy == 0.0 and dp == 0.0:
            return 0.0, 0.0
        x, y, z = self._axes @ direction(self.yaw0 + dy, self.pitch0 + dp)
        q = SHIFT_QUANTUM_PX
        u, v = -self.focal_px * float(x / z), -self.focal_px * float(y / z)
        return round(u / q) * q + 0.0, round(v / q) * q + 0.0

    def moving(self, t: float, dt: float, threshold_px: float) -> bool:
        """True when the view moved by more than `threshold_px` band-grid pixels between t - dt
        and t (the pose is fixed: the image shift's change)."""
        (x0, y0), (x1, y1) = self.image_shift(max(t - dt, 0.0)), self.image_shift(t)
        return math.hypot(x1 - x0, y1 - y0) > threshold_px

    def look_at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(origin, target, up) of the sensor's optical axis: the base pose at every t (tracking,
        pans and jitter are its image_shift)."""
        return (
            self.cam_pos,
            self.cam_pos + direction(self.yaw0, self.pitch0),
            np.array([0.0, 0.0, 1.0]),
        )
