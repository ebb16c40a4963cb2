"""Scan files in, one reader for every format we take: `read_scan_file(path) -> Scan` for PLY,
XYZ/TXT/PTS/CSV text, LAS/LAZ, E57 and PCD (one module each here), the points in the file's own
frame and units. laspy, lazrs and pye57 are imported only when a file of theirs is read, so the
add-on imports this package in Blender's own Python, which lacks them; PCD's LZF is our own
pure-Python lzf.py."""

from pathlib import Path

import numpy as np

from .e57 import read_e57_scan
from .las import read_las_scan
from .pcd import read_pcd_scan
from .ply import read_ply_scan
from .scan import PointCloudError, Scan
from .text import read_text_scan

__all__ = ["SCAN_SUFFIXES", "PointCloudError", "Scan", "check_scan_size", "read_scan_file"]

SCAN_SUFFIXES = (".ply", ".las", ".laz", ".e57", ".pcd", ".xyz", ".txt", ".pts", ".csv")
_READERS = {".ply": read_ply_scan, ".las": read_las_scan, ".laz": read_las_scan, ".e57": read_e57_scan,
            ".pcd": read_pcd_scan, ".xyz": read_text_scan, ".txt": read_text_scan, ".pts": read_text_scan,
            ".csv": read_text_scan}
MIN_POINTS = 100  # a room's scan holds tens of thousands; fewer cannot show a room
EXTENT = (0.5, 200.0)  # m: a room is larger than the first, a storey smaller than the second


def read_scan_file(path) -> Scan:
    """The finite points of the scan file at `path` (its suffix names the format, SCAN_SUFFIXES),
    with their colours and classes where it has them; points with a NaN or infinite coordinate
    are dropped. Refused (PointCloudError, naming the file and place) when it is not a readable
    file of its format, is truncated, or has no finite point."""
    path = Path(path)
    suffixes = ", ".join(SCAN_SUFFIXES)
    if path.is_dir():
        raise PointCloudError(f"{path}: a folder, not a point cloud (and no record: it has no record.json); "
                              f"give a scan file ({suffixes}) or a dataset's record folder")
    if not path.is_file():
        raise PointCloudError(f"{path}: no such file (give a scan file: {suffixes})")
    reader = _READERS.get(path.suffix.lower())
    if reader is None:
        raise PointCloudError(f"{path}: '{path.suffix}' is not a scan format we read; give one of {suffixes} "
                              "(XYZ text: rename it .xyz)")
    return reader(path)


def check_scan_size(points: np.ndarray, path) -> None:
    """Refuse a scan that cannot be of a room or a storey, before any work: too few points, or a
    size no room or storey has (with the likely unit mistake named). Coordinates are metres."""
    if len(points) < MIN_POINTS:
        raise PointCloudError(f"{path}: {len(points)} points; a scan of a room has thousands (at least {MIN_POINTS})")
    extent = float(np.ptp(points, axis=0).max())
    if extent > EXTENT[1]:
        raise PointCloudError(f"{path}: the points span {extent:.0f} units, more than a storey's {EXTENT[1]:.0f} m; "
                              "coordinates are read as metres: if the file is in millimetres or centimetres, "
                              "scale it by 0.001 or 0.01")
    if extent < EXTENT[0]:
        raise PointCloudError(f"{path}: the points span {extent:.3g} units, less than a room's {EXTENT[0]} m; "
                              "coordinates are read as metres: scale the file to metres")
