"""Operators that bring predictions and structures into Blender and corrected structures out.

Every file is read and checked whole before the first object is made, so bad input imports
nothing; each operator is one undo step.
"""

from pathlib import Path

import bpy
import numpy as np
from bpy.props import BoolProperty, FloatProperty, StringProperty
from bpy_extras.io_utils import ExportHelper, ImportHelper
from mathutils import Matrix

from ..dataset_tools.classes import LABEL_ATTRIBUTE, WINDOW
from ..dataset_tools.errors import InputError
from ..dataset_tools.formats.ply import read_point_cloud, read_polygon_mesh, write_polygon_mesh
from ..dataset_tools.formats.predictions import read_prediction
from ..dataset_tools.formats.structures import (
    class_name,
    planes_from_faces,
    read_planes_json,
    write_planes_json,
)
from . import palette, structure_objects


def _collection(parent, name):
    collection = bpy.data.collections.new(name)
    parent.children.link(collection)
    return collection


class PSTRUCT_OT_import_prediction(bpy.types.Operator, ImportHelper):
    """Import a labeled grid (a *_prediction.npz of `python -m ml predict`) or a labeled point
    cloud (.ply) as one object of points coloured by class"""

    bl_idname = "pstruct.import_prediction"
    bl_label = "Import Prediction"
    bl_options = {'REGISTER', 'UNDO'}

    filter_glob: StringProperty(default="*.npz;*.ply", options={'HIDDEN'})
    point_size: FloatProperty(name="Point Size", default=0.05, min=0.001, unit='LENGTH',
                              description="Diameter of the drawn points of a point cloud "
                                          "(a grid's voxels keep their own size)")

    def execute(self, context):
        path = Path(self.filepath)
        try:
            to_scan = None
            if path.suffix == ".npz":
                centres, classes, voxel_size, to_scan = read_prediction(path)
            else:
                centres, classes = read_point_cloud(path)
                voxel_size = self.point_size
        except (InputError, OSError) as error:
            self.report({'ERROR'}, str(error))
            return {'CANCELLED'}
        if len(centres) == 0:
            self.report({'ERROR'}, f"{path.name}: no occupied voxels or points to import")
            return {'CANCELLED'}
        palette.ensure_palette(context.scene)
        name = path.stem
        obj = structure_objects.create_points_object(name, centres, classes, voxel_size / 2,
                                                     palette.palette_colors(context.scene), context.scene.collection)
        if to_scan is not None:  # a scan's room: its grid frame placed on the scan
            obj.matrix_world = Matrix(to_scan.tolist())
        palette.refresh_statistics(context.scene)
        self.report({'INFO'}, f"Imported {len(centres)} labeled points as '{obj.name}'")
        return {'FINISHED'}


class PSTRUCT_OT_import_structures(bpy.types.Operator, ImportHelper):
    """Import extracted structures (planes.json and its layout.ply) as editable, labeled meshes"""

    bl_idname = "pstruct.import_structures"
    bl_label = "Import Structures"
    bl_options = {'REGISTER', 'UNDO'}

    filename_ext = ".json"
    filter_glob: StringProperty(default="*.json", options={'HIDDEN'})
    split: BoolProperty(name="Separate Objects", description="One object per wall, floor and ceiling, in collections "
                        "by class (the layout stops being one closed mesh)")
    wall_thickness: FloatProperty(name="Wall Thickness", default=0.0, min=0.0, max=2.0, unit='LENGTH',
                                  description="Add a Solidify modifier of this thickness (0: none); "
                                              "change it later in the modifier")

    def execute(self, context):
        path = Path(self.filepath)
        try:
            document = read_planes_json(path)
            layout = read_polygon_mesh(path.parent / document["layout"]) if document["layout"] else None
        except (InputError, OSError) as error:
            self.report({'ERROR'}, str(error))
            return {'CANCELLED'}
        palette.ensure_palette(context.scene)
        colors = palette.palette_colors(context.scene)
        root = _collection(context.scene.collection, f"Structures {path.parent.name}")
        root["pstruct_structures"] = str(path)
        windows = [p for p in document["planes"] if p["label"] == WINDOW]
        loose = windows if layout is not None else document["planes"]
        made = 0
        if layout is not None:
            vertices, polygons, face_labels = layout
            if self.split:
                made += self._split(root, vertices, polygons, face_labels, colors)
            else:
                structure_objects.create_polygon_object("Room layout", vertices, polygons, face_labels, colors, root,
                                                        self.wall_thickness)
                made += 1
        by_class = {}
        for plane in loose:  # windows (labeled regions in their walls), or every plane when no layout closes
            if len(plane["boundary"]) < 3:
                continue
            label = plane["label"]
            if label not in by_class:
                by_class[label] = _collection(root,
                                              structure_objects.COLLECTIONS.get(label, class_name(label).capitalize()))
            count = len(by_class[label].objects) + 1
            boundary = np.asarray(plane["boundary"], float)
            structure_objects.create_polygon_object(f"{class_name(label).capitalize()} {count}", boundary,
                                                    [list(range(len(boundary)))], [label], colors, by_class[label])
            made += 1
        if layout is None:
            self.report({'WARNING'}, f"{document['problem']}; imported the {len(loose)} planes found, "
                                     "without a closed layout")
        else:
            self.report({'INFO'}, f"Imported {made} objects from {path.name}")
        return {'FINISHED'}

    def _split(self, root, vertices, polygons, face_labels, colors) -> int:
        collections = {}
        for polygon, label in zip(polygons, face_labels):
            label = int(label)
            if label not in collections:
                collections[label] = _collection(
                    root, structure_objects.COLLECTIONS.get(label, class_name(label).capitalize()))
            count = len(collections[label].objects) + 1
            structure_objects.create_polygon_object(f"{class_name(label).capitalize()} {count}", vertices[polygon],
                                                    [list(range(len(polygon)))], [label], colors, collections[label],
                                                    self.wall_thickness)
        return len(polygons)


class PSTRUCT_OT_export_structures(bpy.types.Operator, ExportHelper):
    """Write the selected labeled structures (edited or not) to planes.json, and the layout
    beside it when one closed layout object is selected: corrected ground truth"""

    bl_idname = "pstruct.export_structures"
    bl_label = "Export Structures"
    bl_options = {'REGISTER', 'UNDO'}

    filename_ext = ".json"
    filter_glob: StringProperty(default="*.json", options={'HIDDEN'})
    overwrite: BoolProperty(name="Overwrite", description="Replace an existing file of that name")

    def execute(self, context):
        path = Path(self.filepath)
        objects = [o for o in context.selected_objects if o.type == 'MESH' and LABEL_ATTRIBUTE in o.data.attributes
                   and o.data.attributes[LABEL_ATTRIBUTE].domain == 'FACE' and len(o.data.polygons)]
        if not objects:
            self.report({'ERROR'}, "Select the structures to export: mesh objects with labeled faces "
                                   "(Import Structures makes them)")
            return {'CANCELLED'}
        if path.exists() and not self.overwrite:
            self.report({'ERROR'}, f"{path} exists; tick Overwrite to replace it")
            return {'CANCELLED'}
        faces = [structure_objects.read_faces(obj) for obj in objects]
        planes = [plane for vertices, polygons, face_labels in faces
                  for plane in planes_from_faces(vertices, polygons, face_labels)]
        for k, plane in enumerate(planes):
            plane["id"] = k
        layout_name = None
        if len(objects) == 1 and _closed(objects[0].data):
            layout_name = path.with_name(path.stem + "_layout.ply").name
            write_polygon_mesh(path.parent / layout_name, *faces[0],
                               comment=f"edited in {bpy.data.filepath or 'Blender'}")
        every_vertex = np.concatenate([vertices for vertices, _, _ in faces])
        write_planes_json(path, planes, bpy.data.filepath or "Blender", None,
                          (every_vertex.min(axis=0), every_vertex.max(axis=0)),
                          layout_name, None if layout_name else "exported from separate objects; no closed layout")
        self.report({'INFO'}, f"Wrote {len(planes)} planes to {path.name}"
                              + (f" and {layout_name}" if layout_name else ""))
        return {'FINISHED'}


def _closed(mesh) -> bool:
    """Every edge shared by exactly two faces."""
    edges = {}
    for polygon in mesh.polygons:
        for key in polygon.edge_keys:
            edges[key] = edges.get(key, 0) + 1
    return bool(edges) and set(edges.values()) == {2}


CLASSES_TO_REGISTER = (PSTRUCT_OT_import_prediction, PSTRUCT_OT_import_structures, PSTRUCT_OT_export_structures)
