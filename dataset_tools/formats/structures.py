"""planes.json, the extracted (or artist-corrected) permanent structures of a room: reading it
with every check done before anything is used, writing it, and planes from mesh faces.

numpy only, so the Blender add-on imports and exports structures with the same code that
`python -m ml extract` writes them with. The format is in docs/formats.md.
"""

from pathlib import Path

import numpy as np

from ..classes import BY_ID
from ..errors import InputError
from ..files import write_json
from ..reading import check, numbers, read_json

PLANES_FORMAT = "permanent-structures/planes"
PLANES_VERSION = 1
# planes.json is in its scan's units (m, or mm, ...): tolerances are voxels of its grid, or metres
# for planes exported from Blender (no grid)
ON_PLANE_VOXELS, ON_PLANE = 0.2, 0.01  # how far a boundary's corners may lie off their plane
OUTSIDE_VOXELS, OUTSIDE = 10.0, 0.5  # how far a plane's boundary may stray outside the grid's box


class StructuresError(InputError):
    """A planes.json (or its layout) that cannot be used; the message says what and where."""


def class_name(label: int) -> str:
    return BY_ID[label].name if label in BY_ID else f"class {label}"


def plane_kind(normal) -> str:
    z = abs(float(normal[2]))
    return "horizontal" if z > 1 - 1e-6 else "vertical" if z < 1e-6 else "slanted"


def write_planes_json(path, planes: list[dict], source: str, voxel_size: float | None, bounds, layout: str | None,
                      problem: str | None) -> dict:
    """Write planes.json atomically; `bounds` is the grid's (low, high) corners, or None."""
    document = {"format": PLANES_FORMAT, "version": PLANES_VERSION, "source": source, "voxel_size": voxel_size,
                "bounds": None if bounds is None else {"low": [round(float(v), 6) for v in bounds[0]],
                                                       "high": [round(float(v), 6) for v in bounds[1]]},
                "planes": planes, "layout": layout, "problem": problem}
    write_json(path, document)
    return document


_FIX = "extract it again with `python -m ml extract` (or export it from Blender)"
_PLANE = {"id": int, "label": int, "class": str, "kind": str, "normal": list, "offset": float, "inliers": (int, None),
          "area": float, "boundary": list}
_PLANES = {"source": str, "voxel_size": (float, None), "bounds": ({"low": list, "high": list}, None),
           "planes": [_PLANE], "layout": (str, None), "problem": (str, None)}


def read_planes_json(path) -> dict:
    """planes.json checked whole: format, version, every key's type, every plane's fields, its
    boundary on its plane and inside the grid's box, and the layout file it names. Raises
    StructuresError."""
    path = Path(path)
    document = read_json(path, StructuresError, PLANES_FORMAT, (PLANES_VERSION,), fix=_FIX, what="planes file")
    check(document, _PLANES, path, StructuresError, fix=_FIX)
    bounds, voxel = document["bounds"], document["voxel_size"]
    if voxel is not None and not (np.isfinite(voxel) and voxel > 0):
        raise StructuresError(f"{path}: voxel_size {voxel} is not a positive length; {_FIX}")
    on_plane = ON_PLANE if voxel is None else ON_PLANE_VOXELS * voxel
    outside = OUTSIDE if voxel is None else OUTSIDE_VOXELS * voxel
    if bounds is not None:
        low, high = (numbers(bounds[key], (3,), path, StructuresError, f"bounds.{key}", _FIX)
                     for key in ("low", "high"))
    for k, plane in enumerate(document["planes"]):
        where = f"{path}: plane {k}"
        normal = numbers(plane["normal"], (3,), path, StructuresError, f"planes[{k}].normal", _FIX)
        boundary = numbers(plane["boundary"], (None, 3), path, StructuresError, f"planes[{k}].boundary", _FIX)
        offset, label = plane["offset"], plane["label"]
        if abs(np.linalg.norm(normal) - 1) > 1e-3:
            raise StructuresError(f"{where}: normal {normal.tolist()} is not a unit 3-vector")
        if label < 0:
            raise StructuresError(f"{where}: label {label} is not a class id (0 or more, dataset_tools.classes)")
        if len(boundary) < 2:
            raise StructuresError(f"{where}: boundary must be at least two finite [x, y, z] points")
        if np.abs(boundary @ normal - offset).max() > on_plane:
            raise StructuresError(f"{where}: its boundary is not on its plane "
                                  f"(off by {np.abs(boundary @ normal - offset).max():.3g}, more than {on_plane:.3g})")
        if bounds is not None and ((boundary < low - outside).any() or (boundary > high + outside).any()):
            raise StructuresError(f"{where} ({class_name(label)}) lies outside the grid's box "
                                  f"{low.round(2).tolist()} to {high.round(2).tolist()}")
    layout = document["layout"]
    if layout is not None and not (path.parent / layout).is_file():
        raise StructuresError(f"{path}: its layout {layout} is missing beside it")
    return document


def planes_from_faces(vertices: np.ndarray, polygons: list[list[int]], labels) -> list[dict]:
    """One planes.json entry per face of an (edited) mesh: Newell normal (faces counter-clockwise
    seen from inside the room, as the layout's are, so it points into the room), offset through
    the face's centroid, its class and the face itself as boundary."""
    planes = []
    for polygon, label in zip(polygons, labels):
        ring = np.asarray(vertices, float)[polygon]
        following = np.roll(ring, -1, axis=0)
        newell = np.array([np.sum((ring[:, 1] - following[:, 1]) * (ring[:, 2] + following[:, 2])),
                           np.sum((ring[:, 2] - following[:, 2]) * (ring[:, 0] + following[:, 0])),
                           np.sum((ring[:, 0] - following[:, 0]) * (ring[:, 1] + following[:, 1]))])
        area = np.linalg.norm(newell) / 2
        if area < 1e-9:
            continue  # a collapsed face has no plane
        normal = newell / (2 * area)
        planes.append({"id": len(planes), "label": int(label), "class": class_name(int(label)),
                       "kind": plane_kind(normal), "normal": normal.round(6).tolist(),
                       "offset": round(float(normal @ ring.mean(axis=0)), 6),
                       "inliers": None, "area": round(float(area), 4), "boundary": ring.round(4).tolist()})
    return planes
