"""Whole-house synthetic scans of generated houses with their truth, for the storey and room
tests and the bench: z up, metres, the lowest floor at z = 0, each point's true room the room
whose footprint holds it (a scanner in one room sees the next through its doorway, so the room
a point was scanned from is not its truth)."""

from dataclasses import dataclass

import numpy as np

from dataset_tools.dataset.grids import sample_surface
from dataset_tools.dataset.records import one_point_per_cube
from dataset_tools.geometry import point_in_polygon
from dataset_tools.houses.generator import generate_house
from dataset_tools.mesh import concatenate
from dataset_tools.scanning.scanner import Scanner, ScannerModel


@dataclass
class HouseScan:
    points: np.ndarray  # (n, 3) float64
    room: np.ndarray  # (n,) int: index into room_ids of the true room holding each point, -1 for none
    room_ids: list[str]
    footprints: list[np.ndarray]  # (m, 2) per room, counter-clockwise
    storey_floors: list[float]  # true floor_z of each storey, lowest first
    storey_ceilings: list[float]  # true highest ceiling of each storey


def scan_house(seed: int, poses: int = 150, trajectories: int = 1, pixel_stride: int = 8, spacing: float = 0.02,
               storeys=None, model: ScannerModel = ScannerModel()) -> HouseScan:
    """A scan of generated house `seed` (its rooms of `storeys`, all when None): every room's
    trajectories ray-cast against the whole house, one point per `spacing` cube per room."""
    house = generate_house(seed, trajectories_per_room=trajectories, poses=poses)
    rooms = [room for room in house.rooms if storeys is None or room.storey in storeys]
    scene = concatenate([room.mesh for room in house.rooms])
    scanner = Scanner(scene.triangles, scene.labels)
    scans = []
    for k, room in enumerate(rooms):
        points = np.concatenate([frame for walk in room.trajectories for frame in scanner.scan(
            walk, lambda f, pose, depth, points, pixels: points, model, seed=k, pixel_stride=pixel_stride)])
        scans.append(one_point_per_cube(points, np.zeros(len(points), np.uint8), spacing, points.min(axis=0))[0])
    return with_truth(np.concatenate(scans), rooms)


def sampled_house(seed: int, spacing: float = 0.03, rooms=None) -> HouseScan:
    """A complete scan of generated house `seed`: its rooms' surfaces (those named in `rooms`,
    all when None) sampled every `spacing`, seen from everywhere, hidden faces too."""
    chosen = [room for room in generate_house(seed, poses=2).rooms if rooms is None or room.room_id in rooms]
    scene = concatenate([room.mesh for room in chosen])
    return with_truth(sample_surface(scene.triangles, scene.labels, spacing, seed)[0], chosen)


def with_truth(points: np.ndarray, rooms) -> HouseScan:
    """Scan points with the truth of generated `rooms`: each point's room is the one whose
    footprint holds it, between that storey's floor and highest ceiling."""
    points = np.asarray(points, dtype=np.float64)
    floors = sorted({room.layout["floor_z"] for room in rooms})
    ceilings = [max(room.layout["ceiling_range"][1] for room in rooms if room.layout["floor_z"] == floor)
                for floor in floors]
    truth = -np.ones(len(points), dtype=int)
    for k, room in enumerate(rooms):
        top = ceilings[floors.index(room.layout["floor_z"])]
        footprint = np.asarray(room.layout["footprint"], float)
        near = np.flatnonzero((points[:, 2] > room.layout["floor_z"] - 0.1) & (points[:, 2] < top + 0.1)
                              & (points[:, :2] >= footprint.min(axis=0)).all(axis=1)
                              & (points[:, :2] <= footprint.max(axis=0)).all(axis=1))
        truth[near[point_in_polygon(points[near, :2], footprint)]] = k
    return HouseScan(points, truth, [room.room_id for room in rooms],
                     [np.asarray(room.layout["footprint"], float) for room in rooms], floors, ceilings)


def stair_points(x0: float, y0: float, width: float, z0: float, z1: float, treads: int = 14, spacing: float = 0.01,
                 run: float = 0.28) -> tuple[np.ndarray, tuple[float, float, float, float]]:
    """(points, (x0, x1, y0, y1)): a straight staircase rising along +x from z0 to z1, its treads'
    tops and risers sampled every `spacing`, and the box of the stairwell it needs."""
    rise = (z1 - z0) / treads
    u, v = np.meshgrid(np.arange(0, run, spacing), np.arange(0, width, spacing), indexing="ij")
    tops = [np.column_stack([x0 + k * run + u.ravel(), y0 + v.ravel(), np.full(u.size, z0 + (k + 1) * rise)])
            for k in range(treads - 1)]  # the last step is the upper floor itself
    h, v = np.meshgrid(np.arange(0, rise, spacing), np.arange(0, width, spacing), indexing="ij")
    risers = [np.column_stack([np.full(h.size, x0 + k * run), y0 + v.ravel(), z0 + k * rise + h.ravel()])
              for k in range(treads)]
    return np.concatenate(tops + risers), (x0, x0 + treads * run, y0, y0 + width)
