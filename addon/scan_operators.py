"""File > Import > Scan and File > Export > Labeled Scan: a real scan comes in as one object of
points at the file's own coordinates, is labeled by hand with the palette (its points in Edit
Mode), and goes out as a labeled PLY: ground truth for a real building."""

from pathlib import Path

import bpy
import numpy as np
from bpy.props import FloatProperty, StringProperty
from bpy_extras.io_utils import ExportHelper, ImportHelper

from ..dataset_tools.errors import InputError
from ..dataset_tools.formats.ply import write_point_cloud
from ..dataset_tools.formats.scans import SCAN_SUFFIXES, read_scan_file
from ..dataset_tools.geometry import surface_spacing
from . import labels, palette, structure_objects

SOURCE = "pstruct_scan"  # object property: the file a scan object was imported from


class PSTRUCT_OT_import_scan(bpy.types.Operator, ImportHelper):
    """Import a scan (PLY, LAS/LAZ, E57, PCD, XYZ/TXT/PTS/CSV) as one object of points at the
    file's own coordinates, with its colours and classes, to label its points with the palette"""

    bl_idname = "pstruct.import_scan"
    bl_label = "Import Scan"
    bl_options = {'REGISTER', 'UNDO'}

    filter_glob: StringProperty(default=";".join(f"*{suffix}" for suffix in SCAN_SUFFIXES), options={'HIDDEN'})
    point_size: FloatProperty(name="Point Size", default=0.0, min=0.0, precision=4,
                              description="Diameter of the drawn points, in the file's units (0: the scan's own "
                                          "point spacing); change it later in the Labeled points modifier")

    def execute(self, context):
        progress = context.window_manager
        progress.progress_begin(0, 3)
        try:
            return self._import(context, Path(self.filepath), progress)
        finally:
            progress.progress_end()

    def _import(self, context, path, progress):
        try:
            scan = read_scan_file(path)
        except (InputError, OSError) as error:
            self.report({'ERROR'}, str(error))
            return {'CANCELLED'}
        count = len(scan.points)
        if count == 0:
            self.report({'ERROR'}, f"{path}: no points to import")
            return {'CANCELLED'}
        progress.progress_update(1)
        if context.mode != 'OBJECT':
            bpy.ops.object.mode_set(mode='OBJECT')
        spacing = surface_spacing(scan.points)
        size = self.point_size or spacing or 0.01
        classes = scan.classes if scan.classes is not None else np.zeros(count, np.int32)
        obj = structure_objects.create_points_object(path.stem, scan.points, classes, size / 2,
                                                     palette.palette_colors(context.scene), context.collection,
                                                     scan.colors)
        obj[SOURCE] = str(path)
        structure_objects.show_class_colors(obj, context.scene.pstruct.show_colors)
        progress.progress_update(2)
        for other in context.selected_objects:  # as Blender's importers: the new object alone selected, active
            other.select_set(False)
        obj.select_set(True)
        context.view_layer.objects.active = obj
        palette.refresh_statistics(context.scene)
        progress.progress_update(3)
        self._warn_precision(path, scan.points, spacing)
        carried = [what for what, data in (("colours", scan.colors), ("classes", scan.classes)) if data is not None]
        self.report({'INFO'}, f"Imported {count} points as '{obj.name}'"
                              + (f" with their {' and '.join(carried)}" if carried else ""))
        return {'FINISHED'}

    def _warn_precision(self, path, points, spacing):
        """Blender keeps positions as 32-bit floats: far from the origin (georeferenced coordinates)
        their steps can be coarser than the scan's detail."""
        reach = float(np.abs(points).max())
        step = float(np.spacing(np.float32(reach)))
        if spacing and step > spacing / 10:
            self.report({'WARNING'}, f"{path.name}: coordinates reach {reach:.6g}, where Blender's 32-bit "
                                     f"positions step by {step:.3g}, coarser than a tenth of the points' spacing "
                                     f"({spacing:.3g}); the points are rounded to those steps")


class PSTRUCT_OT_export_labeled_scan(bpy.types.Operator, ExportHelper):
    """Write the active scan's points (where its object is now), their classes and colours to a
    binary PLY: hand-labeled ground truth that the toolkit reads back"""

    bl_idname = "pstruct.export_labeled_scan"
    bl_label = "Export Labeled Scan"
    bl_options = {'REGISTER', 'UNDO'}

    filename_ext = ".ply"
    filter_glob: StringProperty(default="*.ply", options={'HIDDEN'})

    def invoke(self, context, event):
        obj = context.active_object
        if not self.filepath and obj is not None and SOURCE in obj:  # beside the scan it came from
            source = Path(obj[SOURCE])
            self.filepath = str(source.with_name(f"{source.stem}_labeled.ply"))
        return super().invoke(context, event)

    def execute(self, context):
        obj, path = context.active_object, Path(self.filepath)
        if obj is None or obj.type != 'MESH' or labels.label_domain(obj.data) != 'POINT' \
                or obj not in labels.label_meshes(context.scene):
            self.report({'ERROR'}, "Make a scan the active object: a mesh of points with an INT point attribute "
                                   "'semantic_class' or none (File > Import > Scan makes one)")
            return {'CANCELLED'}
        if path.exists() and not self.check_existing:
            self.report({'ERROR'}, f"{path} exists and was not replaced: export from File > Export, which asks "
                                   "before replacing a file")
            return {'CANCELLED'}
        if obj.mode == 'EDIT':
            obj.update_from_editmode()
        points, classes, colors = _scan_arrays(obj)
        if len(points) == 0:
            self.report({'ERROR'}, f"'{obj.name}' has no points")
            return {'CANCELLED'}
        wrong = (classes < 0) | (classes > 255)
        if wrong.any():
            self.report({'ERROR'}, f"'{obj.name}': point {int(np.argmax(wrong))} has class id "
                                   f"{int(classes[wrong][0])}; a labeled scan's semantic_class holds ids 0 to 255")
            return {'CANCELLED'}
        try:
            write_point_cloud(path, points, classes, colors)
        except OSError as error:
            self.report({'ERROR'}, f"{path}: {error.strerror or error}")
            return {'CANCELLED'}
        self.report({'INFO'}, f"Wrote {len(points)} labeled points of '{obj.name}' to {path.name}"
                              + (" with their colours" if colors is not None else ""))
        return {'FINISHED'}


def _scan_arrays(obj) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """(world points (n, 3) float64, classes (n,) int32, colours (n, 3) uint8 or None) of an
    Object Mode scan object, modifiers ignored."""
    mesh = obj.data
    points = labels.world_vertices(obj)
    attribute = mesh.color_attributes.get(structure_objects.SCAN_COLOR)
    colors = None
    if attribute is not None and attribute.domain == 'POINT':
        rgba = np.zeros(len(mesh.vertices) * 4, np.float32)
        attribute.data.foreach_get("color_srgb", rgba)
        colors = np.round(rgba.reshape(-1, 4)[:, :3] * 255).astype(np.uint8)
    return points, labels.read_labels(mesh), colors


CLASSES_TO_REGISTER = (PSTRUCT_OT_import_scan, PSTRUCT_OT_export_labeled_scan)
