"""Operators for houses and trajectories: generate a house, open a generated house folder,
import and export scanner trajectories."""

from pathlib import Path

import bpy
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty, StringProperty
from bpy_extras.io_utils import ExportHelper, ImportHelper

from ..dataset_tools.errors import InputError
from ..dataset_tools.formats.trajectories import read_trajectory, write_trajectory
from ..dataset_tools.houses.files import read_house_json, read_room
from ..dataset_tools.houses.generator import Room, generate_house
from . import house_objects, palette, trajectory_objects

FORMAT_ITEMS = [
    ('AUTO', "Detect", "From the file name: .txt TUM, .json NeRF, images.txt or a folder COLMAP"),
    ('tum', "TUM RGB-D", "timestamp tx ty tz qx qy qz qw per line"),
    ('nerf', "NeRF transforms.json", "4x4 camera-to-world matrices, OpenGL camera axes"),
    ('colmap', "COLMAP text", "images.txt and cameras.txt in one folder"),
]


def _with_progress(context, total, work):
    window_manager = context.window_manager
    window_manager.progress_begin(0, total)
    try:
        return work(window_manager.progress_update)
    finally:
        window_manager.progress_end()


class PSTRUCT_OT_generate_house(bpy.types.Operator):
    """Build a procedural labeled house: a collection per storey and per room, every face
    labeled, each room with its scanner trajectory as an animated camera"""

    bl_idname = "pstruct.generate_house"
    bl_label = "Generate House"
    bl_options = {'REGISTER', 'UNDO'}

    seed: IntProperty(name="Seed", description="Same seed, same house", default=0, min=0)
    trajectories: IntProperty(name="Trajectories per Room", default=1, min=0, max=10)
    poses: IntProperty(name="Poses", description="Poses per trajectory", default=300, min=1, max=100000)
    coverage: FloatProperty(name="Coverage",
                            description="Fraction of the walk through the room (less: deliberately incomplete scans)",
                            default=1.0, min=0.01, max=1.0, subtype='FACTOR')
    clutter: EnumProperty(name="Clutter", default='BOXES', items=[
        ('BOXES', "Boxes", "Closets, wardrobes, beds, tables, sofas, shelves and small objects: the shipped models' "
                           "training houses"),
        ('VARIED', "Varied", "Also desks with monitors, office chairs, round tables, books, lamps, plants, curtains, "
                             "radiators, whiteboards and pictures: clutter that is not a box"),
    ])

    def execute(self, context):
        if context.mode != 'OBJECT':
            bpy.ops.object.mode_set(mode='OBJECT')
        palette.ensure_palette(context.scene)
        house = generate_house(self.seed, self.trajectories, self.poses, self.coverage, clutter=self.clutter.lower())
        _with_progress(context, len(house.rooms),
                       lambda update: house_objects.build_house(context, f"House {self.seed}", house.rooms, update))
        palette.refresh_statistics(context.scene)
        self.report({'INFO'}, f"House {self.seed}: {len(house.rooms)} rooms on {len(house.storeys())} storeys")
        return {'FINISHED'}


class PSTRUCT_OT_import_house(bpy.types.Operator, ImportHelper):
    """Open a house folder written by `python -m dataset_tools generate` (pick its house.json)"""

    bl_idname = "pstruct.import_house"
    bl_label = "Import Generated House"
    bl_options = {'REGISTER', 'UNDO'}

    filename_ext = ".json"
    filter_glob: StringProperty(default="house.json", options={'HIDDEN'})

    def execute(self, context):
        folder = Path(self.filepath).parent if Path(self.filepath).name == "house.json" else Path(self.filepath)
        try:
            data = read_house_json(folder)
            rooms = []
            for entry in data["rooms"]:
                _, parts, trajectories = read_room(folder, entry)
                rooms.append(Room(entry["room_id"], entry["storey"], parts, entry["layout"], entry["features"],
                                  trajectories))
        except (InputError, OSError) as error:
            self.report({'ERROR'}, str(error))
            return {'CANCELLED'}
        palette.ensure_palette(context.scene)
        _with_progress(context, len(rooms),
                       lambda update: house_objects.build_house(context, folder.name, rooms, update))
        palette.refresh_statistics(context.scene)
        self.report({'INFO'}, f"Imported {folder.name}: {len(rooms)} rooms")
        return {'FINISHED'}


class PSTRUCT_OT_import_trajectory(bpy.types.Operator, ImportHelper):
    """Embed a scanner trajectory (TUM, NeRF transforms.json or COLMAP) as a camera with one
    keyframe per pose, in the room that holds its poses"""

    bl_idname = "pstruct.import_trajectory"
    bl_label = "Import Trajectory"
    bl_options = {'REGISTER', 'UNDO'}

    filter_glob: StringProperty(default="*.txt;*.json", options={'HIDDEN'})
    format: EnumProperty(name="Format", items=FORMAT_ITEMS, default='AUTO')
    require_room: BoolProperty(name="Poses Must Be in a Room", default=True,
                               description="Refuse trajectories with poses outside every room of the scene")

    def execute(self, context):
        try:
            trajectory = read_trajectory(self.filepath, None if self.format == 'AUTO' else self.format)
        except InputError as error:
            self.report({'ERROR'}, str(error))
            return {'CANCELLED'}
        room, outside, has_rooms = house_objects.room_of_poses(context.scene, trajectory.positions)
        if has_rooms and self.require_room and len(outside):
            shown = ", ".join(str(i) for i in outside[:5]) + (", ..." if len(outside) > 5 else "")
            self.report({'ERROR'}, f"{len(outside)} of {len(trajectory)} poses lie outside every room (poses {shown}); "
                                   "is the file in this scene's coordinates? Untick 'Poses Must Be in a Room' "
                                   "to import anyway")
            return {'CANCELLED'}
        collection = room or context.view_layer.active_layer_collection.collection
        name = (Path(self.filepath).stem if Path(self.filepath).name not in ("images.txt", "transforms.json")
                else Path(self.filepath).parent.name)
        camera = trajectory_objects.embed_trajectory(context, trajectory, f"{name} trajectory", collection)
        self.report({'INFO'}, f"{len(trajectory)} poses as '{camera.name}' in '{collection.name}'")
        return {'FINISHED'}


class PSTRUCT_OT_export_trajectory(bpy.types.Operator, ExportHelper):
    """Write the active camera's trajectory (its keyframes, as edited) to TUM, NeRF or COLMAP"""

    bl_idname = "pstruct.export_trajectory"
    bl_label = "Export Trajectory"
    bl_options = {'REGISTER', 'UNDO'}

    filename_ext = ".txt"
    format: EnumProperty(name="Format", items=FORMAT_ITEMS[1:], default='tum')

    @classmethod
    def poll(cls, context):
        camera = context.active_object
        if camera is None or camera.type != 'CAMERA':
            cls.poll_message_set("Select the camera of a trajectory")
            return False
        return True

    def execute(self, context):
        camera = context.active_object
        try:
            trajectory = trajectory_objects.read_trajectory(camera)
        except ValueError as error:
            self.report({'ERROR'}, str(error))
            return {'CANCELLED'}
        path = Path(self.filepath)
        if self.format == 'colmap':
            path = path.with_suffix("")  # a folder holding images.txt and cameras.txt
        elif self.format == 'nerf':
            path = path.with_suffix(".json")
        write_trajectory(trajectory, path, self.format)
        self.report({'INFO'}, f"Wrote {len(trajectory)} poses to {path}")
        return {'FINISHED'}


CLASSES_TO_REGISTER = (PSTRUCT_OT_generate_house, PSTRUCT_OT_import_house, PSTRUCT_OT_import_trajectory,
                       PSTRUCT_OT_export_trajectory)
