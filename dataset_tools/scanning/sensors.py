"""Sensor profiles: the kinds of real scanner a synthetic scan imitates.

- camera: the trajectory's depth images as they are (clean ray casts, or the scanner model's
  noise), every traced point kept. The default; records of it are what they always were.
- rgbd: a hand-held RGB-D camera fused into a mesh, as ScanNet's scans are: Kinect-like noise
  and dropout on the trajectory's depth images, fused into a TSDF, and the mesh's vertices as the
  points. The vertices are where marching cubes puts them (the zero crossings along the grid's
  edges), so no mesh is built; surfaces seen in fewer than MIN_OBSERVATIONS samples are holes.
- laser: a terrestrial laser scanner on 1 to 4 stations along the trajectory, rays on an
  equal-angle grid of azimuth and elevation (rings of points on the floor around each station),
  range noise from a survey scanner's 2 mm to a robot's tilting 2D laser's 3 cm, and the shadows
  everything casts.
- mobile: a spinning 16-beam LiDAR head (beams over +-15 degrees, its axis tilted forward)
  carried along the trajectory: lines of points, sparse ceilings, centimetre noise.

Each record draws its profile's parameters from its own seed (`draw`): the spacing of its
points (0.5 to 5 cm, log-uniform), and, with probability CROP_PROBABILITY, a height where the
scan stops (1.0 to 2.2 m above the floor), as hand-held scans that never looked up do. The
points are thinned to the spacing last, one per cube of that side.
"""

from dataclasses import asdict, dataclass

import numpy as np

from ..errors import InputError
from ..geometry import one_point_per_cube
from .camera import Trajectory
from .scanner import Scanner, ScannerModel

SENSORS = {  # profile: what it imitates, as the command line's and the add-on's help say it
    "camera": "the depth images as traced",
    "rgbd": "a hand-held depth camera fused into a mesh, as ScanNet's scans",
    "laser": "a terrestrial laser scanner on 1 to 4 stations",
    "mobile": "a spinning 16-beam LiDAR carried along the trajectory",
}
SPACING = (0.005, 0.05)  # m: the range a record's point spacing is drawn from (log-uniform)
CROP_PROBABILITY = {"camera": 0.0, "rgbd": 0.5, "laser": 0.25, "mobile": 0.25}
CROP_HEIGHT = (1.0, 2.2)  # m above the floor: where a cropped scan stops
FUSION_VOXEL = (0.02, 0.05)  # m: the rgbd TSDF's voxel, the point spacing clipped to this range
FUSION_TRUNCATION = 3  # voxels each side of a measured surface that a depth pixel updates
MIN_OBSERVATIONS = 3  # TSDF samples a voxel needs to count as seen
RGBD_PIXEL_STRIDE = 4  # the rgbd profile fuses every 4th pixel each way (160 x 120 of 640 x 480)
LASER_STATIONS = (1, 4)
LASER_MIN_STEP = np.radians(0.15)  # the finest angular step (2,400 x 1,000 rays a station)
LASER_REFERENCE_RANGE = 3.0  # m at which the laser's angular step gives the drawn spacing
LASER_LOWEST = np.radians(-60)  # the tripod hides what lies below
LASER_NOISE = (0.002, 0.03)  # m: the range a record's laser noise sigma at the station is drawn from (log-uniform)
LASER_NOISE_PER_M = 0.0005  # m of range noise sigma per m of range, on top
MOBILE_BEAMS = np.radians(np.linspace(-15, 15, 16))
MOBILE_STEP = np.radians(0.2)  # azimuth step of one revolution
MOBILE_TILT = (0.0, 45.0)  # degrees the spin axis leans forward, drawn per record
MOBILE_NOISE = 0.015  # m range sigma
MOBILE_EVERY = 2  # one revolution every 2nd pose


class SensorError(InputError):
    """A sensor profile that does not exist."""


@dataclass(frozen=True)
class SensorDraw:
    """One record's sensor: its profile and the parameters drawn for it."""

    kind: str = "camera"
    spacing: float | None = None  # m between points; None: every traced point (camera)
    top: float | None = None  # m above the floor where the scan stops; None: not cropped
    stations: int | None = None  # laser
    range_noise: float | None = None  # laser: m of range noise sigma at the station; None: LASER_NOISE's least
    tilt_deg: float | None = None  # mobile

    def to_dict(self) -> dict:
        return asdict(self)


def check_sensors(kinds) -> tuple:
    """`kinds` (one profile's name or several) as a tuple, refused in one line if any is unknown."""
    kinds = (kinds,) if isinstance(kinds, str) else tuple(kinds)
    unknown = [k for k in kinds if k not in SENSORS]
    if unknown or not kinds:
        raise SensorError(f"unknown sensor profile {unknown[0] if unknown else '(none)'!r}; choose among "
                          f"{', '.join(SENSORS)}")
    return kinds


def draw(kinds, rng: np.random.Generator) -> SensorDraw:
    """A record's sensor: one of `kinds` and its parameters, from `rng` (the record's seed)."""
    kind = kinds[int(rng.integers(len(kinds)))]
    if kind == "camera":
        return SensorDraw()
    spacing = _log_uniform(SPACING, rng)
    top = float(rng.uniform(*CROP_HEIGHT)) if rng.random() < CROP_PROBABILITY[kind] else None
    stations = int(rng.integers(LASER_STATIONS[0], LASER_STATIONS[1] + 1)) if kind == "laser" else None
    tilt = float(rng.uniform(*MOBILE_TILT)) if kind == "mobile" else None
    noise = _log_uniform(LASER_NOISE, rng) if kind == "laser" else None
    return SensorDraw(kind, round(spacing, 5), None if top is None else round(top, 3), stations,
                      None if noise is None else round(noise, 5), None if tilt is None else round(tilt, 2))


def _log_uniform(bounds, rng: np.random.Generator) -> float:
    return float(np.exp(rng.uniform(*np.log(bounds))))


def sense(scanner: Scanner, trajectory: Trajectory, sensor: SensorDraw, low, high, rng: np.random.Generator,
          threads: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """(points (n, 3) float32, classes (n,) uint8) of `sensor` scanning from `trajectory`, kept
    within the box [low, high] (m; the room's, its floor at low's z) grown by a margin."""
    low, high = np.asarray(low, np.float32) - 0.2, np.asarray(high, np.float32) + 0.2
    if sensor.kind == "rgbd":
        points, classes = _rgbd(scanner, trajectory, sensor, low, high, rng, threads)
    elif sensor.kind == "laser":
        points, classes = _laser(scanner, trajectory, sensor, rng, threads)
    elif sensor.kind == "mobile":
        points, classes = _mobile(scanner, trajectory, sensor, rng, threads)
    else:
        raise SensorError(f"sensor profile {sensor.kind!r} has no point source of its own; the export traces the "
                          "camera's")
    inside = (points >= low).all(axis=1) & (points <= high).all(axis=1)
    if sensor.top is not None:
        inside &= points[:, 2] <= low[2] + 0.2 + sensor.top
    return one_point_per_cube(points[inside], classes[inside], sensor.spacing)


def _along(origins, directions, distance, sigma, rng):
    """The hit points of rays with range noise `sigma` (per ray or one value), misses dropped."""
    hit = distance > 0
    noisy = distance[hit] + rng.normal(0, 1, int(hit.sum())).astype(np.float32) * np.asarray(sigma, np.float32)
    return origins[hit] + directions[hit] * noisy[:, None]


def _laser(scanner, trajectory, sensor, rng, threads):
    step = max(sensor.spacing / LASER_REFERENCE_RANGE, LASER_MIN_STEP)
    azimuth = np.arange(0, 2 * np.pi, step)
    elevation = np.arange(LASER_LOWEST, np.pi / 2, step)
    a, e = np.meshgrid(azimuth, elevation, indexing="ij")
    directions = np.stack([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)], axis=-1).reshape(-1, 3)
    directions = directions.astype(np.float32)
    picks = np.linspace(0, len(trajectory) - 1, sensor.stations + 2)[1:-1].round().astype(int)
    noise = LASER_NOISE[0] if sensor.range_noise is None else sensor.range_noise
    points, classes = [], []
    for station in trajectory.positions[picks]:
        origins = np.broadcast_to(station.astype(np.float32), directions.shape)
        distance, hit_class = scanner.cast(origins, directions, threads)
        sigma = noise + LASER_NOISE_PER_M * distance[distance > 0]
        points.append(_along(origins, directions, distance, sigma, rng))
        classes.append(hit_class[distance > 0])
    return np.concatenate(points), np.concatenate(classes)


def _mobile(scanner, trajectory, sensor, rng, threads):
    azimuth = np.arange(0, 2 * np.pi, MOBILE_STEP)
    a, e = np.meshgrid(azimuth, MOBILE_BEAMS, indexing="ij")
    head = np.stack([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)], axis=-1).reshape(-1, 3)
    tilt = np.radians(sensor.tilt_deg)
    origins, directions = [], []
    for pose in trajectory.camera_to_world[::MOBILE_EVERY]:
        forward = pose[:3, 2].copy()
        forward[2] = 0
        forward = forward / np.linalg.norm(forward) if np.linalg.norm(forward) > 1e-6 else np.array([1.0, 0, 0])
        side = np.array([-forward[1], forward[0], 0.0])
        axis = np.cos(tilt) * np.array([0, 0, 1.0]) + np.sin(tilt) * forward  # the spin axis leans forward
        across = np.cross(axis, side)
        frame = np.stack([side, across, axis], axis=1)  # the head's x, y, z in world axes (columns)
        turned = head @ frame.T
        directions.append(turned.astype(np.float32))
        origins.append(np.broadcast_to(pose[:3, 3].astype(np.float32), turned.shape))
    origins, directions = np.concatenate(origins), np.concatenate(directions)
    distance, hit_class = scanner.cast(origins, directions, threads)
    return _along(origins, directions, distance, MOBILE_NOISE, rng), hit_class[distance > 0]


def _rgbd(scanner, trajectory, sensor, low, high, rng, threads):
    voxel = float(np.clip(sensor.spacing, *FUSION_VOXEL))
    shape = np.ceil((high - low) / voxel).astype(np.int64) + 1
    total, weight = np.zeros(int(np.prod(shape))), np.zeros(int(np.prod(shape)))
    offsets = np.arange(-FUSION_TRUNCATION, FUSION_TRUNCATION + 1, dtype=np.float32) * voxel
    camera = trajectory.intrinsics.subsampled(RGBD_PIXEL_STRIDE)

    def per_frame(frame, pose, depth, points, pixels):
        """The frame's TSDF samples (voxel index, signed distance in front of the surface) and
        every 4th point with the class of the face it hit, for the vertices' classes."""
        origin = pose[:3, 3].astype(np.float32)
        rays = points - origin
        rays /= np.linalg.norm(rays, axis=1, keepdims=True)
        samples = points[None] - offsets[:, None, None] * rays[None]
        ijk = np.floor((samples.reshape(-1, 3) - low) / voxel).astype(np.int64)
        keep = (ijk >= 0).all(axis=1) & (ijk < shape).all(axis=1)
        flat = np.ravel_multi_index(tuple(ijk[keep].T), tuple(shape))
        signed = np.repeat(offsets, len(points))[keep]
        labeled = slice(None, None, 4)
        return flat, signed, points[labeled], scanner.hit_classes(pose, camera, pixels[labeled])

    seed = int(rng.integers(2**62))
    results = scanner.scan(trajectory, per_frame, ScannerModel.realistic(), seed=seed, threads=threads,
                           pixel_stride=RGBD_PIXEL_STRIDE)
    for flat, signed, _, _ in results:
        total += np.bincount(flat, weights=signed, minlength=len(total))
        weight += np.bincount(flat, minlength=len(weight))
    labeled = np.concatenate([r[2] for r in results])
    labels = np.concatenate([r[3] for r in results])
    del results
    seen = weight >= MIN_OBSERVATIONS
    field = np.where(seen, total / np.maximum(weight, 1), np.nan).reshape(tuple(shape)).astype(np.float32)
    vertices = _zero_crossings(field, low, voxel)
    if len(vertices) == 0 or len(labeled) == 0:
        return np.zeros((0, 3), np.float32), np.zeros(0, np.uint8)
    from scipy.spatial import cKDTree  # here, not on import: the add-on imports SENSORS when it registers, and
    # a wheel's module loaded then would outlive a disable (addon/wheel_modules.py)

    _, nearest = cKDTree(labeled).query(vertices, workers=threads)
    return vertices, labels[nearest]


def _zero_crossings(field: np.ndarray, low, voxel: float) -> np.ndarray:
    """(n, 3) float32 points where the TSDF `field` (NaN: unseen) changes sign along the
    grid's edges, linearly interpolated: marching cubes' vertices. Edges between a voxel in
    front of one surface and one behind another (values far apart) are no surface."""
    vertices = []
    for axis in range(3):
        a = np.moveaxis(field, axis, 0)
        here, there = a[:-1], a[1:]
        with np.errstate(invalid="ignore"):
            crossing = ((here > 0) != (there > 0)) & (np.abs(here - there) < 2 * voxel)  # False where unseen
        index = np.argwhere(crossing)
        before, after = here[tuple(index.T)], there[tuple(index.T)]
        position = index.astype(np.float32) + 0.5
        position[:, 0] += before / (before - after)
        vertices.append(_unmove(position, axis))
    return (np.concatenate(vertices) * voxel + np.asarray(low, np.float32)).astype(np.float32)


def _unmove(position: np.ndarray, axis: int) -> np.ndarray:
    """Voxel coordinates of a field moved by np.moveaxis(field, axis, 0) back in x, y, z order."""
    order = [axis] + [b for b in range(3) if b != axis]
    out = np.empty_like(position)
    out[:, order] = position
    return out
