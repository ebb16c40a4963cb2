"""`pstruct.reconstruct` and `pstruct.reconstruct_scan`: one click from a room with an embedded
trajectory, or from an imported scan, to its structures.

The room (and the scene around it, which occludes the scanner) is written as a scene bundle and
`python -m ml reconstruct` runs on it in the toolkit's Python, which has torch (Blender's own
Python has none): scan along the trajectory, complete and label with the network, extract.
The add-on's toolkit runner shows progress in the status bar and Esc cancels; the structures
and the prediction are imported, and their files (WORK/out/rooms, reconstruction.json) are all
that stays of the run: the report names their folder. The scans, the bundle and the rest of a
run go, and all of a failed or cancelled one.
"""

import json
from pathlib import Path

import bpy
from bpy.props import BoolProperty, StringProperty

from ..dataset_tools.formats.bundles import write_bundle
from .dataset_gather import gather
from .house_objects import LAYOUT, room_collections
from .scan_operators import SOURCE
from .toolkit_process import ToolkitProcess


def toolkit_folder(python: str) -> Path | None:
    """The checkout holding ml/: the one whose .venv the toolkit's Python is (make install)."""
    # not resolve(): the venv links to the system Python
    for parent in Path(python).absolute().parents if python else []:
        if (parent / "ml" / "__main__.py").is_file():
            return parent
    return None


def _active_room(context):
    rooms = room_collections(context.scene)
    active = context.view_layer.active_layer_collection.collection
    if active in rooms:
        return active
    obj = context.active_object
    return next((room for room in rooms if obj is not None and obj.name in room.all_objects), None)


class _Reconstruction(ToolkitProcess):
    """What both reconstructions share: the toolkit checkout they run `ml reconstruct` in, the
    network's checkpoint, and what a cancel leaves."""

    checkpoint: StringProperty(name="Checkpoint", subtype='FILE_PATH',
                               description="Completion network (default: the shipped model)")

    def toolkit_python_and_folder(self, context) -> tuple[str, Path] | None:
        """(the toolkit's Python, its checkout), or None after reporting how to set it."""
        python = self.checked_toolkit_python(context, "reconstruction needs torch, which Blender's Python lacks")
        if python is None:
            return None
        folder = toolkit_folder(python)
        if folder is None:
            self.report({'ERROR'}, f"{python} is not the Python of a toolkit checkout (no ml/ above it); "
                                   "point the preference at the checkout's .venv/bin/python")
            return None
        return python, folder

    def checkpoint_arguments(self) -> list[str]:
        return ["--checkpoint", bpy.path.abspath(self.checkpoint)] if self.checkpoint else []

    def cancelled_message(self) -> str:
        return "Reconstruction cancelled; nothing was imported"


class PSTRUCT_OT_reconstruct(_Reconstruction, bpy.types.Operator):
    """Reconstruct the active room from its trajectory: scan, complete and label with the
    network, extract planes and layout, and import them as editable structures"""

    bl_idname = "pstruct.reconstruct"
    bl_label = "Reconstruct Room"
    bl_options = {'REGISTER', 'UNDO'}

    room: StringProperty(name="Room",
                         description="Room collection to reconstruct (default: the active collection's or object's)")
    import_prediction: BoolProperty(name="Import Prediction", default=True,
                                    description="Also import the labeled, completed voxels")

    def toolkit_command(self, context):
        """Check and gather the room; returns the command to run and the folder of its packages, or None after
        reporting why not."""
        found = self.toolkit_python_and_folder(context)
        if found is None:
            return None
        python, folder = found
        room = bpy.data.collections.get(self.room) if self.room else _active_room(context)
        if room is None or room not in room_collections(context.scene):
            self.report({'ERROR'}, f"No room collection {self.room!r}" if self.room else
                        "Make a room collection active (or select an object in one): it needs an embedded trajectory")
            return None
        room_id = json.loads(room[LAYOUT])["room_id"] if LAYOUT in room else room.name
        scenes, _ = gather(context.scene, bpy.data.filepath or "unsaved .blend")
        for scene in scenes:
            scene.rooms[:] = [r for r in scene.rooms if r.room_id == room_id]
        scenes = [s for s in scenes if s.rooms]
        if not scenes:
            self.report({'ERROR'}, f"Room {room.name} has no trajectory; import or generate one first")
            return None
        work = self.work_folder()
        write_bundle(work / "scene.npz", scenes)
        self._out, self._room = work / "out", room
        self.progress_title = f"Reconstructing {room.name}"
        command = [python, "-m", "ml", "reconstruct", str(work / "scene.npz"), "--out", str(self._out)]
        return command + self.checkpoint_arguments(), folder

    def toolkit_finished(self, context):
        result = json.loads((self._out / "reconstruction.json").read_text())
        for room in result["rooms"]:
            if bpy.ops.pstruct.import_structures(filepath=str(self._out / room["planes"])) != {'FINISHED'}:
                return {'CANCELLED'}
            if self.import_prediction:
                bpy.ops.pstruct.import_prediction(filepath=str(self._out / room["prediction"]))
        self.kept_outputs = (self._out / "rooms", self._out / "reconstruction.json")
        problems = [f"{r['room_id']}: {r['problem']}" for r in result["rooms"] if r["problem"]]
        if problems:
            self.report({'WARNING'}, "; ".join(problems) + f"; files in {self._out}")
        else:
            self.report({'INFO'}, f"Reconstructed {self._room.name}; files in {self._out}")
        return {'FINISHED'}


UNITS = [('AUTO', "Find", "Found from the floors' and ceilings' heights")] + [
    (u, u, f"The file's coordinates are in {u}") for u in ("m", "cm", "mm", "in", "ft")]
AXES = [('AUTO', "Find", "Found from the floors and ceilings")] + [
    (a, a, f"The file's {a} axis points up") for a in ("+x", "-x", "+y", "-y", "+z", "-z")]


class PSTRUCT_OT_reconstruct_scan(_Reconstruction, bpy.types.Operator):
    """Reconstruct the active scan: its storeys and rooms, each room's structures and each
    storey's floor plan, imported on the scan"""

    bl_idname = "pstruct.reconstruct_scan"
    bl_label = "Reconstruct Scan"
    bl_options = {'REGISTER', 'UNDO'}

    units: bpy.props.EnumProperty(name="Units", items=UNITS, description="The scan file's unit of length")
    up: bpy.props.EnumProperty(name="Up Axis", items=AXES, description="The scan file's axis that points up")

    def toolkit_command(self, context):
        found = self.toolkit_python_and_folder(context)
        if found is None:
            return None
        python, folder = found
        scan = context.active_object
        if scan is None or SOURCE not in scan or not Path(scan[SOURCE]).is_file():
            self.report({'ERROR'}, "Make an imported scan active (File > Import > Scan); its file must still be there")
            return None
        self._scan = scan.name
        self._out = self.work_folder() / "out"
        self.progress_title = f"Reconstructing {scan.name}"
        command = [python, "-m", "ml", "reconstruct", scan[SOURCE], "--out", str(self._out)]
        command += [] if self.units == 'AUTO' else ["--units", self.units]
        command += [] if self.up == 'AUTO' else ["--up", self.up]
        return command + self.checkpoint_arguments(), folder

    def toolkit_finished(self, context):
        summary = json.loads((self._out / "summary.json").read_text())
        placed = bpy.data.objects[self._scan].matrix_world.copy()  # results lie on the scan where its object is now
        before = set(bpy.data.objects)
        problems = []
        for storey in summary["storeys"]:
            if storey["floor_plan"]:
                bpy.ops.pstruct.import_floor_plan(filepath=str(self._out / storey["floor_plan"]))
            for room in storey["rooms"]:
                planes = self._out / room["folder"] / "planes.json"
                if planes.exists():
                    bpy.ops.pstruct.import_structures(filepath=str(planes))
                problems += [f"{room['id']}: {room['problem']}"] if room.get("problem") else []
        for obj in set(bpy.data.objects) - before:
            if obj.parent is None:
                obj.matrix_world = placed @ obj.matrix_world
        self.kept_outputs = (self._out,)
        rooms = sum(len(storey["rooms"]) for storey in summary["storeys"])
        message = f"Reconstructed {rooms} rooms on {len(summary['storeys'])} storeys; files in {self._out}"
        self.report({'WARNING'} if problems else {'INFO'}, "; ".join([*problems, message]))
        return {'FINISHED'}


CLASSES_TO_REGISTER = (PSTRUCT_OT_reconstruct, PSTRUCT_OT_reconstruct_scan)
