"""The one table of our networks. Each kind names its class and config, how a checkpoint
rebuilds it, and how it labels a room's grids; its shipped weights are ml/models/<kind>.pt.
Checkpoints, training, evaluate, score, predict, reconstruct and the benchmarks look a kind up
here instead of asking a class for its name. ArrangementNet labels a storey's graph, not grids.
"""

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from torch import nn

from .completion import inference as completion_labels
from .completion import network as completion
from .floorplan import network as arrangement
from .voxelcnn import network as voxelcnn
from .voxelcnn import scans as voxelcnn_labels

MODELS = Path(__file__).parent / "models"  # the shipped weights; docs/results.md gives each one's recipe


@dataclass(frozen=True)
class Network:
    kind: str  # what --model names and a checkpoint's "kind" says
    title: str
    module: type[nn.Module]
    config: type  # its config dataclass; a checkpoint's "config" is the config's to_dict()
    from_checkpoint: Callable[[dict], nn.Module]  # a checkpoint's state -> the network it describes, weights not loaded
    label_record: Callable | None = None  # (model, record folder, budget, turns, encoding) -> RoomLabels
    label_points: Callable | None = None  # (model, points (n, 3), box (low, high), name, budget, turns) -> RoomLabels

    @property
    def shipped(self) -> Path:
        """The default checkpoint of this kind."""
        return MODELS / f"{self.kind}.pt"


NETWORKS = {network.kind: network for network in (
    Network("completion", "the completion network", completion.CompletionNetwork, completion.ModelConfig,
            completion.from_checkpoint, completion_labels.label_record, completion_labels.label_points),
    Network("voxelcnn", "the voxel-CNN baseline", voxelcnn.VoxelCNN, voxelcnn.VoxelCNNConfig,
            voxelcnn.from_checkpoint, voxelcnn_labels.label_record, voxelcnn_labels.label_points),
    Network("arrangement", "ArrangementNet", arrangement.ArrangementNet, arrangement.ArrangementNetConfig,
            arrangement.from_checkpoint),
)}
GRID_LABELERS = tuple(kind for kind, network in NETWORKS.items() if network.label_record is not None)


def kind_of(model: nn.Module) -> str:
    """The kind of a network built from this table."""
    for network in NETWORKS.values():
        if isinstance(model, network.module):
            return network.kind
    raise TypeError(f"{type(model).__name__} is none of our networks ({', '.join(NETWORKS)})")
