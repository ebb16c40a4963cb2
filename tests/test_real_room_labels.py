"""The shipped labeled real rooms: the labeling script reproduces them, and the benchmark scores them."""

from pathlib import Path

import numpy as np
import pytest

from bench.pcl_room_labels import DATA, ROOMS, room_labels
from bench.real_scans import label_scan, scores
from dataset_tools.classes import BY_NAME, UNLABELED
from dataset_tools.formats.ply import read_vertices
from dataset_tools.formats.scans import read_scan_file
from dataset_tools.scanning.front_end import understand_scan


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(ROOMS))
def test_the_labeled_room_is_its_scan_with_the_scripts_labels(name):
    labeled, source = read_vertices(DATA / f"{name}_labeled.ply"), read_scan_file(DATA / f"{name}.pcd")
    points = np.column_stack([labeled["x"], labeled["y"], labeled["z"]])
    assert np.allclose(points, source.points, atol=1e-6)  # the same points in the same order
    layout = understand_scan(DATA / f"{name}.pcd")
    room = layout.rooms[0]
    expected = np.full(len(points), UNLABELED, np.uint8)
    expected[room.indices] = room_labels(layout.room_points(room), ROOMS[name])
    assert np.array_equal(labeled["semantic_class"], expected)
    shares = {c: np.mean(expected == BY_NAME[c].id) for c in ("floor", "ceiling", "wall", "object")}
    assert all(share > 0.05 for share in shares.values()), shares  # a room, not a slab of one class


@pytest.mark.slow
def test_the_benchmark_scores_the_rule_on_a_shipped_room():
    path = DATA / "room_scan1_labeled.ply"
    truth = read_vertices(path)["semantic_class"].astype(np.int32)
    _, found = label_scan(Path(path), {"rule": None})
    figures = scores(truth, found["rule"])
    assert set(figures) == {"overall", "floor recall", "ceiling recall", "wall recall", "permanent"}
    assert 0.5 < figures["overall"] <= 1 and figures["ceiling recall"] > 0.9  # a flat ceiling the rule finds
