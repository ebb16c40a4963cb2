"""Scans in E57 files, read with pye57's libe57 binding: every scan of the file, cartesian or
spherical, each moved by its pose (rotation quaternion, translation) into the file's common
frame and merged; colours scaled from their limits to 8 bits when every scan has them; points
marked invalid (cartesianInvalidState, sphericalInvalidState) skipped. pye57 is imported only
when such a file is read, so the add-on loads where it has no wheel (Intel Macs, ARM Linux)."""

from pathlib import Path

import numpy as np

from ...reading import first_line
from .scan import PointCloudError, Scan, eight_bit, finite_scan

INSTALL = "pip install pye57==0.4.19 (pinned in requirements.txt)"
CARTESIAN = ("cartesianX", "cartesianY", "cartesianZ")
SPHERICAL = ("sphericalRange", "sphericalAzimuth", "sphericalElevation")
COLOURS = ("colorRed", "colorGreen", "colorBlue")
CHUNK = 1 << 20  # points read at a time: buffers of a few tens of MB whatever the scan's size


def read_e57_scan(path: Path) -> Scan:
    """The merged points of every scan of an E57 file, in the file's common frame."""
    try:
        from pye57 import libe57
    except ImportError:
        raise PointCloudError(f"{path}: reading .e57 needs the pye57 package, which has no wheel for this platform "
                              f"in the extension; in a toolkit Python, install it with {INSTALL}") from None
    errors = (libe57.E57Exception, RuntimeError, ValueError, TypeError, IndexError, OverflowError, MemoryError)
    try:
        image = libe57.ImageFile(str(path), "r")
    except errors as failure:
        raise PointCloudError(f"{path}: not a readable E57 file, or a truncated one ({first_line(failure)})") from None
    scans, index = [], 0
    try:
        data3d = image.root()["data3D"]
        for index in range(data3d.childCount()):
            scans.append(_scan(path, libe57, image, data3d[index], index))
    except PointCloudError:
        raise
    except errors as failure:
        raise PointCloudError(f"{path}: scan {index} cannot be read, the file is corrupt or truncated "
                              f"({first_line(failure)})") from None
    finally:
        image.close()
    if not scans:
        raise PointCloudError(f"{path}: no scans (its data3D holds none)")
    points = np.concatenate([points for points, _ in scans])
    colors = np.concatenate([colors for _, colors in scans]) if all(c is not None for _, c in scans) else None
    return finite_scan(path, points, colors, None, "valid point")


def _scan(path: Path, libe57, image, node, index: int) -> tuple[np.ndarray, np.ndarray | None]:
    """(points (n, 3) in the file's frame, colours (n, 3) uint8 or None) of one scan's valid points."""
    points = node["points"]
    prototype = libe57.StructureNode(points.prototype())
    fields = {prototype.get(k).elementName() for k in range(prototype.childCount())}
    if set(CARTESIAN) <= fields:
        coordinates, state = CARTESIAN, "cartesianInvalidState"
    elif set(SPHERICAL) <= fields:
        coordinates, state = SPHERICAL, "sphericalInvalidState"
    else:
        raise PointCloudError(f"{path}: scan {index} has neither cartesian nor spherical coordinates (fields "
                              f"{', '.join(sorted(fields))})")
    names = [*coordinates, *(COLOURS if set(COLOURS) <= fields else ()), *((state,) if state in fields else ())]
    columns = _read(path, libe57, image, points, names)
    valid = columns.pop(state) == 0 if state in columns else slice(None)
    xyz = np.stack([columns[name][valid] for name in coordinates], axis=1)
    if coordinates == SPHERICAL:
        distance, azimuth, elevation = xyz.T
        xyz = np.stack([distance * np.cos(elevation) * np.cos(azimuth), distance * np.cos(elevation) * np.sin(azimuth),
                        distance * np.sin(elevation)], axis=1)
    rotation, translation = _pose(path, node, index)
    colors = None
    if COLOURS[0] in columns:
        rgb = np.stack([columns[name][valid] for name in COLOURS], axis=1)
        low, high = _limits(node, prototype)
        colors = eight_bit(np.clip((rgb - low) / (high - low), 0, 1)) if high > low else eight_bit(rgb)
    return xyz @ rotation.T + translation, colors


def _read(path: Path, libe57, image, points, names: list[str]) -> dict[str, np.ndarray]:
    """name -> (n,) float64 of these fields of a compressed vector, read a chunk at a time."""
    count = points.childCount()
    capacity = max(1, min(count, CHUNK))
    buffers, chunks = {name: np.empty(capacity) for name in names}, {name: [] for name in names}
    sources = libe57.VectorSourceDestBuffer()
    for name, buffer in buffers.items():
        sources.append(libe57.SourceDestBuffer(image, name, buffer, capacity, True, True))
    reader = points.reader(sources)
    try:
        read = 0
        while (got := reader.read()) > 0:
            read += got
            for name, buffer in buffers.items():
                chunks[name].append(buffer[:got].copy())
    finally:
        reader.close()
    if read != count:
        raise PointCloudError(f"{path}: {read} points where a scan's header promises {count}; "
                              "the file is truncated")
    return {name: np.concatenate(parts) if parts else np.zeros(0) for name, parts in chunks.items()}


def _pose(path: Path, node, index: int) -> tuple[np.ndarray, np.ndarray]:
    """(3 x 3 rotation, translation) of a scan's pose: its points to the file's common frame."""
    pose = node["pose"] if node.isDefined("pose") else None
    rotation = pose["rotation"] if pose is not None and pose.isDefined("rotation") else None
    translation = pose["translation"] if pose is not None and pose.isDefined("translation") else None
    w, x, y, z = ([rotation[axis].value() for axis in "wxyz"] if rotation is not None else [1.0, 0.0, 0.0, 0.0])
    norm = float(np.sqrt(w * w + x * x + y * y + z * z))
    if not np.isfinite(norm) or norm < 1e-9:
        raise PointCloudError(f"{path}: scan {index}'s pose rotation ({w}, {x}, {y}, {z}) is not a rotation "
                              "quaternion")
    w, x, y, z = w / norm, x / norm, y / norm, z / norm
    matrix = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                       [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                       [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    offset = np.array([translation[axis].value() for axis in "xyz"] if translation is not None else [0.0] * 3)
    return matrix, offset


def _limits(node, prototype) -> tuple[float, float]:
    """(lowest, highest) colour value of a scan: its colorLimits, else its prototype's bounds."""
    if node.isDefined("colorLimits"):
        limits = node["colorLimits"]
        return float(limits["colorRedMinimum"].value()), float(limits["colorRedMaximum"].value())
    red = prototype["colorRed"]
    if hasattr(red, "scaledMinimum"):
        return float(red.scaledMinimum()), float(red.scaledMaximum())
    return float(red.minimum()), float(red.maximum())
