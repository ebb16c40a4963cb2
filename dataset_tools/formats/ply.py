"""Labeled meshes as binary PLY files that open with their labels in Blender and in trimesh.

Each triangle has its own three vertices, so a per-vertex `class_id` property carries the
triangle's class: Blender's own PLY importer (File > Import > Stanford PLY) reads it as a point
attribute. The face property `semantic_class` carries the same ids for tools that read face
properties (trimesh: `mesh.metadata['_ply_raw']['face']['data']['semantic_class']`). The add-on's
importer turns `class_id` into the `semantic_class` face attribute. See docs/formats.md.
"""

from pathlib import Path

import numpy as np

from ..errors import InputError
from ..files import atomic_path
from ..mesh import LabeledMesh
from ..reading import finite, number_rows, read_bytes

_VERTEX = np.dtype([("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("class_id", "<i4")])
_FACE = np.dtype([("count", "u1"), ("corners", "<i4", (3,)), ("semantic_class", "<i4")])


class PlyError(InputError):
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
    _write_binary_ply(path, [
        "comment permanent-structures labeled mesh: class ids per docs/formats.md",
        *[f"comment {line}" for line in comment.splitlines() if line],
        f"element vertex {len(vertices)}", "property float x", "property float y", "property float z",
        "property int class_id",
        f"element face {len(faces)}", "property list uchar int vertex_indices", "property int semantic_class",
    ], vertices, faces)


def _write_binary_ply(path, header_lines, *elements) -> None:
    """A binary little-endian PLY with `header_lines` between the format and end_header lines,
    then the elements' records, written atomically."""
    header = "\n".join(["ply", "format binary_little_endian 1.0", *header_lines, "end_header", ""]).encode("ascii")
    with atomic_path(path) as temporary:
        with open(temporary, "wb") as handle:
            handle.write(header)
            for element in elements:
                handle.write(element.tobytes())


_TYPES = {"char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "<i2", "int16": "<i2", "ushort": "<u2",
          "uint16": "<u2", "int": "<i4", "int32": "<i4", "uint": "<u4", "uint32": "<u4", "float": "<f4",
          "float32": "<f4", "double": "<f8", "float64": "<f8"}


def _read_header(path: Path, error=PlyError) -> tuple[bytes, str, list, int]:
    """(file bytes, format, elements [(name, count, properties)], offset of the body) of a PLY
    file; a property is (name, type) or, for a list, (name, ("list", count type, item type)).
    Refused as `error`."""
    data = read_bytes(path, error)
    end = data.find(b"\nend_header")
    newline = data.find(b"\n", end + 1) if end >= 0 else -1
    if not data.startswith(b"ply") or end < 0:
        raise error(f"{path}: not a PLY file (no 'ply' ... 'end_header' header)")
    if newline < 0 or data[end + 1:newline].strip() != b"end_header":
        raise error(f"{path}: the PLY header ends without a line break after 'end_header'; the file is truncated")
    fmt, elements = None, []
    for number, line in enumerate(data[:end].decode("ascii", errors="replace").splitlines(), start=1):
        words = line.split()
        try:
            if not words or words[0] in ("comment", "obj_info") or words == ["ply"]:
                continue
            if words[0] == "format" and len(words) == 3:
                fmt = words[1]
            elif words[0] == "element" and len(words) == 3 and int(words[2]) >= 0:
                elements.append((words[1], int(words[2]), []))
            elif words[:2] == ["property", "list"] and len(words) == 5 and elements:
                elements[-1][2].append((words[4], ("list", _TYPES[words[2]], _TYPES[words[3]])))
            elif words[0] == "property" and len(words) == 3 and elements:
                elements[-1][2].append((words[2], _TYPES[words[1]]))
            else:
                raise ValueError(line)
        except (ValueError, KeyError):
            raise error(f"{path}: header line {number} '{line.strip()[:60]}' is not a PLY header line "
                        "(format, element NAME COUNT, property TYPE NAME)") from None
    return data, fmt, elements, newline + 1


_XYZ = [("x", "<f4"), ("y", "<f4"), ("z", "<f4")]
_FACES = [("vertex_indices", ("list", "u1", "<i4")), ("semantic_class", "<i4")]


def _classed_body(path: Path, what: str, writer: str, vertex: list) -> tuple[memoryview, int, int]:
    """(body, vertex count, face count) of a binary PLY laid out exactly as our `writer` writes it
    (`vertex` properties, then faces with `semantic_class`); anything else is refused naming `what`
    was expected."""
    data, fmt, elements, body_start = _read_header(path)
    if fmt != "binary_little_endian" or [(name, properties) for name, _, properties in elements] != [
            ("vertex", vertex), ("face", _FACES)]:
        raise PlyError(f"{path}: not {what} (expected binary_little_endian vertices and faces with a property "
                       f"'semantic_class'; write it with dataset_tools.formats.ply.{writer})")
    return memoryview(data)[body_start:], elements[0][1], elements[1][1]


def _check_mesh(path: Path, vertices: np.ndarray, labels: np.ndarray) -> None:
    finite(vertices, path, PlyError, "vertex", "the file is corrupt")
    if len(labels) and labels.min() < 0:
        raise PlyError(f"{path}: face {int(np.argmax(labels < 0))} has class id {labels.min()}; class ids are 0 or "
                       "more (dataset_tools.classes), the file is corrupt")


def read_labeled_mesh(path) -> LabeledMesh:
    """Read a labeled mesh written by write_labeled_mesh."""
    path = Path(path)
    body, vertex_count, face_count = _classed_body(path, "a labeled mesh", "write_labeled_mesh",
                                                   [*_XYZ, ("class_id", "<i4")])
    size = vertex_count * _VERTEX.itemsize + face_count * _FACE.itemsize
    if len(body) != size:
        raise PlyError(f"{path}: {len(body)} bytes of data where the header promises {size}; the file is truncated "
                       "or not ours")
    vertices = np.frombuffer(body, _VERTEX, vertex_count)
    faces = np.frombuffer(body, _FACE, face_count, offset=vertex_count * _VERTEX.itemsize)
    positions = np.stack([vertices["x"], vertices["y"], vertices["z"]], axis=1).astype(np.float64)
    corners = faces["corners"].astype(np.int64)
    if (faces["count"] != 3).any() or (corners < 0).any() or (corners >= vertex_count).any():
        bad = int(np.argmax((faces["count"] != 3) | (corners < 0).any(axis=1) | (corners >= vertex_count).any(axis=1)))
        raise PlyError(f"{path}: face {bad} is not a triangle of the file's {vertex_count} vertices; the file is "
                       "corrupt")
    _check_mesh(path, positions, faces["semantic_class"])
    return LabeledMesh(positions, corners, faces["semantic_class"])


def write_polygon_mesh(path, vertices: np.ndarray, polygons: list[list[int]], labels: np.ndarray,
                       comment: str = "") -> None:
    """A mesh of n-gons with shared vertices and a `semantic_class` per face, atomically: a room
    layout, whose walls stay one face each and whose faces stay joined when one moves."""
    records = [np.concatenate([np.array([len(p)], "u1").view("u1"), np.asarray(p, "<i4").view("u1"),
                               np.array([label], "<i4").view("u1")]) for p, label in zip(polygons, labels)]
    _write_binary_ply(path, [
        "comment permanent-structures polygon mesh: class ids per docs/formats.md",
        *[f"comment {line}" for line in comment.splitlines() if line],
        f"element vertex {len(vertices)}", "property float x", "property float y", "property float z",
        f"element face {len(polygons)}", "property list uchar int vertex_indices", "property int semantic_class",
    ], np.asarray(vertices, "<f4"), np.concatenate(records) if records else np.zeros(0, "u1"))


def read_polygon_mesh(path) -> tuple[np.ndarray, list[list[int]], np.ndarray]:
    """(vertices (v, 3), polygons, labels (f,)) of a file written by write_polygon_mesh."""
    path = Path(path)
    body, vertex_count, face_count = _classed_body(path, "a polygon mesh of ours", "write_polygon_mesh", _XYZ)
    vertex_bytes = vertex_count * 12
    if len(body) < vertex_bytes:
        raise PlyError(f"{path}: truncated: {len(body)} bytes of data, the vertices alone need {vertex_bytes}")
    vertices = np.frombuffer(body, "<f4", vertex_count * 3).reshape(-1, 3).astype(np.float64)
    polygons, labels, at = [], [], vertex_bytes
    for _ in range(face_count):
        size = body[at] if at < len(body) else 0
        end = at + 1 + 4 * size + 4
        if size < 3 or end > len(body):
            raise PlyError(f"{path}: truncated or corrupt at face {len(polygons)}")
        polygons.append(np.frombuffer(body, "<i4", size, offset=at + 1).tolist())
        labels.append(int(np.frombuffer(body, "<i4", 1, offset=at + 1 + 4 * size)[0]))
        at = end
    if at != len(body) or any(max(p) >= len(vertices) or min(p) < 0 for p in polygons):
        raise PlyError(f"{path}: corrupt: faces refer to missing vertices or data follows the last face")
    labels = np.array(labels, dtype=np.int32)
    _check_mesh(path, vertices, labels)
    return vertices, polygons, labels


_RGB_FIELDS = [("red", "u1"), ("green", "u1"), ("blue", "u1")]
_PLY_TYPE = {"<f4": "float", "<f8": "double", "u1": "uchar"}
SINGLE_ERROR = 1e-6  # of a cloud's extent: the most that storing its coordinates as float may move them


def write_point_cloud(path, points: np.ndarray, classes: np.ndarray, colors: np.ndarray | None = None) -> None:
    """A point cloud with each point's class (`semantic_class`, uchar), atomically; with `colors`
    ((n, 3) uint8 RGB), also red, green, blue (uchar) as scanners write them. Blender's PLY
    importer opens it as vertices with a `semantic_class` attribute (and colours). Coordinates are
    float, or double where float would move them (a site's coordinates far from its origin)."""
    points = np.asarray(points, np.float64)
    moved = np.abs(points.astype(np.float32) - points).max(initial=0.0)
    extent = np.ptp(points, axis=0).max() if len(points) else 0.0
    xyz = _XYZ if moved <= SINGLE_ERROR * extent else [(name, "<f8") for name, _ in _XYZ]
    fields = xyz + (_RGB_FIELDS if colors is not None else []) + [("semantic_class", "u1")]
    cloud = np.zeros(len(points), dtype=fields)
    cloud["x"], cloud["y"], cloud["z"] = points.T
    if colors is not None:
        cloud["red"], cloud["green"], cloud["blue"] = np.asarray(colors, np.uint8).T
    cloud["semantic_class"] = classes
    _write_binary_ply(path, ["comment permanent-structures scan points", f"element vertex {len(cloud)}",
                             *[f"property {_PLY_TYPE[kind]} {name}" for name, kind in fields]], cloud)


def read_point_cloud(path) -> tuple[np.ndarray, np.ndarray]:
    """(points (n, 3) float64, classes (n,) uint8, zeros if absent) of a PLY point cloud of ours
    (a record's scan.ply, a prediction's points): x, y, z vertex properties, every one finite."""
    path = Path(path)
    columns = read_vertices(path)
    points = xyz_columns(path, columns)
    finite(points, path, PlyError, "vertex", "remove or fix that point")
    if "semantic_class" not in columns:
        return points, np.zeros(len(points), np.uint8)
    return points, class_column(path, columns["semantic_class"])


def read_vertices(path, error=PlyError) -> dict[str, np.ndarray]:
    """name -> (count,) array of each property of the 'vertex' element of a PLY file, ASCII or
    binary of either byte order, in the type its header declares (ASCII: floats, or the declared
    integer type where every value fits it); earlier elements are skipped. Refused as `error`."""
    path = Path(path)
    data, fmt, elements, at = _read_header(path, error)
    index = next((k for k, (name, _, _) in enumerate(elements) if name == "vertex"), None)
    _, count, properties = elements[index] if index is not None else ("", 0, [])
    names = [name for name, _ in properties]
    if index is None or len(set(names)) != len(names) or any(isinstance(kind, tuple) for _, kind in properties):
        raise error(f"{path}: no element 'vertex' of single-valued properties, each named once (found "
                    f"{', '.join(names) or 'none'}); a point cloud's points are the vertices of its PLY file")
    if fmt == "ascii":
        rows = _ascii_rows(path, data, at, sum(element[1] for element in elements[:index]), count, names, error)
        return {name: _fitted(rows[:, k], np.dtype(kind)) for k, (name, kind) in enumerate(properties)}
    if fmt not in ("binary_little_endian", "binary_big_endian"):
        raise error(f"{path}: PLY format {fmt} is not supported (ascii, binary_little_endian or binary_big_endian)")
    for name, earlier, earlier_properties in elements[:index]:
        if any(isinstance(kind, tuple) for _, kind in earlier_properties):
            raise error(f"{path}: element '{name}' before the vertices has a list property; write the vertices first")
        at += earlier * sum(np.dtype(kind).itemsize for _, kind in earlier_properties)
    dtype = np.dtype(properties).newbyteorder("<" if fmt == "binary_little_endian" else ">")
    if len(data) - at < count * dtype.itemsize:
        raise error(f"{path}: {max(len(data) - at, 0)} bytes of data where the header's {count} vertices need "
                    f"{count * dtype.itemsize}; the file is truncated")
    vertices = np.frombuffer(data, dtype, count, offset=at)
    return {name: vertices[name].astype(vertices[name].dtype.newbyteorder("=")) for name in names}


def xyz_columns(path: Path, columns: dict, error=PlyError) -> np.ndarray:
    """(n, 3) float64 of the vertex properties x, y, z, refused when one is missing."""
    if not {"x", "y", "z"} <= set(columns):
        raise error(f"{path}: needs the vertex properties x, y, z (found {', '.join(columns) or 'none'})")
    return np.stack([columns["x"], columns["y"], columns["z"]], axis=1).astype(np.float64)


def class_column(path: Path, values: np.ndarray, error=PlyError) -> np.ndarray:
    """A `semantic_class` vertex property as uint8, refused where a value is no class id."""
    classes = np.asarray(values, np.float64)
    wrong = ~np.isin(classes, np.arange(256))
    if wrong.any():
        raise error(f"{path}: vertex {int(np.argmax(wrong))} has semantic_class {classes[wrong][0]:g}, not a class id "
                    "0 to 255 (dataset_tools.classes)")
    return classes.astype(np.uint8)


def _fitted(values: np.ndarray, kind: np.dtype) -> np.ndarray:
    """An ASCII column in its declared integer type when every value is one of that type."""
    if kind.kind in "iu" and len(values) and np.isfinite(values).all() and (values == np.round(values)).all() and (
            np.iinfo(kind).min <= values.min() and values.max() <= np.iinfo(kind).max):
        return values.astype(kind.newbyteorder("="))
    return values


def _ascii_rows(path: Path, data: bytes, body_start: int, skip: int, count: int, names: list,
                error=PlyError) -> np.ndarray:
    """(count, len(names)) numbers of the vertex lines of an ASCII PLY (after `skip` lines of
    earlier elements), refused naming the line."""
    try:
        lines = data[body_start:].decode("ascii").splitlines()[skip:skip + count]
    except UnicodeDecodeError:
        raise error(f"{path}: an ASCII PLY whose data holds bytes that are not ASCII text") from None
    first = data[:body_start].count(b"\n") + 1 + skip
    if len(lines) < count:
        raise error(f"{path}:{first + len(lines)}: {len(lines)} vertex lines where the header promises {count}; "
                    "the file is truncated")
    return number_rows(path, lines, first, len(names), " ".join(names), error)
