"""Small helpers the Blender tests share: selecting objects and reading labels back."""

import bpy
import numpy as np


def select(objects, active=None):
    objects = list(objects)
    for obj in bpy.context.scene.objects:  # view_layer.objects lags behind newly linked objects
        obj.select_set(obj in objects)
    bpy.context.view_layer.objects.active = active or (objects[0] if objects else None)


def labels_of(obj) -> np.ndarray:
    mesh = obj.data
    values = np.zeros(len(mesh.polygons), dtype=np.int32)
    mesh.attributes["semantic_class"].data.foreach_get("value", values)
    return values


# attribute data type -> (field of its elements, values per element, numpy dtype)
_FIELDS = {
    'INT': ("value", 1, np.int32), 'FLOAT': ("value", 1, np.float32), 'BOOLEAN': ("value", 1, bool),
    'INT8': ("value", 1, np.int32), 'FLOAT_VECTOR': ("vector", 3, np.float32), 'FLOAT2': ("vector", 2, np.float32),
    'FLOAT_COLOR': ("color", 4, np.float32), 'BYTE_COLOR': ("color", 4, np.float32),
    'INT32_2D': ("value", 2, np.int32), 'QUATERNION': ("value", 4, np.float32),
}


def fingerprint():
    """Everything the tests expect an operator to leave alone: objects, their transforms,
    selection, visibility and every mesh attribute's values."""
    state = {"meshes": sorted(m.name for m in bpy.data.meshes)}
    for obj in bpy.data.objects:
        entry = [tuple(map(tuple, obj.matrix_world)), obj.select_get(), obj.hide_get()]
        if obj.type == 'MESH':
            for attribute in obj.data.attributes:
                field, width, dtype = _FIELDS[attribute.data_type]
                values = np.zeros(len(attribute.data) * width, dtype=dtype)
                attribute.data.foreach_get(field, values)
                entry.append((attribute.name, attribute.data_type, attribute.domain, values.tobytes()))
        state[obj.name] = entry
    return state
