"""The partial scan of one record: its sensor's points inside the room's grid.

The camera profile traces the trajectory's depth images and marks occupied voxels frame by
frame, in the tracing threads (no frame's points are kept but a quarter, for scan.ply); the
other profiles (`scanning.sensors`) return their whole point set, which is then voxelized.
Either way the projective TSDF, the baseline's encoding, fuses the trajectory's camera frames.
"""

from dataclasses import dataclass

import numpy as np

from ..geometry import one_point_per_cube
from ..scanning.scanner import Scanner
from ..scanning.sensors import SensorDraw, sense
from .grids import GridSpec, occupancy


@dataclass
class RecordScan:
    occupied: np.ndarray  # finest grid's occupancy, bool
    points: np.ndarray  # (n, 3) float32: scan.ply's points, one per point_spacing cube
    classes: np.ndarray  # (n,) uint8: the class of the face each hit
    fused: list  # [(camera_to_world, depth)]: the frames the projective TSDF fuses
    hits: int  # rays that hit anything


def scan_record(scanner: Scanner, trajectory, sensor: SensorDraw, specs: list[GridSpec], settings, seed: int,
                box) -> RecordScan:
    """`sensor`'s scan of the room whose grids are `specs` and whose mesh spans `box` (low, high)."""
    finest = specs[-1]
    camera = trajectory.intrinsics.subsampled(settings.pixel_stride)
    tsdf_frames = set(np.linspace(0, len(trajectory) - 1,
                                  min(settings.tsdf_frames, len(trajectory))).round().astype(int).tolist())
    if sensor.kind == "camera":
        return _camera_scan(scanner, trajectory, camera, tsdf_frames, finest, settings, seed)
    points, classes = sense(scanner, trajectory, sensor, *box, np.random.default_rng(seed), settings.threads)
    inside = finest.indices(points)[1]
    points, classes = one_point_per_cube(points[inside], classes[inside], settings.point_spacing)
    fused = [(trajectory.camera_to_world[i], scanner.depth_image(trajectory.camera_to_world[i], camera))
             for i in sorted(tsdf_frames)]
    return RecordScan(occupancy(points, finest), points, classes, fused, int(inside.sum()))


def _camera_scan(scanner, trajectory, camera, tsdf_frames, finest, settings, seed) -> RecordScan:
    occupied = np.zeros(finest.shape, dtype=bool)
    width = camera.width
    origin, inverse_size, shape = (np.asarray(finest.origin, np.float32), np.float32(1 / finest.voxel_size),
                                   np.array(finest.shape))

    def per_frame(frame, pose, depth, points, pixels):
        """Mark the room's occupied voxels; keep every 2nd traced pixel's point each way, with
        the class of the face it hit, for the scan PLY."""
        ijk = np.floor((points - origin) * inverse_size).astype(np.int32)
        inside = (ijk >= 0).all(axis=1) & (ijk < shape).all(axis=1)
        occupied[ijk[inside, 0], ijk[inside, 1], ijk[inside, 2]] = True  # concurrent writes all write True
        sample = inside & ((pixels // width) % 2 == 0) & ((pixels % width) % 2 == 0)
        classes = scanner.hit_classes(pose, camera, pixels[sample])
        return len(points), points[sample], classes, (pose, depth) if frame in tsdf_frames else None

    results = scanner.scan(trajectory, per_frame, settings.scanner, seed=seed, threads=settings.threads,
                           pixel_stride=settings.pixel_stride)
    points, classes = one_point_per_cube(np.concatenate([r[1] for r in results]),
                                         np.concatenate([r[2] for r in results]), settings.point_spacing)
    return RecordScan(occupied, points, classes, [r[3] for r in results if r[3] is not None],
                      sum(r[0] for r in results))

