"""The points of a scan far outside its rooms: a laser scanner's rays through doors and windows,
which stretch every grid over what is not the building. Canonical metres, z up; the rooms from
the walls seen from above, so a room of any shape and a building of any size work the same."""

import numpy as np
from scipy import ndimage

from .surfaces import NORMAL_REACH, Sample, big_planes

OUTSIDE_MARGIN = 0.5  # m beyond the walls seen from above: outside the rooms
FOOTPRINT_CELL = 0.1  # m of the top-down grid of walls
FOOTPRINT_CELLS = 4_000_000
SPARSE_BEYOND = 0.1  # of the points per cell between the outermost walls: behind one, a space only glimpsed
DENSITY_CELL = 0.25  # m of the top-down cells the points per cell are counted in
MIN_ENCLOSED = 1.0  # m2 a wall component must enclose to be the walls of rooms
OVERHEAD = 1.8  # m above the lowest floor: horizontal surfaces this high are ceilings and upper floors


def beyond_rooms(sample: Sample, points: np.ndarray) -> np.ndarray:
    """(n,) bool over `points` (canonical metres): beyond the rooms by more than OUTSIDE_MARGIN,
    from the walls of `sample` (the same points' voxels): outside the walls seen from above, or
    beyond an outermost wall with only sparse points behind it."""
    walls = np.abs(sample.normals[:, 2]) < np.sin(np.radians(15))
    if walls.sum() < 20:
        return np.zeros(len(points), bool)
    overhead = (np.abs(sample.normals[:, 2]) > np.cos(np.radians(15))) & (sample.points[:, 2] > OVERHEAD)
    return (_beyond_footprint(sample.points[walls, :2], sample.points[overhead, :2], points, sample.voxel)
            | _beyond_outer_walls(sample, points))


def _beyond_footprint(xy: np.ndarray, overhead: np.ndarray, points: np.ndarray, voxel: float) -> np.ndarray:
    """Outside a top-down grid of the wall points `xy` (gaps of a door closed, filled inside) and
    of the ceilings `overhead` (x, y) grown by NORMAL_REACH voxels (within that of a wall their
    normals lean, so they stop that short of it), when the walls enclose a room at all: a
    building's sparse walls seldom close every ring, but rays through its windows find no
    ceiling outside."""
    low, high = xy.min(axis=0) - 2 * OUTSIDE_MARGIN, xy.max(axis=0) + 2 * OUTSIDE_MARGIN
    cell = max(FOOTPRINT_CELL, float(np.sqrt((high - low).prod() / FOOTPRINT_CELLS)))
    shape = np.ceil((high - low) / cell).astype(int) + 1
    occupied = np.zeros(shape, bool)
    occupied[tuple(np.floor((xy - low) / cell).astype(int).T)] = True
    reach = max(1, int(round(OUTSIDE_MARGIN / cell)))
    disk = np.hypot(*np.mgrid[-reach:reach + 1, -reach:reach + 1]) <= reach
    closed = ndimage.binary_closing(np.pad(occupied, reach + 1), disk)[reach + 1:-reach - 1, reach + 1:-reach - 1]
    footprint = _enclosing(closed, cell)
    if footprint is None:  # walls that enclose nothing (a single view of a corner): no rooms to be outside of
        return np.zeros(len(points), bool)
    covered = np.zeros(shape, bool)
    at = np.floor((overhead - low) / cell).astype(int)
    covered[tuple(at[((at >= 0) & (at < shape)).all(axis=1)].T)] = True
    covered = ndimage.binary_closing(np.pad(covered, reach + 1), disk)[reach + 1:-reach - 1, reach + 1:-reach - 1]
    covered = ndimage.binary_dilation(covered, iterations=max(1, int(round(NORMAL_REACH * voxel / cell))))
    footprint = ndimage.binary_fill_holes(footprint | covered)
    distance = ndimage.distance_transform_edt(~footprint) * cell
    at = np.floor((points[:, :2] - low) / cell).astype(int)
    within = ((at >= 0) & (at < shape)).all(axis=1)
    beyond = np.ones(len(points), bool)
    beyond[within] = distance[tuple(at[within].T)] > OUTSIDE_MARGIN
    return beyond


def _beyond_outer_walls(sample: Sample, points: np.ndarray) -> np.ndarray:
    """Beyond the outermost big wall along x or y where the points behind it are sparse: a
    single scan's rays through an opening into a space it only glimpses (whose scattered hits,
    closed, look like walls from above). A wing or a room scanned as densely stays."""
    beyond = np.zeros(len(points), bool)
    for k in range(2):
        planes = big_planes(sample, np.eye(3)[k], refine=False)
        if len(planes.offsets) == 0:
            continue
        heights = points[:, k]
        inside = (heights >= planes.offsets.min()) & (heights <= planes.offsets.max())
        for side in (heights < planes.offsets.min() - OUTSIDE_MARGIN, heights > planes.offsets.max() + OUTSIDE_MARGIN):
            if side.any() and _density(points[side]) < SPARSE_BEYOND * _density(points[inside]):
                beyond |= side
    return beyond


def _density(points: np.ndarray) -> float:
    """Points per occupied cell of a DENSITY_CELL grid seen from above."""
    if len(points) == 0:
        return 0.0
    cells = np.unique(np.floor(points[:, :2] / DENSITY_CELL).astype(np.int64), axis=0)
    return len(points) / len(cells)


def _enclosing(walls: np.ndarray, cell: float) -> np.ndarray | None:
    """The area (2D bool) of the wall components that enclose a room (MIN_ENCLOSED m2 or more),
    filled: the rooms' walls enclose them, a facade seen through a window or a stray wall piece
    encloses nothing. Each building of several, or each part of one the doorways split, counts."""
    labels, count = ndimage.label(walls)
    sizes = np.bincount(labels.ravel(), minlength=count + 1)[1:]
    rooms = np.zeros(walls.shape, bool)
    for component in np.flatnonzero(sizes >= MIN_ENCLOSED / cell ** 2) + 1:
        area = ndimage.binary_fill_holes(labels == component)
        if (area.sum() - sizes[component - 1]) * cell ** 2 >= MIN_ENCLOSED:
            rooms |= area
    return rooms if rooms.any() else None
