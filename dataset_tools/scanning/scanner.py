"""Synthetic depth scans: ray-cast depth images from a trajectory against a labeled mesh.

Rays are traced with Intel Embree (through `embreex`, the binding trimesh uses), two threads
at a time (Embree releases the GIL), one depth image per pose: a pinhole camera with the
trajectory's intrinsics, rays through pixel centres, hits beyond `max_range` dropped. An
optional scanner model adds what real scanners do (paper section 5): depth noise growing with
distance, dropout at grazing angles and on glass, and slow pose drift.
"""

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from ..classes import WINDOW
from ..errors import InputError
from ..geometry import triangle_normals_and_areas
from .camera import Intrinsics, Trajectory

CAST_CHUNK = 1 << 18  # rays per Embree call in `Scanner.cast`


@dataclass(frozen=True)
class ScannerModel:
    """Imperfections of a consumer depth camera; all off (zero) by default."""

    noise_base: float = 0.0  # m: depth noise sigma = noise_base + noise_quadratic * depth^2
    noise_quadratic: float = 0.0  # 1/m (a Kinect-like sensor: 0.0012 and 0.0019)
    grazing_dropout: float = 0.0  # probability of losing a pixel seen at more than 75 degrees
    window_dropout: float = 0.0  # probability of losing a pixel that hits glass
    drift_per_second: float = 0.0  # m/s random-walk drift of the camera position

    @classmethod
    def realistic(cls) -> "ScannerModel":
        return cls(0.0012, 0.0019, 0.7, 0.9, 0.002)

    @property
    def enabled(self) -> bool:
        return any((self.noise_base, self.noise_quadratic, self.grazing_dropout, self.window_dropout,
                    self.drift_per_second))


class Scanner:
    """Depth images of one scene. triangles : (t, 3, 3), labels : (t,) class ids."""

    def __init__(self, triangles: np.ndarray, labels: np.ndarray, max_range: float = 8.0):
        from embreex import rtcore_scene
        from embreex.mesh_construction import TriangleMesh

        triangles = np.ascontiguousarray(triangles, dtype=np.float32).reshape(-1, 3, 3)
        if len(triangles) == 0:
            raise InputError("the scene to scan has no triangles")
        self.labels = np.asarray(labels, dtype=np.int32)
        self.normals, _ = triangle_normals_and_areas(triangles)
        self.offsets = np.einsum("ij,ij->i", self.normals, triangles[:, 0])  # n . x = offset on each triangle
        self.max_range = float(max_range)
        self._scene = rtcore_scene.EmbreeScene()
        TriangleMesh(self._scene, triangles)
        self._rays: dict = {}

    def _camera_rays(self, intrinsics: Intrinsics) -> np.ndarray:
        """(h * w, 3) float32 unit ray directions in the camera frame (OpenCV), through pixel centres."""
        if intrinsics not in self._rays:
            u, v = np.meshgrid(np.arange(intrinsics.width, dtype=np.float64),
                               np.arange(intrinsics.height, dtype=np.float64))
            rays = np.stack([(u - intrinsics.cx) / intrinsics.fx, (v - intrinsics.cy) / intrinsics.fy, np.ones_like(u)],
                            axis=-1)
            rays = (rays / np.linalg.norm(rays, axis=-1, keepdims=True)).reshape(-1, 3).astype(np.float32)
            self._rays[intrinsics] = (rays, np.ascontiguousarray(rays.T))
        return self._rays[intrinsics][0]

    def _world_rays(self, camera_to_world, intrinsics, pixels=None) -> np.ndarray:
        """(n, 3) float32 unit ray directions in world axes, for all pixels or `pixels`."""
        self._camera_rays(intrinsics)
        columns = self._rays[intrinsics][1] if pixels is None else self._rays[intrinsics][1][:, pixels]
        return _rotate_columns(columns, camera_to_world)

    def _trace(self, camera_to_world, directions, query):
        """Trace world-axis `directions` (n, 3) from the camera's position."""
        origins = np.empty_like(directions)
        origins[:] = camera_to_world[:3, 3]
        far = np.full(len(directions), self.max_range, dtype=np.float32)  # rays stop at the range: faster
        return self._scene.run(origins, directions, dists=far, query=query)

    def depth_image(self, camera_to_world: np.ndarray, intrinsics: Intrinsics) -> np.ndarray:
        """(h, w) float32 planar depth in metres, 0 where nothing is hit within range."""
        rays = self._camera_rays(intrinsics)
        distance = self._trace(camera_to_world, self._world_rays(camera_to_world, intrinsics), "DISTANCE")
        depth = np.where(distance < self.max_range, distance * rays[:, 2], 0.0).astype(np.float32)
        return depth.reshape(intrinsics.height, intrinsics.width)

    def depth_and_class_image(self, camera_to_world: np.ndarray, intrinsics: Intrinsics):
        """(depth, hit class) images from one trace (hit triangles only; the distance follows
        from the hit triangle's plane): planar depth as depth_image, class 0 where nothing is hit."""
        rays = self._camera_rays(intrinsics)
        origin = camera_to_world[:3, 3].astype(np.float32)
        world = self._world_rays(camera_to_world, intrinsics)
        triangle = self._trace(camera_to_world, world, "INTERSECT")
        hit = triangle >= 0
        seen = triangle[hit]
        normals = self.normals[seen]
        directions = world[hit]
        towards = normals[:, 0] * directions[:, 0] + normals[:, 1] * directions[:, 1] + normals[:, 2] * directions[:, 2]
        distance = (self.offsets[seen] - (normals[:, 0] * origin[0] + normals[:, 1] * origin[1]
                                          + normals[:, 2] * origin[2])) / towards
        depth = np.zeros(len(rays), dtype=np.float32)
        depth[hit] = distance * rays[hit, 2]
        classes = np.zeros(len(rays), dtype=np.uint8)
        classes[hit] = self.labels[seen]
        shape = (intrinsics.height, intrinsics.width)
        return depth.reshape(shape), classes.reshape(shape)

    def cast(self, origins: np.ndarray, directions: np.ndarray, threads: int = 2) -> tuple[np.ndarray, np.ndarray]:
        """(distance (n,) float32, class (n,) uint8) of rays from `origins` along unit
        `directions` (both (n, 3)); distance 0 and class 0 where nothing is hit within range.
        The rays go in chunks over `threads` threads (Embree releases the GIL)."""
        origins = np.ascontiguousarray(origins, dtype=np.float32)
        directions = np.ascontiguousarray(directions, dtype=np.float32)
        distance, classes = np.zeros(len(origins), np.float32), np.zeros(len(origins), np.uint8)

        def chunk(start):
            stop = min(start + CAST_CHUNK, len(origins))
            o, d = origins[start:stop], directions[start:stop]
            triangle = np.asarray(self._scene.run(o, d, dists=np.full(len(o), self.max_range, np.float32),
                                                  query="INTERSECT"), dtype=np.int64)
            hit = np.flatnonzero(triangle >= 0)
            seen, normals = triangle[hit], self.normals[triangle[hit]]
            facing = np.einsum("ij,ij->i", normals, d[hit])
            along = (self.offsets[seen] - np.einsum("ij,ij->i", normals, o[hit])) / facing
            distance[start + hit] = along
            classes[start + hit] = self.labels[seen]

        with ThreadPoolExecutor(threads) as pool:
            list(pool.map(chunk, range(0, len(origins), CAST_CHUNK)))
        return distance, classes

    def hit_triangles(self, camera_to_world: np.ndarray, intrinsics: Intrinsics, pixels: np.ndarray) -> np.ndarray:
        """Index of the triangle seen at each of `pixels` (flat indices), -1 where none."""
        triangle = self._trace(camera_to_world, self._world_rays(camera_to_world, intrinsics, pixels), "INTERSECT")
        return np.asarray(triangle, dtype=np.int64)

    def hit_classes(self, camera_to_world, intrinsics, pixels) -> np.ndarray:
        """Class of the face seen at each of `pixels`, 0 where none."""
        triangle = self.hit_triangles(camera_to_world, intrinsics, pixels)
        return np.where(triangle >= 0, self.labels[np.maximum(triangle, 0)], 0).astype(np.uint8)

    def scan(self, trajectory: Trajectory, process, model: ScannerModel = ScannerModel(), seed: int = 0,
             threads: int = 2, pixel_stride: int = 1):
        """Scan every pose (the scanner model applied, deterministic for `seed`) and return
        [process(frame index, camera_to_world used, depth, points (n, 3) world, pixel index of
        each point (n,))] in frame order; with `pixel_stride` s, depth images are taken through
        every s-th pixel (`Intrinsics.subsampled`). `process` runs in the tracing threads, so per-frame
        work overlaps the ray casting."""
        rng = np.random.default_rng(seed)
        poses = trajectory.camera_to_world.copy()
        if model.drift_per_second:
            steps = np.diff(trajectory.timestamps, prepend=trajectory.timestamps[0])
            walk = np.cumsum(rng.normal(0, 1, (len(poses), 3)) * model.drift_per_second
                             * np.sqrt(np.maximum(steps, 0))[:, None], axis=0)
            poses[:, :3, 3] += walk
        seeds = rng.integers(0, 2**63, len(poses))
        camera = trajectory.intrinsics.subsampled(pixel_stride)
        rays = self._camera_rays(camera)

        def one(index):
            depth = self.depth_image(poses[index], camera)
            if model.enabled:
                depth = self._imperfect(depth, poses[index], camera, np.random.default_rng(seeds[index]), model)
            pixels = np.flatnonzero(depth.ravel() > 0)
            along = depth.ravel()[pixels] / rays[pixels, 2]  # distance along each ray
            world = self._world_rays(poses[index], camera, pixels)
            points = np.empty((len(pixels), 3), dtype=np.float32)
            for axis in range(3):
                points[:, axis] = poses[index][axis, 3] + world[:, axis] * along
            return process(index, poses[index], depth, points, pixels)

        with ThreadPoolExecutor(threads) as pool:
            return list(pool.map(one, range(len(poses))))

    def _imperfect(self, depth, pose, intrinsics, rng, model):
        depth = depth.copy().ravel()
        hit = np.flatnonzero(depth > 0)
        if model.noise_base or model.noise_quadratic:
            sigma = model.noise_base + model.noise_quadratic * depth[hit] ** 2
            depth[hit] += rng.normal(0, 1, len(hit)) * sigma
        if model.grazing_dropout or model.window_dropout:
            triangle = self.hit_triangles(pose, intrinsics, hit)
            seen = np.maximum(triangle, 0)
            drop = np.zeros(len(hit), dtype=bool)
            if model.grazing_dropout:
                world_rays = self._world_rays(pose, intrinsics, hit)
                cosine = np.abs(np.einsum("ij,ij->i", world_rays, self.normals[seen]))
                drop |= (cosine < np.cos(np.radians(75))) & (rng.random(len(hit)) < model.grazing_dropout)
            if model.window_dropout:
                drop |= (self.labels[seen] == WINDOW) & (rng.random(len(hit)) < model.window_dropout)
            depth[hit[drop]] = 0.0
        return np.maximum(depth, 0.0).reshape(intrinsics.height, intrinsics.width)


def _rotate_columns(columns: np.ndarray, camera_to_world: np.ndarray) -> np.ndarray:
    """(3, n) float32 camera-frame vectors as (n, 3) world-axis vectors, from contiguous columns.
    Not `vectors @ R.T`: BLAS starts threads of its own inside each tracing thread and the two
    cores are oversubscribed (measured: 51 against 32 ms per frame); not broadcasting over rows
    of 3 either, numpy's slowest inner loop."""
    rotation = camera_to_world[:3, :3].astype(np.float32)
    out = np.empty((columns.shape[1], 3), dtype=np.float32)
    for row in range(3):
        out[:, row] = rotation[row, 0] * columns[0] + rotation[row, 1] * columns[1] + rotation[row, 2] * columns[2]
    return out
