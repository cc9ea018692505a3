"""Scene shapes and materials as plain data: what the renderer-free plan holds.

A shape is either a triangle mesh (:class:`MeshShape`, world-frame vertices in metres, z up) or
a Mitsuba-style `rectangle` (:class:`RectShape`: the square [-1, 1]^2 at z = 0 moved by a chain
of transform steps, so it keeps its UV coordinates for texture maps). A :class:`Material` names
a library material (scenes/materials), optionally mixed with a second by a weight map.
Everything here is numpy and picklable; hsuav.generator.plan_mitsuba translates it to Mitsuba
(the only module that does), so plans can be built and tested without Mitsuba.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import trimesh


@dataclass(frozen=True)
class Material:
    """A library material (`name`); with `mix_with`, the Lambertian mixture of `name` (weight
    0) and `mix_with` (weight 1) by the (H, W) map `weight` on the shape's UVs, tiled `repeat`
    times. `coating` is the coating reflectance of ``reflective_glazing`` and `base` the
    library material of its diffuse base (the room, blind or curtain seen through the glass)."""

    name: str
    coating: float = 0.3
    base: str = "interior_dark"
    mix_with: str | None = None
    weight: np.ndarray | None = field(default=None, compare=False)
    repeat: tuple[float, float] = (1.0, 1.0)

    @classmethod
    def mix(
        cls, a: str, b: str, weight: np.ndarray, repeat: tuple[float, float] = (1.0, 1.0)
    ) -> Material:
        return cls(a, mix_with=b, weight=np.asarray(weight), repeat=repeat)


@dataclass
class MeshShape:
    """A triangle mesh: (N, 3) vertices, (F, 3) faces, optional (N, 3) vertex normals (smooth
    shading of round things) and (N, 2) UVs."""

    name: str
    vertices: np.ndarray
    faces: np.ndarray
    material: Material
    normals: np.ndarray | None = None

    def triangles(self) -> np.ndarray:
        """(F, 3, 3) world-frame triangle corners."""
        return np.asarray(self.vertices, float)[np.asarray(self.faces, np.int64)]


@dataclass
class RectShape:
    """Mitsuba's `rectangle` moved by `steps`, applied as Mitsuba composes them
    (``T().translate(a).rotate(axis, deg).scale(s)`` = T R S: the last step acts first).
    Each step is (name, args) of mi.ScalarTransform4f: translate [x, y, z], rotate
    ([axis], degrees), scale (s or [sx, sy, sz])."""

    name: str
    steps: tuple[tuple[str, tuple], ...]
    material: Material

    def matrix(self) -> np.ndarray:
        m = np.eye(4)
        for op, args in self.steps:
            m = m @ _step_matrix(op, args)
        return m

    def triangles(self) -> np.ndarray:
        corners = np.array([[-1, -1, 0, 1], [1, -1, 0, 1], [1, 1, 0, 1], [-1, 1, 0, 1]], float)
        p = (corners @ self.matrix().T)[:, :3]
        return np.stack([p[[0, 1, 2]], p[[0, 2, 3]]])


Shape = MeshShape | RectShape


def _step_matrix(op: str, args: tuple) -> np.ndarray:
    m = np.eye(4)
    if op == "translate":
        m[:3, 3] = args[0]
    elif op == "scale":
        m[:3, :3] = np.diag(np.broadcast_to(np.asarray(args[0], float), 3))
    elif op == "rotate":
        axis = np.asarray(args[0], float) / np.linalg.norm(args[0])
        m[:3, :3] = trimesh.transformations.rotation_matrix(math.radians(args[1]), axis)[:3, :3]
    else:
        raise ValueError(f"unknown transform step '{op}'")
    return m


def facing_rect(
    name: str, cx: float, y: float, cz: float, w: float, h: float, material
) -> RectShape:
    """A w x h rectangle centred at (cx, y, cz) whose normal faces -y (the camera)."""
    steps = (("translate", ([cx, y, cz],)), ("rotate", ([1, 0, 0], 90.0)),
             ("scale", ([w / 2.0, h / 2.0, 1.0],)))  # fmt: skip
    return RectShape(name, steps, material)


def mesh_shape(
    name: str, meshes: list[trimesh.Trimesh], material: Material, smooth: bool = False
) -> MeshShape:
    """One mesh from several trimeshes; `smooth` keeps vertex normals (for round things:
    crowns, clouds, leaf clumps; never for boxes, whose corners share vertices)."""
    m = trimesh.util.concatenate(meshes)
    return MeshShape(
        name,
        np.asarray(m.vertices),
        np.asarray(m.faces),
        material,
        normals=np.asarray(m.vertex_normals) if smooth else None,
    )
