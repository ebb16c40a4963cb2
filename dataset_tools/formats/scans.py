"""PLACEHOLDER for the scan reader (the real module reads every scanner format; it replaces this
file when the branches merge). Same interface, PLY only, so the add-on can be built against it."""

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .ply import read_point_cloud
from .point_clouds import PointCloudError

SCAN_SUFFIXES = (".ply", ".las", ".laz", ".e57", ".pcd", ".xyz", ".txt", ".pts", ".csv")


@dataclass
class Scan:
    points: np.ndarray            # (n, 3) float64, in the file's own frame and units
    colors: np.ndarray | None     # (n, 3) uint8 RGB, or None when the file has none
    classes: np.ndarray | None    # (n,) uint8 `semantic_class` when the file carries one, else None
    path: Path


def read_scan_file(path) -> Scan:
    """The scan in `path` (placeholder: PLY only, no colours)."""
    path = Path(path)
    if path.suffix.lower() != ".ply":
        raise PointCloudError(f"{path}: this placeholder reader reads .ply only")
    points, classes = read_point_cloud(path)
    return Scan(points, None, classes, path)
