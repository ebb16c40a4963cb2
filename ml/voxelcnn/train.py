"""Training the voxel-CNN baseline on our datasets (`python -m ml train --model voxelcnn`).

A record's scan (scan.ply: points and the class of the face each hit) becomes, on the record's
finest grid, a density grid and majority labels; cubes are cut around random occupied voxels
(empty voxels are never trained on or scored, as in the paper), turned by the 8 rotations and
flips about the vertical. Adam with weight decay 0.001, batches of 256 cubes (their settings).
"""

from dataclasses import asdict
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from tqdm import tqdm

from dataset_tools.dataset.records import split_records
from dataset_tools.errors import InputError

from ..training_loop import Run, descend, run_training
from .config import VoxelCNNConfig, VoxelCNNTrainConfig
from .inputs import cubes_at
from .network import VoxelCNN
from .scans import ScanGrid, scan_grid


def sample_batch(grids: list[ScanGrid], inputs: list[np.ndarray], size: int, rng, augment: bool):
    """(cubes (b, c, 21, 21, 21), labels (b,)) around random occupied voxels of random rooms;
    `inputs` are the grids' `input_channels`."""
    rooms = rng.integers(0, len(grids), size)
    cubes, labels = [], []
    for room in np.unique(rooms):
        grid = grids[room]
        voxels = grid.occupied[rng.integers(0, len(grid.occupied), int((rooms == room).sum()))]
        cubes.append(cubes_at(inputs[room], voxels))
        labels.append(grid.labels[tuple(voxels.T)])
    cubes, labels = torch.from_numpy(np.concatenate(cubes)), torch.from_numpy(np.concatenate(labels).astype(np.int64))
    if augment:  # one of the 8 turns and flips about the vertical (z) axis for the whole batch
        cubes = torch.rot90(cubes, int(rng.integers(0, 4)), dims=(2, 3))
        if rng.random() < 0.5:
            cubes = torch.flip(cubes, dims=(2,))
    return cubes, labels


def validation_loss(model, grids: list[ScanGrid]) -> float:
    total, count = 0.0, 0
    with torch.no_grad():
        for grid in grids:
            logits = model.dense(torch.from_numpy(grid.channels(model.config))[None])
            at = tuple(grid.occupied.T)
            total += float(F.cross_entropy(logits[(slice(None), *at)].T,
                                           torch.from_numpy(grid.labels[at].astype(np.int64)), reduction="sum"))
            count += len(grid.occupied)
    return total / max(count, 1)


def train_voxelcnn(data, out, config: VoxelCNNTrainConfig = VoxelCNNTrainConfig(),
                   model_config: VoxelCNNConfig = VoxelCNNConfig(), progress: bool = True) -> Path:
    """Train on `data`/train, validate on `data`/val; best.pt, last.pt (resumed), log.csv, curves.png."""
    data, out = Path(data), Path(out)
    out.mkdir(parents=True, exist_ok=True)
    torch.manual_seed(config.seed)
    folders = {split: [data / r["path"] for r in split_records(data, split)] for split in ("train", "val")}
    train_grids = [scan_grid(f) for f in tqdm(folders["train"], desc="reading scans", unit="room",
                                              disable=not progress)]
    if not train_grids:
        raise InputError(f"{data}: no training records")
    val_grids = [scan_grid(f) for f in (folders["val"] or folders["train"])[: config.val_rooms]]
    model = VoxelCNN(model_config)
    inputs = [grid.channels(model.config) for grid in train_grids]

    def step(network, optimizer, index, rng):
        cubes, labels = sample_batch(train_grids, inputs, config.batch_size, rng, config.augment)
        return (descend(optimizer, F.cross_entropy(network(cubes), labels)),)

    def validate(network):
        network.eval()
        return validation_loss(network, val_grids)

    run = Run(out, config.steps, config.val_every, config.seed, "training voxel CNN", ylabel="loss (cross-entropy)",
              extra={"train_config": asdict(config)})
    return run_training(run, model, lambda network: torch.optim.Adam(network.parameters(), lr=config.learning_rate,
                                                                      weight_decay=config.weight_decay),
                        step, validate, progress)
