"""Records as tensors: loading, the 8 x augmentation (plus small yaw), padding with a mask, crops.

A sample holds, per level (coarse to fine), the input (10, x, y, z) of `inputs.model_inputs`,
the target TDF (1, x, y, z) and the target classes (x, y, z). Level l's shape is the coarsest
shape times 2^l, and stays so through augmentation, padding and cropping.
"""

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from scipy import ndimage

from dataset_tools.dataset.grids import ftdf, surface_channel, target_tdf
from dataset_tools.dataset.records import read_dataset_json, read_record, scan_top, split_records
from dataset_tools.errors import InputError

from .inputs import model_inputs, record_inputs


@dataclass
class Sample:
    inputs: list[torch.Tensor]  # per level (10, x, y, z) float32
    tdf: list[torch.Tensor]  # per level (1, x, y, z) float32
    classes: list[torch.Tensor]  # per level (x, y, z) int64
    record: str
    top: int | None = None  # the room's top layer where the scan stopped below it (records.scan_top)


def load_sample(folder: Path, encoding: str = "ftdf", frame: str = "box") -> Sample:
    metadata, arrays = read_record(folder)
    inputs = [torch.from_numpy(x) for x in record_inputs(metadata, arrays, encoding, frame)]
    levels = range(len(metadata["levels"]))
    tdfs = [torch.from_numpy(arrays[f"target_tdf_{level}"][None].astype(np.float32)) for level in levels]
    classes = [torch.from_numpy(arrays[f"target_class_{level}"].astype(np.int64)) for level in levels]
    return Sample(inputs, tdfs, classes, metadata["id"], scan_top(metadata))


class RecordDataset(torch.utils.data.Dataset):
    """The records of one split (train, val, test or all) of a dataset folder."""

    def __init__(self, folder, split: str, encoding: str = "ftdf", augment: bool = False, yaw_deg: float = 5.0,
                 yaw_fraction: float = 0.25, seed: int = 0, frame: str = "box"):
        self.folder = Path(folder)
        data = read_dataset_json(folder)
        self.d_max = data["d_max"]
        self.voxel_sizes = [level["voxel_size"] for level in data["levels"]]
        self.records = split_records(folder, split)
        if not self.records:
            raise InputError(f"{folder}: no records in split {split!r}")
        self.encoding, self.augment, self.yaw_deg, self.yaw_fraction = encoding, augment, yaw_deg, yaw_fraction
        self.frame = frame
        self.rng = np.random.default_rng(seed)

    def __len__(self) -> int:
        return len(self.records)

    def __getitem__(self, index) -> Sample:
        sample = load_sample(self.folder / self.records[index]["path"], self.encoding, self.frame)
        if self.augment:
            # the yaw resamples the grids and recomputes their distance fields (a few tenths of a
            # second per room), so only a share of the samples get one
            yaw = float(self.rng.uniform(-self.yaw_deg, self.yaw_deg)) if self.rng.random() < self.yaw_fraction else 0.0
            sample = augment(sample, int(self.rng.integers(4)), bool(self.rng.integers(2)), yaw, self.d_max,
                             self.encoding, self.frame, self.voxel_sizes[-1])
        return sample


def augment(sample: Sample, quarter_turns: int, flip: bool, yaw_deg: float, d_max: int,
            encoding: str = "ftdf", frame: str = "box", voxel_size: float = 0.05) -> Sample:
    """Rotate every level by quarter_turns x 90 degrees about the vertical axis, flip along x,
    then turn by a small yaw (nearest resampling of occupancy and classes, distance fields
    recomputed from them, so inputs and targets stay exact encodings of the moved room)."""
    def turn(grid, axes=(0, 1)):
        grid = torch.rot90(grid, quarter_turns, dims=tuple(a + grid.dim() - 3 for a in axes))
        return torch.flip(grid, dims=(grid.dim() - 3,)) if flip else grid

    inputs = [turn(x) for x in sample.inputs]
    tdfs = [turn(t) for t in sample.tdf]
    classes = [turn(c) for c in sample.classes]
    if abs(yaw_deg) > 1e-6 and encoding == "ftdf":
        channels = []
        for level in range(len(inputs)):
            occupied = ndimage.rotate(inputs[level][0].numpy() >= 1.0 - 1e-6, yaw_deg, axes=(0, 1), reshape=False,
                                      order=0)
            field = ftdf(occupied, d_max)
            channels.append(np.stack([field / d_max, surface_channel(field, d_max)]))
            turned = ndimage.rotate(classes[level].numpy(), yaw_deg, axes=(0, 1), reshape=False, order=0)
            classes[level] = torch.from_numpy(turned.astype(np.int64))
            tdfs[level] = torch.from_numpy(target_tdf(turned > 0, d_max)[None])
        # the frame, column and line channels of the turned scan
        inputs = [torch.from_numpy(x) for x in model_inputs(channels, occupied, d_max, sample.top, frame, voxel_size)]
    return Sample(inputs, tdfs, classes, sample.record, sample.top)


@dataclass
class Batch:
    inputs: list[torch.Tensor]  # per level (n, 10, x, y, z)
    tdf: list[torch.Tensor]  # per level (n, 1, x, y, z)
    classes: list[torch.Tensor]  # per level (n, x, y, z)
    mask: list[torch.Tensor]  # per level (n, x, y, z) bool: True inside the room's own grid
    records: list[str]


def pad_batch(samples: list[Sample]) -> Batch:
    """Pad every sample to the largest of the batch (zeros: empty, unscanned), with a mask so
    padding never counts (paper 4.1.4: pad, not crop)."""
    levels = len(samples[0].inputs)
    base = np.max([s.inputs[0].shape[-3:] for s in samples], axis=0)
    inputs, tdfs, classes, masks = [], [], [], []
    for level in range(levels):
        shape = tuple(int(v) * 2 ** level for v in base)
        batch_input = torch.zeros((len(samples), samples[0].inputs[level].shape[0], *shape))
        batch_tdf = torch.zeros((len(samples), 1, *shape))
        batch_classes = torch.zeros((len(samples), *shape), dtype=torch.int64)
        batch_mask = torch.zeros((len(samples), *shape), dtype=torch.bool)
        for n, sample in enumerate(samples):
            x, y, z = sample.inputs[level].shape[-3:]
            batch_input[n, :, :x, :y, :z] = sample.inputs[level]
            batch_tdf[n, :, :x, :y, :z] = sample.tdf[level]
            batch_classes[n, :x, :y, :z] = sample.classes[level]
            batch_mask[n, :x, :y, :z] = True
        inputs.append(batch_input)
        tdfs.append(batch_tdf)
        classes.append(batch_classes)
        masks.append(batch_mask)
    return Batch(inputs, tdfs, classes, masks, [s.record for s in samples])


def crop_batch(samples: list[Sample], coarse_size, rng) -> Batch:
    """Random aligned crops of `coarse_size` coarsest voxels (finer levels: 2^l times), padded
    where a room is smaller (the paper's crop strategy, for the ablation)."""
    cropped = []
    for sample in samples:
        shape = np.array(sample.inputs[0].shape[-3:])
        size = np.minimum(coarse_size, shape)
        start = [int(rng.integers(0, s - c + 1)) for s, c in zip(shape, size)]
        cropped.append(Sample(*([_crop(grid, level, start, size) for level, grid in enumerate(grids)]
                                for grids in (sample.inputs, sample.tdf, sample.classes)), sample.record))
    return pad_batch(cropped)


def _crop(grid, level: int, start, size):
    """The window of `size` coarsest voxels from `start` of a level-`level` grid (last three axes)."""
    f = 2 ** level
    return grid[(..., *(slice(a * f, (a + c) * f) for a, c in zip(start, size)))]
