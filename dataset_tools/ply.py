"""Labeled meshes as binary PLY files that open with their labels in Blender and in trimesh.

Each triangle has its own three vertices, so a per-vertex `class_id` property carries the
triangle's class: Blender's own PLY importer (File > Import > Stanford PLY) reads it as a point
attribute. The face property `semantic_class` carries the same ids for tools that read face
properties (trimesh: `mesh.metadata['_ply_raw']['face']['data']['semantic_class']`). The add-on's
importer turns `class_id` into the `semantic_class` face attribute. See docs/formats.md.
"""

from pathlib import Path

import numpy as np

from .files import atomic_path
from .mesh import LabeledMesh

_VERTEX = np.dtype([("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("class_id", "<i4")])
_FACE = np.dtype([("count", "u1"), ("corners", "<i4", (3,)), ("semantic_class", "<i4")])


class PlyError(ValueError):
    """A PLY file that is not a labeled mesh of ours; the message names the file and problem."""


def write_labeled_mesh(path, mesh: LabeledMesh, comment: str = "") -> None:
    """Write `mesh` (coordinates stored as float32, metres) to `path` atomically."""
    triangles = mesh.triangles.reshape(-1, 3)
    vertices = np.zeros(len(triangles), dtype=_VERTEX)
    vertices["x"], vertices["y"], vertices["z"] = triangles.T
    vertices["class_id"] = np.repeat(mesh.labels, 3)
    faces = np.zeros(len(mesh.faces), dtype=_FACE)
    faces["count"] = 3
    faces["corners"] = np.arange(len(triangles)).reshape(-1, 3)
    faces["semantic_class"] = mesh.labels
    header = "\n".join([
        "ply", "format binary_little_endian 1.0",
        "comment permanent-structures labeled mesh: class ids per docs/formats.md",
        *[f"comment {line}" for line in comment.splitlines() if line],
        f"element vertex {len(vertices)}", "property float x", "property float y", "property float z",
        "property int class_id",
        f"element face {len(faces)}", "property list uchar int vertex_indices", "property int semantic_class",
        "end_header", "",
    ]).encode("ascii")
    with atomic_path(path) as temporary:
        with open(temporary, "wb") as handle:
            handle.write(header)
            handle.write(vertices.tobytes())
            handle.write(faces.tobytes())


def read_labeled_mesh(path) -> LabeledMesh:
    """Read a labeled mesh written by write_labeled_mesh."""
    path = Path(path)
    data = path.read_bytes()
    end = data.find(b"end_header\n")
    if not data.startswith(b"ply\n") or end < 0:
        raise PlyError(f"{path}: not a PLY file (no 'ply' ... 'end_header' header)")
    header = data[:end].decode("ascii", errors="replace").splitlines()
    counts = {line.split()[1]: int(line.split()[2]) for line in header if line.startswith("element ")}
    if "format binary_little_endian 1.0" not in header or "property int semantic_class" not in header:
        raise PlyError(f"{path}: not a labeled mesh (expected binary_little_endian with a face "
                       "property 'semantic_class'; write it with dataset_tools.ply.write_labeled_mesh)")
    body = memoryview(data)[end + len(b"end_header\n"):]
    size = counts.get("vertex", 0) * _VERTEX.itemsize + counts.get("face", 0) * _FACE.itemsize
    if len(body) != size:
        raise PlyError(f"{path}: {len(body)} bytes of data where the header promises {size}; the file is truncated or not ours")
    vertices = np.frombuffer(body, _VERTEX, counts["vertex"])
    faces = np.frombuffer(body, _FACE, counts["face"], offset=counts["vertex"] * _VERTEX.itemsize)
    positions = np.stack([vertices["x"], vertices["y"], vertices["z"]], axis=1).astype(np.float64)
    return LabeledMesh(positions, faces["corners"].astype(np.int64), faces["semantic_class"])
