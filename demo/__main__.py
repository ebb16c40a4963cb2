"""`make demo`: build a room in headless Blender, auto-label it, save and render it.

Outputs in demo/out/: room.blend (the labeled room), room.png (class colours) and a table of
the auto-label's accuracy against the room's true labels.
"""

import shutil
import sys
from pathlib import Path

import numpy as np

from dataset_tools.classes import BY_ID, PERMANENT_IDS
from dataset_tools.sample_room import sample_room
from tools import blender_session

from .render import render_class_colors

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "demo" / "out"


def main() -> int:
    OUT.mkdir(parents=True, exist_ok=True)
    user_dir = OUT / "blender_user"  # throwaway Blender configuration, never the person's own
    shutil.rmtree(user_dir, ignore_errors=True)
    print("Installing the extension into a throwaway Blender user directory...")
    bpy = blender_session.start(user_dir, ROOT / "dist")
    bpy.ops.wm.read_homefile(use_empty=True)

    seed = 0
    print("Building the sample room (unlabeled) and auto-labeling it...")
    bpy.ops.pstruct.add_sample_room(seed=seed)
    for obj in bpy.context.scene.objects:
        obj.select_set(True)
    bpy.ops.pstruct.auto_label()
    bpy.context.scene.pstruct.show_colors = True

    print_accuracy(bpy, {part.name: part.mesh.labels for part in sample_room(seed)})
    blend = OUT / "room.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend))
    png = render_class_colors(bpy, OUT / "room.png")
    bpy.ops.wm.save_as_mainfile(filepath=str(blend))  # without the render camera
    shutil.rmtree(user_dir, ignore_errors=True)
    print(f"Wrote {blend.relative_to(ROOT)} and {png.relative_to(ROOT)}")
    return 0


def print_accuracy(bpy, truth) -> None:
    """Per-class area (m^2) labeled by auto-label vs the room's true labels."""
    true_area = np.zeros(9)
    correct_area = np.zeros(9)
    for obj in bpy.context.scene.objects:
        values = np.zeros(len(obj.data.polygons), dtype=np.int32)
        obj.data.attributes["semantic_class"].data.foreach_get("value", values)
        areas = np.array([p.area for p in obj.data.polygons])
        expected = truth[obj.name]
        true_area += np.bincount(expected, weights=areas, minlength=9)
        correct_area += np.bincount(expected, weights=areas * (values == expected), minlength=9)
    print(f"{'class':<16}{'true m2':>9}{'correct':>9}")
    for class_id in range(1, 9):
        if true_area[class_id]:
            print(f"{BY_ID[class_id].name:<16}{true_area[class_id]:9.2f}{correct_area[class_id] / true_area[class_id]:9.1%}")
    permanent = list(PERMANENT_IDS)
    print(f"permanent structure labeled correctly: {correct_area[permanent].sum() / true_area[permanent].sum():.1%} of its area")


if __name__ == "__main__":
    sys.exit(main())
