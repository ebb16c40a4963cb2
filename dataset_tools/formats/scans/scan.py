"""What every scan reader returns and raises, and the steps they share: colours to 8 bits, and
points with a NaN or infinite coordinate dropped with their colours and classes."""

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...errors import InputError


class PointCloudError(InputError):
    """A file that is not a point cloud we read; the message names the file and what is wrong."""


@dataclass
class Scan:
    """A scan as its file holds it: every finite point, in the file's own frame and units."""

    points: np.ndarray  # (n, 3) float64, in the FILE's own frame and units (never changed by the reader)
    colors: np.ndarray | None  # (n, 3) uint8 RGB, or None when the file has none
    classes: np.ndarray | None  # (n,) uint8 `semantic_class` when the file carries one (our labeled PLYs), else None
    path: Path

    def class_ids(self) -> np.ndarray:
        """(n,) uint8: the file's classes, or zeros (unlabeled) where it has none."""
        return self.classes if self.classes is not None else np.zeros(len(self.points), np.uint8)


def eight_bit(values: np.ndarray) -> np.ndarray:
    """(n, 3) colours of any numeric type as uint8: uint8 as they are, 16-bit unsigned integers
    scaled from 0..65535, floats scaled from 0..1 (or, where one exceeds 1, taken as 0..255),
    other integers clipped to 0..255."""
    values = np.asarray(values)
    if values.dtype == np.uint8:
        return values
    if values.dtype.kind == "u" and values.dtype.itemsize == 2:
        return np.round(values / 257.0).astype(np.uint8)
    floats = values.dtype.kind == "f"
    values = np.nan_to_num(values.astype(np.float64), nan=0.0, posinf=255.0, neginf=0.0)
    if floats and len(values) and values.max() <= 1.0:
        values = values * 255.0
    return np.clip(np.round(values), 0, 255).astype(np.uint8)


def finite_scan(path: Path, points: np.ndarray, colors: np.ndarray | None = None,
                classes: np.ndarray | None = None, what: str = "a point") -> Scan:
    """The Scan of the points read, those with a NaN or infinite coordinate dropped (organized
    PCD and E57 clouds mark the cells without a return so) with their colours and classes;
    refused when none is left. `what` says, for the message, what a point of this format is."""
    points = np.asarray(points, np.float64).reshape(-1, 3)
    if len(points) == 0:
        raise PointCloudError(f"{path}: no points (the file holds no {what})")
    keep = np.isfinite(points).all(axis=1)
    if not keep.any():
        raise PointCloudError(f"{path}: every one of its {len(points)} points has a NaN or infinite coordinate; "
                              "no point is left to read")
    if not keep.all():
        points = points[keep]
        colors = None if colors is None else colors[keep]
        classes = None if classes is None else classes[keep]
    return Scan(np.ascontiguousarray(points), colors, classes, path)
