"""Small valid files of every reader, written by our own writers, and how to read each: what
tests/test_readers.py fuzzes."""

import dataclasses
import io
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from scan_files import COLOURS, POINTS, X_QUARTER_TURN, write_e57, write_las, write_pcd, write_ply, write_text

from dataset_tools.classes import FLOOR, WALL
from dataset_tools.dataset.grids import level_specs, scan_fields, surface_channel, target_tdf
from dataset_tools.dataset.records import (
    ExportSettings,
    read_dataset_json,
    read_record,
    read_splits,
    record_specs,
    split_records,
    write_dataset_json,
    write_record,
)
from dataset_tools.formats.bundles import read_bundle_header, read_bundle_scene, write_bundle
from dataset_tools.formats.floor_plans import read_floor_plan, room_feature, wall_feature, write_floor_plan
from dataset_tools.formats.ply import (
    read_labeled_mesh,
    read_point_cloud,
    read_polygon_mesh,
    write_labeled_mesh,
    write_point_cloud,
    write_polygon_mesh,
)
from dataset_tools.formats.predictions import read_prediction
from dataset_tools.formats.scans import read_scan_file
from dataset_tools.formats.structures import planes_from_faces, read_planes_json, write_planes_json
from dataset_tools.formats.trajectories import read_trajectory, write_trajectory
from dataset_tools.houses.files import read_house_json, read_room, write_house
from dataset_tools.houses.generator import House, Room, generate_house
from dataset_tools.mesh import box
from dataset_tools.scanning.camera import Intrinsics, Trajectory, look_rotation
from dataset_tools.scanning.scenes import RoomSource, SceneSource
from ml import checkpoints
from ml.completion.data import load_sample
from ml.voxelcnn.network import VoxelCNN, VoxelCNNConfig

CAMERA = Intrinsics(64, 48, 55.4, 55.4, 31.5, 23.5)


@dataclass(repr=False)
class Kind:
    file: Path  # the file the fuzzers change
    read: object  # () -> everything that reads it (and the files it names)
    truth: object = None  # what the unchanged file reads as
    dump: object = None  # JSON document -> the file's bytes, for the JSON kinds

    def __repr__(self) -> str:
        return f"Kind({self.file.name})"


def same(a, b) -> bool:
    """Equal, through arrays, tensors, networks and dataclasses: what reads "as written" means."""
    if isinstance(a, torch.nn.Module):
        return same(a.state_dict(), b.state_dict())
    if isinstance(a, torch.Tensor):
        return isinstance(b, torch.Tensor) and a.dtype == b.dtype and torch.equal(a, b)
    if isinstance(a, np.ndarray):
        return isinstance(b, np.ndarray) and a.dtype == b.dtype and np.array_equal(a, b)
    if dataclasses.is_dataclass(a):
        return type(a) is type(b) and same(vars(a), vars(b))
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)):
        return isinstance(b, (list, tuple)) and len(a) == len(b) and all(map(same, a, b))
    return a == b


def trajectory(count=3) -> Trajectory:
    poses = np.tile(np.eye(4), (count, 1, 1))
    poses[:, :3, :3] = look_rotation(np.array([[1.0, 0.2 * k, 0.0] for k in range(count)]))
    poses[:, :3, 3] = [[0.1 * k, 0.0, 1.5] for k in range(count)]
    return Trajectory(1000.0 + np.arange(count) / 30, poses, CAMERA)


def record(folder: Path) -> dict:
    """A two-level record of a 0.8 m box written by write_record, and its dataset.json entry."""
    room = box((0.8, 0.8, 0.8), WALL, center=(0.4, 0.4, 0.4))
    specs = level_specs([0, 0, 0], [0.8, 0.8, 0.8], (0.4, 0.2), 2**20)
    occupied = np.zeros(specs[-1].shape, bool)
    occupied[0, :, 1] = True
    arrays, fields = {}, scan_fields(occupied, 2, 3)
    for level, spec in enumerate(specs):
        classes = np.zeros(spec.shape, np.uint8)
        classes[0] = WALL
        arrays.update({f"ftdf_{level}": fields[level], f"surface_{level}": surface_channel(fields[level], 3),
                       f"tsdf_{level}": np.full(spec.shape, -3.0, np.float32), f"target_class_{level}": classes,
                       f"target_tdf_{level}": target_tdf(classes > 0, 3)})
    metadata = {"format": "permanent-structures/record", "version": 1, "id": "h__r__t0", "house_id": "h",
                "room_id": "r", "trajectory": 0, "provenance": {}, "toolkit_version": "0.1.0",
                "levels": [s.to_dict() for s in specs], "d_max": 3, "poses": 2, "intrinsics": CAMERA.to_dict(),
                "scanner": {}, "scan_points": 2, "occupied_input_voxels": [1, 1], "occupied_target_voxels": [2, 4],
                "warnings": []}
    write_record(folder / "records", arrays, metadata, (np.zeros((2, 3)), np.array([WALL, FLOOR])), room)
    return {"id": "h__r__t0", "house_id": "h", "room_id": "r", "trajectory": 0, "path": "records/h__r__t0",
            "shapes": [list(s.shape) for s in specs]}


def json_file(path: Path, read) -> Kind:
    return Kind(path, read, dump=lambda document: json.dumps(document).encode())


def bundle_dump(path: Path):
    """header -> the bundle's bytes with that JSON header and the arrays it was written with."""
    with np.load(path) as data:
        arrays = {key: data[key] for key in data.files}

    def dump(header) -> bytes:
        out = io.BytesIO()
        np.savez(out, **{**arrays, "header": np.array(json.dumps(header))})
        return out.getvalue()
    return dump


def scan_files(root: Path) -> dict:
    """A scan file of each format read_scan_file reads, written by other tools or by hand."""
    csv = [",".join(f"{value:g}" for value in (*point, *colour)) for point, colour in zip(POINTS, COLOURS)]
    pts = [" ".join(f"{value:g}" for value in (*point, -300, *colour)) for point, colour in zip(POINTS, COLOURS)]
    files = {"ply scan": write_ply(root / "big.ply", byte_order=">"), "las": write_las(root / "scan.las"),
             "laz": write_las(root / "scan.laz"), "csv": write_text(root / "scan.csv", ["x,y,z,r,g,b", *csv]),
             "pts": write_text(root / "scan.pts", [str(len(pts)), *pts]),
             "e57": write_e57(root / "scan.e57", [(POINTS[:3], COLOURS[:3], X_QUARTER_TURN, [1.0, 2.0, 3.0], None),
                                                  (POINTS[3:], COLOURS[3:], [1.0, 0, 0, 0], [0.0, 0, 0], [0, 1, 0])]),
             **{f"pcd {kind}": write_pcd(root / f"{kind}.pcd", kind)
                for kind in ("ascii", "binary", "binary_compressed")}}
    return {name: Kind(path, lambda path=path: read_scan_file(path)) for name, path in files.items()}


def valid_files(root: Path) -> dict:
    """One small valid file of each reader under `root`, written by our writers, and how to read it."""
    found = {}
    mesh = box((1.0, 1.0, 1.0), WALL)
    write_labeled_mesh(root / "mesh.ply", mesh)
    found["labeled mesh"] = Kind(root / "mesh.ply", lambda: read_labeled_mesh(root / "mesh.ply"))
    square = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0.0]])
    write_polygon_mesh(root / "layout.ply", square, [[0, 1, 2, 3]], np.array([FLOOR]))
    found["polygon mesh"] = Kind(root / "layout.ply", lambda: read_polygon_mesh(root / "layout.ply"))
    write_point_cloud(root / "scan.ply", np.arange(15.0).reshape(5, 3) / 7, np.array([0, 1, 2, 6, 8]))
    found["point cloud"] = Kind(root / "scan.ply", lambda: read_point_cloud(root / "scan.ply"))
    (root / "ascii.ply").write_text("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                                    "property float z\nproperty uchar semantic_class\nend_header\n"
                                    "0 0 0 1\n1 0.5 0 6\n0 1 2.25 8\n")
    found["ascii point cloud"] = Kind(root / "ascii.ply", lambda: read_scan_file(root / "ascii.ply"))
    (root / "scan.xyz").write_text("# x y z\n0 0 0\n1.5 2 3 0.5\n-1 2e-3 4\n")
    found["xyz"] = Kind(root / "scan.xyz", lambda: read_scan_file(root / "scan.xyz"))
    found.update(scan_files(root))
    for fmt, name in (("tum", "walk.txt"), ("nerf", "transforms.json"), ("colmap", "colmap")):
        write_trajectory(trajectory(), root / name, fmt)
    found["tum"] = Kind(root / "walk.txt", lambda: read_trajectory(root / "walk.txt", "tum", CAMERA))
    found["nerf"] = json_file(root / "transforms.json", lambda: read_trajectory(root / "transforms.json"))
    for name in ("images.txt", "cameras.txt"):
        found[f"colmap {name}"] = Kind(root / "colmap" / name, lambda: read_trajectory(root / "colmap"))
    generated = generate_house(0, trajectories_per_room=1, poses=3, coverage=1.0).rooms[0]
    room = Room(generated.room_id, 0, {"Walls": box((3.0, 3.0, 2.5), WALL)},
                {**generated.layout, "planes": generated.layout["planes"][:1]}, generated.features,
                generated.trajectories)
    house = write_house(House(0, 0.0, 0.2, [room]), root / "house", pictures=False)

    def read_house():
        data = read_house_json(house)
        return data, [read_room(house, entry) for entry in data["rooms"]]
    found["house.json"] = json_file(house / "house.json", read_house)
    found["house room mesh"] = Kind(house / "rooms" / f"{room.room_id}.ply", read_house)
    found["house trajectory"] = Kind(next((house / "trajectories").iterdir()), read_house)
    planes = planes_from_faces(square, [[0, 1, 2, 3]], [FLOOR])
    write_planes_json(root / "planes.json", planes, "test", 0.05, ([0, 0, 0], [1, 1, 1]), "layout.ply", None)
    found["planes.json"] = json_file(root / "planes.json", lambda: read_planes_json(root / "planes.json"))
    door = {"kind": "door", "start": 0.5, "end": 1.4, "bottom": 0.0, "top": 2.0}
    ring = np.array([[0, 0], [4, 0], [4, 3], [0, 3.0]])
    write_floor_plan(root / "floor_plan.json", [room_feature(0, 1, ring, 0.0, 2.5), wall_feature(
        0, 1, [0, 0], [4, 0], 0.0, 2.5, [door], "room 1")], [{"index": 0}], "test")
    found["floor_plan.json"] = json_file(root / "floor_plan.json", lambda: read_floor_plan(root / "floor_plan.json"))
    classes = np.zeros((3, 3, 2), np.uint8)
    classes[1, 1] = [FLOOR, WALL]
    np.savez_compressed(root / "room_prediction.npz", class_2=classes, origin_2=np.array([0.5, 0.0, -1.0]),
                        voxel_size_2=np.array(0.05))
    found["prediction"] = Kind(root / "room_prediction.npz", lambda: read_prediction(root / "room_prediction.npz"))
    small = box((1.0, 1.0, 1.0), WALL)
    write_bundle(root / "scene.npz", [SceneSource("h", small.triangles, small.labels,
                                                  [RoomSource("r", small, [trajectory(2)])], {"source": "x"})])
    found["scene bundle"] = Kind(root / "scene.npz", lambda: (read_bundle_header(root / "scene.npz"),
                                                             read_bundle_scene(root / "scene.npz", 0)),
                                 dump=bundle_dump(root / "scene.npz"))
    dataset = root / "dataset"
    write_dataset_json(dataset, [record(dataset)], ExportSettings(voxel_sizes=(0.4, 0.2)))
    found["dataset.json"] = json_file(dataset / "dataset.json", lambda: (
        read_dataset_json(dataset), split_records(dataset, "all"), read_splits(dataset)))
    folder = dataset / "records" / "h__r__t0"

    def read_whole_record():
        return read_record(folder), read_record(folder, ["target_class_1"]), record_specs(folder), load_sample(folder)
    found["record.json"] = json_file(folder / "record.json", read_whole_record)
    found["grids.npz"] = Kind(folder / "grids.npz", read_whole_record)
    checkpoints.save(root / "tiny.pt", VoxelCNN(VoxelCNNConfig(channels=(2, 2, 2, 2))))
    found["checkpoint"] = Kind(root / "tiny.pt", lambda: (checkpoints.load(root / "tiny.pt", "voxelcnn"),
                                                         checkpoints.kind_of_checkpoint(root / "tiny.pt")))
    for kind in found.values():
        kind.truth = kind.read()
    return found


SCANS = ["ascii point cloud", "xyz", "ply scan", "csv", "pts", "las", "laz", "e57", "pcd ascii", "pcd binary",
         "pcd binary_compressed"]
ALL = ["labeled mesh", "polygon mesh", "point cloud", "ascii point cloud", "xyz", "tum", "nerf", "colmap images.txt",
       "colmap cameras.txt", "house.json", "house room mesh", "house trajectory", "planes.json", "floor_plan.json",
       "prediction", "scene bundle", "dataset.json", "record.json", "grids.npz", "checkpoint", *SCANS[2:]]
JSON = ["nerf", "house.json", "planes.json", "floor_plan.json", "scene bundle", "dataset.json", "record.json"]
