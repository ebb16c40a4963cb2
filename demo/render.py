"""Workbench renders of labeled scenes in class colours, as a doll's house seen from above.

Back-face culling hides the walls and ceilings that face away from the camera, so a camera
outside the room looks in over the near walls.
"""

import os
from pathlib import Path

import numpy as np


def render_class_colors(bpy, path: Path, resolution=(1280, 960)) -> Path:
    """Render the scene's meshes in class colours from a camera above a corner; returns `path`."""
    scene = bpy.context.scene
    points = np.concatenate([
        np.array([obj.matrix_world @ v.co for v in obj.data.vertices])
        for obj in scene.objects if obj.type == 'MESH' and len(obj.data.vertices)
    ])
    low, high = points.min(axis=0), points.max(axis=0)
    center, size = (low + high) / 2, float(np.linalg.norm(high - low))
    camera = bpy.data.objects.new("Demo camera", bpy.data.cameras.new("Demo camera"))
    scene.collection.objects.link(camera)
    camera.location = tuple(center + np.array([0.45, -0.85, 1.1]) * size)
    from mathutils import Vector  # Blender's own module: only importable once bpy is loaded

    camera.rotation_euler = (Vector(center) - camera.location).to_track_quat('-Z', 'Y').to_euler()
    camera.data.lens = 40
    scene.camera = camera
    scene.render.engine = 'BLENDER_WORKBENCH'
    shading = scene.display.shading
    shading.light, shading.color_type, shading.show_backface_culling = 'STUDIO', 'VERTEX', True
    shading.show_cavity = True
    scene.render.resolution_x, scene.render.resolution_y = resolution
    scene.render.film_transparent = False
    partial = path.with_name(path.stem + ".partial.png")
    scene.render.filepath = str(partial)
    bpy.ops.render.render(write_still=True)
    os.replace(partial, path)
    bpy.data.objects.remove(camera)
    return path
