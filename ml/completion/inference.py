"""Running the completion network on one room within a memory budget: whole when it fits,
otherwise in overlapping tiles along x and y.

The network is fully convolutional and its inputs carry the room-frame, column and line
channels of the whole grid, so a tile with a margin around it sees nearly what the whole room
shows it there; only its core is kept. Tiles run the whole hierarchy on aligned crops of every
level. The exact receptive field of the hierarchy (group after group, level after level) spans
several metres, so tiled results are close to, not bit-identical with, a whole-room pass; tests
measure the agreement on a real room.

Every run averages the network over the four quarter turns about the vertical axis (the
rotations training augments with): class probabilities and TDFs of the turned room are turned
back and averaged. On the default dataset's test split this lifts completion IoU from 0.896
to 0.900, walls from 0.889 to 0.894 and the class mean from 0.746 to 0.770 (the shipped
model), for about three times the time (docs/model.md; the flips of the eightfold
augmentation added nothing more on the validation split). The average is also exactly
equivariant: a turned room gets the turned prediction. `turns=1` is the single pass (the speed
benchmark times that one).

All of it is numpy: the network is a callable of either backend (`ml.backends`).
"""

import math
from pathlib import Path

import numpy as np

from dataset_tools.dataset.records import read_record, record_specs
from dataset_tools.errors import InputError

from ..room_labels import RoomLabels
from .inputs import encode_points, record_inputs

DEFAULT_BUDGET = 2 * 2**30  # bytes of working memory for one room's inference
# peak working memory per finest voxel (measured with the default model: 590 to 711 B averaging
# four turns, 460 to 547 B for one)
BYTES_PER_VOXEL = 750
MARGIN = 8  # coarsest voxels of context around every tile (1.6 m at 20 cm)
TURNS = 4  # quarter turns averaged by default
TURN_CHOICES = (1, 2, 4)  # the groups of quarter turns, so every average is equivariant under its own


class RoomTooLarge(InputError):
    """Not even the smallest tile of the room fits the memory budget."""


def needed_bytes(finest_shape) -> int:
    return int(np.prod(finest_shape)) * BYTES_PER_VOXEL


def complete(network, inputs: list[np.ndarray], budget: int = DEFAULT_BUDGET,
             turns: int = TURNS) -> list[tuple[np.ndarray, np.ndarray]]:
    """network : the completion network, loaded by `ml.backends.load`; inputs : per level
    (channels, x, y, z) float32, coarse first; turns : how many quarter turns to
    average, 1, 2 or 4 (each a group, so the average is equivariant under its turns). Returns
    per level (TDF (x, y, z) float32, classes (x, y, z) uint8)."""
    if turns not in TURN_CHOICES:
        raise InputError(f"turns is 1, 2 or 4 (quarter turns about the vertical axis to average), not {turns}")
    levels = len(inputs)
    coarse = np.array(inputs[0].shape[-3:])
    scale = 2 ** (levels - 1)
    if needed_bytes(inputs[-1].shape[-3:]) <= budget:
        return _run(network, inputs, turns)
    # the largest square core whose tile (core plus margins, full height) fits the budget
    per_column = coarse[2] * scale ** 3 * BYTES_PER_VOXEL  # one coarse (x, y) column at full height, finest voxels
    side = math.isqrt(max(0, budget // per_column))
    core = side - 2 * MARGIN
    if core < 1:
        raise RoomTooLarge(
            f"a room {coarse[2]} coarse voxels high needs {per_column * (2 * MARGIN + 1) ** 2 / 2**20:.0f} MB for its "
            f"smallest tile, over the {budget / 2**20:.0f} MB budget; raise --memory-budget or use coarser voxels")
    outputs = [(np.zeros(x.shape[-3:], np.float32), np.zeros(x.shape[-3:], np.uint8)) for x in inputs]
    for x0 in range(0, coarse[0], core):
        for y0 in range(0, coarse[1], core):
            x1, y1 = min(coarse[0], x0 + core), min(coarse[1], y0 + core)  # the tile's core, coarse voxels
            low = (max(0, x0 - MARGIN), max(0, y0 - MARGIN))
            high = (min(coarse[0], x1 + MARGIN), min(coarse[1], y1 + MARGIN))
            crops = [x[:, low[0] * 2**level:high[0] * 2**level, low[1] * 2**level:high[1] * 2**level]
                     for level, x in enumerate(inputs)]
            tile = _run(network, crops, turns)
            for level, ((tdf, classes), (tile_tdf, tile_classes)) in enumerate(zip(outputs, tile)):
                f = 2 ** level
                keep = (slice(x0 * f, x1 * f), slice(y0 * f, y1 * f))
                inner = (slice((x0 - low[0]) * f, (x1 - low[0]) * f), slice((y0 - low[1]) * f, (y1 - low[1]) * f))
                tdf[keep], classes[keep] = tile_tdf[inner], tile_classes[inner]
    return outputs


def _run(network, inputs, turns):
    """The whole hierarchy on `inputs`, averaged over `turns` quarter turns of the (x, y) plane.
    Each turned pass is added into a turned view of the sums, so nothing is turned back by copying."""
    sums = None
    for turn in range(turns):
        quarter = turn * 4 // turns
        results = network({name: np.ascontiguousarray(np.rot90(x, quarter, axes=(1, 2)))[None]
                           for name, x in zip(network.inputs, inputs)})
        levels = [(results[tdf][0, 0], results[probabilities][0])  # the outputs: per level TDF, probabilities
                  for tdf, probabilities in zip(network.outputs[::2], network.outputs[1::2])]
        if sums is None:
            sums = [(np.zeros_like(tdf), np.zeros_like(probabilities)) for tdf, probabilities in levels]
        for (tdf_sum, probability_sum), (tdf, probabilities) in zip(sums, levels):
            np.rot90(tdf_sum, quarter, axes=(0, 1))[...] += tdf
            np.rot90(probability_sum, quarter, axes=(1, 2))[...] += probabilities
        del results, levels
    return [(tdf_sum / turns, probability_sum.argmax(axis=0).astype(np.uint8)) for tdf_sum, probability_sum in sums]


def label_record(network, folder: Path, budget: int = DEFAULT_BUDGET, turns: int = TURNS,
                 encoding: str = "ftdf") -> RoomLabels:
    """A record's room completed and labeled on every level, from its scan encoded as `encoding`."""
    metadata, arrays = read_record(Path(folder))
    inputs = record_inputs(metadata, arrays, encoding, network.config["frame"])
    return _room_labels(network, inputs, record_specs(folder), metadata["id"], budget, turns)


def label_points(network, points: np.ndarray, box, name: str, budget: int = DEFAULT_BUDGET,
                 turns: int = TURNS) -> RoomLabels:
    """A scanned room completed and labeled on the grids of its `box` (floor to ceiling)."""
    inputs, specs = encode_points(points, box, frame=network.config["frame"])
    return _room_labels(network, inputs, specs, name, budget, turns)


def _room_labels(network, inputs, specs, name: str, budget: int, turns: int) -> RoomLabels:
    outputs = complete(network, inputs, budget, turns)
    return RoomLabels(name, specs, {level: classes for level, (_, classes) in enumerate(outputs)},
                      {level: tdf for level, (tdf, _) in enumerate(outputs)}, inputs[-1][0] >= 1 - 1e-6)
