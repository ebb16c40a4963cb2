"""Real rooms labeled per point, scored per room: the completion network, the voxel CNN and the geometric rule.

Each labels the room's points through `ml predict SCAN`'s path (the scan front end's frame,
storeys and rooms, each room labeled in its own frame, every point given its voxel's class).

Per room and labeler: overall accuracy over six groups (floor, ceiling, wall, window, door,
other), recall of floor, ceiling and wall where the room has them, and permanent against
clutter accuracy; a point of no room, or one the labeler left empty, counts as wrong. Points
without a true label are left out.

Rooms: labeled point clouds as the toolkit writes them (`--labeled FILE.ply`: x, y, z and
`semantic_class`, our class ids, as in `ml predict SCAN`'s `<name>_points.ply`; two ship:
tests/data/real_scans/room_scan*_labeled.ply, from bench/pcl_room_labels.py) and ScanNet
scenes (`--scannet SCENE_vh_clean_2.ply`, its `.labels.ply` beside it, NYU40 labels mapped by
bench/nyu40_mesh.py). ScanNet's and S3DIS's terms allow research use only: keep their files in a
cache outside the repository and use them only to measure (docs/results.md).
Run: .venv/bin/python -m bench.real_scans --labeled tests/data/real_scans/room_scan*_labeled.ply
(and --scannet CACHE/scene0470_00_vh_clean_2.ply)
"""

import argparse
from pathlib import Path

import numpy as np

from dataset_tools.classes import BY_NAME, PERMANENT_IDS, UNLABELED
from dataset_tools.formats.ply import read_vertices
from dataset_tools.scanning.front_end import understand_scan
from ml import backends
from ml.completion.inference import DEFAULT_BUDGET, TURNS
from ml.completion.inputs import encode_points
from ml.networks import NETWORKS
from ml.pictures import labeled_points_comparison
from ml.room_labels import RoomLabels
from ml.scan_predict import point_classes, room_points_and_box
from ml.structures.geometric_labels import label_by_rule

from .nyu40_mesh import vertex_classes

# the six groups of the overall accuracy: a class's group, 0 for none (empty, unlabeled)
GROUPS = {"floor": ("floor",), "ceiling": ("ceiling", "slanted ceiling"), "wall": ("wall",), "window": ("window",),
          "door": ("door", "door frame"), "other": ("object",)}
GROUP_OF = np.zeros(16, np.int8)
for number, members in enumerate(GROUPS.values(), start=1):
    GROUP_OF[[BY_NAME[member].id for member in members]] = number
LABELERS = ("completion", "voxelcnn", "rule")


def rule_labels(points: np.ndarray, box, name: str) -> RoomLabels:
    """The geometric rule on the room's finest grid, as a network's labels of it."""
    inputs, specs = encode_points(points, box)
    scanned = inputs[-1][0] >= 1 - 1e-6
    finest = len(specs) - 1
    return RoomLabels(name, specs, {finest: label_by_rule(scanned, specs[finest].voxel_size)}, {}, scanned)


def label_scan(path: Path, labelers: dict) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """(every point of the scan in canonical metres (n, 3), {labeler: (n,) uint8 class of each}),
    in the file's order."""
    layout = understand_scan(path)
    found = {name: np.zeros(len(layout.canonical), np.uint8) for name in labelers}
    for room in layout.rooms:
        local, box = room_points_and_box(layout, room)
        for name, network in labelers.items():
            labels = (rule_labels(local, box, room.id) if network is None else
                      NETWORKS[network.kind].label_points(network, local, box, room.id, DEFAULT_BUDGET, TURNS))
            found[name][room.indices] = point_classes(labels, local)
    return layout.canonical, found


def scores(truth: np.ndarray, found: np.ndarray) -> dict[str, float]:
    """The module docstring's figures of one room (nan where the room lacks the class)."""
    known = truth != UNLABELED
    truth, found = truth[known], found[known]
    true_group, found_group = GROUP_OF[truth], GROUP_OF[found]
    result = {"overall": float(np.mean(true_group == found_group))}
    for name in ("floor", "ceiling", "wall"):
        mask = true_group == list(GROUPS).index(name) + 1
        result[f"{name} recall"] = float(np.mean(found_group[mask] == true_group[mask])) if mask.any() else np.nan
    result["permanent"] = float(np.mean(np.isin(truth, PERMANENT_IDS) == np.isin(found, PERMANENT_IDS)))
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--labeled", type=Path, nargs="*", default=[], help="labeled point clouds (PLY)")
    parser.add_argument("--scannet", type=Path, nargs="*", default=[], help="ScanNet SCENE_vh_clean_2.ply files")
    parser.add_argument("--backend", choices=backends.BACKENDS,
                        help="default: onnx for the shipped networks and .onnx files, torch for .pt")
    parser.add_argument("--completion", type=Path, metavar="CHECKPOINT", help="default: the shipped network")
    parser.add_argument("--voxelcnn", type=Path, metavar="CHECKPOINT", help="default: the shipped network")
    parser.add_argument("--pictures", type=Path, help="write each room's labels as a PNG here (truth, each labeler)")
    args = parser.parse_args()
    chosen = {"completion": args.completion, "voxelcnn": args.voxelcnn}
    labelers = {kind: backends.load(path, kind, args.backend or (None if path else "onnx"))
                for kind, path in chosen.items()} | {"rule": None}
    columns = ["overall", "floor recall", "ceiling recall", "wall recall", "permanent"]
    print("| room | labeler | " + " | ".join(columns) + " |")
    print("|---|---|" + "---:|" * len(columns))
    rooms = [(path, read_vertices(path)["semantic_class"].astype(np.int32), path.stem) for path in args.labeled]
    rooms += [(path, vertex_classes(path), path.name.split("_vh")[0]) for path in args.scannet]
    if not rooms:
        parser.error("no rooms: give --labeled or --scannet files")
    if args.pictures:
        args.pictures.mkdir(parents=True, exist_ok=True)
    for path, truth, name in rooms:
        points, labeled = label_scan(path, labelers)
        if args.pictures:
            labeled_points_comparison(args.pictures / f"{name}.png", points, {"truth": truth, **labeled}, name)
        for labeler, found in labeled.items():
            figures = scores(truth, found)
            cells = ["-" if np.isnan(figures[c]) else f"{figures[c]:.2f}" for c in columns]
            print(f"| {name} | {labeler} | " + " | ".join(cells) + " |")

if __name__ == "__main__":
    main()
