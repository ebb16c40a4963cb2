"""One-click dataset export in Blender gives the same records as the command line, run in Blender's
own Python with the extension's wheels (no Toolkit Python set)."""

import json
import subprocess
from pathlib import Path

import bpy
import numpy as np
import pytest
from conftest import TOOLKIT_PYTHON
from scene_helpers import fingerprint

from dataset_tools.houses.files import write_house
from dataset_tools.houses.generator import generate_house

ROOT = Path(__file__).resolve().parents[2]
OPTIONS = ["--voxel-sizes", "0.4", "0.2", "0.1", "--pixel-stride", "4"]


def read(folder: Path):
    data = json.loads((folder / "dataset.json").read_text())
    records = {}
    for record in data["records"]:
        metadata = json.loads((folder / record["path"] / "record.json").read_text())
        with np.load(folder / record["path"] / "grids.npz", allow_pickle=False) as grids:
            arrays = {key: grids[key] for key in grids.files}
        metadata.pop("provenance")
        records[record["id"]] = (metadata, arrays)
    return data, records


def test_blender_and_command_line_write_identical_records(empty_file, tmp_path):
    """With two sensor profiles, so that the records draw both, as the command line's do."""
    houses = tmp_path / "houses"
    write_house(generate_house(7, poses=8), houses / "house_0000", pictures=False)
    bpy.ops.pstruct.import_house(filepath=str(houses / "house_0000" / "house.json"))
    before = fingerprint()
    assert bpy.ops.pstruct.export_dataset(directory=str(tmp_path / "from_blender"), voxel_sizes=(0.4, 0.2, 0.1),
                                          pixel_stride=4, sensors={"camera", "mobile"}) == {'FINISHED'}
    assert fingerprint() == before  # the scene is left as it was
    result = subprocess.run([str(TOOLKIT_PYTHON), "-m", "dataset_tools", "export", str(houses), "--out",
                             str(tmp_path / "from_cli"), *OPTIONS, "--sensor", "camera", "mobile"],
                            cwd=ROOT, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    data_b, blender = read(tmp_path / "from_blender")
    data_c, cli = read(tmp_path / "from_cli")
    assert sorted(blender) == sorted(cli) and len(cli) == len(generate_house(7).rooms)
    assert data_b["splits"] == data_c["splits"]
    assert {metadata["sensor"]["kind"] for metadata, _ in cli.values()} == {"camera", "mobile"}
    for record_id in cli:
        assert blender[record_id][0] == cli[record_id][0]
        for key, array in cli[record_id][1].items():
            assert np.array_equal(blender[record_id][1][key], array), (record_id, key)


def test_export_checks_labels_and_trajectories_first(empty_file, tmp_path, capfd):
    bpy.ops.pstruct.generate_house(seed=6, trajectories=0)
    with pytest.raises(RuntimeError, match="No room collection has a trajectory"):
        bpy.ops.pstruct.export_dataset(directory=str(tmp_path / "ds"))
    assert "4 rooms have no trajectory" in capfd.readouterr().out
    assert not (tmp_path / "ds").exists()


def test_scan_ply_opens_in_blenders_importer(empty_file, tmp_path):
    bpy.ops.pstruct.generate_house(seed=6, poses=5)
    assert bpy.ops.pstruct.export_dataset(directory=str(tmp_path / "ds"), voxel_sizes=(0.4, 0.2, 0.1),
                                          pixel_stride=4) == {'FINISHED'}
    scan = next((tmp_path / "ds" / "records").glob("*/scan.ply"))
    bpy.ops.wm.ply_import(filepath=str(scan))
    (cloud,) = bpy.context.selected_objects
    assert len(cloud.data.vertices) > 100 and "semantic_class" in cloud.data.attributes


def test_command_line_exports_a_blend_like_the_add_on(empty_file, tmp_path):
    bpy.ops.pstruct.generate_house(seed=8, poses=6)
    blend = tmp_path / "house.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend))
    assert bpy.ops.pstruct.export_dataset(directory=str(tmp_path / "from_blender"), voxel_sizes=(0.4, 0.2, 0.1),
                                          pixel_stride=4) == {'FINISHED'}
    result = subprocess.run([str(TOOLKIT_PYTHON), "-m", "dataset_tools", "export", str(blend), "--out",
                             str(tmp_path / "from_cli"), *OPTIONS],
                            cwd=ROOT, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    _, blender = read(tmp_path / "from_blender")
    _, cli = read(tmp_path / "from_cli")
    assert sorted(blender) == sorted(cli) and cli
    for record_id in cli:
        assert blender[record_id][0] == cli[record_id][0]
        assert all(np.array_equal(blender[record_id][1][key], array) for key, array in cli[record_id][1].items())
