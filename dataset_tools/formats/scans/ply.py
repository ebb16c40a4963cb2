"""Scans in PLY files: the vertices of any PLY (ASCII or binary of either byte order, float or
double coordinates), their colours and our `semantic_class`; normals and other properties are
ignored."""

from pathlib import Path

import numpy as np

from ..ply import class_column, read_vertices, xyz_columns
from .scan import PointCloudError, Scan, eight_bit, finite_scan

COLOUR_NAMES = (("red", "green", "blue"), ("diffuse_red", "diffuse_green", "diffuse_blue"), ("r", "g", "b"))


def read_ply_scan(path: Path) -> Scan:
    """The vertices of a PLY file as a Scan: x, y, z; red, green, blue (uchar as they are,
    ushort scaled from 0..65535, float from 0..1) when present; `semantic_class` as classes."""
    columns = read_vertices(path, PointCloudError)
    points = xyz_columns(path, columns, PointCloudError)
    names = next((names for names in COLOUR_NAMES if set(names) <= set(columns)), None)
    colors = None if names is None else eight_bit(np.stack([columns[name] for name in names], axis=1))
    classes = class_column(path, columns["semantic_class"], PointCloudError) if "semantic_class" in columns else None
    return finite_scan(path, points, colors, classes, "vertex")
