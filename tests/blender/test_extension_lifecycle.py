"""Install from the zip, enable, use, disable: Blender must be left exactly as it was."""

import addon_utils
import bpy
from conftest import EXTENSION_MODULE
from scene_helpers import select


def blender_state():
    """What an add-on can leave behind: classes, operators, properties, handlers, keymaps, menus."""
    keyconfig = bpy.context.window_manager.keyconfigs.addon
    return {
        "types": sorted(name for name in dir(bpy.types) if name.startswith("PSTRUCT")),
        "operators": sorted(dir(bpy.ops.pstruct)),
        "scene_properties": hasattr(bpy.types.Scene, "pstruct"),
        "handlers": {name: len(getattr(bpy.app.handlers, name)) for name in dir(bpy.app.handlers)
                     if isinstance(getattr(bpy.app.handlers, name), list)},
        "keymap_items": sorted((km.name, item.idname, getattr(item.properties, "name", ""))
                               for km in keyconfig.keymaps for item in km.keymap_items),
        "menu_draw_functions": {name: len(getattr(getattr(bpy.types, name).draw, "_draw_funcs", []))
                                for name in ("VIEW3D_MT_object", "VIEW3D_MT_edit_mesh_faces",
                                             "VIEW3D_MT_edit_mesh_vertices", "TOPBAR_MT_file_import",
                                             "TOPBAR_MT_file_export")},
    }


def test_the_installed_zip_is_the_enabled_extension():
    assert EXTENSION_MODULE in bpy.context.preferences.addons
    module = next(m for m in addon_utils.modules() if m.__name__ == EXTENSION_MODULE)
    assert module.__file__.startswith(bpy.utils.user_resource('EXTENSIONS'))


def test_disable_leaves_blender_as_it_was(empty_file):
    bpy.ops.preferences.addon_disable(module=EXTENSION_MODULE)
    before = blender_state()
    assert before["types"] == [] and not before["scene_properties"]

    bpy.ops.preferences.addon_enable(module=EXTENSION_MODULE)
    enabled = blender_state()
    assert "PSTRUCT_PT_palette" in enabled["types"] and enabled["scene_properties"]
    assert any(item[2] == "PSTRUCT_MT_class_pie" for item in enabled["keymap_items"])
    assert enabled["menu_draw_functions"] != before["menu_draw_functions"]
    bpy.ops.pstruct.add_sample_room(seed=2)
    select(bpy.data.objects)
    assert bpy.ops.pstruct.auto_label() == {'FINISHED'}
    assert bpy.ops.pstruct.assign_class(class_id=6) == {'FINISHED'}
    assert bpy.ops.pstruct.select_class(class_id=6) == {'FINISHED'}

    bpy.ops.preferences.addon_disable(module=EXTENSION_MODULE)
    assert blender_state() == before
    bpy.ops.preferences.addon_enable(module=EXTENSION_MODULE)  # for the tests that follow


def test_every_operator_is_undoable_and_documented():
    operators = [getattr(bpy.types, name) for name in dir(bpy.types) if name.startswith("PSTRUCT_OT_")]
    assert len(operators) >= 9
    for operator in operators:
        assert {'REGISTER', 'UNDO'} <= set(operator.bl_options), operator.bl_idname
        assert operator.__doc__ and operator.__doc__.strip(), operator.bl_idname
