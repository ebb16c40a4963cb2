"""`python -m ml predict`: complete and label a room from a dataset record or a raw point cloud.

A scan file (dataset_tools.formats.scans: PLY, LAS/LAZ, E57, PCD or XYZ text) is voxelized and
encoded with exactly the export's code (dataset_tools.dataset.grids). Writes the labeled grids
(npz; the completion network completes every level, the voxel CNN labels the finest), the
occupied voxel centres of the finest level with their classes (PLY, opens in Blender) and a
top-down PNG.
"""

from pathlib import Path

import numpy as np

from dataset_tools.files import atomic_path, check_output, refuse_overwrite
from dataset_tools.formats.ply import write_point_cloud
from dataset_tools.formats.scans import check_scan_size, read_scan_file

from . import checkpoints
from .completion.inference import DEFAULT_BUDGET, TURNS
from .networks import GRID_LABELERS, NETWORKS, kind_of
from .pictures import top_down_comparison
from .room_labels import RoomLabels

SUFFIXES = (".npz", ".ply", ".png")  # of the prediction's files, <name>_prediction<suffix>


def predict(source, checkpoint, out, budget: int = DEFAULT_BUDGET, turns: int = TURNS, force: bool = False) -> dict:
    """{"voxels": occupied voxels predicted, "npz": the prediction file}; `source` a record folder
    or a point cloud file. The checkpoint and `out` are checked before the source is read, and
    an earlier prediction of the same name in `out` is replaced only with `force`."""
    source, out = Path(source), Path(out)
    model, _ = checkpoints.load(checkpoint, GRID_LABELERS)
    model.eval()
    check_output(out)
    record = source.is_dir() and (source / "record.json").exists()
    name = source.resolve().name if record else source.stem  # a record's folder is named by its id
    files = [out / f"{name}_prediction{suffix}" for suffix in SUFFIXES]
    refuse_overwrite(files, force)
    network = NETWORKS[kind_of(model)]
    if record:
        labels = network.label_record(model, source, budget, turns, "ftdf")
    else:
        scan = read_scan_file(source)
        check_scan_size(scan.points, source)
        labels = network.label_points(model, scan.points, name, budget, turns)
    return write_prediction(files, labels)


def write_prediction(files: list[Path], labels: RoomLabels) -> dict:
    """The npz, the labeled PLY of its finest level's occupied voxels and the top-down PNG."""
    npz, ply, png = files
    with atomic_path(npz) as temporary, open(temporary, "wb") as handle:
        np.savez_compressed(handle, **labels.arrays())
    spec = labels.specs[-1]
    occupied = np.argwhere(labels.finest > 0)
    centres = np.asarray(spec.origin) + (occupied + 0.5) * spec.voxel_size
    write_point_cloud(ply, centres, labels.finest[tuple(occupied.T)])
    drawn = labels.scanned.astype(np.uint8) * 8  # the input in the object colour
    top_down_comparison(png, drawn, labels.finest, labels.name, ("input scan", "prediction"))
    return {"voxels": int(len(occupied)), "npz": npz}
