"""The scans the voxel CNN reads and its labels of them: a record's scan.ply (or a raw point
cloud) on the room's finest grid as point densities and majority labels, and the labels the
network gives every scanned voxel in one fully convolutional pass (numpy; the network is a
callable of either backend, `ml.backends`).

The voxel CNN labels what was scanned and completes nothing, so it labels the finest level only.
"""

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dataset_tools.dataset.grids import majority_vote, room_specs
from dataset_tools.dataset.records import ExportSettings, read_record_json, record_specs, scan_top
from dataset_tools.errors import InputError
from dataset_tools.formats.ply import read_point_cloud
from dataset_tools.geometry import one_point_per_cube

from ..room_labels import RoomLabels
from .inputs import density_grid, input_channels


@dataclass
class ScanGrid:
    """One record's scan on its finest grid."""

    record: str
    density: np.ndarray  # (x, y, z) float32, log(1 + points)
    labels: np.ndarray  # (x, y, z) uint8, majority class of the scan's points, 0 where none
    occupied: np.ndarray  # (n, 3) voxel indices with points
    top: int | None = None  # the room's top layer where the scan stopped below it (records.scan_top)
    voxel_size: float = 0.05  # metres

    def channels(self, config) -> np.ndarray:
        """The network's input for this scan (`config`: a VoxelCNNConfig)."""
        return input_channels(self.density, config.height, self.top, config.frame, self.voxel_size)


def scan_grid(folder: Path) -> ScanGrid:
    """A record's scan.ply on the record's finest grid (the points are those the export kept:
    one per 1 cm cube, so a raw point cloud is thinned the same way before its density)."""
    spec = record_specs(folder)[-1]
    points, classes = read_point_cloud(folder / "scan.ply")
    density = density_grid(points, spec.origin, spec.voxel_size, spec.shape)
    labels = majority_vote(points, classes, spec)
    return ScanGrid(folder.name, density, labels, np.argwhere(density > 0), scan_top(read_record_json(folder)),
                    spec.voxel_size)


def thin_like_export(points: np.ndarray, spacing: float = 0.01) -> np.ndarray:
    """One point per 1 cm cube, as the export writes scan.ply: densities then mean the same."""
    kept, _ = one_point_per_cube(np.asarray(points, np.float32), np.zeros(len(points), np.uint8), spacing)
    return kept.astype(np.float64)


def classify(network, density: np.ndarray, voxel_size: float, top: int | None = None) -> np.ndarray:
    """(x, y, z) uint8 classes of a whole grid of `voxel_size` metres in one fully convolutional
    pass (0 where empty); `top`: the room's top layer, where known apart from the scan (`input_channels`)."""
    (name,), (output,) = network.inputs, network.outputs
    config = network.config
    inputs = input_channels(density, config["height"], top, config["frame"], voxel_size)
    probabilities = network({name: inputs[None]})[output]
    classes = probabilities[1:].argmax(axis=0).astype(np.uint8) + 1  # an occupied voxel is never called empty
    classes[density == 0] = 0
    return classes


def label_record(network, folder: Path, budget: int, turns: int, encoding: str) -> RoomLabels:
    """The record's scanned voxels labeled on its finest grid. `budget`, `turns` and `encoding`
    are the completion network's settings: the voxel CNN runs once, whole, on densities."""
    specs = record_specs(folder)
    grid = scan_grid(folder)
    return _labels(network, grid.density, specs, Path(folder).name, grid.top)


def label_points(network, points: np.ndarray, box, name: str, budget: int, turns: int) -> RoomLabels:
    """A scanned room's voxels labeled on the grids a record of its `box` (floor to ceiling)
    would have, its points thinned as the export thins a scan first; the room's height runs to
    the box's top."""
    if len(points) == 0:
        raise InputError("the point cloud is empty")
    settings = ExportSettings()
    specs = room_specs(*box, settings.voxel_sizes, settings.memory_budget)
    spec = specs[-1]
    density = density_grid(thin_like_export(points), spec.origin, spec.voxel_size, spec.shape)
    return _labels(network, density, specs, name, top=spec.layer(box[1][2]))


def _labels(network, density: np.ndarray, specs, name: str, top: int | None = None) -> RoomLabels:
    classes = classify(network, density, specs[-1].voxel_size, top)
    return RoomLabels(name, specs, {len(specs) - 1: classes}, {}, density > 0)
