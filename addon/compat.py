"""The one place where Blender 4.2 and 5.0 differ for us.

Blender 4.4 introduced layered ("slotted") actions and 5.0 removed the old `Action.fcurves`;
an object's F-curves now live in the channel bag of its action slot.
"""

import bpy


def action_fcurves(obj):
    """The F-curves animating `obj` (empty when it has no action)."""
    animation = obj.animation_data
    if animation is None or animation.action is None:
        return []
    action = animation.action
    if bpy.app.version >= (4, 4, 0):
        from bpy_extras import anim_utils

        channelbag = anim_utils.action_get_channelbag_for_slot(action, animation.action_slot)
        return list(channelbag.fcurves) if channelbag is not None else []
    return list(action.fcurves)
