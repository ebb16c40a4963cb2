"""Every reader against bad bytes: random bytes, every truncation of a small valid file of our own
writers, JSON values of another type or missing, NaN and infinite numbers in JSON, PLY bodies and
npz arrays. Each input is read as written or refused with InputError, on one line naming the file;
any other exception is a bug. Then the survey's cases, each message naming the place."""

import io
import json
import math
import struct
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest
import torch
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from reader_files import ALL, JSON, SCANS, Kind, record, same, trajectory, valid_files
from scan_files import lzf_compress

from dataset_tools.dataset.records import ExportSettings, read_record, split_records, write_dataset_json
from dataset_tools.errors import InputError
from dataset_tools.formats.bundles import read_bundle_header
from dataset_tools.formats.floor_plans import read_floor_plan
from dataset_tools.formats.scans import Scan, lzf, read_scan_file
from dataset_tools.formats.structures import read_planes_json
from dataset_tools.formats.trajectories import read_trajectory, write_trajectory
from dataset_tools.scanning.camera import Intrinsics, IntrinsicsError
from ml import checkpoints
from ml.completion.data import load_sample
from ml.voxelcnn.network import VoxelCNN, VoxelCNNConfig

# derandomized: the same examples on every run, so CI is deterministic; no example database on disk
FUZZ = {"deadline": None, "derandomize": True, "database": None, "suppress_health_check": [HealthCheck.too_slow]}


@pytest.fixture(scope="module")
def kinds(tmp_path_factory) -> dict:
    return valid_files(tmp_path_factory.mktemp("readers"))


@contextmanager
def changed(kind: Kind):
    """Yields a function that writes the kind's file; the valid file is back afterwards."""
    original = kind.file.read_bytes()
    try:
        yield kind.file.write_bytes
    finally:
        kind.file.write_bytes(original)


def outcome(kind: Kind):
    """What reading gives: its result, or None where it was refused as it must be: InputError,
    one line, naming the file (or its folder) and never suggesting an unsafe load."""
    try:
        return kind.read()
    except InputError as error:
        message = str(error)
        assert "\n" not in message and "weights_only=False" not in message, message
        assert kind.file.name in message or kind.file.parent.name in message, message
        return None


def test_every_valid_file_reads_as_written(kinds):
    assert set(kinds) == set(ALL)
    for kind in kinds.values():
        assert same(outcome(kind), kind.truth)


@pytest.mark.parametrize("name", ALL)
def test_every_truncation_is_refused_or_read(kinds, name):
    """Every length from empty to whole: refused, or read (a text file cut at a line's end is a
    shorter valid file); whole, exactly as written."""
    kind = kinds[name]
    original = kind.file.read_bytes()
    with changed(kind) as write:
        for cut in range(len(original) + 1):
            write(original[:cut])
            result = outcome(kind)
            assert cut < len(original) or same(result, kind.truth)


@pytest.mark.parametrize("name", ALL)
@settings(max_examples=50, **FUZZ)
@given(noise=st.binary(max_size=300), keep=st.sampled_from([0, 0.25, 0.9]))
def test_random_bytes_are_refused_or_read(kinds, name, noise, keep):
    """Random bytes alone, and after the first quarter or nine tenths of a valid file (past its
    magic numbers and headers, into the body)."""
    kind = kinds[name]
    original = kind.file.read_bytes()
    with changed(kind) as write:
        write(original[:int(keep * len(original))] + noise)
        outcome(kind)


def key_paths(document, prefix=()) -> list[tuple]:
    """Every key path into a parsed JSON document, to objects and lists as well as to numbers."""
    items = (document.items() if isinstance(document, dict)
             else enumerate(document) if isinstance(document, list) else ())
    return [path for key, value in items for path in [(*prefix, key), *key_paths(value, (*prefix, key))]]


DELETE = object()
NON_FINITE = st.sampled_from([math.nan, math.inf, -math.inf])
OTHER_VALUES = st.one_of(st.just(DELETE), st.none(), st.booleans(), st.integers(-2, 2**40), st.floats(-1e9, 1e9),
                         NON_FINITE, st.text("ab1.", max_size=4), st.just([]), st.just({}),
                         st.lists(st.integers(-1, 3), max_size=3), st.dictionaries(st.text("ab", max_size=2),
                                                                                   st.integers(), max_size=2))


@pytest.mark.parametrize("name", JSON)
@settings(max_examples=150, **FUZZ)
@given(data=st.data())
def test_json_values_of_another_type_or_missing_are_refused_or_read(kinds, name, data):
    """A value at any key replaced by another JSON type, a number (NaN and infinities among
    them: refused always), or deleted."""
    kind = kinds[name]
    document = read_bundle_header(kind.file) if name == "scene bundle" else json.loads(kind.file.read_text())
    path = data.draw(st.sampled_from(key_paths(document)))
    value = data.draw(OTHER_VALUES)
    changed_document = json.loads(json.dumps(document))
    parent = changed_document
    for key in path[:-1]:
        parent = parent[key]
    if value is DELETE:
        del parent[path[-1]]
    else:
        parent[path[-1]] = value
    with changed(kind) as write:
        write(kind.dump(changed_document))
        result = outcome(kind)
    if isinstance(value, float) and not math.isfinite(value):
        assert result is None, f"{path} = {value} was accepted"


def ply_body(data: bytes, vertex_size: int, data_draw, value) -> bytes:
    count = int(data.split(b"element vertex ")[1].split()[0])
    at = data.index(b"end_header\n") + 11 + data_draw(st.integers(0, count - 1)) * vertex_size
    at += 4 * data_draw(st.integers(0, 2))
    return data[:at] + struct.pack("<f", value) + data[at + 4:]


def text_number(data: bytes, data_draw, value, after: bytes = b"", columns: int = 99) -> bytes:
    """A number of a text file (after `after`, in the first `columns` of a line) made `value`."""
    head, body = (data.split(after, 1) if after else (b"", data))
    lines = body.decode().split("\n")
    spots = [(n, k) for n, line in enumerate(lines) if not line.startswith("#")
             for k, word in enumerate(line.split()[:columns])
             if word.lstrip("-").replace(".", "").replace("e", "").isdigit()]
    n, k = data_draw(st.sampled_from(spots))
    words = lines[n].split()
    words[k] = str(value)
    lines[n] = " ".join(words)
    return head + after + "\n".join(lines).encode()


def npz_array(data: bytes, data_draw, value, save=np.savez_compressed) -> bytes:
    with np.load(io.BytesIO(data)) as archive:
        arrays = {key: archive[key] for key in archive.files}
    key = data_draw(st.sampled_from(sorted(k for k, a in arrays.items() if a.dtype.kind == "f")))
    array = arrays[key].copy()
    array.reshape(-1)[data_draw(st.integers(0, array.size - 1))] = value
    out = io.BytesIO()
    save(out, **{**arrays, key: array})
    return out.getvalue()


def checkpoint_weight(data: bytes, data_draw, value) -> bytes:
    state = torch.load(io.BytesIO(data), weights_only=True)
    name = data_draw(st.sampled_from(sorted(k for k, t in state["model"].items() if t.is_floating_point())))
    state["model"][name].view(-1)[data_draw(st.integers(0, state["model"][name].numel() - 1))] = value
    out = io.BytesIO()
    torch.save(state, out)
    return out.getvalue()


NON_FINITE_IN = {
    "labeled mesh": lambda data, draw, value: ply_body(data, 16, draw, value),
    "house room mesh": lambda data, draw, value: ply_body(data, 16, draw, value),
    "polygon mesh": lambda data, draw, value: ply_body(data, 12, draw, value),
    "point cloud": lambda data, draw, value: ply_body(data, 13, draw, value),
    "tum": text_number,
    "house trajectory": text_number, "colmap images.txt": text_number, "colmap cameras.txt": text_number,
    "prediction": npz_array, "grids.npz": npz_array,
    "scene bundle": lambda data, draw, value: npz_array(data, draw, value, np.savez), "checkpoint": checkpoint_weight,
}


@pytest.mark.parametrize("name", sorted(NON_FINITE_IN))
@settings(max_examples=30, **FUZZ)
@given(data=st.data(), value=NON_FINITE)
def test_nan_and_infinite_numbers_in_bodies_and_arrays_are_refused(kinds, name, data, value):
    """NaN or an infinity at a coordinate of a PLY body, a number of a text file, an element of
    a float array of an npz, a weight of a checkpoint: always refused."""
    kind = kinds[name]
    with changed(kind) as write:
        write(NON_FINITE_IN[name](kind.file.read_bytes(), data.draw, value))
        assert outcome(kind) is None


def text_point(data: bytes, k: int, j: int, value, after: bytes = b"", skip: int = 0, sep: str = " ") -> bytes:
    """Coordinate j of point k of a text scan (its line k after `after` and `skip` lines) made `value`."""
    head, body = data.split(after, 1) if after else (b"", data)
    lines = body.decode().split("\n")
    words = lines[skip + k].split(sep)
    words[j] = str(value)
    lines[skip + k] = sep.join(words)
    return head + after + "\n".join(lines).encode()


def binary_point(data: bytes, k: int, j: int, value, after: bytes, size: int, fmt: str) -> bytes:
    at = data.index(after) + len(after) + k * size + j * struct.calcsize(fmt)
    return data[:at] + struct.pack(fmt, value) + data[at + struct.calcsize(fmt):]


def compressed_point(data: bytes, k: int, j: int, value) -> bytes:
    """The same in a PCD's binary_compressed data: decompressed, changed, compressed again."""
    at = data.index(b"DATA binary_compressed\n") + 23
    count, (packed, size) = int(data.split(b"POINTS ")[1].split()[0]), struct.unpack_from("<II", data, at)
    raw = lzf.decompress(Path("binary_compressed.pcd"), data[at + 8:at + 8 + packed], size)
    raw[(j * count + k) * 4:(j * count + k + 1) * 4] = struct.pack("<f", value)
    compressed = lzf_compress(bytes(raw))
    return data[:at] + struct.pack("<II", len(compressed), len(raw)) + compressed


NAN_POINT_IN = {
    "ascii point cloud": lambda data, k, j, value: text_point(data, k, j, value, b"end_header\n"),
    "xyz": lambda data, k, j, value: text_point(data, k, j, value, skip=1),
    "csv": lambda data, k, j, value: text_point(data, k, j, value, skip=1, sep=","),
    "pts": lambda data, k, j, value: text_point(data, k, j, value, skip=1),
    "pcd ascii": lambda data, k, j, value: text_point(data, k, j, value, b"DATA ascii\n"),
    "ply scan": lambda data, k, j, value: binary_point(data, k, j, value, b"end_header\n", 40, ">d"),
    "pcd binary": lambda data, k, j, value: binary_point(data, k, j, value, b"DATA binary\n", 20, "<f"),
    "pcd binary_compressed": compressed_point,
}


@pytest.mark.parametrize("name", sorted(NAN_POINT_IN))
@settings(max_examples=20, **FUZZ)
@given(data=st.data(), value=NON_FINITE)
def test_a_nan_or_infinite_coordinate_of_a_scan_drops_its_point_with_its_colour_and_class(kinds, name, data, value):
    """Scans (organized PCD and E57 clouds above all) mark the cells without a return so: the
    point is left out, the others read as written."""
    kind, truth = kinds[name], kinds[name].truth
    k, j = data.draw(st.integers(0, len(truth.points) - 1)), data.draw(st.integers(0, 2))
    with changed(kind) as write:
        write(NAN_POINT_IN[name](kind.file.read_bytes(), k, j, value))
        result = outcome(kind)
    keep = np.arange(len(truth.points)) != k
    assert same(result, Scan(truth.points[keep], *(None if values is None else values[keep]
                                                   for values in (truth.colors, truth.classes)), truth.path))
    assert set(NAN_POINT_IN) | {"las", "laz", "e57"} == set(SCANS)  # LAS holds integers; E57 has invalid states


@pytest.mark.parametrize("name", SCANS)
@settings(max_examples=40, **FUZZ)
@given(data=st.data())
def test_scans_with_bytes_changed_in_place_are_refused_or_read(kinds, name, data):
    """Corruption that keeps the length (a flipped bit on a disk, a bad copy): headers, LZF
    streams, LAZ chunks and E57 pages with wrong bytes at their places."""
    kind = kinds[name]
    changed_bytes = bytearray(kind.file.read_bytes())
    for _ in range(data.draw(st.integers(1, 4))):
        changed_bytes[data.draw(st.integers(0, len(changed_bytes) - 1))] = data.draw(st.integers(0, 255))
    with changed(kind) as write:
        write(bytes(changed_bytes))
        outcome(kind)


POSE = "0 0 1.5 0 0 0 1"  # tx ty tz qx qy qz qw of a TUM line


def test_the_surveys_text_files_name_the_line(tmp_path):
    (tmp_path / "scan.xyz").write_text("0.5 1.0\n2.0 3.0\n")  # two columns: no z
    with pytest.raises(InputError, match=r"scan.xyz:1: '0.5 1.0' does not start with three numbers; an XYZ file"):
        read_scan_file(tmp_path / "scan.xyz")
    (tmp_path / "walk.txt").write_text(f"# t pose\n1.0 {POSE}\n2.0 {POSE}\n1.5 {POSE}\n")
    with pytest.raises(InputError, match=r"walk.txt:4: timestamp 1.5 is not after line 3's 2.0; poses must run "
                                         r"forward in time \(sort the lines by timestamp\)"):
        read_trajectory(tmp_path / "walk.txt")
    (tmp_path / "walk.txt").write_text(f"1.0 {POSE}\n1.0 {POSE}\n")
    with pytest.raises(InputError, match=r"walk.txt:2: timestamp 1.0 is not after line 1's 1.0"):
        read_trajectory(tmp_path / "walk.txt")
    (tmp_path / "cut.ply").write_bytes(b"ply\nformat binary_little_endian 1.0\nelement vertex 2\nproperty float x\n"
                                       b"property float y\nproperty float z\nend_header\n" + bytes(20))
    with pytest.raises(InputError, match=r"cut.ply: 20 bytes of data where the header's 2 vertices need 24; the file "
                                         "is truncated"):
        read_scan_file(tmp_path / "cut.ply")


def test_trajectories_out_of_time_order_or_with_impossible_cameras_are_refused(tmp_path):
    write_trajectory(trajectory(3), tmp_path / "transforms.json", "nerf")
    document = json.loads((tmp_path / "transforms.json").read_text())
    document["frames"][2]["timestamp"] = 999.0
    (tmp_path / "transforms.json").write_text(json.dumps(document))
    with pytest.raises(InputError, match=r"transforms.json: frames\[2\]: timestamp 999.0 is not after frames\[1\]'s"):
        read_trajectory(tmp_path / "transforms.json")
    document["fl_x"], document["frames"] = -500.0, document["frames"][:2]
    (tmp_path / "transforms.json").write_text(json.dumps(document))
    with pytest.raises(InputError, match=r"transforms.json: focal length fx -500.0 is not positive"):
        read_trajectory(tmp_path / "transforms.json")
    write_trajectory(trajectory(3), tmp_path / "colmap", "colmap")
    images = (tmp_path / "colmap" / "images.txt").read_text().split("\n")
    (tmp_path / "colmap" / "images.txt").write_text("\n".join(images[:2] + images[6:8] + images[2:6]))
    walk = read_trajectory(tmp_path / "colmap")  # images.txt in another order: the poses in time order
    assert np.allclose(walk.timestamps, trajectory(3).timestamps)
    assert np.allclose(walk.camera_to_world, trajectory(3).camera_to_world, atol=1e-6)
    (tmp_path / "colmap" / "images.txt").write_text("\n".join(images[:4] + images[2:4]))
    with pytest.raises(InputError, match=r"images.txt:\d: image 1000.000000.png has the timestamp 1000.0 of line"):
        read_trajectory(tmp_path / "colmap")
    (tmp_path / "colmap" / "cameras.txt").write_text("1 PINHOLE 64 48 -55.4 55.4 31.5 23.5\n")
    with pytest.raises(InputError, match=r"cameras.txt:1: focal length fx -55.4 is not positive"):
        read_trajectory(tmp_path / "colmap")
    with pytest.raises(IntrinsicsError, match="width 0 is not a positive number of pixels"):
        Intrinsics(0, 48)


def test_the_surveys_json_files_name_the_key(tmp_path):
    dataset = tmp_path / "dataset"
    write_dataset_json(dataset, [record(dataset)], ExportSettings(voxel_sizes=(0.4, 0.2)))
    document = json.loads((dataset / "dataset.json").read_text())
    for change, message in (({"format": "someone/else"}, r"dataset.json: not a dataset.json \(format 'someone/else', "
                                                         r"expected 'permanent-structures/dataset'\)"),
                            ({"version": 7}, r"dataset.json: dataset.json of version 7; this toolkit reads version 1 "
                                             "of permanent-structures/dataset"),
                            ({"d_max": None}, r"dataset.json: key 'd_max' is null, not an integer"),
                            ({"records": [{"id": "x"}]}, r"dataset.json: key 'records\[0\].house_id' is missing")):
        (dataset / "dataset.json").write_text(json.dumps({**document, **change}))
        with pytest.raises(InputError, match=message):
            split_records(dataset, "all")
    (tmp_path / "planes.json").write_text('{"format": "permanent-structures/planes", "version": 1, "x": [1, NaN]}')
    with pytest.raises(InputError, match=r"planes.json: key 'x\[1\]' is NaN or infinite"):
        read_planes_json(tmp_path / "planes.json")
    (tmp_path / "plan.json").write_text(json.dumps({"format": "permanent-structures/floor-plan", "version": 2}))
    with pytest.raises(InputError, match="plan.json: floor plan .* of version 2; this toolkit reads version 1"):
        read_floor_plan(tmp_path / "plan.json")


def test_the_surveys_records_and_checkpoints_name_the_array(tmp_path):
    folder = tmp_path / record(tmp_path)["path"]
    grids = folder / "grids.npz"
    with np.load(grids) as data:
        arrays = {key: data[key] for key in data.files}
    target = arrays["target_tdf_1"].copy()
    target[1, 2, 3] = np.nan
    np.savez_compressed(grids, **{**arrays, "target_tdf_1": target})
    with pytest.raises(InputError, match=r"grids.npz: array 'target_tdf_1' holds a NaN or infinite value at index "
                                         r"\(1, 2, 3\)"):
        load_sample(folder)
    np.savez_compressed(grids, **{**arrays, "target_class_0": arrays["target_class_0"] + 9})
    with pytest.raises(InputError, match=r"array 'target_class_0' holds class 15, not a class id 0 to 8"):
        read_record(folder)
    grids.write_bytes(grids.read_bytes()[:300])
    with pytest.raises(InputError, match=r"grids.npz: not a readable record's grids.npz, or a truncated one"):
        read_record(folder)
    checkpoint = tmp_path / "model.pt"
    checkpoints.save(checkpoint, VoxelCNN(VoxelCNNConfig(channels=(2, 2, 2, 2))))
    for data in (np.random.default_rng(0).bytes(4096), b"", checkpoint.read_bytes()[:2000]):
        checkpoint.write_bytes(data)
        with pytest.raises(InputError, match=r"model.pt: not a checkpoint, or a truncated one \(torch.save writes a "
                                             r"zip archive and this is none\)"):
            checkpoints.load(checkpoint)
