"""Turning toolkit meshes (dataset_tools.mesh.LabeledMesh) into Blender mesh objects."""

import bpy
import numpy as np

from . import labels


def create_labeled_object(name, labeled_mesh, collection, palette_colors, labeled=True):
    """A new mesh object in `collection` with the mesh's triangles; with `labeled`, its class ids
    go to the semantic_class attribute (otherwise the object starts unlabeled)."""
    vertices, faces = labeled_mesh.vertices, labeled_mesh.faces
    mesh = bpy.data.meshes.new(name)
    mesh.vertices.add(len(vertices))
    mesh.vertices.foreach_set("co", vertices.astype(np.float32).ravel())
    mesh.loops.add(faces.size)
    mesh.loops.foreach_set("vertex_index", faces.astype(np.int32).ravel())
    mesh.polygons.add(len(faces))
    mesh.polygons.foreach_set("loop_start", np.arange(0, faces.size, 3, dtype=np.int32))
    mesh.update()
    mesh.validate()
    if labeled:
        labels.write_labels(mesh, labeled_mesh.labels, palette_colors)
    obj = bpy.data.objects.new(name, mesh)
    collection.objects.link(obj)
    return obj
