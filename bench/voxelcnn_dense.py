"""The voxel CNN on one room: a cube per occupied voxel (the paper's way) against the fully
convolutional pass over the whole grid with the same weights, in one run.

Run: .venv/bin/python -m bench.voxelcnn_dense --record DATA/records/<record> [--checkpoint ml/models/voxelcnn.pt]
"""

import argparse
import time
from pathlib import Path

import numpy as np
import torch

from ml import backends, checkpoints
from ml.networks import NETWORKS
from ml.voxelcnn.inputs import cubes_at
from ml.voxelcnn.scans import classify, scan_grid


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--record", required=True)
    parser.add_argument("--checkpoint", default=str(NETWORKS["voxelcnn"].shipped))
    parser.add_argument("--batch", type=int, default=1024)
    args = parser.parse_args()
    model, _ = checkpoints.load(args.checkpoint)
    model.eval()
    network = backends.load(args.checkpoint, "voxelcnn", "torch")
    grid = scan_grid(Path(args.record))
    start = time.perf_counter()
    dense = classify(network, grid.density, grid.voxel_size, grid.top)
    dense_s = time.perf_counter() - start
    start = time.perf_counter()
    inputs = grid.channels(model.config)
    cubes = np.zeros(len(grid.occupied), np.uint8)
    with torch.no_grad():
        for first in range(0, len(grid.occupied), args.batch):
            chunk = grid.occupied[first:first + args.batch]
            cubes[first:first + len(chunk)] = model(
                torch.from_numpy(cubes_at(inputs, chunk)))[:, 1:].argmax(1).numpy() + 1
    cubes_s = time.perf_counter() - start
    agree = np.mean(dense[tuple(grid.occupied.T)] == cubes)
    print(f"{grid.record}: grid {grid.density.shape}, {len(grid.occupied)} occupied voxels")
    print(f"cube per voxel (batches of {args.batch}): {cubes_s:.2f} s")
    print(f"fully convolutional, whole grid:       {dense_s:.2f} s")
    print(f"ratio cubes / dense: {cubes_s / dense_s:.1f}; the two agree on {agree:.4%} of the voxels")


if __name__ == "__main__":
    main()
