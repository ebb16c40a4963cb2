"""`pstruct.export_dataset`: one click from a labeled scene with trajectories to a training set.

The add-on gathers triangles, labels and poses (dataset_gather), writes them as a scene bundle
and runs the toolkit's own `python -m dataset_tools export` on it through the add-on's toolkit
runner, in Blender's own Python with the extension's scipy and embreex wheels: progress in the
status bar, Esc cancels (finished records stay, and the next export resumes).
"""

from pathlib import Path

import bpy
from bpy.props import BoolProperty, EnumProperty, FloatVectorProperty, IntProperty, StringProperty

from ..dataset_tools.formats.bundles import write_bundle
from ..dataset_tools.scanning.sensors import SENSORS
from .dataset_gather import gather
from .toolkit_process import ToolkitProcess


class PSTRUCT_OT_export_dataset(ToolkitProcess, bpy.types.Operator):
    """Export every room collection that has a trajectory as training records (scans, targets)"""

    bl_idname = "pstruct.export_dataset"
    bl_label = "Export Dataset"
    bl_options = {'REGISTER', 'UNDO'}

    directory: StringProperty(name="Dataset Folder", subtype='DIR_PATH')
    voxel_sizes: FloatVectorProperty(name="Voxel Sizes", size=3, default=(0.2, 0.1, 0.05), min=0.005, unit='LENGTH',
                                     description="Coarse to fine, each half the previous")
    pixel_stride: IntProperty(name="Pixel Stride", default=2, min=1, max=8,
                              description="Trace every n-th pixel each way")
    scanner_model: BoolProperty(name="Scanner Model",
                                description="Depth noise, dropout at grazing angles and on glass, pose drift")
    sensors: EnumProperty(name="Sensors", options={'ENUM_FLAG'}, default={"camera"},
                          items=[(kind, "RGB-D" if kind == "rgbd" else kind.title(), what.capitalize())
                                 for kind, what in SENSORS.items()],
                          description="Sensor profiles each record draws one of, with its point spacing and height "
                                      "crop")
    overwrite: BoolProperty(name="Replace Existing Dataset", description="Replace a finished dataset in the folder")

    progress_title = "Exporting dataset"

    def invoke(self, context, event):
        context.window_manager.fileselect_add(self)
        return {'RUNNING_MODAL'}

    def toolkit_command(self, context):
        """Check and gather; returns the command's arguments, or None after reporting why not."""
        if not self.directory:
            self.report({'ERROR'}, "Choose a dataset folder")
            return None
        if not self.sensors:
            self.report({'ERROR'}, "Choose at least one sensor")
            return None
        scenes, report = gather(context.scene, bpy.data.filepath or "unsaved .blend")
        if report["rooms_without_trajectory"]:
            self.report({'WARNING'}, f"{len(report['rooms_without_trajectory'])} rooms have no trajectory "
                                     "and are skipped: " + ", ".join(report["rooms_without_trajectory"][:5]))
        if report["unlabeled_faces"]:
            self.report({'WARNING'}, f"{report['unlabeled_faces']} faces are unlabeled (class 0); they count as empty "
                                     "in the targets")
        if not scenes:
            self.report({'ERROR'}, "No room collection has a trajectory; import or generate one first")
            return None
        bundle = self.work_folder() / "scene.npz"
        write_bundle(bundle, scenes)
        self._out = Path(bpy.path.abspath(self.directory)).absolute()  # the command runs in another folder
        command = ["-m", "dataset_tools", "export", str(bundle), "--out", str(self._out),
                   "--voxel-sizes", *[f"{v:.6g}" for v in self.voxel_sizes], "--pixel-stride", str(self.pixel_stride)]
        if self.scanner_model:
            command.append("--scanner-model")
        command += ["--sensor", *[kind for kind in SENSORS if kind in self.sensors]]
        if self.overwrite:
            command.append("--force")
        return command

    def cancelled_message(self) -> str:
        return f"Export cancelled; finished records stay in {self._out} and the next export resumes"

    def toolkit_finished(self, context):
        self.report({'INFO'}, f"Dataset written to {self._out}")
        return {'FINISHED'}


CLASSES_TO_REGISTER = (PSTRUCT_OT_export_dataset,)
