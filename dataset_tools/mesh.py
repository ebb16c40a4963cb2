"""Labeled triangle meshes: the one in-memory mesh type of the toolkit.

A `LabeledMesh` is what the add-on gathers from a Blender object and what the toolkit builds,
writes and voxelizes: vertices, triangles and one class id per triangle.
"""

from dataclasses import dataclass

import numpy as np

from .errors import InputError
from .geometry import transform_points


@dataclass
class LabeledMesh:
    """vertices : (n, 3) float64, faces : (m, 3) int64 (counter-clockwise seen from the front),
    labels : (m,) int32 class ids (0 = unlabeled)."""

    vertices: np.ndarray
    faces: np.ndarray
    labels: np.ndarray

    def __post_init__(self):
        self.vertices = np.asarray(self.vertices, dtype=np.float64).reshape(-1, 3)
        self.faces = np.asarray(self.faces, dtype=np.int64).reshape(-1, 3)
        self.labels = np.asarray(self.labels, dtype=np.int32).reshape(-1)
        if len(self.labels) != len(self.faces):
            raise InputError(f"{len(self.faces)} faces but {len(self.labels)} labels")

    @property
    def triangles(self) -> np.ndarray:
        """(m, 3, 3) float64 corner positions."""
        return self.vertices[self.faces]

    def transformed(self, matrix: np.ndarray) -> "LabeledMesh":
        """A copy with vertices moved by a 4x4 rigid transform."""
        return LabeledMesh(transform_points(self.vertices, matrix), self.faces, self.labels)


def concatenate(meshes) -> LabeledMesh:
    """One mesh holding all of `meshes` (faces re-indexed)."""
    meshes = list(meshes)
    if not meshes:
        return LabeledMesh(np.zeros((0, 3)), np.zeros((0, 3), int), np.zeros(0, int))
    offsets = np.cumsum([0] + [len(m.vertices) for m in meshes[:-1]])
    return LabeledMesh(
        np.concatenate([m.vertices for m in meshes]),
        np.concatenate([m.faces + o for m, o in zip(meshes, offsets)]),
        np.concatenate([m.labels for m in meshes]),
    )


def quad(corners, label: int) -> LabeledMesh:
    """Two triangles from 4 corners given counter-clockwise as seen from the front."""
    return LabeledMesh(np.asarray(corners, float), [[0, 1, 2], [0, 2, 3]], [label, label])


def box(size, label: int, center=(0.0, 0.0, 0.0), yaw: float = 0.0) -> LabeledMesh:
    """A closed box with outward normals; `size` = (sx, sy, sz), rotated by `yaw` radians about z
    around its centre."""
    sx, sy, sz = np.asarray(size, float) / 2.0
    corners = np.array([[x, y, z] for z in (-sz, sz) for y in (-sy, sy) for x in (-sx, sx)])
    faces = [
        [0, 2, 3], [0, 3, 1],  # bottom (-z)
        [4, 5, 7], [4, 7, 6],  # top (+z)
        [0, 1, 5], [0, 5, 4],  # -y
        [2, 6, 7], [2, 7, 3],  # +y
        [0, 4, 6], [0, 6, 2],  # -x
        [1, 3, 7], [1, 7, 5],  # +x
    ]
    c, s = np.cos(yaw), np.sin(yaw)
    rotation = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return LabeledMesh(corners @ rotation.T + np.asarray(center, float), faces, [label] * 12)


def ellipsoid(radii, label: int, center=(0.0, 0.0, 0.0), rings: int = 6, segments: int = 12,
              top: float = 1.0) -> LabeledMesh:
    """A closed ellipsoid of half-axes `radii` ((rx, ry, rz)) with outward normals, as a UV sphere
    of `rings` x `segments` quads; `top` < 1 cuts it flat at that share of its height from the
    bottom (a cone's or a lampshade's stand-in is a cut one, a cylinder's `cylinder`)."""
    heights = np.linspace(-1.0, 2.0 * top - 1.0, rings + 1)
    angles = np.linspace(0.0, 2 * np.pi, segments, endpoint=False)
    circle = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    return _revolved(np.sqrt(np.clip(1 - heights ** 2, 0, 1)), heights, circle, radii, label, center)


def cylinder(radius: float, height: float, label: int, center=(0.0, 0.0, 0.0), segments: int = 12) -> LabeledMesh:
    """A closed upright cylinder (flat caps, outward normals) centred on `center`."""
    angles = np.linspace(0.0, 2 * np.pi, segments, endpoint=False)
    circle = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    return _revolved(np.array([1.0, 1.0]), np.array([-1.0, 1.0]), circle, (radius, radius, height / 2), label, center)


def _revolved(widths, heights, circle, radii, label, center) -> LabeledMesh:
    """The closed surface of revolution of rings at `heights` (-1 to 1) of relative `widths`,
    scaled by `radii` and capped where a ring is wider than a point."""
    n = len(circle)
    rings = [np.column_stack([circle * w, np.full(n, h)]) for w, h in zip(widths, heights)]
    vertices = [np.concatenate(rings), [[0.0, 0.0, heights[0]], [0.0, 0.0, heights[-1]]]]
    bottom, top = len(rings) * n, len(rings) * n + 1
    faces = []
    for r in range(len(rings) - 1):
        for k in range(n):
            a, b, c, d = r * n + k, r * n + (k + 1) % n, (r + 1) * n + (k + 1) % n, (r + 1) * n + k
            faces += [[a, b, c], [a, c, d]]
    last = (len(rings) - 1) * n
    faces += [[bottom, (k + 1) % n, k] for k in range(n)] + [[top, last + k, last + (k + 1) % n] for k in range(n)]
    vertices = np.concatenate(vertices) * np.asarray(radii, float) + np.asarray(center, float)
    faces = np.array(faces)
    keep = np.abs(np.cross(vertices[faces[:, 1]] - vertices[faces[:, 0]],
                           vertices[faces[:, 2]] - vertices[faces[:, 0]])).sum(axis=1) > 1e-12  # no slivers at poles
    return LabeledMesh(vertices, faces[keep], [label] * int(keep.sum()))
