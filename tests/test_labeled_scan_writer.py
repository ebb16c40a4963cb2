"""A hand-labeled scan as the add-on writes it: points, classes and the scan's own colours."""

import numpy as np

from dataset_tools.formats.ply import read_point_cloud, write_point_cloud
from dataset_tools.geometry import surface_spacing


def test_colours_go_between_the_coordinates_and_the_class(tmp_path):
    rng = np.random.default_rng(0)
    points, classes = rng.random((50, 3)) * 1000, rng.integers(0, 256, 50)
    colors = rng.integers(0, 256, (50, 3)).astype(np.uint8)
    write_point_cloud(tmp_path / "labeled.ply", points, classes, colors)
    header, body = (tmp_path / "labeled.ply").read_bytes().split(b"end_header\n")
    assert header.decode().splitlines()[-7:] == [f"property {kind} {name}" for kind, name in (
        ("float", "x"), ("float", "y"), ("float", "z"), ("uchar", "red"), ("uchar", "green"), ("uchar", "blue"),
        ("uchar", "semantic_class"))]
    assert np.array_equal(np.frombuffer(body, [("xyz", "<f4", 3), ("rgb", "u1", 3), ("c", "u1")])["rgb"], colors)
    read, read_classes = read_point_cloud(tmp_path / "labeled.ply")
    assert np.array_equal(read, points.astype(np.float32)) and np.array_equal(read_classes, classes)
    write_point_cloud(tmp_path / "plain.ply", points, classes)
    assert b"red" not in (tmp_path / "plain.ply").read_bytes().split(b"end_header")[0]


def test_a_site_far_from_its_origin_keeps_its_millimetres_in_doubles(tmp_path):
    """Float would move a point 512 km from the origin by up to 3 cm: such clouds are written in double."""
    points = np.random.default_rng(2).random((50, 3)) * 10 + [512_345.0, 6_100_000.0, 40.0]
    write_point_cloud(tmp_path / "site.ply", points, np.ones(50, np.uint8))
    assert b"property double x" in (tmp_path / "site.ply").read_bytes().split(b"end_header")[0]
    assert np.array_equal(read_point_cloud(tmp_path / "site.ply")[0], points)


def test_surface_spacing_of_a_scanned_box():
    rng = np.random.default_rng(1)
    points = rng.random((40_000, 3)) * [5.0, 4.0, 2.5]
    assert abs(surface_spacing(points) - np.sqrt(85.0 / 40_000)) < 1e-3  # 85 m² of box sides, 40,000 points
    assert surface_spacing(np.zeros((10, 3))) == 0.0 and surface_spacing(np.zeros((0, 3))) == 0.0
