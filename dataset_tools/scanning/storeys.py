"""The storeys of a canonical scan (metres, z up, the lowest floor near z = 0), from the height
levels of its horizontal surfaces: a floor is a large level with walls rising above it and
nothing below it (the slab, or the ground); a ceiling the other way round.

Surfaces are found on a sparse voxel grid, never per point: a voxel is *horizontal* when its
column holds nothing a hand's width above and below it (a floor, a ceiling, a table top), so
walls, which fill their columns from floor to ceiling, never are. `split_rooms` (rooms.py)
reads the same voxels from above.
"""

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from ..errors import InputError

LEVEL_CELL = 0.1  # m: top-down cells of the level histogram
LEVEL_BIN = 0.03  # m: height bins; a scanner's noise on a floor stays within two
CLEAR_FROM, CLEAR_TO = 3, 7  # bins: a horizontal voxel has nothing 9 to 21 cm above and below it in its column
MIN_FLOOR_AREA = 2.0  # m^2 of a level's cells: a stair tread (0.3 m^2) or a landing (1-2 m^2) is no floor
MIN_FLOOR_SHARE = 0.1  # of the largest floor's area: a table or a bed top never passes as a floor
MIN_STOREY_HEIGHT = 1.8  # m between two storeys' floors: a step in a floor (up to 0.45 m) stays in its storey
SIDE_REACH = 3  # cells (30 cm): the walls standing on a level's edge count as its sides
FLOOR_RATIO = 3.0  # a floor has this many more non-horizontal voxels just above it than just below
CEILING_SNAP = LEVEL_BIN  # m: the highest ceiling level this close below a storey's top is its ceiling
TOP_POINTS = 50  # points in a height bin: the highest such bin of a storey holds its ceiling
MAX_RASTER_CELLS = 16_000_000  # top-down cells (200 x 200 m at 5 cm): a few arrays of them stay under 1 GB
OPEN_TOP_HEIGHT = 2.6  # m above the floor: a room's top where the scan saw no ceiling (generated rooms: 2.2 to 3.5)
MARGIN = 0.1  # m of noise kept below a floor and above a ceiling (half the slab where it is thinner)


class StoreyError(InputError):
    """A scan whose storeys cannot be found (no floor in it, or too wide to raster); the message says
    what was measured."""


@dataclass
class StoreySplit:
    index: int
    floor_z: float  # m: the storey's main floor (the largest level; a raised step lies above it)
    ceiling_z: float  # m: its highest ceiling (under a roof: the collar or the ridge, not the knee)
    mask: np.ndarray  # (n,) bool over the points given: floor_z - margin <= z <= ceiling_z + margin
    ceiling_seen: bool = True  # False: no ceiling level in its points (the scan stops below it); ceiling_z: their top


@dataclass
class Voxels:
    """The occupied voxels of a point set: integer (i, j, k) of each, whether it is horizontal,
    and the voxel of every point."""

    ijk: np.ndarray  # (m, 3) int64, from `origin` in steps of (cell, cell, dz)
    horizontal: np.ndarray  # (m,) bool
    of_point: np.ndarray  # (n,) int64 index into ijk
    origin: np.ndarray  # (3,) float64
    cell: float
    dz: float

    @property
    def shape2d(self) -> tuple[int, int]:
        return int(self.ijk[:, 0].max()) + 1, int(self.ijk[:, 1].max()) + 1


def voxelize(points: np.ndarray, cell: float, dz: float) -> Voxels:
    """Sparse voxels of (n, 3) points and which are horizontal (sorted keys and binary
    searches, so 1 M points take a fraction of a second)."""
    points = np.asarray(points, dtype=np.float64)
    origin = points.min(axis=0)
    ijk = np.floor((points - origin) / [cell, cell, dz]).astype(np.int64)
    span = ijk.max(axis=0) + 1
    if span[0] * span[1] > MAX_RASTER_CELLS:
        size = np.ptp(points, axis=0)
        raise StoreyError(f"points: they span {size[0]:.0f} x {size[1]:.0f} m, {span[0] * span[1]:,} cells of "
                          f"{cell * 100:g} cm seen from above (at most {MAX_RASTER_CELLS:,}); crop the scan to the "
                          "building or drop the points far outside its rooms (rays through windows), in metres")
    depth = span[2] + 2 * CLEAR_TO  # padded so a column's search never reaches the next column
    keys = (ijk[:, 0] * span[1] + ijk[:, 1]) * depth + ijk[:, 2] + CLEAR_TO
    unique, of_point = np.unique(keys, return_inverse=True)

    def clear(lo, hi):  # no occupied voxel from lo to hi bins above (below, negative) each voxel in its column
        return np.searchsorted(unique, unique + hi, "right") == np.searchsorted(unique, unique + lo)

    horizontal = clear(CLEAR_FROM, CLEAR_TO) & clear(-CLEAR_TO, -CLEAR_FROM)
    k = unique % depth - CLEAR_TO
    column = unique // depth
    voxel_ijk = np.column_stack([column // span[1], column % span[1], k])
    return Voxels(voxel_ijk, horizontal, of_point.reshape(-1), origin, cell, dz)


@dataclass
class Level:
    z: float  # m, the median height of its points
    area: float  # m^2 of cells it covers
    above: int  # non-horizontal voxels just above it, near its cells
    below: int

    @property
    def is_floor(self) -> bool:
        return self.above > FLOOR_RATIO * self.below and self.above > 0

    @property
    def is_ceiling(self) -> bool:
        return self.below > FLOOR_RATIO * self.above and self.below > 0


def horizontal_levels(points: np.ndarray, voxels: Voxels | None = None) -> list[Level]:
    """The height levels of a scan's horizontal surfaces covering at least 0.5 m^2, lowest first."""
    voxels = voxels if voxels is not None else voxelize(points, LEVEL_CELL, LEVEL_BIN)
    ijk, flat = voxels.ijk, voxels.horizontal
    nx, ny = voxels.shape2d
    nz = int(ijk[:, 2].max()) + 1
    cells = ijk[flat, 0] * ny + ijk[flat, 1]
    # cells with a horizontal voxel in bins k-1..k+1: a noisy floor spread over two bins counts once
    spread = np.unique(np.concatenate([(ijk[flat, 2] + d) * (nx * ny) + cells for d in (-1, 0, 1)]))
    area = np.bincount(np.clip(spread // (nx * ny), 0, nz - 1), minlength=nz) * voxels.cell ** 2
    left = np.r_[-1.0, area[:-1]]  # of a plateau of equal bins, the first is the peak
    peaks = np.flatnonzero((area >= 0.5) & (area == ndimage.maximum_filter1d(area, 7)) & (area > left))
    point_z, point_flat = points[:, 2], flat[voxels.of_point]
    point_k = ijk[voxels.of_point, 2]
    walls = np.flatnonzero(~flat)
    walls = walls[np.argsort(ijk[walls, 2], kind="stable")]
    wall_k = ijk[walls, 2]
    levels = []
    for k in peaks:
        near = flat & (np.abs(ijk[:, 2] - k) <= 1)
        covered = np.zeros((nx, ny), dtype=bool)
        covered[ijk[near, 0], ijk[near, 1]] = True
        sides = ndimage.maximum_filter(covered, size=2 * SIDE_REACH + 1)
        counts = []
        for lo, hi in ((k + 2, k + CLEAR_TO), (k - CLEAR_TO, k - 2)):
            band = walls[np.searchsorted(wall_k, lo):np.searchsorted(wall_k, hi, "right")]
            counts.append(int(sides[ijk[band, 0], ijk[band, 1]].sum()))
        on_level = point_flat & (np.abs(point_k - k) <= 1)
        levels.append(Level(float(np.median(point_z[on_level])), float(area[k]), *counts))
    return levels


def split_storeys(points) -> list[StoreySplit]:
    """The storeys of canonical (n, 3) points, lowest first: each floor is a large horizontal
    level with walls above it; storeys' floors are at least MIN_STOREY_HEIGHT apart, so neither
    the treads of a staircase nor a step in a floor make one. A point belongs to the storey
    between whose floor and ceiling it lies (within MARGIN); points in a slab go to neither."""
    points = np.asarray(points, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 3 or len(points) == 0:
        raise StoreyError(f"points: need an (n, 3) array of canonical metres, got shape {points.shape}")
    levels = horizontal_levels(points)
    floors = [level for level in levels if level.is_floor]
    largest = max((level.area for level in floors), default=0.0)
    storey_floors: list[float] = []
    for level in sorted(floors, key=lambda level: -level.area):
        if level.area >= max(MIN_FLOOR_AREA, MIN_FLOOR_SHARE * largest) and all(
                abs(level.z - z) >= MIN_STOREY_HEIGHT for z in storey_floors):
            storey_floors.append(level.z)
    if not storey_floors:
        widest = max(levels, key=lambda level: level.area, default=None)
        found = "it has no horizontal level" if widest is None else (
            f"its widest horizontal level covers {widest.area:.1f} m^2 at z = {widest.z:.2f} m with {widest.above} "
            f"wall voxels above and {widest.below} below")
        raise StoreyError(f"no floor level found in {len(points)} points spanning z {points[:, 2].min():.2f} to "
                          f"{points[:, 2].max():.2f} m: {found} (a floor covers {MIN_FLOOR_AREA:g} m^2 with walls "
                          "standing on it); are the points in metres with z up?")
    storey_floors.sort()
    ceilings = np.array([level.z for level in levels if level.is_ceiling])
    z = points[:, 2]
    storeys = []
    for index, floor in enumerate(storey_floors):
        above = storey_floors[index + 1] if index + 1 < len(storey_floors) else np.inf
        top = _top(z[(z >= floor) & (z < above - 0.05)], floor)
        candidates = ceilings[(ceilings > floor + 1.0) & (ceilings <= top + 0.05)]
        if np.isinf(above):  # the top storey: under a roof its ridge is higher than any flat ceiling
            ceiling = float(candidates.max()) if len(candidates) and top - candidates.max() <= CEILING_SNAP else top
        else:  # under a slab: its ceiling is flat; the stairs' treads rise above it into the slab
            ceiling = float(candidates.max()) if len(candidates) else top
        lower = MARGIN if index == 0 else min(MARGIN, (floor - storeys[-1].ceiling_z) / 2)
        upper = MARGIN if np.isinf(above) else min(MARGIN, (above - ceiling) / 2)
        storeys.append(StoreySplit(index, floor, ceiling, (z >= floor - lower) & (z <= ceiling + upper),
                                   len(candidates) > 0))
    return storeys


def _top(z: np.ndarray, floor: float) -> float:
    """The highest point of a storey's heights `z` with TOP_POINTS others within a bin below it
    (a stray point above the ceiling is not its top; a small room's ceiling seen little is)."""
    if len(z) == 0:
        return floor
    bins = np.floor((z - floor) / LEVEL_BIN).astype(np.int64)
    counts = np.bincount(bins)
    dense = np.flatnonzero(counts >= min(TOP_POINTS, len(z)))
    return float(z[bins == dense.max()].max())
