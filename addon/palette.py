"""The class palette stored in the .blend: the default class table plus the artist's own classes.

Default ids 0-8 come from dataset_tools.classes and are never renumbered; an artist may rename
or recolour them and add classes with ids from 9 up. Face counts and areas (of meshes) and point
counts (of scans) are cached on the palette items, refreshed by every pstruct operator and by the
Refresh button.
"""

import bpy
import numpy as np
from bpy.props import BoolProperty, CollectionProperty, FloatProperty, FloatVectorProperty, IntProperty, PointerProperty
from bpy.types import PropertyGroup

from ..dataset_tools.classes import CLASSES, UNLABELED
from . import labels
from .display import apply_color_display

_filling_defaults = False  # set while ensure_palette writes colours, so each write doesn't recolour


def _on_color_changed(self, context):
    if not _filling_defaults:
        recolor_scene(context.scene)


def _on_show_colors(self, context):
    apply_color_display(context, self.show_colors)


class PSTRUCT_PG_class(PropertyGroup):
    """One palette entry; `name` (the PropertyGroup's own) is the display name."""

    class_id: IntProperty(name="Id", description="Class id stored in the semantic_class attribute", min=0)
    color: FloatVectorProperty(name="Colour", subtype='COLOR', size=3, min=0.0, max=1.0,
                               default=(0.5, 0.5, 0.5), update=_on_color_changed)
    permanent: BoolProperty(name="Permanent structure",
                            description="Kept for plane extraction (otherwise clutter, removed)")
    priority: IntProperty(name="Priority", description="Higher wins a voxel's priority vote", default=1)
    hidden: BoolProperty(name="Hidden", description="Faces of this class are hidden")
    face_count: IntProperty(name="Faces")
    area: FloatProperty(name="Area", unit='AREA')
    point_count: IntProperty(name="Points", description="Points of scans with this class")


class PSTRUCT_PG_settings(PropertyGroup):
    classes: CollectionProperty(type=PSTRUCT_PG_class)
    active_index: IntProperty(name="Active class", default=1)
    show_colors: BoolProperty(name="Show class colours", update=_on_show_colors,
                              description="Show faces in their class colours in Solid mode, and scans' points "
                                          "in Material Preview (materials and a scan's own colours are kept; "
                                          "turn off to see them again)")
    unlabeled_faces: IntProperty(name="Unlabeled faces")
    unlabeled_area: FloatProperty(name="Unlabeled area", unit='AREA')
    unlabeled_points: IntProperty(name="Unlabeled points")
    scan_points: IntProperty(name="Scan points", description="Points of all scans in the scene, labeled or not")


CLASSES_TO_REGISTER = (PSTRUCT_PG_class, PSTRUCT_PG_settings)


def register_properties():
    bpy.types.Scene.pstruct = PointerProperty(type=PSTRUCT_PG_settings)


def unregister_properties():
    del bpy.types.Scene.pstruct


def ensure_palette(scene):
    """Add any missing default class to the scene's palette (existing entries are kept as edited)."""
    global _filling_defaults
    palette = scene.pstruct.classes
    present = {item.class_id for item in palette}
    _filling_defaults = True
    try:
        for cls in CLASSES:
            if cls.id == UNLABELED or cls.id in present:
                continue
            item = palette.add()
            item.class_id, item.name, item.permanent, item.priority = cls.id, cls.name, cls.permanent, cls.priority
            item.color = cls.color
    finally:
        _filling_defaults = False
    for target in range(len(palette)):  # keep the list in id order (selection sort by moves)
        smallest = min(range(target, len(palette)), key=lambda i: palette[i].class_id)
        if smallest != target:
            palette.move(smallest, target)
    return palette


def is_default(class_id: int) -> bool:
    """Whether `class_id` is one of the fixed ids of the class table."""
    return any(cls.id == class_id for cls in CLASSES)


def palette_colors(scene) -> np.ndarray:
    """(max_id + 1, 3) colours indexed by class id; unlabeled (and gaps) are dark grey."""
    palette = ensure_palette(scene)
    colors = np.full((max(item.class_id for item in palette) + 1, 3), 0.05, dtype=np.float32)
    for item in palette:
        colors[item.class_id] = item.color
    return colors


def find(scene, class_id: int):
    """The palette item with `class_id`, or None."""
    return next((item for item in ensure_palette(scene) if item.class_id == class_id), None)


def refresh_statistics(scene) -> None:
    """Recount faces and world-space area per class over the scene's meshes, and points over its scans."""
    palette = ensure_palette(scene)
    size = max(item.class_id for item in palette) + 1
    counts, points = np.zeros(size + 1, dtype=np.int64), np.zeros(size + 1, dtype=np.int64)
    areas = np.zeros(size + 1, dtype=np.float64)
    for obj in labels.label_meshes(scene):
        if labels.label_domain(obj.data) == 'POINT':
            points += np.bincount(_bins(labels.current_labels(obj), size), minlength=size + 1)
            continue
        ids, face_areas = labels.labels_and_areas(obj)
        ids = _bins(ids, size)
        counts += np.bincount(ids, minlength=size + 1)
        areas += np.bincount(ids, weights=face_areas, minlength=size + 1)
    for item in palette:
        item.face_count, item.area = int(counts[item.class_id]), float(areas[item.class_id])
        item.point_count = int(points[item.class_id])
    scene.pstruct.unlabeled_faces = int(counts[UNLABELED])
    scene.pstruct.unlabeled_area = float(areas[UNLABELED])
    scene.pstruct.unlabeled_points = int(points[UNLABELED])
    scene.pstruct.scan_points = int(points.sum())


def _bins(ids: np.ndarray, size: int) -> np.ndarray:
    """Class ids as bins of a count over `size` ids; unknown ids are counted apart, in bin `size`."""
    return np.where((ids >= 0) & (ids < size), ids, size)


def recolor_scene(scene) -> None:
    """Rewrite the class colours of every labeled Object Mode mesh and scan (after a palette recolour)."""
    colors = palette_colors(scene)
    for obj in labels.label_meshes(scene):
        mesh = obj.data
        if obj.mode == 'OBJECT' and mesh.attributes.get(labels.LABEL_ATTRIBUTE) is not None and len(mesh.vertices):
            labels.write_colors(mesh, labels.read_labels(mesh), colors)
            mesh.update()
