"""How often each feature the generator promises appears in a set of generated houses."""

from pathlib import Path

import numpy as np

from .clutter import KINDS
from .files import HouseFileError, read_house_json

# (label, test on a room's features) for room-level features
ROOM_FEATURES = [
    ("rectangular footprint", lambda f: f["shape"] == "rectangle"),
    ("L-shaped footprint", lambda f: f["shape"] == "L"),
    ("U-shaped footprint", lambda f: f["shape"] == "U"),
    ("slanted ceiling (attic)", lambda f: f["slanted_ceiling"]),
    ("dormer", lambda f: f["dormers"] > 0),
    ("step in the floor", lambda f: f["floor_step"]),
    ("window in a wall opening", lambda f: f["windows"] > 0),
    ("door closed", lambda f: f["doors_closed"] > 0),
    ("door open", lambda f: f["doors_open"] > 0),
    ("door frame", lambda f: f["door_frames"] > 0),
    ("closet flush against a wall", lambda f: f["closet_flush"] > 0),
    ("wardrobe reaching the ceiling", lambda f: f["wardrobe_to_ceiling"] > 0),
    ("bed", lambda f: f["bed"] > 0),
    ("table", lambda f: f["table"] > 0),
    ("sofa", lambda f: f["sofa"] > 0),
    ("shelf", lambda f: f["shelf"] > 0),
    ("small objects", lambda f: f["small_objects"] > 0),
    *[(kind.replace("_", " "), lambda f, kind=kind: f.get(kind, 0) > 0) for kind in KINDS],  # --clutter varied
    ("rotated off the axes", lambda f: abs(f["rotated_deg"]) > 0),
]


def house_folders(folder) -> list[Path]:
    folders = sorted(p.parent for p in Path(folder).glob("*/house.json"))
    if not folders:
        raise HouseFileError(f"{folder}: no generated houses (no */house.json)")
    return folders


def feature_stats(folder) -> dict:
    """Counts of rooms and houses with each feature, and the ranges of sizes and heights."""
    houses = [read_house_json(f) for f in house_folders(folder)]
    rooms = [room["features"] for house in houses for room in house["rooms"]]
    result = {"houses": len(houses), "rooms": len(rooms), "features": {}}
    for label, test in ROOM_FEATURES:
        result["features"][label] = {
            "rooms": sum(bool(test(f)) for f in rooms),
            "houses": sum(any(test(r["features"]) for r in house["rooms"]) for house in houses),
        }
    sizes = np.array([f["size_m"] for f in rooms])
    ceilings = np.array([f["ceiling_m"] for f in rooms if not f["slanted_ceiling"]])
    attic = np.array([f["ceiling_m"] for f in rooms if f["slanted_ceiling"]]).reshape(-1, 2)
    result["room_size_m"] = [float(sizes.min()), float(sizes.max())]
    result["ceiling_height_m"] = [float(ceilings.min()), float(ceilings.max())]
    result["attic_ceiling_m"] = [float(attic.min()), float(attic.max())] if len(attic) else None
    result["wall_thickness_m"] = [float(min(f["wall_thickness_m"] for f in rooms)),
                                  float(max(f["wall_thickness_m"] for f in rooms))]
    result["storeys"] = {str(n): sum(len({r["storey"] for r in h["rooms"]}) == n for h in houses) for n in (1, 2, 3)}
    return result


def format_stats(stats: dict) -> str:
    lines = [f"{stats['houses']} houses, {stats['rooms']} rooms", "",
             f"{'feature':<32}{'rooms':>7}{'share':>8}{'houses':>8}"]
    for label, counts in stats["features"].items():
        lines.append(f"{label:<32}{counts['rooms']:>7}{counts['rooms'] / stats['rooms']:>8.1%}{counts['houses']:>8}")
    lines += ["",
              f"room extent (m):     {stats['room_size_m'][0]:.2f} to {stats['room_size_m'][1]:.2f}",
              f"flat ceilings (m):   {stats['ceiling_height_m'][0]:.2f} to {stats['ceiling_height_m'][1]:.2f}",
              "attic ceilings (m):  " + ("none" if stats["attic_ceiling_m"] is None else
                                         f"{stats['attic_ceiling_m'][0]:.2f} (eaves) to "
                                         f"{stats['attic_ceiling_m'][1]:.2f}"),
              f"wall thickness (m):  {stats['wall_thickness_m'][0]:.2f} to {stats['wall_thickness_m'][1]:.2f}",
              "storeys per house:   " + ", ".join(f"{n}: {c}" for n, c in stats["storeys"].items())]
    return "\n".join(lines)
