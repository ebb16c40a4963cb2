"""Planes of a room's permanent structure: detected on voxel centres, merged, regularized and
labeled by majority vote (the paper's section 3.5).

Points are voxel centres (n, 3) of one grid (`voxel_size`), so every tolerance is a number of
voxels. Detection is RANSAC with point-and-normal hypotheses (Schnabel et al.'s efficient
RANSAC), scored for many hypotheses at once as one matrix product.
"""

from dataclasses import dataclass, replace

import numpy as np
from scipy.ndimage import binary_erosion

from dataset_tools.classes import CEILING, FLOOR, SLANTED_CEILING, UNLABELED, WALL
from dataset_tools.formats.structures import plane_kind
from dataset_tools.geometry import estimate_normals

UP = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class PlaneSettings:
    distance_voxels: float = 1.0  # inlier band half-width: a voxelized slanted plane strays 0.7 voxel
    normal_degrees: float = 30.0  # a point's estimated normal may differ this much from its plane's
    min_area: float = 0.15  # m2 of inliers a plane needs (0.15 m2: a narrow wall piece beside a door)
    hypotheses: int = 64  # per round
    max_planes: int = 60
    normal_reach: int = 3  # voxels each way for normals: sees across a 3-voxel-thick predicted wall
    scored_points: int = 4000  # hypotheses are scored on a random sample of this many points
    merge_degrees: float = 5.0  # near-coplanar planes (voxelization splits one surface) merge ...
    merge_voxels: float = 2.0  # ... within this offset
    snap_degrees: float = 10.0  # near-horizontal, near-vertical and near-orthogonal snap to exact
    seed: int = 0


@dataclass(frozen=True)
class Plane:
    """n . x = offset, with `normal` a unit vector pointing into the room."""

    normal: np.ndarray  # (3,)
    offset: float
    inliers: np.ndarray  # (k,) indices into the points
    label: int = UNLABELED

    def distance(self, points: np.ndarray) -> np.ndarray:
        return points @ self.normal - self.offset

    @property
    def kind(self) -> str:
        """horizontal, vertical or slanted (exact after regularization)."""
        return plane_kind(self.normal)


def detect_planes(points: np.ndarray, voxel_size: float, settings: PlaneSettings = PlaneSettings()) -> list[Plane]:
    """Planes found greedily, largest first, each refit by least squares on its inliers."""
    if len(points) < 3:
        return []
    rng = np.random.default_rng(settings.seed)
    normals = estimate_normals(points, voxel_size, settings.normal_reach)
    band = settings.distance_voxels * voxel_size
    cos_normal = np.cos(np.radians(settings.normal_degrees))
    min_points = max(10, int(settings.min_area / voxel_size**2))
    remaining = np.arange(len(points))
    planes = []
    while len(remaining) >= min_points and len(planes) < settings.max_planes:
        seeds = rng.choice(remaining, size=min(settings.hypotheses, len(remaining)), replace=False)
        normal_h, offset_h = normals[seeds], np.einsum("ij,ij->i", normals[seeds], points[seeds])
        sample = (remaining if len(remaining) <= settings.scored_points
                  else rng.choice(remaining, settings.scored_points, replace=False))
        p, n = points[sample].astype(np.float32), normals[sample].astype(np.float32)
        distance = np.abs(p @ normal_h.T.astype(np.float32) - offset_h.astype(np.float32)) / band
        aligned = np.abs(n @ normal_h.T.astype(np.float32)) > cos_normal
        # MSAC: tight planes beat wide bands
        best = int(np.argmax((np.clip(1 - distance**2, 0, None) * aligned).sum(axis=0)))
        normal, offset = normal_h[best], offset_h[best]
        if len(_inliers(points, normals, remaining, normal, offset, band, cos_normal)) < min_points:
            break
        score = _score(points, normals, remaining, normal, offset, band, cos_normal)
        for _ in range(2):  # refit on the inliers while that tightens the plane
            chosen = _inliers(points, normals, remaining, normal, offset, band, cos_normal)
            refit = _fit(points[chosen])
            refit_score = _score(points, normals, remaining, *refit, band, cos_normal)
            if refit_score <= score:
                break
            (normal, offset), score = refit, refit_score
        chosen = _inliers(points, normals, remaining, normal, offset, band, cos_normal)
        remaining = np.setdiff1d(remaining, chosen, assume_unique=True)
        if _is_surface(points[chosen], normal, voxel_size):
            planes.append(Plane(normal, offset, chosen))
    return planes


def _inliers(points, normals, among, normal, offset, band, cos_normal) -> np.ndarray:
    near = np.abs(points[among] @ normal - offset) < band
    return among[near & (np.abs(normals[among] @ normal) > cos_normal)]


def _score(points, normals, among, normal, offset, band, cos_normal) -> float:
    distance = np.abs(points[among] @ normal - offset) / band
    return float((np.clip(1 - distance**2, 0, None) * (np.abs(normals[among] @ normal) > cos_normal)).sum())


def plane_basis(normal: np.ndarray) -> np.ndarray:
    """(3, 2): two orthonormal directions in the plane of `normal`, (u, n x u) counter-clockwise
    seen from the side the normal points to."""
    u = np.cross(normal, [1.0, 0.0, 0.0] if abs(normal[0]) < 0.9 else [0.0, 1.0, 0.0])
    u /= np.linalg.norm(u)
    return np.column_stack([u, np.cross(normal, u)])


def _is_surface(points: np.ndarray, normal: np.ndarray, voxel_size: float) -> bool:
    """Whether inliers cover an area rather than lines: the voxels along the edge where two
    planes meet have blended normals, are left over by both, and line up with a plane at 45
    degrees. On a raster in the plane a surface survives a 3 x 3 erosion; lines do not."""
    cells = np.floor(points @ plane_basis(normal) / (1.5 * voxel_size)).astype(int)
    cells -= cells.min(axis=0)
    raster = np.zeros(cells.max(axis=0) + 1, dtype=bool)
    raster[tuple(cells.T)] = True
    return binary_erosion(raster, np.ones((3, 3), bool)).sum() >= 0.25 * raster.sum()


def _fit(points: np.ndarray) -> tuple[np.ndarray, float]:
    centre = points.mean(axis=0)
    normal = np.linalg.svd(points - centre, full_matrices=False)[2][-1]
    return normal, float(normal @ centre)


def merge_coplanar(planes: list[Plane], points: np.ndarray, voxel_size: float,
                   settings: PlaneSettings = PlaneSettings()) -> list[Plane]:
    """Planes within `merge_degrees` and `merge_voxels` of each other become one, refit; what
    voxelization does to one surface (two layers, a staircase) must not make two walls."""
    planes = sorted(planes, key=lambda p: -len(p.inliers))
    cos_merge = np.cos(np.radians(settings.merge_degrees))
    centres = {}

    def centre(plane):
        key = (len(plane.inliers), int(plane.inliers[0]), int(plane.inliers[-1]))
        if key not in centres:
            centres[key] = points[plane.inliers].mean(axis=0)
        return centres[key]

    merged = True
    while merged:
        merged = False
        for i in range(len(planes)):
            for j in range(i + 1, len(planes)):
                a, b = planes[i], planes[j]
                sign = np.sign(a.normal @ b.normal)
                if (abs(a.normal @ b.normal) < cos_merge
                        or abs(a.distance(centre(b))) > 4 * settings.merge_voxels * voxel_size):
                    continue  # not parallel, or parallel and far apart (opposite walls): no need to look at the points
                # the smaller plane's points must lie on the larger one
                if np.abs(np.median(a.distance(points[b.inliers]))) > settings.merge_voxels * voxel_size:
                    continue
                inliers = np.union1d(a.inliers, b.inliers)
                normal, offset = _fit(points[inliers])
                if normal @ a.normal * sign < 0:
                    normal, offset = -normal, -offset
                planes[i] = replace(a, normal=normal, offset=offset, inliers=inliers)
                del planes[j]
                merged = True
                break
            if merged:
                break
    return planes


def regularize(planes: list[Plane], points: np.ndarray, settings: PlaneSettings = PlaneSettings()) -> list[Plane]:
    """Near-horizontal planes made exactly horizontal, near-vertical ones exactly vertical, and
    walls (and the slope direction of slanted ceilings) snapped to the room's two orthogonal
    directions; truly slanted ceilings keep their slope. Offsets are then refit to the inliers."""
    snap = np.radians(settings.snap_degrees)
    tilts = np.arccos(np.clip(np.array([abs(p.normal[2]) for p in planes]), 0, 1)) if planes else np.array([])
    vertical = np.abs(tilts - np.pi / 2) < snap
    horizontal = tilts < snap
    base = dominant_direction([p for p, v in zip(planes, vertical) if v])
    result = []
    for plane, is_vertical, is_horizontal in zip(planes, vertical, horizontal):
        n = plane.normal.copy()
        if is_horizontal:
            n = np.sign(n[2]) * UP
        else:
            azimuth = np.arctan2(n[1], n[0])
            quarter = np.pi / 2
            snapped = base + quarter * np.round((azimuth - base) / quarter)
            if abs(snapped - azimuth) < snap:
                azimuth = snapped
            tilt = np.pi / 2 if is_vertical else np.arccos(abs(n[2]))
            n = np.array([np.cos(azimuth) * np.sin(tilt), np.sin(azimuth) * np.sin(tilt), np.sign(n[2]) * np.cos(tilt)])
        if is_vertical:
            n[2] = 0.0
        n /= np.linalg.norm(n)
        result.append(replace(plane, normal=n, offset=float(np.median(points[plane.inliers] @ n))))
    return result


def dominant_direction(walls: list[Plane]) -> float:
    """The room's wall azimuth modulo 90 degrees (radians in [-pi/4, pi/4)), weighted by inliers:
    the mean of 4 x azimuth on the circle, so walls at 90 degrees to each other agree."""
    if not walls:
        return 0.0
    azimuths = np.array([np.arctan2(p.normal[1], p.normal[0]) for p in walls])
    weights = np.array([len(p.inliers) for p in walls], dtype=float)
    return float(np.angle(np.sum(weights * np.exp(4j * azimuths))) / 4)


def label_planes(planes: list[Plane], labels: np.ndarray) -> list[Plane]:
    """Each plane gets the most common class of its inliers (section 3.5)."""
    return [replace(p, label=int(np.bincount(labels[p.inliers]).argmax())) for p in planes]


def label_by_geometry(planes: list[Plane], points: np.ndarray) -> list[Plane]:
    """Labels without semantics (`--no-semantics`): vertical planes are walls, horizontal ones
    floor below mid-height and ceiling above, slanted ones slanted ceilings. What the paper's
    Figure 14 shows: a closet's side becomes a wall."""
    middle = (points[:, 2].min() + points[:, 2].max()) / 2
    out = []
    for plane in planes:
        height = np.median(points[plane.inliers, 2])
        if plane.kind == "vertical":
            label = WALL
        elif plane.kind == "horizontal":
            label = FLOOR if height < middle else CEILING
        else:
            label = SLANTED_CEILING if height >= middle else WALL
        out.append(replace(plane, label=label))
    return out


def orient_into_room(planes: list[Plane], points: np.ndarray, inside) -> list[Plane]:
    """Normals flipped to point into the room: floors up, ceilings down, and a wall towards the
    side where `inside` ((m, 2) xy -> (m,) bool, the room's floor area) holds more of the points
    a short step off its inliers."""
    out = []
    for plane in planes:
        n, d = plane.normal, plane.offset
        if plane.kind != "vertical":
            flip = (n[2] < 0) if plane.label == FLOOR else (n[2] > 0)
        else:
            sample = points[plane.inliers][:: max(1, len(plane.inliers) // 200), :2]
            step = 0.3 * n[:2]
            flip = inside(sample - step).sum() > inside(sample + step).sum()
        out.append(replace(plane, normal=-n, offset=-d) if flip else plane)
    return out


def extract_planes(points: np.ndarray, labels: np.ndarray | None, voxel_size: float,
                   settings: PlaneSettings = PlaneSettings()) -> list[Plane]:
    """Detect, merge, regularize, merge what became coplanar, and label: the whole chain on the
    permanent points of one room. `labels` None labels by geometry instead of by vote."""
    planes = merge_coplanar(detect_planes(points, voxel_size, settings), points, voxel_size, settings)
    planes = merge_coplanar(regularize(planes, points, settings), points, voxel_size, settings)
    planes = regularize(planes, points, settings)  # a merge refits freely; make it exact again
    return label_planes(planes, labels) if labels is not None else label_by_geometry(planes, points)

