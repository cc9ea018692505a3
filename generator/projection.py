"""Pinhole projection matching Mitsuba's `perspective` sensor, for amodal ground truth.

Mitsuba's look_at builds camera axes left = normalize(up x dir), up' = dir x left, forward = dir;
image x grows opposite to `left` (to the right), image y opposite to up' (downwards). With the
horizontal field of view fov_x over W pixels, f = (W / 2) / tan(fov_x / 2) and a point at
camera coordinates (xc, yc, zc) lands at u = W/2 - f xc / zc, v = H/2 - f yc / zc, in continuous
0-based pixel coordinates (hsuav.boxes). A sensor shift (dx, dy) pixels (Mitsuba's
principal_point_offset = (dx / W, dy / H); hsuav.generator.trajectory.CameraPointing.image_shift)
moves the window over the image plane: u - dx, v - dy. Checked against rendered masks in tests.
"""

from __future__ import annotations

import math

import numpy as np

from hsuav.boxes import Box


def look_at_axes(origin, target, up) -> np.ndarray:
    """(3, 3) rows: Mitsuba look_at's camera x (left), y (up') and z (forward) in world axes."""
    o, t, u = (np.asarray(v, dtype=np.float64) for v in (origin, target, up))
    d = t - o
    d /= np.linalg.norm(d)
    left = np.cross(u, d)
    left /= np.linalg.norm(left)
    return np.stack([left, np.cross(d, left), d])


class PinholeProjector:
    def __init__(
        self,
        origin,
        target,
        up,
        fov_x_deg: float,
        width: int,
        height: int,
        shift: tuple[float, float] = (0.0, 0.0),
    ) -> None:
        self.axes = look_at_axes(origin, target, up)  # rows: camera x, y, z in world
        self.origin = np.asarray(origin, dtype=np.float64)
        self.width, self.height = width, height
        self.f = (width / 2.0) / math.tan(math.radians(fov_x_deg) / 2.0)
        self.shift = (float(shift[0]), float(shift[1]))

    def camera_coords(self, points: np.ndarray) -> np.ndarray:
        return (np.asarray(points, dtype=np.float64) - self.origin) @ self.axes.T

    def project(self, points: np.ndarray) -> np.ndarray:
        """(N, 3) world points -> (N, 2) pixel (u, v); points behind the camera give NaN."""
        pc = self.camera_coords(points)
        z = np.where(pc[:, 2] > 1e-9, pc[:, 2], np.nan)
        return np.stack(
            [
                self.width / 2.0 - self.shift[0] - self.f * pc[:, 0] / z,
                self.height / 2.0 - self.shift[1] - self.f * pc[:, 1] / z,
            ],
            axis=1,
        )

    def pixel_rays(self, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        """(N, 3) unit world directions of the rays through the centres of pixels (xs, ys) (the
        inverse of project, the image shift included)."""
        xs, ys = np.asarray(xs, np.float64), np.asarray(ys, np.float64)
        cam = np.stack(
            [
                (self.width / 2.0 - self.shift[0] - (xs + 0.5)) / self.f,
                (self.height / 2.0 - self.shift[1] - (ys + 0.5)) / self.f,
                np.ones(len(xs)),
            ],
            axis=1,
        )
        dirs = cam @ self.axes
        return dirs / np.linalg.norm(dirs, axis=1, keepdims=True)

    def amodal_box(self, vertices: np.ndarray) -> Box | None:
        """Box of the projected vertices (may extend past the frame); None if behind the camera."""
        uv = self.project(vertices)
        if np.isnan(uv).any():
            return None
        return Box.from_corners(*uv.min(axis=0), *uv.max(axis=0))

    def silhouette_mask(
        self, vertices: np.ndarray, faces: np.ndarray
    ) -> tuple[np.ndarray, int, int]:
        """Pixels whose centre the projected mesh covers, on an unbounded image plane (the frame
        plus whatever part of the silhouette lies outside it). Returns (mask, x0, y0): the mask
        covers columns x0.. and rows y0.. of the image. Same centre-sampling rule as the
        renderer's mask pass, so visible / silhouette is a true visible fraction."""
        uv = self.project(vertices)
        if np.isnan(uv).any():
            return np.zeros((0, 0), bool), 0, 0
        x0, y0 = (int(v) for v in np.floor(uv.min(axis=0)))
        x1, y1 = (int(v) for v in np.ceil(uv.max(axis=0)))
        if (x1 - x0) * (y1 - y0) > 4e7:  # absurdly close to the camera: bound the raster
            raise ValueError("target silhouette too large to rasterise")
        # every face against the pixel centres of its own box, all faces at once: (face,
        # pixel) pairs laid out flat (np.repeat), the edge tests per pair, hits scattered
        tri = uv[np.asarray(faces, dtype=np.int64)]  # (F, 3, 2)
        # a face of zero projected area covers no centre (the edge tests below would pass every
        # pixel it touches): edge-on faces, and rotor-disc faces collapsed onto a point
        # (uav.drop_faces), which no mask ray meets either
        e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
        tri = tri[e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0] != 0.0]
        lo = np.maximum(np.floor(tri.min(axis=1) - 0.5).astype(np.int64), [x0, y0])
        hi = np.minimum(np.ceil(tri.max(axis=1) - 0.5).astype(np.int64), [x1 - 1, y1 - 1])
        size = np.maximum(hi - lo + 1, 0)  # (F, 2): columns, rows
        count = size[:, 0] * size[:, 1]
        face = np.repeat(np.arange(len(tri)), count)
        local = np.arange(len(face)) - np.repeat(np.cumsum(count) - count, count)
        ix = lo[face, 0] + local % np.maximum(size[face, 0], 1)
        iy = lo[face, 1] + local // np.maximum(size[face, 0], 1)
        px, py = ix + 0.5, iy + 0.5
        a, b, c = (tri[face, j] for j in range(3))
        d1 = (px - b[:, 0]) * (a[:, 1] - b[:, 1]) - (a[:, 0] - b[:, 0]) * (py - b[:, 1])
        d2 = (px - c[:, 0]) * (b[:, 1] - c[:, 1]) - (b[:, 0] - c[:, 0]) * (py - c[:, 1])
        d3 = (px - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (py - a[:, 1])
        neg = (d1 < 0) | (d2 < 0) | (d3 < 0)
        pos = (d1 > 0) | (d2 > 0) | (d3 > 0)
        inside = ~(neg & pos)
        mask = np.zeros((y1 - y0, x1 - x0), dtype=bool)
        mask[iy[inside] - y0, ix[inside] - x0] = True
        return mask, x0, y0

    def silhouette_pixels(self, vertices: np.ndarray, faces: np.ndarray) -> int:
        return int(self.silhouette_mask(vertices, faces)[0].sum())
