"""Blender objects for scans, predictions and structures: labeled point clouds drawn through
Geometry Nodes, room layouts as closed n-gon meshes with class materials, and planes back out of them."""

import bpy
import numpy as np

from ..dataset_tools.classes import CEILING, FLOOR, SLANTED_CEILING, WALL, WINDOW
from ..dataset_tools.formats.structures import class_name
from . import labels

POINTS_NODE_GROUP = "PStruct Labeled Points"
POINTS_MODIFIER = "Labeled points"
SCAN_COLOR = "scan_color"  # BYTE_COLOR point attribute: a scan's own colours, as the file has them
COLLECTIONS = {WALL: "Walls", FLOOR: "Floors", CEILING: "Ceilings", SLANTED_CEILING: "Slanted ceilings",
               WINDOW: "Windows"}


def class_material(label: int, palette_colors: np.ndarray):
    """One material per class, its viewport and base colour the palette's."""
    name = f"PStruct {class_name(label)}"
    material = bpy.data.materials.get(name) or bpy.data.materials.new(name)
    color = (*palette_colors[label if label < len(palette_colors) else 0], 1.0)
    material.diffuse_color = color
    return material


def _attribute_material(name: str, attribute_name: str):
    """A material whose base colour is a point attribute (shown in Material Preview and renders)."""
    material = bpy.data.materials.get(name)
    if material is None:
        material = bpy.data.materials.new(name)
        if bpy.app.version < (5, 0, 0):  # node trees are always on from 5.0, where the switch is deprecated
            material.use_nodes = True
        tree = material.node_tree
        attribute = tree.nodes.new("ShaderNodeAttribute")
        attribute.attribute_name = attribute_name
        shader = tree.nodes.get("Principled BSDF") or tree.nodes.new("ShaderNodeBsdfPrincipled")
        tree.links.new(attribute.outputs["Color"], shader.inputs["Base Color"])
    return material


def points_material():
    """Shows each point in its class colour (the labels' colour attribute)."""
    return _attribute_material("PStruct class colours", labels.COLOR_ATTRIBUTE)


def scan_colors_material():
    """Shows each point of a scan in its own colour (SCAN_COLOR)."""
    return _attribute_material("PStruct scan colours", SCAN_COLOR)


def points_node_group():
    """Geometry Nodes: the vertices as points of a given radius in a given material (class colours
    unless told otherwise). A mesh's loose vertices don't show in Object Mode; these points do."""
    group = bpy.data.node_groups.get(POINTS_NODE_GROUP)
    if group is not None and "Material" in group.interface.items_tree:
        return group
    if group is not None:  # made by an earlier version, without the Material input: keep it for its users
        group.name = f"{POINTS_NODE_GROUP} (old)"
    group = bpy.data.node_groups.new(POINTS_NODE_GROUP, 'GeometryNodeTree')
    group.interface.new_socket("Geometry", in_out='INPUT', socket_type='NodeSocketGeometry')
    radius_socket = group.interface.new_socket("Radius", in_out='INPUT', socket_type='NodeSocketFloat')
    radius_socket.default_value = 0.025
    material_socket = group.interface.new_socket("Material", in_out='INPUT', socket_type='NodeSocketMaterial')
    material_socket.default_value = points_material()
    group.interface.new_socket("Geometry", in_out='OUTPUT', socket_type='NodeSocketGeometry')
    nodes, links = group.nodes, group.links
    source, sink = nodes.new("NodeGroupInput"), nodes.new("NodeGroupOutput")
    to_points = nodes.new("GeometryNodeMeshToPoints")
    material = nodes.new("GeometryNodeSetMaterial")
    links.new(source.outputs["Geometry"], to_points.inputs["Mesh"])
    links.new(source.outputs["Radius"], to_points.inputs["Radius"])
    links.new(to_points.outputs["Points"], material.inputs["Geometry"])
    links.new(source.outputs["Material"], material.inputs["Material"])
    links.new(material.outputs["Geometry"], sink.inputs["Geometry"])
    return group


def _input(modifier, name: str) -> str:
    return modifier.node_group.interface.items_tree[name].identifier


def create_points_object(name, points: np.ndarray, classes: np.ndarray, radius: float, palette_colors, collection,
                         colors: np.ndarray | None = None):
    """One object: a vertex per point (coordinates as given, the object untransformed) with its
    class (`semantic_class`, INT on POINT) and class colour, and with `colors` ((n, 3) uint8 RGB)
    the scan's own colours (SCAN_COLOR), drawn as points of `radius`. Arrays go in with
    foreach_set, so a million points take a fraction of a second."""
    mesh = bpy.data.meshes.new(name)
    mesh.vertices.add(len(points))
    mesh.vertices.foreach_set("co", np.ascontiguousarray(points, dtype=np.float32).ravel())
    if colors is not None:
        rgba = np.ones((len(points), 4), np.float32)
        rgba[:, :3] = np.asarray(colors, np.float32) / 255.0
        mesh.color_attributes.new(SCAN_COLOR, 'BYTE_COLOR', 'POINT').data.foreach_set("color_srgb", rgba.ravel())
    labels.write_labels(mesh, np.asarray(classes, np.int32), palette_colors)
    obj = bpy.data.objects.new(name, mesh)
    collection.objects.link(obj)
    modifier = obj.modifiers.new(POINTS_MODIFIER, 'NODES')
    modifier.node_group = points_node_group()
    modifier[_input(modifier, "Radius")] = radius
    return obj


def show_class_colors(obj, show: bool) -> None:
    """Draw a points object in its class colours, or (`show` off) in its scan's own colours if it has them."""
    modifier = obj.modifiers.get(POINTS_MODIFIER)
    if modifier is None or modifier.type != 'NODES' or modifier.node_group is None \
            or "Material" not in modifier.node_group.interface.items_tree:
        return
    own = not show and obj.data.color_attributes.get(SCAN_COLOR) is not None
    modifier[_input(modifier, "Material")] = scan_colors_material() if own else points_material()
    obj.update_tag()


def create_polygon_object(name, vertices: np.ndarray, polygons: list[list[int]], face_labels, palette_colors,
                          collection, thickness: float = 0.0):
    """A mesh of n-gons with shared vertices, `semantic_class` per face, one material slot per
    class present; with `thickness`, a Solidify modifier outwards (normals point into the room)."""
    mesh = bpy.data.meshes.new(name)
    mesh.vertices.add(len(vertices))
    mesh.vertices.foreach_set("co", np.ascontiguousarray(vertices, dtype=np.float32).ravel())
    sizes = np.array([len(p) for p in polygons], dtype=np.int32)
    mesh.loops.add(int(sizes.sum()))
    mesh.loops.foreach_set("vertex_index", np.concatenate([np.asarray(p, np.int32) for p in polygons]))
    mesh.polygons.add(len(polygons))
    mesh.polygons.foreach_set("loop_start", np.r_[0, np.cumsum(sizes)[:-1]].astype(np.int32))
    mesh.update()
    mesh.validate()
    face_labels = np.asarray(face_labels, dtype=np.int32)
    labels.write_labels(mesh, face_labels, palette_colors)
    mesh.color_attributes.active_color_name = labels.COLOR_ATTRIBUTE  # Solid mode's Attribute colours show classes
    present = sorted(set(face_labels.tolist()))
    for label in present:
        mesh.materials.append(class_material(label, palette_colors))
    mesh.polygons.foreach_set("material_index", np.searchsorted(present, face_labels).astype(np.int32))
    obj = bpy.data.objects.new(name, mesh)
    collection.objects.link(obj)
    if thickness > 0:
        solidify = obj.modifiers.new("Wall thickness", 'SOLIDIFY')
        solidify.thickness = thickness
        solidify.offset = -1.0  # away from the normal: into the wall, the room keeps its size
    return obj


def read_faces(obj) -> tuple[np.ndarray, list[list[int]], np.ndarray]:
    """(world vertices, polygons, semantic_class per face) of a mesh object, modifiers ignored."""
    polygons = [list(p.vertices) for p in obj.data.polygons]
    return labels.world_vertices(obj), polygons, labels.read_labels(obj.data)
