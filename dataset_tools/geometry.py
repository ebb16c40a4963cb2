"""The one home of the geometric helpers over numpy arrays that the toolkit, the networks and the
add-on share: moving points, triangles' normals and areas, polygons' areas and the points they
contain, normals of voxel centres."""

import numpy as np


def transform_points(points: np.ndarray, matrix) -> np.ndarray:
    """(n, 3) points moved by the 4x4 affine `matrix` (a pose, a Blender object's world matrix)."""
    matrix = np.asarray(matrix, dtype=np.float64)
    return points @ matrix[:3, :3].T + matrix[:3, 3]


def similarity_scale(matrix) -> float:
    """The uniform scale of a 4x4 similarity transform (a rotation times a scale, and a shift):
    how lengths change under it."""
    return float(abs(np.linalg.det(np.asarray(matrix, np.float64)[:3, :3])) ** (1 / 3))


def transform_plane(normal, offset: float, matrix) -> tuple[np.ndarray, float]:
    """The plane n . x = offset moved by the 4x4 similarity `matrix`: (unit normal, offset)."""
    matrix = np.asarray(matrix, np.float64)
    normal = np.asarray(normal, np.float64)
    turned = matrix[:3, :3] @ normal / similarity_scale(matrix)
    on_plane = transform_points((normal * offset)[None], matrix)[0]
    return turned, float(turned @ on_plane)


def point_in_polygon(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """(n,) bool: whether each of (n, 2) points lies inside the (m, 2) polygon (even-odd rule)."""
    points, polygon = np.asarray(points, float), np.asarray(polygon, float)
    x, y = points[:, 0:1], points[:, 1:2]
    ax, ay = polygon[:, 0], polygon[:, 1]
    bx, by = np.roll(ax, -1), np.roll(ay, -1)
    crosses = ((ay > y) != (by > y)) & (x < (bx - ax) * (y - ay) / np.where(by != ay, by - ay, 1) + ax)
    return crosses.sum(axis=1) % 2 == 1


def polygon_area(polygon: np.ndarray) -> float:
    """Signed area (positive when counter-clockwise) of an (m, 2) polygon."""
    x, y = np.asarray(polygon, float).T
    return float(0.5 * (np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def triangle_normals_and_areas(triangles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit normals (m, 3) and areas (m,) of (m, 3, 3) triangles; degenerate ones get a zero normal."""
    cross = np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0])
    doubled = np.linalg.norm(cross, axis=1)
    normals = np.divide(cross, doubled[:, None], out=np.zeros_like(cross), where=doubled[:, None] > 0)
    return normals, doubled / 2.0


def surface_spacing(points: np.ndarray) -> float:
    """Typical spacing of (n, 3) points spread evenly over the sides of their bounding box, in
    their own units (a room's scan lies on its walls, floor and ceiling); 0 for no points or
    points on one line."""
    if len(points) == 0:
        return 0.0
    a, b, c = np.ptp(points, axis=0)
    return float(np.sqrt(2.0 * (a * b + b * c + c * a) / len(points)))


def estimate_normals(points: np.ndarray, voxel_size: float, reach: int) -> np.ndarray:
    """(n, 3) unit normals of voxel centres: the least-variance direction of the occupied voxels
    within `reach` voxels each way. The points lie on a grid, so the neighbourhoods' moments are
    box filters over it (separable, a few passes over the grid) instead of a neighbour search."""
    from scipy.ndimage import uniform_filter  # here: the add-on imports this module in Blender, which has no scipy

    index = np.round((points - points.min(axis=0)) / voxel_size).astype(np.int64)
    shape = index.max(axis=0) + 1
    # float32 halves the filters' time; centred coordinates keep it exact enough
    occupied = np.zeros(tuple(shape), np.float32)
    occupied[tuple(index.T)] = 1.0
    size = 2 * reach + 1
    coordinates = np.indices(occupied.shape, dtype=np.float32) - (shape // 2).astype(np.float32)[:, None, None, None]
    at = tuple(index.T)
    moments = {}
    for a in range(3):
        weighted = occupied * coordinates[a]
        moments[a] = uniform_filter(weighted, size, mode="constant")[at].astype(np.float64)
        for b in range(a, 3):
            moments[a, b] = uniform_filter(weighted * coordinates[b], size, mode="constant")[at].astype(np.float64)
    count = uniform_filter(occupied, size, mode="constant")[at].astype(np.float64)
    mean = np.stack([moments[a] for a in range(3)], axis=1) / count[:, None]
    covariance = np.empty((len(points), 3, 3), np.float32)  # float32: eigh twice as fast, normals as good
    for a in range(3):
        for b in range(a, 3):
            covariance[:, a, b] = covariance[:, b, a] = moments[a, b] / count - mean[:, a] * mean[:, b]
    return np.linalg.eigh(covariance)[1][:, :, 0].astype(np.float64)


def one_point_per_cube(points: np.ndarray, values: np.ndarray, spacing: float):
    """(points, values) of the first point in each cube of side `spacing` (cubes of a lattice
    fixed in the world, so thinning twice keeps what thinning once kept), in the points' order:
    thinning that keeps real positions."""
    if len(points) == 0:
        return points, values
    keys = np.floor(points * np.float32(1 / spacing)).astype(np.int64)
    keys -= keys.min(axis=0)
    span = keys.max(axis=0) + 1
    linear = (keys[:, 0] * span[1] + keys[:, 1]) * span[2] + keys[:, 2]
    _, first = np.unique(linear, return_index=True)
    first.sort()
    return points[first], values[first]
