"""Import a floor plan (floor_plan.json of `python -m ml predict --model arrangement`) as an
editable BIM-style model: per storey a collection of room floors, ceilings and walls, each its
own labeled object, walls with their door and window openings cut.

The file is read and checked whole before the first object is made, so a bad file imports
nothing; the import is one undo step.
"""

from pathlib import Path

import bpy
from bpy.props import BoolProperty, FloatProperty, StringProperty
from bpy_extras.io_utils import ImportHelper
from mathutils import Matrix

from ..dataset_tools.errors import InputError
from ..dataset_tools.formats.floor_plans import plan_meshes, read_floor_plan
from . import palette, structure_objects

GROUPS = {"floor": "Rooms", "ceiling": "Ceilings", "wall": "Walls"}


class PSTRUCT_OT_import_floor_plan(bpy.types.Operator, ImportHelper):
    """Import a floor plan (floor_plan.json) as rooms, ceilings and walls with openings, one
    collection per storey"""

    bl_idname = "pstruct.import_floor_plan"
    bl_label = "Import Floor Plan"
    bl_options = {'REGISTER', 'UNDO'}

    filename_ext = ".json"
    filter_glob: StringProperty(default="*.json", options={'HIDDEN'})
    ceilings: BoolProperty(name="Ceilings", default=True, description="Also make each room's ceiling")
    wall_thickness: FloatProperty(name="Wall Thickness", default=0.0, min=0.0, max=2.0, unit='LENGTH',
                                  description="Add a Solidify modifier of this thickness to the walls (0: none)")

    def execute(self, context):
        path = Path(self.filepath)
        try:
            document = read_floor_plan(path)
        except InputError as error:
            self.report({'ERROR'}, str(error))
            return {'CANCELLED'}
        meshes = [m for m in plan_meshes(document) if self.ceilings or m["kind"] != "ceiling"]
        if not meshes:
            self.report({'ERROR'}, f"{path.name}: the floor plan holds no rooms or walls")
            return {'CANCELLED'}
        palette.ensure_palette(context.scene)
        colors = palette.palette_colors(context.scene)
        root = bpy.data.collections.new(f"Floor plan {document.get('source') or path.stem}")
        context.scene.collection.children.link(root)
        root["pstruct_floor_plan"] = str(path)
        collections = {}
        placed = Matrix(document["to_scan"]) if "to_scan" in document else None
        window_manager = context.window_manager
        window_manager.progress_begin(0, len(meshes))
        try:
            for done, mesh in enumerate(meshes):
                key = (mesh["storey"], mesh["kind"])
                if key not in collections:
                    storey = collections.get(mesh["storey"])
                    if storey is None:
                        storey = collections[mesh["storey"]] = bpy.data.collections.new(f"Storey {mesh['storey']}")
                        root.children.link(storey)
                    collections[key] = bpy.data.collections.new(f"{GROUPS[mesh['kind']]} (storey {mesh['storey']})")
                    storey.children.link(collections[key])
                thickness = self.wall_thickness if mesh["kind"] == "wall" else 0.0
                obj = structure_objects.create_polygon_object(mesh["name"], mesh["vertices"], mesh["polygons"],
                                                              [mesh["label"]] * len(mesh["polygons"]), colors,
                                                              collections[key], thickness)
                obj["pstruct_kind"] = mesh["kind"]
                if placed is not None:  # a scan's plan: placed on the scan, in its frame and units
                    obj.matrix_world = placed
                if mesh["kind"] == "wall":
                    obj["pstruct_openings"] = mesh["openings"]
                window_manager.progress_update(done + 1)
        finally:
            window_manager.progress_end()
        storeys = len({m["storey"] for m in meshes})
        rooms = sum(m["kind"] == "floor" for m in meshes)
        walls = sum(m["kind"] == "wall" for m in meshes)
        openings = sum(m.get("openings", 0) for m in meshes)
        self.report({'INFO'}, f"Imported {rooms} rooms, {walls} walls ({openings} openings) on {storeys} storeys "
                              f"from {path.name}")
        return {'FINISHED'}


CLASSES_TO_REGISTER = (PSTRUCT_OT_import_floor_plan,)
