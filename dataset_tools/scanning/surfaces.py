"""The surfaces of a scan in any unit and orientation: a voxel subsample with normals, planes as
peaks along a direction, walls' direction about an up axis, and which way the objects stand.

Planes are peaks of a histogram of the points whose normal lies along one direction: a floor
level gathers every room's floor and clutter (many small planes) never outweighs it. Tolerances
are in voxels, so nothing here needs the unit.
"""

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

SAMPLE_VOXELS = 60_000  # voxels of the subsample every search runs on: about 0.1 m in a house
MAX_CELLS = 4_000_000  # of the normals' dense grid: the voxel grows before the grid outgrows memory
NORMAL_REACH = 2  # voxels each way for normals: 5 voxels see across a wall, not through a room
FIT_DEGREES = 5.0  # normals within this of a direction belong to its planes
BIG_PLANE = 0.25  # of the largest plane along a direction: a floor, a ceiling or a wall, not furniture
BAND_VOXELS = 1.5  # a plane's points lie within this of it (noise and a voxel's rounding)
PLANAR = 0.02  # a part whose thinnest spread (variance) is under this of its middle one is a plane


@dataclass
class Sample:
    """One point per occupied voxel: `points` (m, 3) the centroids of the scan's points in it,
    `normals` (m, 3) of the occupied voxels, `index` (m, 3) their grid cells, `voxel` the side."""

    points: np.ndarray
    normals: np.ndarray
    index: np.ndarray
    voxel: float


def _linear(keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    span = keys.max(axis=0) + 1
    return (keys[:, 0] * span[1] + keys[:, 1]) * span[2] + keys[:, 2], span


def voxel_sample(points: np.ndarray, voxels: int = SAMPLE_VOXELS) -> Sample:
    """About `voxels` voxel centroids of (n, 3) `points` with their normals; the voxel follows the
    scan's surface area, whatever its unit. Deterministic: a grid, no random draws. The 0.5 %
    farthest along each axis (rays through windows) stay out."""
    probe = points[:: max(1, len(points) // 200_000)]
    low, high = np.percentile(probe, [0.5, 99.5], axis=0)
    margin = 0.05 * float((high - low).max()) + 1e-12
    low, high = low - margin, high + margin
    inside = points[((points >= low) & (points <= high)).all(axis=1)]
    probe = probe[((probe >= low) & (probe <= high)).all(axis=1)]
    extent = high - low
    smallest = float((extent.prod() / MAX_CELLS) ** (1 / 3))
    voxel = float(extent.max()) / 200
    for _ in range(3):  # the count of a surface's voxels goes as 1 / voxel**2
        count = len(np.unique(_linear(np.floor((probe - low) / voxel).astype(np.int64))[0]))
        voxel = max(smallest, voxel * np.sqrt(count / voxels))
    keys = np.floor((inside - low) / voxel).astype(np.int64)
    linear, span = _linear(keys)
    cells, inverse, counts = np.unique(linear, return_inverse=True, return_counts=True)
    centroids = np.stack([np.bincount(inverse, inside[:, a]) for a in range(3)], axis=1) / counts[:, None]
    index = np.stack([cells // (span[1] * span[2]), cells // span[2] % span[1], cells % span[2]], axis=1)
    return Sample(centroids, centroid_normals(index, centroids - low), index, voxel)


def centroid_normals(index: np.ndarray, centroids: np.ndarray, reach: int = NORMAL_REACH) -> np.ndarray:
    """(m, 3) unit normals of occupied voxels `index`: the least-variance direction of the
    centroids within `reach` voxels each way. Centroids, not voxel centres: a plane lying across
    two layers of voxels (a tilt, noise) keeps its normal, where the centres' terraces lean it to
    the grid's axes. Box filters over the grid, as `geometry.estimate_normals`."""
    shape = tuple(index.max(axis=0) + 1)
    at = tuple(index.T)
    size = 2 * reach + 1
    centred = (centroids - centroids.mean(axis=0)).astype(np.float32)  # float32 sums: centred stay exact enough

    def summed(values: np.ndarray) -> np.ndarray:
        grid = np.zeros(shape, np.float32)
        grid[at] = values
        return ndimage.uniform_filter(grid, size, mode="constant")[at].astype(np.float64)

    count = summed(np.ones(len(index), np.float32))
    mean = np.stack([summed(centred[:, a]) for a in range(3)], axis=1) / count[:, None]
    covariance = np.empty((len(index), 3, 3), np.float32)
    for a in range(3):
        for b in range(a, 3):
            product = summed(centred[:, a] * centred[:, b]) / count
            covariance[:, a, b] = covariance[:, b, a] = product - mean[:, a] * mean[:, b]
    return np.linalg.eigh(covariance)[1][:, :, 0].astype(np.float64)


def refine_direction(normals: np.ndarray, direction: np.ndarray, degrees: float = FIT_DEGREES):
    """(direction, mask): the mean axis of the normals within `degrees` of `direction` (its sign
    kept), and which normals those are."""
    along = np.abs(normals @ direction) > np.cos(np.radians(degrees))
    if along.sum() < 3:
        return direction, along
    chosen = normals[along]
    refined = np.linalg.eigh(chosen.T @ chosen)[1][:, -1]
    return refined * np.sign(refined @ direction), along


def planes_along(heights: np.ndarray, voxel: float, min_points: int = 20) -> tuple[np.ndarray, np.ndarray]:
    """Planes among points at `heights` along one direction: (offsets, masses), largest first; the
    peaks of their histogram (bins of a voxel, three bins summed)."""
    if len(heights) == 0:
        return np.zeros(0), np.zeros(0, np.int64)
    low = heights.min()
    histogram = np.bincount(np.floor((heights - low) / voxel).astype(np.int64))
    summed = histogram + np.r_[0, histogram[:-1]] + np.r_[histogram[1:], 0]
    peak = np.flatnonzero((summed >= np.r_[0, summed[:-1]]) & (summed > np.r_[summed[1:], 0]) & (summed >= min_points))
    order = np.argsort(-summed[peak], kind="stable")
    return low + (peak[order] + 0.5) * voxel, summed[peak[order]]


@dataclass
class Planes:
    """The big planes along one unit `direction`: `offsets` and `masses` (voxels), largest first."""

    direction: np.ndarray
    offsets: np.ndarray
    masses: np.ndarray


def big_planes(sample: Sample, direction: np.ndarray, share: float = BIG_PLANE, refine: bool = True) -> Planes:
    """Planes along `direction` (refined to its normals unless not `refine`) holding at least
    `share` of the largest."""
    if refine:
        direction, along = refine_direction(sample.normals, direction)
    else:
        along = np.abs(sample.normals @ direction) > np.cos(np.radians(FIT_DEGREES))
    offsets, masses = planes_along(sample.points[along] @ direction, sample.voxel)
    keep = masses >= share * masses[0] if len(masses) else np.zeros(0, bool)
    return Planes(direction, offsets[keep], masses[keep])


def plane_points(sample: Sample, direction: np.ndarray, offset: float) -> np.ndarray:
    """The points of the plane at `offset` along `direction`: those in its band with normals
    along it, fitted and trimmed to ever closer to the fit, so that a second surface in the band
    (a ceiling a few centimetres higher next door, a wall's other face) drops out."""
    along = np.abs(sample.normals @ direction) > np.cos(np.radians(FIT_DEGREES))
    inliers = sample.points[along & (np.abs(sample.points @ direction - offset) < BAND_VOXELS * sample.voxel)]
    for keep in (1.0, 0.5, 0.25):
        if len(inliers) < 3:
            break
        centre = inliers.mean(axis=0)
        normal = np.linalg.svd(inliers - centre, full_matrices=False)[2][-1]
        inliers = inliers[np.abs((inliers - centre) @ normal) < keep * sample.voxel]
    return inliers


def fit_direction(sample: Sample, planes: Planes) -> np.ndarray:
    """The common normal of the big parallel `planes` (sign of theirs): each plane fitted to its
    points (a mean of normals is a degree off on a voxel grid), then the size-weighted median of
    their lean, as a plane of two levels (ceilings a few centimetres apart) fits leaning."""
    u, w = basis(planes.direction)
    leans, weights = [], []
    for offset in planes.offsets:
        points = plane_points(sample, planes.direction, offset)
        if len(points) >= 3:
            normal = np.linalg.svd(points - points.mean(axis=0), full_matrices=False)[2][-1]
            normal *= np.sign(normal @ planes.direction)
            leans.append([normal @ u, normal @ w])
            weights.append(len(points))
    if not leans:
        return planes.direction
    lean = np.array([weighted_median(np.array(leans)[:, a], np.array(weights)) for a in range(2)])
    normal = planes.direction + lean[0] * u + lean[1] * w
    return normal / np.linalg.norm(normal)


def weighted_median(values: np.ndarray, weights: np.ndarray) -> float:
    order = np.argsort(values)
    cumulative = np.cumsum(weights[order])
    return float(values[order][np.searchsorted(cumulative, 0.5 * cumulative[-1])])


def fit_offset(heights: np.ndarray, offset: float, voxel: float) -> float:
    """A plane's offset to well under a voxel: the median of the heights in its band, twice."""
    for width in (BAND_VOXELS * voxel, 0.5 * voxel):
        near = heights[np.abs(heights - offset) < width]
        if len(near) == 0:
            break
        offset = float(np.median(near))
    return offset


def basis(direction: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors completing `direction` to a right-handed frame."""
    u = np.cross(direction, [1.0, 0.0, 0.0] if abs(direction[0]) < 0.9 else [0.0, 1.0, 0.0])
    u /= np.linalg.norm(u)
    return u, np.cross(direction, u)


def wall_azimuth(sample: Sample, up: np.ndarray) -> float | None:
    """The walls' direction about `up` (radians, modulo 90 degrees, in [-pi/4, pi/4)) measured from
    `basis(up)[0]`: the normals of the vertical voxels give it to a degree, then a line fitted to
    each big wall's points (their size-weighted median) to a small part of one. None without walls."""
    u, w = basis(up)
    vertical = np.abs(sample.normals @ up) < np.sin(np.radians(FIT_DEGREES))
    if vertical.sum() < 20:
        return None
    azimuth = np.arctan2(sample.normals[vertical] @ w, sample.normals[vertical] @ u)
    angle = float(np.angle(np.exp(4j * azimuth).sum()) / 4)
    for _ in range(2):
        turns, weights = [], []
        for turn in (angle, angle + np.pi / 2):
            planes = big_planes(sample, np.cos(turn) * u + np.sin(turn) * w)
            for offset in planes.offsets:
                inliers = plane_points(sample, planes.direction, offset)
                if len(inliers) < 3:
                    continue
                flat = np.column_stack([inliers @ u, inliers @ w])
                normal = np.linalg.svd(flat - flat.mean(axis=0), full_matrices=False)[2][-1]
                turns.append((np.arctan2(normal[1], normal[0]) - angle + np.pi / 4) % (np.pi / 2) - np.pi / 4)
                weights.append(len(inliers))
        if not turns:
            break
        angle += weighted_median(np.array(turns), np.array(weights))  # a wall's two faces in one band fit turned
    return (angle + np.pi / 4) % (np.pi / 2) - np.pi / 4


def standing(sample: Sample, frames: list[Planes]) -> np.ndarray:
    """Which way things stand along each of `frames`' directions: (k,) in [-1, 1], the share of the
    objects (connected parts off every big plane, not themselves planar; weighted by size) that
    rest on a plane below them less the share that hang from one above. Furniture, doors and
    their frames stand on floors: along up the vote is clearly positive, along a wall it is
    mixed (things stand against walls on both sides), and down it is negative."""
    voxel = sample.voxel
    structural = np.zeros(len(sample.points), bool)
    heights = [sample.points @ planes.direction for planes in frames]
    for planes, height in zip(frames, heights):
        for offset in planes.offsets:
            structural |= np.abs(height - offset) < BAND_VOXELS * voxel
    loose = np.flatnonzero(~structural)
    if len(loose) < 20:
        return np.zeros(len(frames))
    grid = np.zeros(tuple(sample.index.max(axis=0) + 1), bool)
    grid[tuple(sample.index[loose].T)] = True
    labels, count = ndimage.label(grid, np.ones((3, 3, 3), bool))
    part = labels[tuple(sample.index[loose].T)] - 1
    sizes = np.bincount(part, minlength=count).astype(np.float64)
    counted = (sizes >= 5) & ~_planar(sample.points[loose], part, sizes)
    votes = np.zeros(len(frames))
    if sizes[counted].sum() == 0:
        return votes
    for k, (planes, height) in enumerate(zip(frames, heights)):
        offsets = np.sort(planes.offsets)
        if len(offsets) == 0:
            continue
        low = np.full(count, np.inf)
        high = np.full(count, -np.inf)
        np.minimum.at(low, part, height[loose])
        np.maximum.at(high, part, height[loose])
        below = low - offsets[np.clip(np.searchsorted(offsets, low) - 1, 0, len(offsets) - 1)]
        above = offsets[np.clip(np.searchsorted(offsets, high), 0, len(offsets) - 1)] - high
        rests = (below > -BAND_VOXELS * voxel) & (below < 3 * voxel)
        hangs = (above > -BAND_VOXELS * voxel) & (above < 3 * voxel)
        votes[k] = (sizes * counted * (rests & ~hangs)).sum() - (sizes * counted * (hangs & ~rests)).sum()
    return votes / sizes[counted].sum()


def _planar(points: np.ndarray, part: np.ndarray, sizes: np.ndarray) -> np.ndarray:
    """Which parts are flat (a slanted ceiling, a dormer's side): structure, not objects."""
    count = len(sizes)
    weight = np.maximum(sizes, 1)
    mean = np.stack([np.bincount(part, points[:, a], count) for a in range(3)], axis=1) / weight[:, None]
    offset = points - mean[part]
    covariance = np.empty((count, 3, 3))
    for a in range(3):
        for b in range(a, 3):
            covariance[:, a, b] = covariance[:, b, a] = np.bincount(part, offset[:, a] * offset[:, b], count) / weight
    spread = np.linalg.eigvalsh(covariance)
    return spread[:, 0] < PLANAR * spread[:, 1]
