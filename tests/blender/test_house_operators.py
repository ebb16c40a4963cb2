"""Generated houses and trajectories in headless Blender: build, scrub, edit, save, export."""

import bpy
import numpy as np
import pytest
from scene_helpers import fingerprint, labels_of

from dataset_tools.classes import OBJECT
from dataset_tools.formats.trajectories import read_trajectory, write_trajectory
from dataset_tools.houses.files import read_house_json, read_room, write_house
from dataset_tools.houses.generator import generate_house, house_seed
from dataset_tools.scanning.camera import opencv_to_opengl


def room_collections():
    return [c for c in bpy.data.collections if c.get("pstruct_room")]


def cameras():
    return [o for o in bpy.data.objects if o.type == 'CAMERA']


def test_generate_house_builds_labeled_rooms_with_trajectories(empty_file):
    assert bpy.ops.pstruct.generate_house(seed=6, poses=40) == {'FINISHED'}
    house = generate_house(6, poses=40)
    rooms = room_collections()
    assert len(rooms) == len(house.rooms)
    for collection, room in zip(sorted(rooms, key=lambda c: c.name), sorted(house.rooms, key=lambda r: r.room_id)):
        meshes = [o for o in collection.objects if o.type == 'MESH']
        assert len(meshes) == len(room.parts)
        assert all((labels_of(o) > 0).all() for o in meshes)
        assert sum(len(o.data.polygons) for o in meshes) == len(room.mesh.faces)
        (camera,) = [o for o in collection.objects if o.type == 'CAMERA']
        expected = opencv_to_opengl(room.trajectories[0].camera_to_world)
        for frame in (1, 17, 40):  # scrubbing the timeline shows each pose
            bpy.context.scene.frame_set(frame)
            assert np.allclose(np.array(camera.matrix_world), expected[frame - 1], atol=1e-4)
        assert camera.motion_path is not None
    assert bpy.context.scene.frame_end >= 40


def test_generate_house_with_varied_clutter_matches_the_toolkits(empty_file):
    assert bpy.ops.pstruct.generate_house(seed=3, poses=5, clutter='VARIED') == {'FINISHED'}
    house = generate_house(3, poses=5, clutter="varied")
    names = {name for room in house.rooms for name in room.parts}
    assert {"Curtain 1", "Picture 1"} <= names
    meshes = [o for c in room_collections() for o in c.objects if o.type == 'MESH']
    assert len(meshes) == sum(len(room.parts) for room in house.rooms)
    assert sum(len(o.data.polygons) for o in meshes) == sum(len(room.mesh.faces) for room in house.rooms)
    curtains = [o for o in meshes if o.name.split(" ", 1)[1].startswith("Curtain")]  # named "<room> Curtain 1"
    assert curtains and all((labels_of(o) == OBJECT).all() for o in curtains)


@pytest.mark.parametrize("fmt, name", [("tum", "walk.txt"), ("nerf", "transforms.json"), ("colmap", "images.txt")])
def test_import_each_format_into_the_room_holding_its_poses(empty_file, tmp_path, fmt, name):
    bpy.ops.pstruct.generate_house(seed=6, trajectories=0)
    room = generate_house(6).rooms[1]
    target = tmp_path / name if fmt != "colmap" else tmp_path
    write_trajectory(room.trajectories[0], target, fmt)
    assert bpy.ops.pstruct.import_trajectory(filepath=str(tmp_path / name)) == {'FINISHED'}
    (camera,) = cameras()
    assert camera.users_collection[0].name.endswith(room.room_id)
    bpy.context.scene.frame_set(120)
    assert np.allclose(np.array(camera.matrix_world), opencv_to_opengl(room.trajectories[0].camera_to_world[119]),
                       atol=1e-4)


def test_edited_trajectory_is_saved_and_exported(empty_file, tmp_path):
    from addon_helpers import action_fcurves

    bpy.ops.pstruct.generate_house(seed=6, poses=50)
    camera = cameras()[0]
    original = generate_house(6, poses=50)
    for fcurve in action_fcurves(camera):  # delete pose 10 (frame 11) in every channel
        point = next(p for p in fcurve.keyframe_points if p.co[0] == 11)
        fcurve.keyframe_points.remove(point)
    for fcurve in action_fcurves(camera):  # and move pose 0 up by 10 cm
        if fcurve.data_path == "location" and fcurve.array_index == 2:
            fcurve.keyframe_points[0].co[1] += 0.1
            fcurve.update()
    path, name = str(tmp_path / "edited.blend"), camera.name
    bpy.ops.wm.save_as_mainfile(filepath=path)
    bpy.ops.wm.open_mainfile(filepath=path)
    camera = bpy.data.objects[name]
    bpy.context.view_layer.objects.active = camera
    assert bpy.ops.pstruct.export_trajectory(filepath=str(tmp_path / "out.txt"), format='tum') == {'FINISHED'}
    exported = read_trajectory(tmp_path / "out.txt")
    room = next(r for r in original.rooms if camera.name.startswith(r.room_id))
    truth = room.trajectories[0]
    keep = np.r_[0:10, 11:50]
    assert len(exported) == 49
    assert np.allclose(exported.timestamps, truth.timestamps[keep], atol=1e-4)
    assert exported.positions[0, 2] == pytest.approx(truth.positions[0, 2] + 0.1, abs=1e-4)
    assert np.allclose(exported.camera_to_world[1:], truth.camera_to_world[keep][1:], atol=1e-4)


@pytest.mark.parametrize("content, message", [
    ("1.0 0 0 1.5 0 0 0 1\n2.0 0 0\n", "walk.txt:2: expected 8 numbers"),
    ("1.0 0 0 1.5 0 0 0 3\n", "walk.txt:1: rotation quaternion has norm 3.0000"),
    ("", "no poses"),
    ("1.0 500 500 1.5 0 0 0 1\n", "1 of 1 poses lie outside every room"),
])
def test_bad_trajectory_files_import_nothing(empty_file, tmp_path, content, message):
    bpy.ops.pstruct.generate_house(seed=6, trajectories=0)
    before = fingerprint()
    (tmp_path / "walk.txt").write_text(content)
    with pytest.raises(RuntimeError, match=message):
        bpy.ops.pstruct.import_trajectory(filepath=str(tmp_path / "walk.txt"))
    assert fingerprint() == before and not cameras()


def test_unknown_format_is_refused(empty_file, tmp_path):
    (tmp_path / "walk.ply").write_text("ply\n")
    with pytest.raises(RuntimeError, match="unknown trajectory format '.ply'"):
        bpy.ops.pstruct.import_trajectory(filepath=str(tmp_path / "walk.ply"))


def test_house_written_by_the_toolkit_opens_with_labels(empty_file, tmp_path):
    folder = write_house(generate_house(house_seed(3, 0), poses=20), tmp_path / "house_0000", pictures=False)
    assert bpy.ops.pstruct.import_house(filepath=str(folder / "house.json")) == {'FINISHED'}
    data = read_house_json(folder)
    assert len(room_collections()) == len(data["rooms"]) and len(cameras()) == len(data["rooms"])
    for entry in data["rooms"]:
        _, parts, _ = read_room(folder, entry)
        for name, mesh in parts.items():
            assert np.array_equal(labels_of(bpy.data.objects[f"{entry['room_id']} {name}"]), mesh.labels)


def test_blenders_own_ply_importer_reads_the_labels(empty_file, tmp_path):
    from dataset_tools.formats.ply import write_labeled_mesh

    mesh = generate_house(4).rooms[0].mesh
    write_labeled_mesh(tmp_path / "room.ply", mesh)
    bpy.ops.wm.ply_import(filepath=str(tmp_path / "room.ply"))
    (obj,) = bpy.context.selected_objects
    values = np.zeros(len(obj.data.vertices), dtype=np.float32)
    obj.data.attributes["class_id"].data.foreach_get("value", values)
    corners = np.zeros(len(obj.data.polygons) * 3, dtype=np.int32)
    obj.data.polygons.foreach_get("vertices", corners)
    assert np.array_equal(values[corners.reshape(-1, 3)[:, 0]].astype(int), mesh.labels)
