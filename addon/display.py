"""Showing class colours in the viewport without touching the artist's materials.

Solid mode can colour faces by a colour attribute instead of by material; we switch that
display setting (per 3D view, and for Workbench renders) and make `semantic_color` the active
colour attribute. Turning the display off goes back to material colours; materials are never
modified. Points (scans, predictions) show their colours through their Geometry Nodes material
in Material Preview and renders: class colours, or with the display off a scan's own colours.
"""

from . import labels, structure_objects


def apply_color_display(context, show: bool) -> None:
    color_type = 'VERTEX' if show else 'MATERIAL'
    context.scene.display.shading.color_type = color_type  # Workbench renders
    for screen in context.blend_data.screens:
        for area in screen.areas:
            for space in area.spaces:
                if space.type == 'VIEW_3D':
                    space.shading.color_type = color_type
    for obj in labels.label_meshes(context.scene):
        if labels.label_domain(obj.data) == 'POINT':
            structure_objects.show_class_colors(obj, show)
        elif show and obj.data.color_attributes.get(labels.COLOR_ATTRIBUTE) is not None:
            obj.data.color_attributes.active_color_name = labels.COLOR_ATTRIBUTE
