"""Inference of a 7 x 5 x 3 m room, all three levels (20/10/5 cm), with the unrolled schedule
and the naive one (issue 5: at least 5 x faster, the unrolled one under 30 s on 2 CPU cores),
then one training step's time and peak memory on the same room.

Each measurement runs in a fresh process so its peak resident memory is its own; inference
is the best of 5 runs, the training step the best of 2.
Run: .venv/bin/python -m bench.unrolled_vs_naive
"""

import multiprocessing
import resource
import time

import torch

from ml.model import INPUT_CHANNELS, CompletionNetwork, ModelConfig

SIZES = [(35, 25, 15), (70, 50, 30), (140, 100, 60)]  # 7 x 5 x 3 m at 20, 10 and 5 cm


def _peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def measure(task: str, repeats: int) -> tuple[float, float]:
    """(best seconds, peak memory growth in MB) of `task` in this process; the best of several
    runs, because single runs on the shared 2 cores vary by a third."""
    torch.manual_seed(0)
    torch.set_num_threads(2)
    network = CompletionNetwork(ModelConfig())
    scans = [torch.rand(1, INPUT_CHANNELS, *size) for size in SIZES]
    classes = [torch.randint(0, 9, (1, *size)) for size in SIZES]
    optimizer = torch.optim.AdamW(network.parameters())
    before, best = _peak_mb(), float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        if task == "train step":
            network.train()
            outputs = network(scans)
            loss = sum(tdf.abs().mean() + torch.nn.functional.cross_entropy(logits, target)
                       for (tdf, logits), target in zip(outputs, classes))
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
        else:
            network.eval()
            with torch.inference_mode():
                network(scans, naive=task == "naive")
        best = min(best, time.perf_counter() - start)
    return best, _peak_mb() - before


def main() -> None:
    context = multiprocessing.get_context("spawn")
    results = {}
    for task in ("unrolled", "naive", "train step"):
        with context.Pool(1) as pool:
            results[task] = pool.apply(measure, (task, 2 if task == "train step" else 5))
    network = CompletionNetwork(ModelConfig())
    voxels = SIZES[-1][0] * SIZES[-1][1] * SIZES[-1][2]
    print(f"7 x 5 x 3 m room, levels {SIZES}, {sum(p.numel() for p in network.parameters())} parameters, 2 threads")
    for task, (seconds, memory) in results.items():
        print(f"  {task:10s}: {seconds:6.2f} s, peak memory +{memory:5.0f} MB ({memory * 2**20 / voxels:4.0f} B per finest voxel)")
    unrolled, naive = results["unrolled"][0], results["naive"][0]
    print(f"  unrolled inference under 30 s: {unrolled < 30}")
    print(f"  unrolled is {naive / unrolled:.1f} x faster than naive (target: at least 5 x; the paper reports about 10)")


if __name__ == "__main__":
    main()
