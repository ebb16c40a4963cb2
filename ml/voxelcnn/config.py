"""The voxel CNN's widths (`VoxelCNNConfig`, a checkpoint's "config") and its training settings,
apart from the network so the command line and the onnx backend read them without torch."""

from dataclasses import asdict, dataclass

from dataset_tools.classes import NUM_CLASSES


@dataclass(frozen=True)
class VoxelCNNConfig:
    channels: tuple = (16, 32, 64, 64)  # feature maps per block (not given in the paper)
    height: bool = True  # a relative-height input channel beside the density (module docstring)
    frame: str = "box"  # what the height is relative to: the scan's extent, or the floor (inputs.input_channels)
    classes: int = NUM_CLASSES

    def to_dict(self) -> dict:
        return {**asdict(self), "channels": list(self.channels)}


@dataclass(frozen=True)
class VoxelCNNTrainConfig:
    steps: int = 3000
    batch_size: int = 256  # paper 3.2
    learning_rate: float = 1e-3
    weight_decay: float = 0.001  # paper 3.2
    val_every: int = 500
    val_rooms: int = 6  # validation rooms scored densely each time
    augment: bool = True
    seed: int = 0
