"""Scans in PCD files (the Point Cloud Library's format): DATA ascii, binary and
binary_compressed (LZF, decompressed by our own lzf.py); x y z, and
colours packed in one rgb or rgba field (the bits 0x00RRGGBB of a float or a uint32) or given as
separate r g b fields. The header's VIEWPOINT is not applied, as PCL and Open3D do not."""

import struct
from pathlib import Path

import numpy as np

from ...reading import number_rows, read_bytes
from . import lzf
from .scan import PointCloudError, Scan, eight_bit, finite_scan

_TYPES = {("F", "4"): "<f4", ("F", "8"): "<f8", ("I", "1"): "i1", ("I", "2"): "<i2", ("I", "4"): "<i4",
          ("I", "8"): "<i8", ("U", "1"): "u1", ("U", "2"): "<u2", ("U", "4"): "<u4", ("U", "8"): "<u8"}
LZF_RATIO = 88  # LZF's longest back reference, 264 bytes, takes 3: no LZF data grows more (bounds memory)
_HEADER_LINES = 64  # a PCD header has about a dozen; past this the file is no PCD


def read_pcd_scan(path: Path) -> Scan:
    """The points of a PCD file, their colours where it has them."""
    data = read_bytes(path, PointCloudError)
    fields, count, kind, start = _header(path, data)
    if kind == "ascii":
        columns = _ascii(path, data, start, fields, count)
    elif kind == "binary":
        dtype = np.dtype([(name, type_, (size,)) for name, type_, size in fields])
        if len(data) - start < count * dtype.itemsize:
            raise PointCloudError(f"{path}: {len(data) - start} bytes of data where the header's {count} points "
                                  f"need {count * dtype.itemsize}; the file is truncated")
        records = np.frombuffer(data, dtype, count, offset=start)
        columns = {name: records[name] for name, _, _ in fields}
    elif kind == "binary_compressed":
        columns = _compressed(path, data, start, fields, count)
    else:
        raise PointCloudError(f"{path}: DATA {kind} is not a PCD data kind (ascii, binary or binary_compressed)")
    with np.errstate(invalid="ignore", over="ignore"):  # signalling NaNs and huge numbers: dropped or clipped
        points = np.stack([columns[axis][:, 0] for axis in "xyz"], axis=1).astype(np.float64)
        colors = _colours(columns, {name: type_ for name, type_, _ in fields})
    return finite_scan(path, points, colors, None, "point")


def _header(path: Path, data: bytes) -> tuple[list, int, str, int]:
    """([(field name, numpy type, count)], points, data kind, offset of the data) of a PCD file."""
    values, at = {}, 0
    for number in range(1, _HEADER_LINES + 1):
        end = data.find(b"\n", at)
        line = data[at:end if end >= 0 else len(data)].decode("ascii", errors="replace").strip()
        at = end + 1 if end >= 0 else len(data)
        words = line.split()
        if words and not words[0].startswith("#"):
            values[words[0].upper()] = (number, words[1:])
            if words[0].upper() == "DATA":
                break
        if end < 0:
            raise PointCloudError(f"{path}: not a PCD file, or a truncated one (its header has no DATA line)")
    else:
        raise PointCloudError(f"{path}: not a PCD file (no DATA line in its first {_HEADER_LINES} lines)")
    names = values.get("FIELDS", (0, []))[1]
    sizes, types = values.get("SIZE", (0, []))[1], values.get("TYPE", (0, []))[1]
    counts = values.get("COUNT", (0, ["1"] * len(names)))[1]
    if not names or not len(names) == len(sizes) == len(types) == len(counts):
        raise PointCloudError(f"{path}: its FIELDS, SIZE, TYPE and COUNT lines do not name the same number of "
                              f"fields ({len(names)}, {len(sizes)}, {len(types)}, {len(counts)})")
    fields, seen = [], set()
    for name, size, type_, count in zip(names, sizes, types, counts):
        if (type_.upper(), size) not in _TYPES or not count.isdigit() or int(count) < 1:
            raise PointCloudError(f"{path}: field '{name}' has TYPE {type_} SIZE {size} COUNT {count}, not a PCD "
                                  "field (TYPE F, I or U; SIZE 1, 2, 4 or 8; COUNT 1 or more)")
        unique = name if name not in seen else f"{name}_{len(fields)}"  # PCL pads with several fields '_'
        seen.add(unique)
        fields.append((unique, _TYPES[type_.upper(), size], int(count)))
    if not {"x", "y", "z"} <= seen:
        raise PointCloudError(f"{path}: needs the fields x, y, z (found {', '.join(names)})")
    points = values.get("POINTS", (0, []))[1]
    if not points:  # files of PCD 0.6 and before: WIDTH x HEIGHT
        width, height = values.get("WIDTH", (0, []))[1][:1], values.get("HEIGHT", (0, ["1"]))[1][:1]
        points = [str(int(width[0]) * int(height[0]))] if width and height and (width[0] + height[0]).isdigit() else []
    if len(points) != 1 or not points[0].isdigit():
        raise PointCloudError(f"{path}: its POINTS line ({' '.join(points) or 'missing'}) is not a number of points")
    kind = values["DATA"][1]
    return fields, int(points[0]), kind[0].lower() if kind else "", at


def _ascii(path: Path, data: bytes, start: int, fields: list, count: int) -> dict[str, np.ndarray]:
    """name -> (count, field count) float64 of the lines of DATA ascii, refused naming the line."""
    try:
        lines = [line for line in data[start:].decode("ascii").splitlines() if line.strip()][:count]
    except UnicodeDecodeError:
        raise PointCloudError(f"{path}: DATA ascii whose points hold bytes that are not ASCII text") from None
    first = data[:start].count(b"\n") + 1
    width = sum(size for _, _, size in fields)
    if len(lines) < count:
        raise PointCloudError(f"{path}: {len(lines)} point lines where the header promises {count}; the file is "
                              "truncated")
    rows = number_rows(path, lines, first, width, "the fields' counts", PointCloudError)
    columns, at = {}, 0
    for name, _, size in fields:
        columns[name], at = rows[:, at:at + size], at + size
    return columns


def _compressed(path: Path, data: bytes, start: int, fields: list, count: int) -> dict[str, np.ndarray]:
    """name -> (count, field count) of DATA binary_compressed: two uint32 sizes, then LZF bytes
    that hold each field's values for every point in turn."""
    if len(data) - start < 8:
        raise PointCloudError(f"{path}: binary_compressed data without its two sizes; the file is truncated")
    packed, size = struct.unpack_from("<II", data, start)
    needed = count * sum(np.dtype(type_).itemsize * width for _, type_, width in fields)
    if len(data) - start - 8 < packed:
        raise PointCloudError(f"{path}: {len(data) - start - 8} compressed bytes where the header promises "
                              f"{packed}; the file is truncated")
    if size != needed or size > LZF_RATIO * packed:
        raise PointCloudError(f"{path}: binary_compressed data of {size} bytes (from {packed} compressed) where the "
                              f"header's {count} points need {needed}; the file is corrupt")
    raw = lzf.decompress(path, data[start + 8:start + 8 + packed], size)
    columns, at = {}, 0
    for name, type_, width in fields:
        columns[name] = np.frombuffer(raw, type_, count * width, offset=at).reshape(count, width)
        at += count * width * np.dtype(type_).itemsize
    return columns


def _colours(columns: dict, types: dict) -> np.ndarray | None:
    """(n, 3) uint8 of a packed rgb/rgba field (0x00RRGGBB) or of separate r g b fields."""
    packed = next((name for name in ("rgb", "rgba") if name in columns and columns[name].shape[1] == 1
                   and np.dtype(types[name]).itemsize == 4), None)
    if packed is not None:
        values, kind = columns[packed][:, 0], np.dtype(types[packed])
        if values.dtype != kind:  # DATA ascii: the numbers as written, a float's value or an integer
            values = values.astype(np.float32) if kind.kind == "f" else _fitted(values, np.dtype(np.uint32))
        bits = np.ascontiguousarray(values).view(np.uint32)
        return np.stack([(bits >> 16) & 255, (bits >> 8) & 255, bits & 255], axis=1).astype(np.uint8)
    if not {"r", "g", "b"} <= set(columns):
        return None
    values, kind = np.concatenate([columns[name][:, :1] for name in "rgb"], axis=1), np.dtype(types["r"])
    if values.dtype != kind and kind.kind in "iu":  # DATA ascii: integers read as floats
        values = _fitted(values, kind)
    return eight_bit(values)


def _fitted(values: np.ndarray, kind: np.dtype) -> np.ndarray:
    """Numbers read as floats in an integer type, clipped to its range."""
    return np.clip(np.nan_to_num(values), np.iinfo(kind).min, np.iinfo(kind).max).astype(kind)
