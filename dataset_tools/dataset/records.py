"""The training dataset: one record per room and trajectory, built as the paper's section 3.4.

For every pose a depth image is ray-cast against the whole house (a scanner sees through
doorways), or the record's sensor profile scans it (`record_scan`); the points that fall inside
the room's grid are the partial scan, encoded at every level as FTDF + surface channel (and
projective TSDF for the baseline). The room's complete
labeled mesh, sampled densely, gives the targets: priority-vote classes and TDF.

Sources are scenes (`SceneSource`): a folder of generated houses, or a scene bundle the
Blender add-on writes. Both go through `export_dataset`, so both front doors produce the same
records for the same scene.
"""

import hashlib
import json
import os
import re
import shutil
import zipfile
import zlib
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from .. import __version__
from ..classes import CLASSES, NUM_CLASSES
from ..files import write_json, write_npz
from ..geometry import triangle_normals_and_areas
from ..mesh import LabeledMesh
from ..reading import check, finite, npz_arrays, numbers, read_json
from ..scanning.scanner import Scanner, ScannerModel
from ..scanning.scenes import ExportError, RoomSource, SceneSource
from ..scanning.sensors import check_sensors, draw
from ..scanning.storeys import OPEN_TOP_HEIGHT
from .grids import (
    ROOM_MARGIN,
    GridSpec,
    priority_vote,
    projective_tsdf,
    room_specs,
    sample_surface,
    scan_fields,
    surface_channel,
    target_tdf,
)
from .record_scan import scan_record

DATASET_FORMAT = "permanent-structures/dataset"
RECORD_FORMAT = "permanent-structures/record"
DATASET_VERSION = RECORD_VERSION = 1  # datasets and records written before versions were have none: version 1
RECORD_FILES = ("grids.npz", "scan.ply", "room.ply", "record.json")  # all a record folder holds, record.json last
GRID_KINDS = ("ftdf", "surface", "tsdf", "target_class", "target_tdf")  # the arrays of every level in grids.npz


@dataclass(frozen=True)
class ExportSettings:
    voxel_sizes: tuple = (0.2, 0.1, 0.05)  # metres, coarse to fine (paper: 19, 9, 5 cm)
    d_max: int = 3  # truncation of FTDF and TDF, voxels (paper Eq. 1)
    max_range: float = 8.0  # m, beyond it the scanner sees nothing
    scanner: ScannerModel = ScannerModel()
    memory_budget: float = 2 * 2**30  # bytes of grids per record
    sample_spacing: float = 1 / 3  # target points every voxel_size * this, on the finest level
    tsdf_frames: int = 20  # poses fused into the projective TSDF (evenly spread)
    pixel_stride: int = 2  # trace every 2nd pixel each way: 1.3 cm apart at 4 m, far finer than 5 cm voxels
    point_spacing: float = 0.01  # m: the scan PLY keeps a quarter of the traced points, one per such cube
    threads: int = 2
    sensors: tuple = ("camera",)  # the sensor profiles records draw from (scanning.sensors)

    def __post_init__(self):
        object.__setattr__(self, "sensors", check_sensors(self.sensors))

    def to_dict(self) -> dict:
        data = asdict(self)
        data["voxel_sizes"], data["sensors"] = list(self.voxel_sizes), list(self.sensors)
        return data

    def record_settings(self) -> dict:
        """What a record's content depends on, as record.json keeps it: every option but the
        threads (records come out the same with any number)."""
        return {k: v for k, v in self.to_dict().items() if k != "threads"}


def record_id(house_id: str, room_id: str, trajectory: int) -> str:
    """The record's name, also its folder's: anything but letters, digits, '.', '-' becomes '_'."""
    return re.sub(r"[^\w.-]", "_", f"{house_id}__{room_id}__t{trajectory}")


def _stable_seed(text: str) -> int:
    return zlib.crc32(text.encode())


def clean_mesh(mesh: LabeledMesh, what: str):
    """The mesh's triangles without degenerate ones, and a warning naming how many were dropped."""
    triangles = mesh.triangles
    _, areas = triangle_normals_and_areas(triangles)
    keep = areas > 1e-10
    warning = f"{what}: {int((~keep).sum())} degenerate triangles ignored" if (~keep).any() else None
    return triangles[keep], mesh.labels[keep], warning


def build_record(scanner: Scanner, scene: SceneSource, room: RoomSource, index: int, settings: ExportSettings):
    """Arrays and metadata of one record (nothing written)."""
    rid = record_id(scene.house_id, room.room_id, index)
    seed = _stable_seed(rid)  # the scanner model's noise and the target sampling, per record
    triangles, labels, warning = clean_mesh(room.mesh, f"room {room.room_id}")
    if not (labels > 0).any():
        raise ExportError(f"room {room.room_id} of {scene.house_id} has no labeled faces; label it (auto-label) first")
    low, high = triangles.reshape(-1, 3).min(axis=0), triangles.reshape(-1, 3).max(axis=0)
    specs = room_specs(low, high, settings.voxel_sizes, settings.memory_budget)
    finest = specs[-1]
    trajectory = room.trajectories[index]
    sensor = draw(settings.sensors, np.random.default_rng([seed, 1]))
    scan = scan_record(scanner, trajectory, sensor, specs, settings, seed, (low, high))
    if not scan.hits:
        raise ExportError(f"trajectory {index} of room {room.room_id} hits nothing within {settings.max_range:g} m; "
                          "are the poses inside the house?")
    if not scan.occupied.any():
        raise ExportError(f"trajectory {index} of room {room.room_id} sees nothing of the room (all its poses miss "
                          "the room's grid); is it assigned to the right room?")
    occupied, fused, camera = scan.occupied, scan.fused, trajectory.intrinsics.subsampled(settings.pixel_stride)
    target_points, target_labels = sample_surface(triangles, labels, finest.voxel_size * settings.sample_spacing, seed)
    arrays = {}
    fields = scan_fields(occupied, len(specs), settings.d_max)
    for level in reversed(range(len(specs))):
        spec, field_ = specs[level], fields[level]
        target_classes = priority_vote(target_points, target_labels, spec)
        arrays[f"ftdf_{level}"] = field_
        arrays[f"surface_{level}"] = surface_channel(field_, settings.d_max)
        arrays[f"tsdf_{level}"] = projective_tsdf(spec, fused, camera, settings.d_max)
        arrays[f"target_class_{level}"] = target_classes
        arrays[f"target_tdf_{level}"] = target_tdf(target_classes > 0, settings.d_max)
    metadata = {
        "format": RECORD_FORMAT, "version": RECORD_VERSION, "id": rid, "house_id": scene.house_id,
        "room_id": room.room_id, "trajectory": index,
        "provenance": {**scene.provenance, "fingerprint": source_fingerprint(scene, room, index)},
        "export": settings.record_settings(), "toolkit_version": __version__,
        "levels": [spec.to_dict() for spec in specs], "d_max": settings.d_max, "poses": len(trajectory),
        "intrinsics": trajectory.intrinsics.to_dict(), "scanner": asdict(settings.scanner),
        "sensor": sensor.to_dict(), "scan_points": int(len(scan.points)),
        "occupied_input_voxels": [int((arrays[f"ftdf_{level}"] == settings.d_max).sum())
                                  for level in range(len(specs))],
        "occupied_target_voxels": [int((arrays[f"target_class_{level}"] > 0).sum()) for level in range(len(specs))],
        "warnings": [w for w in [warning] if w],
    }
    return arrays, metadata, (scan.points, scan.classes)


def write_record(folder: Path, arrays, metadata, scan, room: LabeledMesh) -> Path:
    """Write one record under `folder`/<id>, complete or not at all (built in a .partial
    folder, renamed when everything is on disk). The room's labeled mesh goes with it as
    room.ply: the truth that extracted structures are scored against."""
    from ..formats.ply import write_labeled_mesh, write_point_cloud

    final = folder / metadata["id"]
    partial = folder / f".{metadata['id']}.partial"
    shutil.rmtree(partial, ignore_errors=True)
    partial.mkdir(parents=True)
    write_npz(partial / "grids.npz", arrays)
    write_point_cloud(partial / "scan.ply", *scan)
    write_labeled_mesh(partial / "room.ply", room, comment=f"room {metadata['room_id']} of {metadata['house_id']}")
    sizes = {name: (partial / name).stat().st_size for name in RECORD_FILES if name != "record.json"}
    write_json(partial / "record.json", {**metadata, "file_bytes": sizes})
    os.replace(partial, final)
    return final


def source_fingerprint(scene: SceneSource, room: RoomSource, index: int) -> str:
    """A hash of everything a record is made from: the scene the scanner sees, the room's labeled
    mesh and the trajectory. Triangles are hashed in a sorted order, so the same scene gathered in
    another order (a .blend's objects, a house folder's rooms) has the same fingerprint."""
    digest = hashlib.sha256(f"{scene.house_id}/{room.room_id}/{index}".encode())
    for triangles, labels in ((scene.triangles, scene.labels), (room.mesh.triangles, room.mesh.labels)):
        triangles = np.asarray(triangles, np.float64).reshape(-1, 9)
        order = np.lexsort(triangles.T[::-1])
        digest.update(triangles[order].tobytes())
        digest.update(np.asarray(labels, np.int64)[order].tobytes())
    trajectory = room.trajectories[index]
    digest.update(np.asarray(trajectory.camera_to_world, np.float64).tobytes())
    digest.update(np.asarray(trajectory.timestamps, np.float64).tobytes())
    digest.update(json.dumps(trajectory.intrinsics.to_dict(), sort_keys=True).encode())
    return digest.hexdigest()


def finished_record_problem(folder: Path, settings: ExportSettings) -> str | None:
    """Why the finished record in `folder` cannot be reused for an export with `settings`, or None:
    another toolkit's or another export's record, different options, or files that are missing,
    truncated or unreadable. (Whether it was made from the same scene is `source_fingerprint`'s
    to say, once the scene is loaded.)"""
    try:
        metadata = read_record_json(folder)
    except ExportError as error:
        return str(error).split(": ", 1)[-1]
    written = metadata.get("export")
    if not isinstance(written, dict):
        return "it was exported by an earlier toolkit, which did not keep the export's options"
    wanted = json.loads(json.dumps(settings.record_settings()))
    for key, value in wanted.items():
        if written.get(key) != value:
            return f"it was exported with {key} {written.get(key)!r}, not {value!r}"
    for name, size in (metadata.get("file_bytes") or {}).items():
        if not (folder / name).is_file() or (folder / name).stat().st_size != size:
            return f"its {name} is missing or truncated"
    try:
        with np.load(folder / "grids.npz", allow_pickle=False) as grids:
            members = set(grids.files)
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as error:
        return f"its grids.npz is unreadable ({error})"
    expected = {f"{kind}_{level}" for kind in GRID_KINDS for level in range(len(metadata.get("levels", [])))}
    if not expected <= members:
        return f"its grids.npz lacks {', '.join(sorted(expected - members)[:3])}"
    return None


def scan_top(metadata: dict) -> int | None:
    """The finest layer a record's network inputs take as its room's top: None (the scan's own
    top) where the scan saw the ceiling; where the sensor's height crop stopped it below, the
    layer OPEN_TOP_HEIGHT above the floor (the grid's top at most), as the real-scan front end
    guesses the top of a room whose ceiling it never saw."""
    if (metadata.get("sensor") or {}).get("top") is None:
        return None
    level = metadata["levels"][-1]
    spec = GridSpec(tuple(level["origin"]), level["voxel_size"], tuple(level["shape"]))
    return spec.layer(spec.origin[2] + ROOM_MARGIN * spec.voxel_size + OPEN_TOP_HEIGHT)


def split_houses(house_ids, seed: int = 0, keep: dict | None = None) -> dict:
    """train / val / test by house, never by room: 10% test and 10% val (at least one house each
    from three houses on), the rest train; stable for the same set of houses. Houses named in
    `keep` (house -> split, from an earlier dataset) keep their split and the others are split
    among themselves, so a dataset grown from another never moves a house a model trained on
    into its test split."""
    keep, every = keep or {}, set(house_ids)
    kept = every & keep.keys()
    houses = sorted(every - kept)
    order = np.random.default_rng(seed).permutation(len(houses))
    count = len(houses)
    n_test = max(1, round(0.1 * count)) if count >= 3 else 0
    n_val = max(1, round(0.1 * count)) if count >= 3 else 0
    split = {house: keep[house] for house in sorted(kept)}
    for rank, index in enumerate(order):
        split[houses[index]] = "test" if rank < n_test else "val" if rank < n_test + n_val else "train"
    return split


SPLITS = ("train", "val", "test", "all")  # what a command's --split takes; all is every record
_DATASET_FIX = "give a dataset folder written by `python -m dataset_tools build` or `export`"
_DATASET = {"levels": [{"voxel_size": float}], "d_max": int, "splits": dict,
            "records": [{"id": str, "house_id": str, "room_id": str, "trajectory": int, "path": str, "split": str}]}


def _dataset_document(path: Path, schema: dict) -> dict:
    document = read_json(path, ExportError, DATASET_FORMAT, (DATASET_VERSION,), DATASET_VERSION, _DATASET_FIX,
                         "dataset.json")
    check(document, schema, path, ExportError, fix=_DATASET_FIX)
    wrong = sorted(house for house, split in document["splits"].items() if split not in SPLITS[:3])
    if wrong:
        raise ExportError(f"{path}: house {wrong[0]} has split {document['splits'][wrong[0]]!r}; a split is train, "
                          "val or test")
    return document


def read_dataset_json(folder) -> dict:
    """A dataset folder's dataset.json, checked: format, version, the levels, d_max, the splits
    and every record entry's keys."""
    path = Path(folder) / "dataset.json"
    if not path.is_file():
        raise ExportError(f"{folder}: no dataset.json; {_DATASET_FIX}")
    document = _dataset_document(path, _DATASET)
    if not document["levels"] or document["d_max"] < 1 or min(v["voxel_size"] for v in document["levels"]) <= 0:
        raise ExportError(f"{path}: keys 'levels' and 'd_max' must be positive voxel sizes and a positive truncation; "
                          f"{_DATASET_FIX}")
    for k, record in enumerate(document["records"]):
        if record["split"] not in SPLITS[:3]:
            raise ExportError(f"{path}: key 'records[{k}].split' is {record['split']!r}; a split is train, val or test")
    return document


def split_records(folder, split: str) -> list[dict]:
    """The dataset.json entries of `split` (train, val, test, or all), in the file's order; each
    entry's "path" is relative to the dataset folder."""
    if split not in SPLITS:
        raise ExportError(f"unknown split {split!r}; a split is one of {', '.join(SPLITS)}")
    return [r for r in read_dataset_json(folder)["records"] if split == "all" or r["split"] == split]


_RECORD_FIX = "export the record again (python -m dataset_tools export)"
_RECORD = {"id": str, "house_id": str, "room_id": str, "trajectory": int, "provenance": dict, "toolkit_version": str,
           "levels": [{"origin": list, "voxel_size": float, "shape": [int]}], "d_max": int, "poses": int,
           "scan_points": int, "occupied_input_voxels": [int], "occupied_target_voxels": [int], "warnings": [str]}
GRIDS = ("ftdf", "surface", "tsdf", "target_class", "target_tdf")  # a record's arrays, `name`_`level` each


def read_record_json(folder) -> dict:
    """A record's record.json, checked: format, version, keys, and levels that run coarse to fine,
    each twice the previous in shape over the same origin."""
    path = Path(folder) / "record.json"
    metadata = read_json(path, ExportError, RECORD_FORMAT, (RECORD_VERSION,), RECORD_VERSION, _RECORD_FIX,
                         "record.json")
    check(metadata, _RECORD, path, ExportError, fix=_RECORD_FIX)
    levels = metadata["levels"]
    if not levels or metadata["d_max"] < 1 or {len(levels)} != {len(metadata[key]) for key in (
            "occupied_input_voxels", "occupied_target_voxels")}:
        raise ExportError(f"{path}: keys 'levels', 'd_max' and the occupied voxel counts must hold one entry per level "
                          f"and a positive truncation; {_RECORD_FIX}")
    for level, spec in enumerate(levels):
        origin = numbers(spec["origin"], (3,), path, ExportError, f"levels[{level}].origin", _RECORD_FIX)
        if len(spec["shape"]) != 3 or min(spec["shape"]) < 1 or spec["voxel_size"] <= 0:
            raise ExportError(f"{path}: key 'levels[{level}]' needs a shape of 3 positive counts and a positive voxel "
                              f"size; {_RECORD_FIX}")
        coarser = levels[level - 1]
        if level and (spec["shape"] != [2 * v for v in coarser["shape"]] or not np.allclose(origin, coarser["origin"])
                      or abs(2 * spec["voxel_size"] - coarser["voxel_size"]) > 1e-9):
            raise ExportError(f"{path}: key 'levels[{level}]' is not level {level - 1} halved (twice the shape, half "
                              f"the voxel size, the same origin); levels run coarse to fine; {_RECORD_FIX}")
    return metadata


def record_specs(folder) -> list[GridSpec]:
    """A record's grids, coarse to fine, from its record.json."""
    return [GridSpec(tuple(level["origin"]), level["voxel_size"], tuple(level["shape"]))
            for level in read_record_json(folder)["levels"]]


def read_splits(dataset) -> dict:
    """house -> split of an existing dataset folder (its dataset.json), checked."""
    path = Path(dataset) / "dataset.json"
    if not path.is_file():
        raise ExportError(f"{path}: no such file; --splits-from takes a dataset folder written by export or build")
    return _dataset_document(path, {"splits": dict})["splits"]


def write_dataset_json(out: Path, records: list[dict], settings: ExportSettings,
                       keep_splits: dict | None = None) -> None:
    split = split_houses([r["house_id"] for r in records], keep=keep_splits)
    write_json(out / "dataset.json", {
        "format": DATASET_FORMAT, "version": DATASET_VERSION, "toolkit_version": __version__,
        "classes": [{"id": c.id, "name": c.name, "color": list(c.color), "priority": c.priority,
                     "permanent": c.permanent}
                    for c in CLASSES],
        "levels": [{"voxel_size": v} for v in settings.voxel_sizes], "d_max": settings.d_max,
        "settings": settings.to_dict(),
        "splits": split,
        "records": [{**r, "split": split[r["house_id"]]} for r in sorted(records, key=lambda r: r["id"])],
    })


def read_record(folder, keys=None) -> tuple[dict, dict]:
    """(metadata, arrays) of a record folder; only the arrays named in `keys` when given (the
    archive reads each array on demand, so one grid costs one grid's read, not all of them).
    Every grid read is checked: its level's shape, numbers, finite, class ids of the class table."""
    folder = Path(folder)
    metadata = read_record_json(folder)
    path = folder / "grids.npz"
    arrays = npz_arrays(path, ExportError, keys, _RECORD_FIX, "record's grids.npz")
    shapes = [tuple(level["shape"]) for level in metadata["levels"]]
    wanted = [f"{name}_{level}" for level in range(len(shapes)) for name in GRIDS] if keys is None else keys
    missing = [key for key in wanted if key not in arrays]
    if missing:
        raise ExportError(f"{path}: no array '{missing[0]}'; {_RECORD_FIX}")
    for key in wanted:
        name, _, level = key.rpartition("_")
        array = arrays[key]
        if name not in GRIDS or not level.isdigit() or int(level) >= len(shapes):
            continue
        if array.shape != shapes[int(level)] or array.dtype.kind not in ("iu" if name == "target_class" else "iuf"):
            raise ExportError(f"{path}: array '{key}' is {array.shape} {array.dtype}, not level {level}'s "
                              f"{shapes[int(level)]} grid of numbers; {_RECORD_FIX}")
        finite(array, path, ExportError, f"array '{key}'", _RECORD_FIX, rows=False)
        if name == "target_class" and array.size and not 0 <= array.min() <= array.max() < NUM_CLASSES:
            raise ExportError(f"{path}: array '{key}' holds class {array.max() if array.min() >= 0 else array.min()}, "
                              f"not a class id 0 to {NUM_CLASSES - 1} of dataset_tools.classes; {_RECORD_FIX}")
    return metadata, arrays
