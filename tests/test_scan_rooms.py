"""Storeys and rooms of canonical scans: synthetic buildings with their truth (two storeys, a
staircase, furniture, a room turned against the others) and a real laser scan of one room."""

from pathlib import Path

import numpy as np
import pytest

from dataset_tools.errors import InputError
from dataset_tools.formats.scans import read_scan_file
from dataset_tools.geometry import point_in_polygon, polygon_area
from dataset_tools.scanning.building_scan import building_plan, building_scan, house_scan
from dataset_tools.scanning.rooms import RoomSplit, StoreySplit, split_rooms, split_storeys

REAL_SCANS = Path(__file__).parent / "data" / "real_scans"


def matched_rooms(rooms: list[RoomSplit], truth: np.ndarray, true_rooms: list[int]) -> list[float]:
    """The point IoU of each true room with the predicted room that overlaps it most, each
    predicted room matched at most once (a second match scores 0)."""
    ious, used = [], set()
    for k in true_rooms:
        mine = truth == k
        scores = [(r.mask & mine).sum() / max((r.mask | mine).sum(), 1) for r in rooms]
        best = int(np.argmax(scores))
        ious.append(0.0 if best in used else float(scores[best]))
        used.add(best)
    return ious


def check_building(seed: int, size, points: int, turned_deg: float = 0.0) -> list[float]:
    """Storeys within 5 cm of the plan's, rooms one to one with its rooms; the IoUs."""
    xyz, storey, room = building_scan(seed, size=size, points=points, turned_deg=turned_deg)
    plan = building_plan(seed, size=size, turned_deg=turned_deg)
    storeys = split_storeys(xyz)
    assert [s.index for s in storeys] == [0, 1]  # the staircase between them is no storey
    ious = []
    for s in storeys:
        assert abs(s.floor_z - plan.floors[s.index]) < 0.05 and abs(s.ceiling_z - plan.ceilings[s.index]) < 0.05
        assert s.mask[storey == s.index].mean() > 0.999
        rooms = split_rooms(xyz, s)
        true_rooms = [k for k, r in enumerate(plan.rooms) if r.storey == s.index]
        assert len(rooms) == len(true_rooms)
        assert all((r.mask <= s.mask).all() and r.storey == s.index for r in rooms)
        assert [r.id for r in rooms] == [f"s{s.index}_r{k}" for k in range(len(rooms))]
        assert all(polygon_area(r.footprint) > 0 for r in rooms)  # counter-clockwise
        ious += matched_rooms(rooms, room, true_rooms)
    assert min(ious) >= 0.8, ious
    return ious


def test_a_small_two_storey_building_splits_into_its_storeys_and_rooms():
    check_building(3, size=(14.0, 10.0), points=250_000)


def test_a_room_turned_against_the_others_gets_its_own_wall_direction():
    xyz, storey, room = building_scan(1, size=(14.0, 10.0), points=250_000, turned_deg=30.0)
    plan = building_plan(1, size=(14.0, 10.0), turned_deg=30.0)
    turned = next(k for k, r in enumerate(plan.rooms) if r.yaw_deg)
    rooms = split_rooms(xyz, split_storeys(xyz)[0])
    mine = max(rooms, key=lambda r: (r.mask & (room == turned)).sum())
    assert abs(mine.yaw_deg - 30.0) < 1.0
    others = [r.yaw_deg for r in rooms if r is not mine and polygon_area(r.footprint) > 4.0]
    assert np.abs(others).max() < 1.0
    centre = plan.rooms[turned].footprint.mean(axis=0)
    assert point_in_polygon(centre[None], mine.footprint)[0]


@pytest.mark.slow
def test_whole_buildings_of_30_by_20_m_match_their_rooms():
    ious = [iou for seed in range(3) for iou in check_building(seed, size=(30.0, 20.0), points=800_000)]
    assert np.mean(ious) > 0.95


def test_a_real_room_scan_is_one_storey_with_its_room():
    points = read_scan_file(REAL_SCANS / "room_scan1.pcd").points
    points[:, 2] += 1.25  # canonical: the floor at z = 0 (the file is +z up, in metres)
    # its walls stand at x = -2.6 and 8.2, y = -1.5 and 3.05 (the peaks of its wall points); rays through its
    # openings reach 15 m away, which the frame's outside_rooms drops: here, what lies 0.2 m beyond its walls
    inside = (points[:, 0] > -2.8) & (points[:, 0] < 8.4) & (points[:, 1] > -1.7) & (points[:, 1] < 3.25)
    storeys = split_storeys(points[inside])
    assert len(storeys) == 1
    assert abs(storeys[0].floor_z) < 0.05 and abs(storeys[0].ceiling_z - 2.93) < 0.05
    rooms = split_rooms(points[inside], storeys[0])
    main = max(rooms, key=lambda r: polygon_area(r.footprint))
    assert main.mask.mean() > 0.95 and abs(main.yaw_deg) < 1.0
    grid = np.mgrid[-4:10:0.05, -3:5:0.05].reshape(2, -1).T
    floor = grid[point_in_polygon(grid, main.footprint)]
    low, high = np.percentile(floor, [2, 98], axis=0)
    extent = (high - low) / 0.96  # the extent of a box whose middle 96 % is this
    assert np.abs(extent - [10.8, 4.6]).max() < 0.3, extent


def test_bad_points_say_what_is_wrong():
    with pytest.raises(InputError, match="need an \\(n, 3\\) array"):
        split_storeys(np.zeros((10, 2)))
    flat = np.random.default_rng(0).random((1000, 3)) * [10.0, 10.0, 0.01]
    with pytest.raises(InputError, match="no floor level found"):
        split_storeys(flat)
    far = np.array([[0.0, 0.0, 0.0], [5000.0, 3000.0, 3.0]])
    with pytest.raises(InputError, match="crop the scan"):
        split_rooms(far, StoreySplit(0, 0.0, 3.0, np.ones(2, bool)))


def test_a_generated_house_splits_into_its_storeys_and_rooms():
    points, storey, room, rooms = house_scan(1)  # dataset_tools.houses: a roof over the upper storey
    floors = sorted({r.layout["floor_z"] for r in rooms})
    storeys = split_storeys(points)
    assert [round(s.floor_z, 2) for s in storeys] == [round(f, 2) for f in floors]
    for s in storeys:
        assert s.mask[storey == s.index].mean() > 0.99
        true_rooms = [k for k, r in enumerate(rooms) if floors.index(r.layout["floor_z"]) == s.index]
        found = split_rooms(points, s)
        assert len(found) == len(true_rooms)
        assert min(matched_rooms(found, room, true_rooms)) >= 0.8
