"""Label the PCL room scans (tests/data/real_scans, BSD-3-Clause) per point for `bench.real_scans`.

A person placed the planes below by looking at the scan in its room's own frame (as `ml predict
SCAN` finds it: floor at z = 0, walls along the axes) and the rules give every point its class:
- within 5 cm of the floor: floor; above `ceiling_from`: ceiling;
- within the wall bands (x or y ranges, metres): wall;
- inside the walls, between floor and ceiling: object (tables, shelves, the robot that carries the
  scanner, and the tall cabinets in the room);
- outside the walls (glimpses through the openings) or past `far` along x, where the scan is too
  sparse to tell: no label, left out of every score.
Doors and windows are not told apart: closed, they lie in the wall bands and count as wall.

Written as the add-on's *Export Labeled Scan* writes a scan (x, y, z in the file's frame and
units, `semantic_class`), so the file also opens in Blender to check or correct the labels.
Run: .venv/bin/python -m bench.pcl_room_labels   (writes tests/data/real_scans/<name>_labeled.ply)
"""

from pathlib import Path

import numpy as np

from dataset_tools.classes import BY_NAME, UNLABELED
from dataset_tools.formats.ply import write_point_cloud
from dataset_tools.scanning.front_end import understand_scan

DATA = Path(__file__).resolve().parent.parent / "tests" / "data" / "real_scans"

# per scan, in its first room's own frame: wall bands along x and along y, the ceiling's lowest
# points, and how far along x the scan is dense enough to label
ROOMS = {
    "room_scan1": {"x_walls": [(0.50, 0.66), (10.30, 10.50)], "y_walls": [(0.40, 0.56), (5.00, 5.25)],
                   "ceiling_from": 2.80, "far": 10.50},
    "room_scan2": {"x_walls": [(0.40, 0.58), (10.64, 11.12)], "y_walls": [(5.48, 5.72), (10.20, 10.42)],
                   "ceiling_from": 2.80, "far": 11.12},
}


def room_labels(local: np.ndarray, planes: dict) -> np.ndarray:
    """(k,) class of each of a room's points (room frame, metres) by the module docstring's rules."""
    x, y, z = local.T
    (x_low, _), (_, x_high) = planes["x_walls"][0], planes["x_walls"][-1]
    (y_low, _), (_, y_high) = planes["y_walls"][0], planes["y_walls"][-1]
    inside = (x >= x_low) & (x <= min(x_high, planes["far"])) & (y >= y_low) & (y <= y_high)
    classes = np.where(inside, BY_NAME["object"].id, UNLABELED).astype(np.uint8)
    walls = np.zeros(len(local), bool)
    for axis, bands in ((x, planes["x_walls"]), (y, planes["y_walls"])):
        for low, high in bands:
            walls |= (axis >= low) & (axis <= high)
    classes[inside & walls] = BY_NAME["wall"].id
    classes[inside & (np.abs(z) < 0.05)] = BY_NAME["floor"].id
    classes[inside & (z >= planes["ceiling_from"])] = BY_NAME["ceiling"].id
    return classes


def main() -> None:
    for name, planes in ROOMS.items():
        source = DATA / f"{name}.pcd"
        layout = understand_scan(source)
        classes = np.full(len(layout.canonical), UNLABELED, np.uint8)
        room = layout.rooms[0]
        classes[room.indices] = room_labels(layout.room_points(room), planes)
        points = layout.scan.points  # the file's own frame and units, in its order
        out = DATA / f"{name}_labeled.ply"
        write_point_cloud(out, points, classes)
        counts = {c.name: int((classes == c.id).sum()) for c in BY_NAME.values() if (classes == c.id).any()}
        print(f"{out}: {len(points)} points, {int((classes == UNLABELED).sum())} unlabeled; {counts}")


if __name__ == "__main__":
    main()
