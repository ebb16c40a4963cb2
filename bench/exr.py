"""Reading the uncompressed scanline EXR files Blender writes (benchmarks only, no OpenEXR
library needed): every channel of a single- or multi-part file as float32 arrays."""

import struct
from pathlib import Path

import numpy as np

_TYPES = {0: np.dtype("<u4"), 1: np.dtype("<f2"), 2: np.dtype("<f4")}
_MULTIPART = 0x1000


def _header(data, position):
    header = {}
    while data[position] != 0:
        name_end = data.index(b"\0", position)
        type_end = data.index(b"\0", name_end + 1)
        (size,) = struct.unpack_from("<i", data, type_end + 1)
        header[data[position:name_end].decode()] = data[type_end + 5:type_end + 5 + size]
        position = type_end + 5 + size
    return header, position + 1


def _channels(raw):
    channels = []
    while raw and raw[0] != 0:
        end = raw.index(b"\0")
        (pixel_type,) = struct.unpack_from("<i", raw, end + 1)
        channels.append((raw[:end].decode(), _TYPES[pixel_type]))
        raw = raw[end + 17:]
    return sorted(channels)


def read_exr(path) -> dict:
    """{channel name: (height, width) float32} of an EXR written with codec NONE."""
    data = Path(path).read_bytes()
    if data[:4] != b"\x76\x2f\x31\x01":
        raise ValueError(f"{path}: not an EXR file")
    (flags,) = struct.unpack_from("<i", data, 4)
    multipart = bool(flags & _MULTIPART)
    headers, position = [], 8
    while True:
        header, position = _header(data, position)
        headers.append(header)
        if not multipart or data[position] == 0:
            position += 1 if multipart else 0
            break
    out = {}
    tables = []
    for header in headers:
        if header["compression"] != b"\0":
            raise ValueError(f"{path}: compressed EXR; write it with codec NONE")
        x0, y0, x1, y1 = struct.unpack("<4i", header["dataWindow"])
        count = struct.unpack("<i", header["chunkCount"])[0] if "chunkCount" in header else y1 - y0 + 1
        tables.append(np.frombuffer(data, "<u8", count, position))
        position += 8 * count
    for header, offsets in zip(headers, tables):
        x0, y0, x1, y1 = struct.unpack("<4i", header["dataWindow"])
        width, height = x1 - x0 + 1, y1 - y0 + 1
        channels = _channels(header["channels"])
        planes = {name: np.zeros((height, width), np.float32) for name, _ in channels}
        for offset in offsets:
            cursor = int(offset) + (4 if multipart else 0)
            (y,) = struct.unpack_from("<i", data, cursor)
            cursor += 8  # y and data size
            for name, dtype in channels:
                planes[name][y - y0] = np.frombuffer(data, dtype, width, cursor)
                cursor += width * dtype.itemsize
        out.update(planes)
    return out
