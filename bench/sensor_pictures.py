"""Each sensor profile's synthetic scan of a generated room beside a real scan of the same kind.

One row per profile: the synthetic scan's lowest 1.5 m from above and a 0.6 m slice of it from the side,
coloured by class, then a real scan (canonical frame from the scan front end, coloured by
height) from above and from the side. The real ones are the permissively licensed scans in
tests/data/real_scans: office1.pcd (one RGB-D frame) beside rgbd, room_scan1.pcd (a rotating
laser's 360-degree scan) beside laser; none of them is a mobile LiDAR scan, so that row has the
synthetic scan only.
Run: .venv/bin/python -m bench.sensor_pictures --out docs/images/sensor_profiles.png
"""

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from dataset_tools.classes import class_colors  # noqa: E402
from dataset_tools.files import check_output, refuse_overwrite  # noqa: E402
from dataset_tools.houses.generator import generate_house  # noqa: E402
from dataset_tools.scanning.front_end import understand_scan  # noqa: E402
from dataset_tools.scanning.scanner import Scanner  # noqa: E402
from dataset_tools.scanning.sensors import SensorDraw, sense  # noqa: E402

REAL = Path(__file__).resolve().parents[1] / "tests" / "data" / "real_scans"
ROWS = [
    ("camera", SensorDraw(), None),
    ("rgbd, cropped at 1.6 m", SensorDraw("rgbd", spacing=0.02, top=1.6), "office1.pcd"),
    ("laser, 2 stations", SensorDraw("laser", spacing=0.01, stations=2), "room_scan1.pcd"),
    ("mobile, tilted 25 degrees", SensorDraw("mobile", spacing=0.01, tilt_deg=25.0), None),
]
SLICE = 0.3  # m each side of the middle: the side view's slice
BELOW = 1.5  # m above the floor: the view from above shows what lies lower (the ceiling would hide it)


def synthetic_scans(seed: int = 7):
    """{row title: (points, classes)} of the first room with a trajectory of house `seed`."""
    house = generate_house(seed, poses=150)
    scanner = Scanner(np.concatenate([r.mesh.triangles for r in house.rooms]),
                      np.concatenate([r.mesh.labels for r in house.rooms]))
    room = next(r for r in house.rooms if r.trajectories)
    corners = room.mesh.triangles.reshape(-1, 3)
    scans = {}
    for title, sensor, _ in ROWS:
        if sensor.kind == "camera":
            camera = room.trajectories[0].intrinsics.subsampled(8)
            frames = scanner.scan(room.trajectories[0], lambda f, pose, depth, points, pixels, camera=camera: (
                points, scanner.hit_classes(pose, camera, pixels)), pixel_stride=8)
            points, classes = np.concatenate([f[0] for f in frames]), np.concatenate([f[1] for f in frames])
            inside = ((points >= corners.min(axis=0) - 0.2) & (points <= corners.max(axis=0) + 0.2)).all(axis=1)
            scans[title] = points[inside], classes[inside]
        else:
            scans[title] = sense(scanner, room.trajectories[0], sensor, corners.min(axis=0), corners.max(axis=0),
                                 np.random.default_rng(0))
    return scans


def draw_views(top, side, points, colours, cmap=None):
    middle = np.median(points[:, 1])
    near = np.abs(points[:, 1] - middle) < SLICE
    below = np.flatnonzero(points[:, 2] < np.percentile(points[:, 2], 1) + BELOW)
    order = below[np.argsort(points[below, 2])]
    top.scatter(points[order, 0], points[order, 1], s=0.02, c=colours[order], cmap=cmap)
    side.scatter(points[near, 0], points[near, 2], s=0.05, c=colours[near], cmap=cmap)
    for axes in (top, side):
        axes.set_aspect("equal")
        axes.tick_params(labelsize=6)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, required=True, help="the PNG to write")
    parser.add_argument("--force", action="store_true", help="replace an existing --out")
    args = parser.parse_args(argv)
    check_output(args.out, folder=False)
    refuse_overwrite([args.out], args.force)
    palette = class_colors()
    scans = synthetic_scans()
    figure, axes = plt.subplots(len(ROWS), 4, figsize=(14, 3.2 * len(ROWS)))
    for row, (title, _, real) in enumerate(ROWS):
        points, classes = scans[title]
        draw_views(axes[row, 0], axes[row, 1], points, palette[classes])
        axes[row, 0].set_title(f"synthetic {title}: {len(points):,} points", fontsize=8)
        if real is None:
            for axis in axes[row, 2:]:
                axis.axis("off")
            continue
        layout = understand_scan(REAL / real)
        points = layout.canonical[~layout.outside]
        draw_views(axes[row, 2], axes[row, 3], points, points[:, 2], cmap="viridis")
        axes[row, 2].set_title(f"real {real}: {len(points):,} points (colour: height)", fontsize=8)
    figure.tight_layout()
    partial = args.out.with_suffix(".partial.png")
    figure.savefig(partial, dpi=90)
    partial.replace(args.out)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
