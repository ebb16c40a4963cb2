"""Reading the completed, labeled grids that `python -m ml predict` writes (docs/formats.md), as
labeled voxel centres: numpy only, for extraction and for the Blender add-on alike."""

import re
from pathlib import Path

import numpy as np

from ..classes import NUM_CLASSES
from ..errors import InputError
from ..reading import finite, npz_arrays

TO_SCAN = "to_scan"  # the array of the matrix from the prediction's grid frame to the scan's


class PredictionError(InputError):
    """A file that is not a readable prediction; the message says which and how to fix it."""


def read_prediction(path) -> tuple[np.ndarray, np.ndarray, float, np.ndarray]:
    """(centres (n, 3), classes (n,) int64, voxel size, to_scan (4, 4)) of the occupied voxels of
    the finest level of a *_prediction.npz: centres in the grid's frame, and the matrix that takes
    them into the scan's own frame and units (identity for a record's prediction, whose grid is
    the record's)."""
    path = Path(path)
    fix = "run `python -m ml predict` again"

    def finest(names):
        levels = sorted(int(name[6:]) for name in names if re.fullmatch(r"class_\d+", name))
        if not levels:
            raise PredictionError(f"{path}: no class_N arrays; not a prediction of `python -m ml predict`")
        return [f"{key}_{levels[-1]}" for key in ("class", "origin", "voxel_size")]

    arrays = npz_arrays(path, PredictionError, finest, fix, "prediction npz")
    (name, classes), (_, origin), (_, voxel_size) = arrays.items()
    if (classes.ndim != 3 or classes.dtype.kind not in "iu" or origin.shape != (3,) or voxel_size.shape != ()
            or origin.dtype.kind not in "iuf" or voxel_size.dtype.kind not in "iuf"):
        raise PredictionError(f"{path}: {name} must be a 3D grid of class ids with a 3-vector origin and a voxel size; "
                              f"{fix}")
    finite(origin.astype(np.float64), path, PredictionError, f"array '{name.replace('class', 'origin')}'", fix, False)
    voxel_size = float(voxel_size)
    if not 0 < voxel_size < np.inf:
        raise PredictionError(f"{path}: voxel size {voxel_size} is not a positive length; {fix}")
    if classes.size and not 0 <= classes.min() <= classes.max() < NUM_CLASSES:
        raise PredictionError(f"{path}: {name} holds class ids {classes.min()} to {classes.max()}, beyond the "
                              f"{NUM_CLASSES} classes 0 to {NUM_CLASSES - 1} of dataset_tools.classes; {fix}")
    index = np.argwhere(classes > 0)
    return (origin + (index + 0.5) * voxel_size, classes[tuple(index.T)].astype(np.int64), voxel_size,
            _to_scan(path, fix))


def _to_scan(path, fix: str) -> np.ndarray:
    """The prediction's `to_scan` matrix, checked: a finite 4x4 similarity transform."""
    arrays = npz_arrays(path, PredictionError, lambda names: [n for n in names if n == TO_SCAN], fix, "prediction npz")
    if TO_SCAN not in arrays:
        return np.eye(4)
    matrix = np.asarray(arrays[TO_SCAN], np.float64)
    finite(matrix, path, PredictionError, f"array '{TO_SCAN}'", fix, False)
    if matrix.shape != (4, 4) or not np.allclose(matrix[3], [0, 0, 0, 1]) or abs(np.linalg.det(matrix[:3, :3])) < 1e-12:
        raise PredictionError(f"{path}: array '{TO_SCAN}' is not a 4x4 transform with a last row 0 0 0 1; {fix}")
    return matrix
