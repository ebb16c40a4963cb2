"""The completion network's widths (`ModelConfig`, a checkpoint's "config") and its training
settings (`TrainConfig`), apart from the network so the command line and the onnx backend read
them without torch."""

from dataclasses import asdict, dataclass, field

# FTDF and surface channel (paper Eq. 1 and 3), then room-frame, column and line channels (ml.completion.data)
INPUT_CHANNELS = 10
# what the frame, column and line channels know: the scan's bounding box, the floor and the scan's
# footprint, or nothing (all eight zero: the scan's two channels alone)
FRAMES = ("box", "floor", "none")


@dataclass(frozen=True)
class ModelConfig:
    levels: int = 3  # coarse to fine (paper: 19, 9, 5 cm)
    classes: int = 9  # the class table, 0 = empty
    scan_channels: int = 64  # per-level scan encoder output width (4c of its blocks; paper Figure 5: 32 and 64)
    scan_blocks: int = 4  # the scan encoder is shared by all 8 groups, so capacity goes here
    dilated_blocks: int = 0  # more scan encoder blocks, their 3x3x3 convs dilated 2, 4, 8...: context across the room
    group_channels: int = 4  # c of the group subnetwork's blocks (4c out); they run 8 times per level
    prediction_channels: int = 8  # features of one group's prediction
    blocks_per_group: int = 1
    d_max: float = 3.0  # TDF truncation, voxels
    frame: str = "box"  # one of FRAMES (inputs.model_inputs)

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class TrainConfig:
    steps: int = 2000
    batch_size: int = 1  # whole rooms; a larger batch pads every room to the largest one
    learning_rate: float = 2e-3
    weight_decay: float = 1e-4
    val_every: int = 100
    tdf_weight: float = 1.0
    # empty counts less
    class_weights: list = field(default_factory=lambda: [0.3, 1.0, 1.0, 1.5, 2.0, 2.0, 1.0, 1.5, 1.0])
    teacher_forcing: bool = False
    augment: bool = True
    yaw_fraction: float = 0.25  # share of training samples also turned by a small random yaw
    preparation: str = "pad"  # or "crop"
    crop_metres: float = 3.2  # edge of the cubic crops (the paper's 3 m crops of its finer levels)
    encoding: str = "ftdf"  # or "tsdf" (the baseline's input)
    seed: int = 0
