"""The geometric rule, the third way to label a scan (beside the two networks): normals and
heights, as the mesh auto-label does it (dataset_tools.labeling.auto_label), on occupied voxels.

A surface bounds the room when nothing was scanned beyond it: a horizontal voxel lowest in its
column and in the room's lower half is floor, highest and in the upper half is ceiling (sloping
and highest: slanted ceiling), a vertical one
outermost along its normal's axis is wall; everything else is object. Windows, doors and door
frames lie in the walls and the rule cannot tell them apart: they come out as wall or object.
"""

import numpy as np

from dataset_tools.classes import CEILING, FLOOR, OBJECT, SLANTED_CEILING, WALL
from dataset_tools.geometry import estimate_normals

FLAT = np.cos(np.radians(10))  # |n_z| above this: horizontal (auto-label's 10 degrees)
UPRIGHT = np.sin(np.radians(10))  # |n_z| below this: vertical


def _extreme(index: np.ndarray, axis: int) -> tuple[np.ndarray, np.ndarray]:
    """(lowest, highest) along `axis` among the voxels of each line through the grid, within a voxel."""
    others = [a for a in range(3) if a != axis]
    lines, line = np.unique(index[:, others], axis=0, return_inverse=True)
    line = line.reshape(-1)
    low = np.full(len(lines), np.iinfo(np.int64).max)
    high = np.full(len(lines), -1)
    np.minimum.at(low, line, index[:, axis])
    np.maximum.at(high, line, index[:, axis])
    return index[:, axis] <= low[line] + 1, index[:, axis] >= high[line] - 1  # a surface may take two layers


def label_by_rule(occupied: np.ndarray, voxel_size: float) -> np.ndarray:
    """(x, y, z) uint8 classes of the occupied voxels of a scan grid (0 where empty)."""
    labels = np.zeros(occupied.shape, np.uint8)
    index = np.argwhere(occupied)
    if len(index) < 3:
        return labels
    normals = estimate_normals(index * voxel_size, voxel_size, 3)
    nz = np.abs(normals[:, 2])
    lowest, highest = _extreme(index, 2)
    # in the room's lower half (a column may lack a ceiling)
    low = index[:, 2] < (index[:, 2].min() + index[:, 2].max()) / 2
    classes = np.full(len(index), OBJECT, np.uint8)
    classes[(nz > FLAT) & lowest & low] = FLOOR
    classes[(nz > FLAT) & highest & ~low] = CEILING
    classes[(nz > UPRIGHT) & (nz <= FLAT) & highest & ~low] = SLANTED_CEILING
    upright = nz < UPRIGHT
    along_x = np.abs(normals[:, 0]) >= np.abs(normals[:, 1])
    for axis, chosen in ((0, along_x), (1, ~along_x)):
        first, last = _extreme(index, axis)
        classes[upright & chosen & (first | last)] = WALL
    labels[tuple(index.T)] = classes
    return labels
