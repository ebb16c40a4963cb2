"""Reading and writing the `semantic_class` attribute, in Object Mode and in Edit Mode.

Labels live on the mesh as an INT attribute, so Blender itself keeps them through save and
reload, joining, separating and modifiers: on the FACE domain of a mesh with faces, on the POINT
domain of a mesh of vertices only (a scan). A colour attribute mirrors them for display (CORNER
for faces, POINT for points); it is derived data, rewritten whenever labels change.
"""

import bmesh
import numpy as np

from ..dataset_tools.classes import LABEL_ATTRIBUTE, UNLABELED
from ..dataset_tools.geometry import transform_points, triangle_normals_and_areas

COLOR_ATTRIBUTE = "semantic_color"


class LabelError(Exception):
    """An object whose labels can't be read or written; the message says how to fix it."""


def label_domain(mesh) -> str:
    """Where `mesh`'s labels live: 'FACE' when it has faces, 'POINT' when it is vertices only (a scan).
    In Edit Mode this is the mesh as it was when Edit Mode began."""
    return 'FACE' if len(mesh.polygons) else 'POINT'


def labeled_elements(mesh):
    """The faces or the vertices of an Object Mode mesh, whichever carry its labels."""
    return mesh.polygons if label_domain(mesh) == 'FACE' else mesh.vertices


def check_editable(obj, faces_only: bool = False) -> None:
    """Raise LabelError if `obj`'s labels can't be edited (no mesh, nothing to label, linked, bad
    attribute); with `faces_only`, a mesh without faces can't be edited either."""
    if obj.type != 'MESH':
        raise LabelError(f"'{obj.name}' is a {obj.type.lower()}, not a mesh")
    mesh = obj.data
    if obj.library is not None or mesh.library is not None:
        source = (obj.library or mesh.library).filepath
        raise LabelError(f"'{obj.name}' is linked from {source} and can't be edited; "
                         "make it local first (Object > Relations > Make Local)")
    if faces_only and len(mesh.polygons) == 0:
        raise LabelError(f"'{obj.name}' has no faces")
    if obj.mode != 'EDIT' and len(mesh.vertices) == 0:
        raise LabelError(f"'{obj.name}' has no faces or points")
    domain = label_domain(mesh)
    attribute = mesh.attributes.get(LABEL_ATTRIBUTE)
    if attribute is not None and (attribute.data_type != 'INT' or attribute.domain != domain):
        raise LabelError(f"'{obj.name}' already has a '{LABEL_ATTRIBUTE}' attribute of type "
                         f"{attribute.data_type} on {attribute.domain}, not INT on {domain}; rename or "
                         "remove it in Object Data Properties > Attributes")


def read_labels(mesh) -> np.ndarray:
    """(faces,) or (points,) int32 labels of an Object Mode mesh; zeros when it has no attribute yet."""
    labels = np.zeros(len(labeled_elements(mesh)), dtype=np.int32)
    attribute = mesh.attributes.get(LABEL_ATTRIBUTE)
    if attribute is not None:
        attribute.data.foreach_get("value", labels)
    return labels


def write_labels(mesh, labels: np.ndarray, palette_colors: np.ndarray) -> None:
    """Store (faces,) or (points,) labels on an Object Mode mesh and refresh its class colours."""
    attribute = (mesh.attributes.get(LABEL_ATTRIBUTE)
                 or mesh.attributes.new(LABEL_ATTRIBUTE, 'INT', label_domain(mesh)))
    attribute.data.foreach_set("value", np.ascontiguousarray(labels, dtype=np.int32))
    write_colors(mesh, labels, palette_colors)
    mesh.update()


def write_colors(mesh, labels: np.ndarray, palette_colors: np.ndarray) -> None:
    """Write the class colour of each face to all its corners, or of each point to it (Object Mode mesh)."""
    points = label_domain(mesh) == 'POINT'
    colors = mesh.color_attributes.get(COLOR_ATTRIBUTE)
    if colors is None:
        colors = mesh.color_attributes.new(COLOR_ATTRIBUTE, 'BYTE_COLOR', 'POINT' if points else 'CORNER')
    if points:
        colors.data.foreach_set("color", lookup(palette_colors, labels).ravel())
        return
    loop_totals = np.zeros(len(mesh.polygons), dtype=np.int32)
    mesh.polygons.foreach_get("loop_total", loop_totals)
    per_corner = np.repeat(lookup(palette_colors, labels), loop_totals, axis=0)
    colors.data.foreach_set("color", per_corner.ravel())


def lookup(palette_colors: np.ndarray, labels: np.ndarray) -> np.ndarray:
    """(n, 4) RGBA colours of `labels`; ids outside the palette show as unlabeled."""
    safe = np.where((labels >= 0) & (labels < len(palette_colors)), labels, UNLABELED)
    rgb = palette_colors[safe]
    return np.concatenate([rgb, np.ones((len(rgb), 1), dtype=rgb.dtype)], axis=1)


def label_meshes(scene):
    """The scene's mesh objects whose labels can be read (so count in statistics and selections):
    local data, and no `semantic_class` attribute of another type or domain (faces, or points of a scan)."""
    def readable(obj):
        attribute = obj.data.attributes.get(LABEL_ATTRIBUTE)
        return attribute is None or (attribute.data_type == 'INT' and attribute.domain == label_domain(obj.data))

    return [obj for obj in scene.objects if obj.type == 'MESH' and obj.data.library is None and readable(obj)]


class EditLabels:
    """Labels of a mesh in Edit Mode, through bmesh, with the colour layer kept in sync: on its faces,
    or on its vertices when it is a scan (`elements` are whichever carry the labels)."""

    def __init__(self, obj):
        self.mesh = obj.data
        self.bm = bmesh.from_edit_mesh(obj.data)
        self.domain = label_domain(obj.data)
        self.elements = self.bm.faces if self.domain == 'FACE' else self.bm.verts
        self.layer = self.elements.layers.int.get(LABEL_ATTRIBUTE)

    def get(self, element) -> int:
        return element[self.layer] if self.layer is not None else UNLABELED

    def labels(self) -> np.ndarray:
        """(elements,) int32 labels in bmesh order (the order of the mesh when Edit Mode ends)."""
        if self.layer is None:
            return np.zeros(len(self.elements), dtype=np.int32)
        return np.fromiter((element[self.layer] for element in self.elements), np.int32, len(self.elements))

    def assign_selected(self, label: int, palette_colors: np.ndarray) -> int:
        """Label the selected faces (colouring their corners) or points (colouring them); returns
        how many were labeled."""
        if not any(element.select for element in self.elements):
            return 0
        # Layers are created before elements are touched: adding a layer invalidates references.
        if self.layer is None:
            self.layer = self.elements.layers.int.new(LABEL_ATTRIBUTE)
        owners = self.bm.loops if self.domain == 'FACE' else self.bm.verts
        colors = owners.layers.color.get(COLOR_ATTRIBUTE) or owners.layers.color.new(COLOR_ATTRIBUTE)
        rgba = tuple(lookup(palette_colors, np.array([label]))[0])
        count = 0
        for element in self.elements:
            if element.select:
                element[self.layer] = label
                if self.domain == 'FACE':
                    for loop in element.loops:
                        loop[colors] = rgba
                else:
                    element[colors] = rgba
                count += 1
        return count

    def commit(self) -> None:
        bmesh.update_edit_mesh(self.mesh, loop_triangles=False, destructive=False)


def current_labels(obj) -> np.ndarray:
    """(faces,) or (points,) labels of a mesh object in Object or Edit Mode."""
    return EditLabels(obj).labels() if obj.mode == 'EDIT' else read_labels(obj.data)


def labels_and_areas(obj) -> tuple[np.ndarray, np.ndarray]:
    """(faces,) labels and world-space areas of a mesh object with faces in Object or Edit Mode."""
    if obj.mode != 'EDIT':
        return read_labels(obj.data), face_areas(obj)
    edit = EditLabels(obj)
    edit.bm.faces.ensure_lookup_table()
    edit.bm.faces.index_update()
    values = edit.labels()
    loop_triangles = edit.bm.calc_loop_triangles()
    if not loop_triangles:
        return values, np.zeros(len(values))
    corners = np.array([[loop.vert.co[:] for loop in tri] for tri in loop_triangles])
    owner = np.array([tri[0].face.index for tri in loop_triangles])
    world = transform_points(corners.reshape(-1, 3), obj.matrix_world).reshape(-1, 3, 3)
    return values, _triangle_areas_by_face(world, owner, len(values))


def _triangle_areas_by_face(triangles, owner, face_count) -> np.ndarray:
    _, areas = triangle_normals_and_areas(triangles)
    return np.bincount(owner, weights=areas, minlength=face_count)


def world_vertices(obj) -> np.ndarray:
    """(n, 3) float64 world-space vertex positions of an Object Mode mesh, modifiers ignored."""
    positions = np.zeros(len(obj.data.vertices) * 3, dtype=np.float64)
    obj.data.vertices.foreach_get("co", positions)
    return transform_points(positions.reshape(-1, 3), obj.matrix_world)


def world_triangles(obj) -> tuple[np.ndarray, np.ndarray]:
    """(t, 3, 3) world-space triangles of an Object Mode mesh and the face index of each."""
    mesh = obj.data
    mesh.calc_loop_triangles()
    count = len(mesh.loop_triangles)
    corners = np.zeros(count * 3, dtype=np.int32)
    faces = np.zeros(count, dtype=np.int32)
    mesh.loop_triangles.foreach_get("vertices", corners)
    mesh.loop_triangles.foreach_get("polygon_index", faces)
    return world_vertices(obj)[corners.reshape(-1, 3)], faces


def face_areas(obj) -> np.ndarray:
    """World-space area of each face of an Object Mode mesh."""
    triangles, faces = world_triangles(obj)
    return _triangle_areas_by_face(triangles, faces, len(obj.data.polygons))
