"""`make demo`: generate a labeled house in headless Blender, with its scanner trajectories,
check auto-label against its true labels, save it, render each storey, export it as a training
dataset with the add-on's one-click export, then complete and label every room's scan with the
shipped default model and compare it with the truth.

Outputs in demo/out/: house.blend (the house, trajectories embedded as cameras),
house_storey_<k>.png (class colours, trajectories in magenta), dataset/ (one record per room),
record_slices/ (PNG slices of one record's input and target) and prediction/ (per room a
top-down picture of target vs prediction, the confusion matrix, results.md).
"""

import shutil
import sys
from pathlib import Path

import numpy as np

from dataset_tools.auto_label import propose_labels
from dataset_tools.classes import BY_ID, PERMANENT_IDS
from dataset_tools.house_generator import generate_house
from dataset_tools.inspect import describe
from dataset_tools.mesh import face_normals_and_areas
from dataset_tools.record_pictures import write_slices
from ml.checkpoints import DEFAULT_CHECKPOINT
from ml.evaluate import evaluate
from ml.metrics import markdown
from tools import blender_session

from .render import render_class_colors, trajectory_tubes

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "demo" / "out"
SEED = 6  # an L-shaped room, an attic with slanted ceilings and dormers, open and closed doors


def main() -> int:
    OUT.mkdir(parents=True, exist_ok=True)
    user_dir = OUT / "blender_user"  # throwaway Blender configuration, never the person's own
    shutil.rmtree(user_dir, ignore_errors=True)
    print("Installing the extension into a throwaway Blender user directory...")
    bpy = blender_session.start(user_dir, ROOT / "dist")
    bpy.ops.wm.read_homefile(use_empty=True)

    print(f"Generating house {SEED} in Blender (pstruct.generate_house)...")
    bpy.ops.pstruct.generate_house(seed=SEED)
    print_auto_label_check(generate_house(SEED))
    bpy.context.scene.pstruct.show_colors = True
    blend = OUT / "house.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend))

    house = bpy.data.collections[f"House {SEED}"]
    written = []
    for storey in sorted(house.children, key=lambda c: c.name):
        cameras = [o for o in storey.all_objects if o.type == 'CAMERA']
        tubes = trajectory_tubes(bpy, cameras)
        meshes = [o for o in storey.all_objects if o.type == 'MESH']
        index = storey.name.rsplit(" ", 1)[-1]
        written.append(render_class_colors(bpy, OUT / f"house_storey_{index}.png", meshes))
        for tube in tubes:
            bpy.data.meshes.remove(tube.data)
    print("Exporting the training dataset (pstruct.export_dataset)...")
    bpy.context.preferences.addons[blender_session.EXTENSION_MODULE].preferences.toolkit_python = sys.executable
    dataset = OUT / "dataset"
    bpy.ops.pstruct.export_dataset(directory=str(dataset), overwrite=True)
    record = sorted((dataset / "records").iterdir())[0]
    shutil.rmtree(OUT / "record_slices", ignore_errors=True)
    slices = write_slices(record, OUT / "record_slices")
    shutil.rmtree(user_dir, ignore_errors=True)
    print(describe(dataset))
    print("Completing and labeling every room's scan with the default model (python -m ml evaluate)...")
    prediction = OUT / "prediction"
    shutil.rmtree(prediction, ignore_errors=True)
    print(markdown(evaluate(dataset, DEFAULT_CHECKPOINT, "all", prediction, pictures=1000)))
    print("Wrote " + ", ".join(str(p.relative_to(ROOT)) for p in [blend, *written, dataset, *slices, prediction]))
    return 0


def print_auto_label_check(house) -> None:
    """How much of each class's area the geometric auto-label gets right on this house."""
    true_area, correct_area = np.zeros(9), np.zeros(9)
    for room in house.rooms:
        mesh = room.mesh
        proposed = propose_labels(mesh.triangles)
        _, areas = face_normals_and_areas(mesh.triangles)
        true_area += np.bincount(mesh.labels, weights=areas, minlength=9)
        correct_area += np.bincount(mesh.labels, weights=areas * (proposed == mesh.labels), minlength=9)
    print(f"Auto-label against the true labels ({len(house.rooms)} rooms):")
    print(f"  {'class':<16}{'true m2':>9}{'correct':>9}")
    for class_id in range(1, 9):
        if true_area[class_id]:
            print(f"  {BY_ID[class_id].name:<16}{true_area[class_id]:9.1f}{correct_area[class_id] / true_area[class_id]:9.1%}")
    permanent = list(PERMANENT_IDS)
    print(f"  permanent structure: {correct_area[permanent].sum() / true_area[permanent].sum():.1%} of its area labeled correctly")


if __name__ == "__main__":
    sys.exit(main())
