"""The generator's guarantees: every face labeled, layouts consistent with meshes, determinism,
every promised feature present across 50 houses."""

import json
import subprocess
import sys

import numpy as np
import pytest
import trimesh

from dataset_tools import classes
from dataset_tools.formats.ply import PlyError, read_labeled_mesh, write_labeled_mesh
from dataset_tools.geometry import point_in_polygon, polygon_area, triangle_normals_and_areas
from dataset_tools.houses.files import read_house_json, read_room, write_house
from dataset_tools.houses.generator import generate_house, house_seed

HOUSES = [generate_house(house_seed(0, i)) for i in range(12)]


@pytest.mark.parametrize("house", HOUSES, ids=lambda h: f"seed{h.seed}")
def test_every_face_carries_a_class_of_the_table(house):
    for room in house.rooms:
        mesh = room.mesh
        assert len(mesh.faces) > 50
        assert np.isin(mesh.labels, [c.id for c in classes.CLASSES if c.id]).all()
        _, areas = triangle_normals_and_areas(mesh.triangles)
        assert (areas > 1e-8).all(), "no degenerate triangles"


@pytest.mark.parametrize("house", HOUSES, ids=lambda h: f"seed{h.seed}")
def test_layout_is_consistent_with_the_mesh(house):
    for room in house.rooms:
        mesh, layout = room.mesh, room.layout
        permanent = np.isin(mesh.labels, classes.PERMANENT_IDS)
        triangles, labels = mesh.triangles[permanent], mesh.labels[permanent]
        normals, areas = triangle_normals_and_areas(triangles)
        planes = layout["planes"]
        plane_normals = np.array([p["normal"] for p in planes])
        plane_offsets = np.array([p["offset"] for p in planes])
        plane_labels = np.array([p["label"] for p in planes])
        # every permanent face lies on a layout plane of its class, facing the same way
        distance = np.abs(np.einsum("fk,pk->fp", triangles.mean(axis=1), plane_normals) - plane_offsets)
        match = (distance < 1e-3) & (normals @ plane_normals.T > 0.999) & (labels[:, None] == plane_labels)
        assert match.any(axis=1).all()
        assert abs(sum(p["area"] for p in planes) - areas.sum()) < 1e-3 * areas.sum()
        # the footprint encloses exactly the floor, steps included
        floor = mesh.labels == classes.FLOOR
        floor_normals, floor_areas = triangle_normals_and_areas(mesh.triangles[floor])
        horizontal_floor = floor_areas[np.abs(floor_normals[:, 2]) > 0.99].sum()
        assert polygon_area(layout["footprint"]) == pytest.approx(horizontal_floor, rel=1e-4)
        assert layout["floor_levels"][0] == pytest.approx(layout["floor_z"], abs=1e-6)
        # trajectories stay in the room, at a person's height
        for trajectory in room.trajectories:
            positions = trajectory.positions
            assert point_in_polygon(positions[:, :2], np.array(layout["footprint"])).all()
            assert (positions[:, 2] > layout["floor_z"]).all() and (positions[:, 2] < layout["ceiling_range"][1]).all()


def test_rooms_at_a_persons_height_in_full_rooms():
    heights = np.concatenate([t.positions[:, 2] - r.layout["floor_z"] for h in HOUSES for r in h.rooms
                              if not r.features["slanted_ceiling"] and not r.features["floor_step"]
                              for t in r.trajectories])
    assert heights.min() >= 1.19 and heights.max() <= 1.81


def test_same_seed_same_house_and_house_seeds_do_not_depend_on_the_count():
    a, b = generate_house(1234), generate_house(1234)
    for room_a, room_b in zip(a.rooms, b.rooms):
        assert np.array_equal(room_a.mesh.vertices, room_b.mesh.vertices)
        assert np.array_equal(room_a.mesh.labels, room_b.mesh.labels)
        assert np.array_equal(room_a.trajectories[0].camera_to_world, room_b.trajectories[0].camera_to_world)
    assert house_seed(5, 3) == house_seed(5, 3) != house_seed(5, 4) != house_seed(6, 3)
    assert generate_house(1).rooms[0].mesh.vertices.shape != generate_house(2).rooms[0].mesh.vertices.shape or \
        not np.array_equal(generate_house(1).rooms[0].mesh.vertices, generate_house(2).rooms[0].mesh.vertices)


def test_written_house_reads_back_and_opens_in_trimesh(tmp_path):
    house = HOUSES[0]
    write_house(house, tmp_path / "house", pictures=True)
    data = read_house_json(tmp_path / "house")
    assert (tmp_path / "house" / "storey_0.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    for room, entry in zip(house.rooms, data["rooms"]):
        mesh, parts, trajectories = read_room(tmp_path / "house", entry)
        assert np.allclose(mesh.triangles, room.mesh.triangles, atol=1e-5)  # float32 on disk
        assert np.array_equal(mesh.labels, room.mesh.labels)
        assert list(parts) == list(room.parts)
        assert np.allclose(trajectories[0].camera_to_world, room.trajectories[0].camera_to_world, atol=1e-5)
        loaded = trimesh.load(tmp_path / "house" / entry["mesh"], process=False)
        faces = loaded.metadata["_ply_raw"]["face"]["data"]
        assert np.array_equal(faces["semantic_class"], room.mesh.labels)
        assert np.allclose(loaded.triangles, room.mesh.triangles, atol=1e-5)


def test_truncated_or_foreign_ply_is_refused(tmp_path):
    path = tmp_path / "room.ply"
    write_labeled_mesh(path, HOUSES[0].rooms[0].mesh)
    path.write_bytes(path.read_bytes()[:-10])
    with pytest.raises(PlyError, match="truncated"):
        read_labeled_mesh(path)
    trimesh.creation.box().export(tmp_path / "box.ply")
    with pytest.raises(PlyError, match="not a labeled mesh"):
        read_labeled_mesh(tmp_path / "box.ply")


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "dataset_tools", *map(str, args)], capture_output=True, text=True)


@pytest.mark.slow
def test_generate_50_houses_shows_every_feature(tmp_path):
    """With varied clutter, which adds its pieces to the box furniture, every feature appears."""
    out = tmp_path / "houses"
    result = run_cli("generate", "--houses", 50, "--seed", 0, "--out", out, "--no-pictures", "--poses", 30, "--jobs", 2,
                     "--clutter", "varied")
    assert result.returncode == 0, result.stderr
    stats_file = tmp_path / "stats.json"
    result = run_cli("stats", out, "--json", stats_file)
    assert result.returncode == 0, result.stderr
    assert "L-shaped footprint" in result.stdout
    stats = json.loads(stats_file.read_text())
    assert stats["houses"] == 50
    for label, counts in stats["features"].items():
        assert counts["rooms"] > 0, f"{label} never generated"
    assert 2.0 <= stats["room_size_m"][0] and stats["room_size_m"][1] <= 10.0
    assert stats["room_size_m"][1] > 8.0 and stats["room_size_m"][0] < 2.6
    assert 2.2 <= stats["ceiling_height_m"][0] < 2.4 and 3.3 < stats["ceiling_height_m"][1] <= 3.5
    assert stats["storeys"]["1"] > 0 and stats["storeys"]["2"] + stats["storeys"]["3"] > 0
    assert stats["wall_thickness_m"][0] >= 0.1 and stats["wall_thickness_m"][1] <= 0.3


def test_generate_is_deterministic_on_disk_and_never_overwrites(tmp_path):
    for name in ("a", "b"):
        assert run_cli("generate", "--houses", 2, "--seed", 9, "--out", tmp_path / name,
                       "--no-pictures").returncode == 0
    files_a = sorted(p.relative_to(tmp_path / "a") for p in (tmp_path / "a").rglob("*") if p.is_file())
    files_b = sorted(p.relative_to(tmp_path / "b") for p in (tmp_path / "b").rglob("*") if p.is_file())
    assert files_a == files_b and len(files_a) > 10
    for relative in files_a:
        assert (tmp_path / "a" / relative).read_bytes() == (tmp_path / "b" / relative).read_bytes()
    again = run_cli("generate", "--houses", 1, "--out", tmp_path / "a")
    assert again.returncode == 2 and "--force" in again.stderr
    assert (tmp_path / "a" / "house_0001" / "house.json").exists()


def test_inspect_summarises_every_file_it_writes(tmp_path):
    assert run_cli("generate", "--houses", 1, "--seed", 2, "--out", tmp_path).returncode == 0
    house = tmp_path / "house_0000"
    room = read_house_json(house)["rooms"][0]
    for target, expected in [(house, "house seed"), (house / "house.json", "house seed"),
                             (house / room["mesh"], "labeled mesh"),
                             (house / room["trajectories"][0]["path"], "300 poses"), (tmp_path, "1 houses"),
                             (house / "storey_0.png", "800 x 800 pixels")]:
        result = run_cli("inspect", target)
        assert result.returncode == 0 and expected in result.stdout, (target, result.stdout, result.stderr)
    result = run_cli("inspect", tmp_path / "nothing.ply")
    assert result.returncode == 2 and "nothing.ply" in result.stderr
