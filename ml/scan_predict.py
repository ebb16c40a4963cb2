"""`python -m ml predict SCAN`: a real scan's rooms completed and labeled one by one.

The scan goes through the front end (dataset_tools.scanning.front_end: its frame, storeys and
rooms), each room through the network in the room's own frame, and every result back into the
file's frame and units, so it lies on the scan: each room's prediction under
OUT/s<storey>/<room>/ (the npz keeps its `to_scan` matrix, the PLY lies on the scan) and every
input point, in input order, with its class in OUT/<name>_points.ply.
"""

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import ndimage
from tqdm import tqdm

from dataset_tools.files import check_output, refuse_overwrite
from dataset_tools.formats.ply import write_point_cloud
from dataset_tools.scanning.front_end import ScanLayout, ScanRoom, understand_scan
from dataset_tools.scanning.storeys import OPEN_TOP_HEIGHT

from .completion.inference import DEFAULT_BUDGET, TURNS
from .networks import NETWORKS
from .predict import SUFFIXES, write_prediction
from .room_labels import RoomLabels

REACH = 2  # finest voxels: a scanned point the network left empty takes the class of a labeled voxel this near


@dataclass
class ScanPrediction:
    layout: ScanLayout
    rooms: list[tuple[ScanRoom, RoomLabels]]
    point_classes: np.ndarray  # (n,) uint8: every input point's class, 0 outside every room
    points_file: Path


def room_folder(out: Path, room: ScanRoom) -> Path:
    return Path(out) / f"s{room.split.storey}" / room.id


def predict_scan(path, network, out, units: str | None = None, up: str | None = None, budget: int = DEFAULT_BUDGET,
                 turns: int = TURNS, force: bool = False, progress: bool = True) -> ScanPrediction:
    """Every room of the scan at `path` labeled by `network` (one that labels grids, `backends.load`) into
    `out`; `units` and `up` override what the front end finds. Earlier results are replaced only
    with `force`."""
    out = check_output(out)
    layout = understand_scan(path, units, up)
    points_file = out / f"{layout.name}_points.ply"
    refuse_overwrite([points_file, *(room_folder(out, room) / f"{room.id}_prediction{suffix}"
                                     for room in layout.rooms for suffix in SUFFIXES)], force)
    labeler = NETWORKS[network.kind]
    classes = np.zeros(len(layout.canonical), np.uint8)
    rooms = []
    for room in tqdm(layout.rooms, desc="labeling rooms", unit="room", disable=not progress):
        local, box = room_points_and_box(layout, room)
        labels = labeler.label_points(network, local, box, room.id, budget, turns)
        folder = room_folder(out, room)
        write_prediction([folder / f"{room.id}_prediction{suffix}" for suffix in SUFFIXES], labels,
                         layout.to_file(room))
        classes[room.indices] = point_classes(labels, local)
        rooms.append((room, labels))
    write_point_cloud(points_file, layout.scan.points, classes)
    return ScanPrediction(layout, rooms, classes, points_file)


def room_points_and_box(layout: ScanLayout, room: ScanRoom) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray]]:
    """What a network labels a scan's room from: its points (k, 3) in its own frame and `room_box`."""
    local = layout.room_points(room)
    return local, room_box(layout, room, local)


def room_box(layout: ScanLayout, room: ScanRoom, local: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) of the room in its own frame: its points' extent across, its storey's floor to
    ceiling up. Records' grids start at their room's floor, which puts the floor at a voxel's
    centre; a scan's lowest points (noise, reflections under the floor) would shift it off.
    Where the scan saw no ceiling (a handheld scan that stops at 1.3 m), the box reaches at least
    OPEN_TOP_HEIGHT above the floor: the box's top is where the network's inputs put the room's
    top (`encode_points`), and at the scan's own top it called the tops of furniture ceiling
    (docs/results.md, real rooms)."""
    storey = next(s for s in layout.storeys if s.index == room.split.storey)
    top = storey.ceiling_z if storey.ceiling_seen else max(storey.ceiling_z, storey.floor_z + OPEN_TOP_HEIGHT)
    return (np.r_[local[:, :2].min(axis=0), storey.floor_z], np.r_[local[:, :2].max(axis=0), top])


def point_classes(labels: RoomLabels, points: np.ndarray) -> np.ndarray:
    """(k,) uint8: each point's class, that of its finest voxel or, where the network left that
    voxel empty (a point of clutter thinner than a voxel, a stray ray), the class of the nearest
    labeled voxel within REACH voxels; 0 beyond, and outside the grid."""
    spec = labels.specs[-1]
    finest = labels.finest
    distance, nearest = ndimage.distance_transform_edt(finest == 0, return_indices=True)
    filled = finest[tuple(nearest)]
    filled[distance > REACH] = 0
    ijk, inside = spec.indices(points)
    result = np.zeros(len(points), np.uint8)
    result[inside] = filled[tuple(ijk[inside].T)]
    return result
