"""Inference of a 7 x 5 x 3 m room, all three levels (20/10/5 cm), with the unrolled schedule
and the naive one (issue 5: at least 5 x faster, the unrolled one under 30 s on 2 CPU cores).

Run: .venv/bin/python -m bench.unrolled_vs_naive
"""

import time

import torch

from ml.model import CompletionNetwork, ModelConfig


def timed(network, scans, naive: bool, repeats: int = 2) -> float:
    best = float("inf")
    with torch.inference_mode():
        for _ in range(repeats):
            start = time.perf_counter()
            network(scans, naive=naive)
            best = min(best, time.perf_counter() - start)
    return best


def main() -> None:
    torch.manual_seed(0)
    torch.set_num_threads(2)
    config = ModelConfig()
    network = CompletionNetwork(config).eval()
    sizes = [(35, 25, 15), (70, 50, 30), (140, 100, 60)]  # 7 x 5 x 3 m at 20, 10 and 5 cm
    scans = [torch.rand(1, 2, *size) for size in sizes]
    unrolled = timed(network, scans, naive=False)
    naive = timed(network, scans, naive=True)
    print(f"7 x 5 x 3 m room, levels {sizes}, {sum(p.numel() for p in network.parameters())} parameters, "
          f"{torch.get_num_threads()} threads")
    print(f"  unrolled: {unrolled:6.2f} s   (target < 30 s)")
    print(f"  naive:    {naive:6.2f} s")
    print(f"  unrolled is {naive / unrolled:.1f} x faster (target: at least 5 x; the paper reports about 10)")


if __name__ == "__main__":
    main()
