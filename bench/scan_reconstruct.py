"""A whole building's scan through `ml reconstruct`: time and peak memory against the targets.

A synthetic two-storey building (dataset_tools.scanning.building_scan: 30 x 20 m, rooms,
doorways, furniture, a staircase) is written as a scanner would leave it: in millimetres, Y up,
turned 20 degrees and far from the origin, as a binary PLY. Then, each in a process of its own
so that its peak memory is its own:
- the front end alone (read, frame, storeys, rooms) on 1 M points (target: under 30 s);
- `python -m ml reconstruct` on 0.8 M points (targets: under 10 minutes, peak memory under 8 GB).

    .venv/bin/python -m bench.scan_reconstruct [--points 800000] [--front-points 1000000]
"""

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from dataset_tools.formats.ply import write_point_cloud
from dataset_tools.scanning.building_scan import building_scan

TARGETS = {"front end": 30.0, "reconstruct": 600.0}  # seconds
MEMORY_TARGET = 8.0  # GB
FRONT_END = """
import sys, time
from dataset_tools.scanning.front_end import understand_scan
start = time.perf_counter()
layout = understand_scan(sys.argv[1])
print(time.perf_counter() - start, len(layout.storeys), len(layout.rooms), layout.frame.units, layout.frame.up_axis)
"""


def as_scanner_file(points: np.ndarray, path: Path) -> np.ndarray:
    """The building's canonical points written in millimetres with Y up, turned 20 degrees about
    up and moved 120 m away; returns the 4x4 that made them (canonical -> file)."""
    c, s = np.cos(np.radians(20)), np.sin(np.radians(20))
    turn = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    y_up = np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]])  # canonical z -> file y
    linear = 1000.0 * y_up @ turn
    offset = np.array([120_000.0, 3_000.0, -45_000.0])
    write_point_cloud(path, points @ linear.T + offset, np.zeros(len(points), np.uint8))
    matrix = np.eye(4)
    matrix[:3, :3], matrix[:3, 3] = linear, offset
    return matrix


def run(command: list[str]) -> tuple[str, float, float]:
    """(stdout, seconds, peak GB) of `command` in a child process."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    start = time.perf_counter()
    result = subprocess.run(command, capture_output=True, text=True)
    seconds = time.perf_counter() - start
    if result.returncode != 0:
        raise SystemExit(f"{' '.join(command)} failed:\n{result.stderr[-3000:]}")
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    return result.stdout, seconds, max(peak, before) / 1024**2


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=800_000, help="points of the reconstructed scan")
    parser.add_argument("--front-points", type=int, default=1_000_000, help="points of the front end's scan")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="scan-bench-") as work:
        work = Path(work)
        rows = []
        for name, count in (("front end", args.front_points), ("reconstruct", args.points)):
            points, storey, room = building_scan(args.seed, storeys=2, size=(30.0, 20.0), points=count)
            path = work / f"building_{count}.ply"
            as_scanner_file(points, path)
            truth = f"{len(np.unique(storey[storey >= 0]))} storeys, {len(np.unique(room[room >= 0]))} rooms"
            if name == "front end":
                stdout, _, peak = run([sys.executable, "-c", FRONT_END, str(path)])
                seconds, storeys, rooms, units, up = stdout.split()
                found = f"{storeys} storeys, {rooms} rooms, {units}, {up} up"
                seconds = float(seconds)
            else:
                out = work / "out"
                _, seconds, peak = run([sys.executable, "-m", "ml", "reconstruct", str(path), "--out", str(out)])
                summary = json.loads((out / "summary.json").read_text())
                rooms = [room for storey in summary["storeys"] for room in storey["rooms"]]
                walls = sum(room["planes"]["wall"] for room in rooms)
                layouts = sum(room["layout"] for room in rooms)
                plans = sum(storey["floor_plan"] is not None for storey in summary["storeys"])
                found = (f"{len(summary['storeys'])} storeys, {len(rooms)} rooms ({layouts} with a layout, "
                         f"{walls} walls), {plans} plans, {summary['input']['units']}, "
                         f"{summary['input']['up_axis']} up")
            rows.append((name, count, seconds, peak, truth, found))
            print(f"{name}: {count:,} points, {seconds:.1f} s ({seconds / TARGETS[name]:.2f} x the "
                  f"{TARGETS[name]:.0f} s target), peak {peak:.2f} GB ({peak / MEMORY_TARGET:.2f} x 8 GB); "
                  f"truth {truth}; found {found}", flush=True)
    print("\n| stage | points | seconds | against target | peak memory | truth | found |")
    print("|---|---:|---:|---:|---:|---|---|")
    for name, count, seconds, peak, truth, found in rows:
        print(f"| {name} | {count:,} | {seconds:.1f} | {seconds / TARGETS[name]:.2f} x {TARGETS[name]:.0f} s "
              f"| {peak:.2f} GB | {truth} | {found} |")


if __name__ == "__main__":
    main()
