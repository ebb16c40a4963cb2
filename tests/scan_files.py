"""Small scan files of every format read by dataset_tools.formats.scans, each written by a tool
other than ours (plyfile, laspy, pye57) or by hand from the format's specification (PCD, and
the LZF of its binary_compressed data): what tests/test_scan_readers.py reads back and tests/test_readers.py fuzzes."""

import struct
from pathlib import Path

import laspy
import numpy as np
import pye57
from plyfile import PlyData, PlyElement

# float32-exact, so every format (E57 and PCD store single precision) reads them back exactly
POINTS = np.array([[0.5, 1.25, 2.0], [-1.5, 0.0, 3.75], [2.0, -2.5, 0.125], [4.0, 1.0, -0.5], [0.0, 0.0, 0.0],
                   [1.0, 2.0, 3.0]])
COLOURS = np.array([[255, 0, 0], [0, 255, 0], [0, 0, 255], [12, 34, 56], [0, 0, 0], [255, 255, 255]], np.uint8)
CLASSES = np.array([1, 2, 0, 6, 8, 3], np.uint8)
X_QUARTER_TURN = np.array([np.cos(np.pi / 4), np.sin(np.pi / 4), 0.0, 0.0])  # w x y z: 90 degrees about x


def write_ply(path: Path, points=POINTS, colors=COLOURS, classes=CLASSES, text=False, byte_order="<",
              coordinate="f8", colour="u1") -> Path:
    """A PLY by plyfile: coordinates of type `coordinate`, normals, colours of type `colour`
    (u1 as they are, u2 times 257, f4 divided by 255; None for none), classes, then faces."""
    fields = [("x", coordinate), ("y", coordinate), ("z", coordinate), ("nx", "f4"), ("ny", "f4"), ("nz", "f4")]
    fields += [(name, colour) for name in ("red", "green", "blue")] if colors is not None else []
    fields += [("semantic_class", "u1")] if classes is not None else []
    vertices = np.zeros(len(points), fields)
    vertices["x"], vertices["y"], vertices["z"] = np.asarray(points).T
    vertices["nz"] = 1.0
    if colors is not None:
        scale = {"u1": 1, "u2": 257, "f4": 1 / 255}[colour]
        for name, channel in zip(("red", "green", "blue"), np.asarray(colors).T):
            vertices[name] = channel * scale
    if classes is not None:
        vertices["semantic_class"] = classes
    faces = np.array([([0, 1, 2],)], [("vertex_indices", "i4", (3,))])
    PlyData([PlyElement.describe(vertices, "vertex"), PlyElement.describe(faces, "face")], text=text,
            byte_order=byte_order).write(str(path))
    return path


def write_las(path: Path, points=POINTS, colors=COLOURS) -> Path:
    """A LAS 1.2 (point format 3, 16-bit RGB) or, for a .laz path, LAZ file by laspy."""
    header = laspy.LasHeader(point_format=3 if colors is not None else 1, version="1.2")
    header.scales, header.offsets = [0.001] * 3, [0.0] * 3
    las = laspy.LasData(header)
    las.x, las.y, las.z = np.asarray(points).T
    if colors is not None:
        las.red, las.green, las.blue = np.asarray(colors, np.uint16).T * 257
    las.write(str(path), laz_backend=laspy.LazBackend.Lazrs if path.suffix == ".laz" else None)
    return path


def write_e57(path: Path, scans: list[tuple]) -> Path:
    """An E57 file by pye57: one scan per (points, colours or None, rotation w x y z, translation,
    cartesianInvalidState or None)."""
    e57 = pye57.E57(str(path), mode="w")
    for points, colors, rotation, translation, invalid in scans:
        data = {f"cartesian{axis}": np.asarray(points[:, k], np.float64) for k, axis in enumerate("XYZ")}
        if colors is not None:
            data.update({f"color{name}": colors[:, k] for k, name in enumerate(("Red", "Green", "Blue"))})
        if invalid is not None:
            data["cartesianInvalidState"] = np.asarray(invalid, np.int8)
        e57.write_scan_raw(data, rotation=np.asarray(rotation, float), translation=np.asarray(translation, float))
    e57.close()
    return path


def rotated(points: np.ndarray, rotation, translation) -> np.ndarray:
    """Where a pose (w x y z quaternion, translation) puts points, by the quaternion's sandwich
    product q p q* (independent of the reader's matrix)."""
    w, v = rotation[0], np.asarray(rotation[1:], float)
    t = 2 * np.cross(v, points)
    return points + w * t + np.cross(v, t) + np.asarray(translation, float)


def write_pcd(path: Path, kind: str, points=POINTS, colors=COLOURS, packed=True) -> Path:
    """A PCD (DATA ascii, binary or binary_compressed) written from the format's specification:
    x y z float, a padding field '_', then rgb packed in a float (0x00RRGGBB) or r g b uchar."""
    n = len(points)
    record = [("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("_", "<f4")]
    record += ([("rgb", "<f4")] if packed else [("r", "u1"), ("g", "u1"), ("b", "u1")]) if colors is not None else []
    cloud = np.zeros(n, record)
    cloud["x"], cloud["y"], cloud["z"] = np.asarray(points, np.float32).T
    if colors is not None and packed:
        bits = (colors[:, 0].astype(np.uint32) << 16) | (colors[:, 1].astype(np.uint32) << 8) | colors[:, 2]
        cloud["rgb"] = bits.view(np.float32)
    elif colors is not None:
        cloud["r"], cloud["g"], cloud["b"] = colors.T
    names = [name for name, _ in record]
    header = (f"# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS {' '.join(names)}\n"
              f"SIZE {' '.join(str(np.dtype(t).itemsize) for _, t in record)}\n"
              f"TYPE {' '.join('U' if t == 'u1' else 'F' for _, t in record)}\nCOUNT {' '.join('1' for _ in record)}\n"
              f"WIDTH {n}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\nDATA {kind}\n").encode()
    if kind == "ascii":
        rows = zip(*(cloud[name].tolist() for name in names))  # exact: float32 values as doubles, repr'd
        body = "".join(" ".join(repr(value) for value in row) + "\n" for row in rows).encode()
    elif kind == "binary":
        body = cloud.tobytes()
    else:  # each field's values for every point in turn, LZF-compressed after two uint32 sizes
        raw = b"".join(cloud[name].tobytes() for name in names)
        compressed = lzf_compress(raw)
        body = struct.pack("<II", len(compressed), len(raw)) + compressed
    path.write_bytes(header + body)
    return path


def lzf_compress(raw: bytes) -> bytes:
    """LZF by liblzf's format, greedily: a back reference to the last place each 3 bytes were seen
    (at most 8,192 back, 264 long, overlapping where it runs on), else literal runs of at most 32."""
    out, literal, seen, at = bytearray(), bytearray(), {}, 0

    def flush():
        for k in range(0, len(literal), 32):
            out.append(len(literal[k:k + 32]) - 1)
            out.extend(literal[k:k + 32])
        literal.clear()

    while at < len(raw):
        earlier = seen.get(raw[at:at + 3], -1)
        seen[raw[at:at + 3]] = at
        length = 0
        if earlier >= 0 and at - earlier <= 8192:
            while length < 264 and at + length < len(raw) and raw[earlier + length] == raw[at + length]:
                length += 1
        if length < 3:
            literal.append(raw[at])
            at += 1
            continue
        flush()
        distance = at - earlier - 1
        head = min(length - 2, 7)
        out.append((head << 5) | (distance >> 8))
        out.extend([length - 9] if head == 7 else [])
        out.append(distance & 255)
        at += length
    flush()
    return bytes(out)


def write_text(path: Path, lines: list[str]) -> Path:
    path.write_text("".join(line + "\n" for line in lines))
    return path


def write_spherical_e57(path: Path, rae: np.ndarray, translation) -> Path:
    """An E57 file of one scan in spherical coordinates (range, azimuth, elevation: doubles),
    built node by node with libe57, as terrestrial scanners write them (pye57 writes cartesian)."""
    e57 = pye57.E57(str(path), mode="w")
    image = e57.image_file
    scan, prototype, pose = (pye57.libe57.StructureNode(image) for _ in range(3))
    scan.set("guid", pye57.libe57.StringNode(image, "{spherical-scan}"))
    names = ("sphericalRange", "sphericalAzimuth", "sphericalElevation")
    for name in names:
        prototype.set(name, pye57.libe57.FloatNode(image, 0.0, pye57.libe57.E57_DOUBLE, -1e3, 1e3))
    points = pye57.libe57.CompressedVectorNode(image, prototype, pye57.libe57.VectorNode(image, True))
    scan.set("points", points)
    offset = pye57.libe57.StructureNode(image)
    for axis, value in zip("xyz", translation):
        offset.set(axis, pye57.libe57.FloatNode(image, float(value)))
    pose.set("translation", offset)
    scan.set("pose", pose)
    e57.data3d.append(scan)
    columns = [np.ascontiguousarray(rae[:, k], np.float64) for k in range(3)]
    buffers = pye57.libe57.VectorSourceDestBuffer()
    for name, column in zip(names, columns):
        buffers.append(pye57.libe57.SourceDestBuffer(image, name, column, len(column), True, True))
    writer = points.writer(buffers)
    writer.write(len(rae))
    writer.close()
    e57.close()
    return path
