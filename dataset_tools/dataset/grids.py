"""Voxel grids of a room and the encodings the network reads and predicts.

Arrays are indexed [i, j, k] along x, y, z. A room's levels share one origin and each level's
voxels are exactly twice as large as the next one's, so 2 x 2 x 2 fine voxels make one coarse
voxel (the coarsest shape is rounded up, the finer shapes are its multiples).

- FTDF (paper Eq. 1): d = max(d_max - L1 distance to the nearest occupied voxel, 0).
- Surface channel (Eq. 3): 1 where d = d_max, -1 where d = d_max - 1, else 0.
- Target TDF: Euclidean distance in voxels to the nearest occupied voxel, truncated at d_max.
- Target classes: the priority vote of the labeled points in each voxel (section 3.4).
- Projective TSDF (the baseline's input): signed distance along each camera ray, in voxels,
  truncated at d_max, positive in front of the surface, -d_max where nothing was observed.
"""

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from ..classes import CLASSES
from ..errors import InputError
from ..geometry import triangle_normals_and_areas

ROOM_MARGIN = 1.5  # finest voxels around a room's box in its grids (room_specs)


@dataclass(frozen=True)
class GridSpec:
    origin: tuple  # (3,) world position of the corner of voxel [0, 0, 0], metres
    voxel_size: float
    shape: tuple  # (nx, ny, nz)

    @property
    def voxel_count(self) -> int:
        return int(np.prod(self.shape))

    def to_dict(self) -> dict:
        return {"origin": [float(v) for v in self.origin], "voxel_size": self.voxel_size,
                "shape": [int(v) for v in self.shape]}

    def indices(self, points: np.ndarray):
        """(n, 3) integer voxel indices of points and a mask of those inside the grid."""
        ijk = np.floor((np.asarray(points, float) - np.asarray(self.origin)) / self.voxel_size).astype(np.int64)
        inside = ((ijk >= 0) & (ijk < np.asarray(self.shape))).all(axis=1)
        return ijk, inside

    def layer(self, z: float) -> int:
        """The index of the voxel layer holding height `z`, within the grid."""
        return int(np.clip(np.floor((z - self.origin[2]) / self.voxel_size), 0, self.shape[2] - 1))

    def centres(self) -> np.ndarray:
        """(nx, ny, nz, 3) world positions of voxel centres."""
        axes = [self.origin[a] + (np.arange(self.shape[a]) + 0.5) * self.voxel_size for a in range(3)]
        return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)


class GridTooLarge(InputError):
    """A room whose grids would not fit the memory budget."""


def scan_fields(occupied: np.ndarray, levels: int, d_max: int) -> list[np.ndarray]:
    """The FTDF of a scan at every level, coarse to fine, from its finest occupancy: a coarse
    voxel is occupied when any of its 8 fine voxels is, so the levels agree exactly. The export
    and `ml predict` both encode scans through this."""
    fields = []
    for level in range(levels):
        if level:
            nx, ny, nz = (np.array(occupied.shape) // 2).tolist()
            occupied = occupied.reshape(nx, 2, ny, 2, nz, 2).any(axis=(1, 3, 5))
        fields.append(ftdf(occupied, d_max))
    return fields[::-1]


def room_specs(low, high, voxel_sizes, memory_budget_bytes: float) -> list[GridSpec]:
    """The grids of a room (or a scan) spanning [low, high], with a margin of 1.5 finest voxels.

    Floors and walls lie on the box, and in generated houses at round coordinates; the half
    voxel puts them at voxel centres, never on a boundary where float rounding would scatter
    the scan's points of one flat floor across two layers of voxels (and away from the target's
    layer)."""
    margin = ROOM_MARGIN * float(voxel_sizes[-1])
    return level_specs(np.asarray(low, float) - margin, np.asarray(high, float) + margin, voxel_sizes,
                       memory_budget_bytes)


def level_specs(low, high, voxel_sizes, memory_budget_bytes: float, bytes_per_voxel: float = 20.0) -> list[GridSpec]:
    """Aligned grids over the box [low, high], finest last in `voxel_sizes` order (coarse first)."""
    voxel_sizes = [float(v) for v in voxel_sizes]
    for coarse, fine in zip(voxel_sizes[:-1], voxel_sizes[1:]):
        if abs(coarse - 2 * fine) > 1e-9:
            raise InputError(f"voxel sizes must halve from level to level, got {voxel_sizes}")
    low, high = np.asarray(low, float), np.asarray(high, float)
    coarse_shape = np.maximum(np.ceil((high - low) / voxel_sizes[0] - 1e-9).astype(int), 1)
    specs = [GridSpec(tuple(low), size, tuple(int(v) for v in coarse_shape * 2 ** level))
             for level, size in enumerate(voxel_sizes)]
    needed = sum(s.voxel_count for s in specs) * bytes_per_voxel
    if needed > memory_budget_bytes:
        extent = " x ".join(f"{e:.1f}" for e in high - low)
        raise GridTooLarge(f"a {extent} m room at {voxel_sizes[-1] * 100:g} cm needs {needed / 2**20:.0f} MB of grids, "
                           f"over the {memory_budget_bytes / 2**20:.0f} MB budget; use coarser voxel sizes "
                           f"(--voxel-sizes {' '.join(f'{2 * v:g}' for v in voxel_sizes)}) or raise --memory-budget")
    return specs


def occupancy(points: np.ndarray, spec: GridSpec) -> np.ndarray:
    """bool grid, True where at least one point falls."""
    grid = np.zeros(spec.shape, dtype=bool)
    ijk, inside = spec.indices(points)
    grid[tuple(ijk[inside].T)] = True
    return grid


def ftdf(occupied: np.ndarray, d_max: int = 3) -> np.ndarray:
    """Flipped truncated Manhattan distance field (Eq. 1) as uint8, by d_max six-neighbour dilations."""
    field = np.where(occupied, d_max, 0).astype(np.uint8)
    reached = occupied.copy()
    for step in range(1, d_max):
        grown = reached.copy()
        for axis in range(3):
            lead = [slice(None)] * 3
            lag = [slice(None)] * 3
            lead[axis], lag[axis] = slice(1, None), slice(None, -1)
            grown[tuple(lead)] |= reached[tuple(lag)]
            grown[tuple(lag)] |= reached[tuple(lead)]
        field[grown & ~reached] = d_max - step
        reached = grown
    return field


def surface_channel(field: np.ndarray, d_max: int = 3) -> np.ndarray:
    """Eq. 3: int8, 1 on occupied voxels, -1 on their Manhattan neighbours, 0 elsewhere."""
    return np.where(field == d_max, 1, np.where(field == d_max - 1, -1, 0)).astype(np.int8)


def target_tdf(occupied: np.ndarray, d_max: int = 3) -> np.ndarray:
    """float32 Euclidean distance (voxels) to the nearest occupied voxel, truncated at d_max."""
    if not occupied.any():
        return np.full(occupied.shape, float(d_max), dtype=np.float32)
    return np.minimum(ndimage.distance_transform_edt(~occupied), d_max).astype(np.float32)


def priority_vote(points: np.ndarray, labels: np.ndarray, spec: GridSpec) -> np.ndarray:
    """uint8 grid of the highest-priority class among the points in each voxel (0 where none)."""
    priority = np.zeros(max(c.id for c in CLASSES) + 1, dtype=np.int64)
    for cls in CLASSES:
        priority[cls.id] = cls.priority
    ijk, inside = spec.indices(points)
    flat = np.ravel_multi_index(tuple(ijk[inside].T), spec.shape)
    best = np.zeros(spec.voxel_count, dtype=np.int64)  # priority << 8 | class id, max wins
    np.maximum.at(best, flat, (priority[labels[inside]] << 8) | labels[inside])
    return (best & 0xFF).astype(np.uint8).reshape(spec.shape)


def majority_vote(points: np.ndarray, labels: np.ndarray, spec: GridSpec) -> np.ndarray:
    """uint8 grid of the most common class among the points in each voxel (ties to the lower
    id; 0 where none): the voxel-CNN paper's rule, beside our priority vote."""
    ijk, inside = spec.indices(points)
    flat = np.ravel_multi_index(tuple(ijk[inside].T), spec.shape)
    occupied, inverse = np.unique(flat, return_inverse=True)
    labels = np.asarray(labels)[inside].astype(np.int64)
    votes = np.zeros((len(occupied), int(labels.max(initial=0)) + 1), np.int64)
    np.add.at(votes, (inverse.reshape(-1), labels), 1)
    grid = np.zeros(spec.voxel_count, np.uint8)
    grid[occupied] = votes.argmax(axis=1)
    return grid.reshape(spec.shape)


def sample_surface(triangles: np.ndarray, labels: np.ndarray, spacing: float, seed: int):
    """Points on the triangles, about one per spacing^2 of area (at least one per triangle),
    with their labels. Order-independent: triangles are sorted first, so the same mesh in any
    order gives the same points."""
    triangles = np.asarray(triangles, float).reshape(-1, 3, 3)
    order = np.lexsort(triangles.reshape(len(triangles), 9).T[::-1])
    triangles, labels = triangles[order], np.asarray(labels)[order]
    _, areas = triangle_normals_and_areas(triangles)
    counts = np.maximum(np.ceil(areas / spacing ** 2).astype(np.int64), 1)
    owner = np.repeat(np.arange(len(triangles)), counts)
    rng = np.random.default_rng(seed)
    r1, r2 = rng.random(len(owner)), rng.random(len(owner))
    flip = r1 + r2 > 1
    r1, r2 = np.where(flip, 1 - r1, r1), np.where(flip, 1 - r2, r2)
    t = triangles[owner]
    points = t[:, 0] + r1[:, None] * (t[:, 1] - t[:, 0]) + r2[:, None] * (t[:, 2] - t[:, 0])
    return points, labels[owner]


def projective_tsdf(spec: GridSpec, frames, intrinsics, d_max: int = 3) -> np.ndarray:
    """float32 projective TSDF in voxel units, fused (averaged) over (camera_to_world, depth) frames."""
    centres = spec.centres().reshape(-1, 3).astype(np.float32)
    total = np.zeros(len(centres), dtype=np.float32)
    weight = np.zeros(len(centres), dtype=np.float32)
    k = intrinsics
    for camera_to_world, depth in frames:
        world_to_camera = np.linalg.inv(camera_to_world).astype(np.float32)
        z = centres @ world_to_camera[2, :3] + world_to_camera[2, 3]
        candidates = np.flatnonzero((z > 1e-3) & (z < depth.max() + d_max * spec.voxel_size))
        if len(candidates) == 0:
            continue
        camera = centres[candidates] @ world_to_camera[:3, :3].T + world_to_camera[:3, 3]
        zc = camera[:, 2]
        u = k.fx * camera[:, 0] / zc + k.cx + 0.5
        v = k.fy * camera[:, 1] / zc + k.cy + 0.5
        seen = (u >= 0) & (u < k.width) & (v >= 0) & (v < k.height)
        candidates, zc, u, v = candidates[seen], zc[seen], u[seen].astype(np.int32), v[seen].astype(np.int32)
        measured = depth[v, u]
        signed = (measured - zc) / spec.voxel_size
        keep = (measured > 0) & (signed > -d_max)  # far behind the surface is unknown, not observed
        total[candidates[keep]] += np.minimum(signed[keep], d_max)
        weight[candidates[keep]] += 1
    tsdf = np.where(weight > 0, total / np.maximum(weight, 1), -d_max)
    return tsdf.astype(np.float32).reshape(spec.shape)
