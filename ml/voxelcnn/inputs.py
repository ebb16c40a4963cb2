"""What the voxel CNN reads, in numpy: a scan's point densities on a grid, the network's input
channels of them, and the 21^3 cubes around voxels that it trains on."""

import numpy as np

from dataset_tools.dataset.grids import ROOM_MARGIN
from dataset_tools.errors import InputError
from dataset_tools.scanning.storeys import OPEN_TOP_HEIGHT

CUBE = 21  # voxels per side of a cube (paper 3.1)
HEIGHT_FRAMES = ("box", "floor")  # what the height channel is relative to (input_channels)


def density_grid(points: np.ndarray, origin, voxel_size: float, shape) -> np.ndarray:
    """(x, y, z) float32 log(1 + points per voxel): the paper's density, compressed, because a
    surface near the scanner holds a hundred times the points of one across the room."""
    index = np.floor((np.asarray(points, float) - np.asarray(origin)) / voxel_size).astype(np.int64)
    inside = ((index >= 0) & (index < np.asarray(shape))).all(axis=1)
    counts = np.zeros(tuple(shape), np.float32)
    np.add.at(counts, tuple(index[inside].T), 1.0)
    return np.log1p(counts)


def input_channels(density: np.ndarray, height: bool, top: int | None = None, frame: str = "box",
                   voxel_size: float = 0.05) -> np.ndarray:
    """(c, x, y, z) float32 network input: the density and, with `height`, each voxel's height.

    `frame` "box": between the lowest (0) and highest (1) occupied voxel of the scan, or the
    layer `top` where the room's top is known apart from the scan: a real scan that stops below
    its ceiling would make its own top the room's (on docs/results.md's real room, floor recall
    0.40 instead of 0.86). "floor": above the floor, at the grid's ROOM_MARGIN as in every
    record and real room, in units of OPEN_TOP_HEIGHT (voxels of `voxel_size` metres), which no
    scan's extent moves."""
    if frame not in HEIGHT_FRAMES:
        raise InputError(f"unknown input frame {frame!r} for the voxel CNN ({' or '.join(HEIGHT_FRAMES)}; "
                         "without a frame it is --density-only)")
    if not height:
        return density[None].astype(np.float32)
    layers = np.arange(density.shape[2], dtype=np.float32)
    if frame == "floor":
        relative = (layers - int(ROOM_MARGIN)) * np.float32(voxel_size / OPEN_TOP_HEIGHT)
    else:
        levels = np.flatnonzero((density > 0).any(axis=(0, 1)))
        low, high = (levels[0], levels[-1]) if len(levels) else (0, 0)
        high = high if top is None else top
        relative = (layers - low) / max(high - low, 1)
    return np.stack([density.astype(np.float32), np.broadcast_to(relative, density.shape)])


def cubes_at(inputs: np.ndarray, voxels: np.ndarray) -> np.ndarray:
    """(n, c, 21, 21, 21) float32: the cube of (c, x, y, z) `inputs` centred on each of
    `voxels` ((n, 3) indices), zero-padded where it reaches past the grid's border."""
    before = (CUBE - 1) // 2
    padded = np.pad(inputs, [(0, 0)] + [(before, CUBE - 1 - before)] * 3)
    offsets = np.arange(CUBE)
    i = voxels[:, 0, None, None, None] + offsets[None, :, None, None]
    j = voxels[:, 1, None, None, None] + offsets[None, None, :, None]
    k = voxels[:, 2, None, None, None] + offsets[None, None, None, :]
    return np.moveaxis(padded[:, i, j, k], 0, 1).astype(np.float32)
