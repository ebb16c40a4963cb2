"""Clutter that is not a box (`--clutter varied`): where its pieces stand, hang and fit."""

import numpy as np
import pytest
from matplotlib.path import Path as Polygon

from dataset_tools.classes import OBJECT
from dataset_tools.errors import InputError
from dataset_tools.geometry import triangle_normals_and_areas
from dataset_tools.houses.clutter import KINDS
from dataset_tools.houses.generator import generate_house
from dataset_tools.mesh import cylinder, ellipsoid

WALL_HUNG = ("curtain", "radiator", "whiteboard", "picture")


@pytest.fixture(scope="module")
def houses():
    return [generate_house(seed, poses=10, clutter="varied") for seed in range(6)]


def pieces(room, kind):
    label = kind.replace("_", " ").capitalize()
    return [mesh for name, mesh in room.parts.items() if name.rsplit(" ", 1)[0] == label]


def distance_to_outline(points, outline):
    """(n,) distance of each (x, y) point to the closed polygon's edges."""
    a, b = outline, np.roll(outline, -1, axis=0)
    t = np.clip(np.einsum("nkj,kj->nk", points[:, None] - a, b - a) / np.einsum("kj,kj->k", b - a, b - a), 0, 1)
    return np.linalg.norm(points[:, None] - (a + t[..., None] * (b - a)), axis=2).min(axis=1)


@pytest.mark.slow
def test_every_piece_stands_inside_its_room_between_floor_and_ceiling(houses):
    seen = dict.fromkeys(KINDS, 0)
    for house in houses:
        for room in house.rooms:
            outline = np.array(room.layout["footprint"])
            low, high = room.layout["floor_z"], room.layout["ceiling_range"][1]
            for kind in KINDS:
                for mesh in pieces(room, kind):
                    seen[kind] += 1
                    xy, z = mesh.vertices[:, :2], mesh.vertices[:, 2]
                    inside = Polygon(outline).contains_points(xy) | (distance_to_outline(xy, outline) < 1e-3)
                    assert inside.all(), f"{room.room_id}: a {kind} reaches through a wall"
                    assert z.min() >= low - 1e-6 and z.max() <= high + 1e-6, f"{room.room_id}: a {kind} of {z}"
                    if kind in WALL_HUNG:  # on a wall or right before one
                        assert np.median(distance_to_outline(xy, outline)) < 0.4, f"{room.room_id}: {kind} off the wall"
    assert all(count > 0 for count in seen.values()), seen
    assert room.features["curtain"] == len(pieces(room, "curtain"))


@pytest.mark.slow
def test_round_parts_and_thin_parts_are_not_boxes(houses):
    """A cylinder's or an ellipsoid's sides face every way about the vertical; a box's four."""
    rooms = [room for house in houses for room in house.rooms]
    lamp = next(mesh for room in rooms for mesh in pieces(room, "floor_lamp"))
    normals, areas = triangle_normals_and_areas(lamp.triangles)
    side = np.abs(normals[:, 2]) < 0.9
    assert len(np.unique(np.round(np.degrees(np.arctan2(normals[side, 1], normals[side, 0]))))) >= 12
    curtain = next(mesh for room in rooms for mesh in pieces(room, "curtain"))
    assert np.ptp(curtain.vertices, axis=0).min() < 0.15  # a hanging sheet, folded
    chair = next(mesh for room in rooms for mesh in pieces(room, "round_table"))
    low = chair.vertices[chair.vertices[:, 2] < chair.vertices[:, 2].min() + 0.2]
    assert len(low) > 8  # legs and a pedestal down to the floor, not one block


@pytest.mark.parametrize("mesh, volume, area", [
    (cylinder(0.5, 2.0, OBJECT, (1, 2, 3), 48), np.pi * 0.25 * 2, 2 * np.pi * 0.5 * 2 + 2 * np.pi * 0.25),
    (ellipsoid((0.3, 0.3, 0.3), OBJECT, (0, 0, 1), 24, 48), 4 / 3 * np.pi * 0.3 ** 3, 4 * np.pi * 0.09),
])
def test_round_primitives_are_closed_with_outward_normals(mesh, volume, area):
    """Their signed volume (divergence theorem) is positive, so the normals face out, and it and
    their area are the solid's within 2 % at these resolutions."""
    t = mesh.triangles - mesh.vertices.mean(axis=0)
    signed = np.einsum("ij,ij->i", t[:, 0], np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])).sum() / 6
    assert signed == pytest.approx(volume, rel=0.02)
    assert triangle_normals_and_areas(mesh.triangles)[1].sum() == pytest.approx(area, rel=0.02)
    _, same = np.unique(np.round(mesh.vertices, 9), axis=0, return_inverse=True)  # a pole's ring is one point
    faces = same.reshape(-1)[mesh.faces]
    edges = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    assert (np.unique(edges, axis=0, return_counts=True)[1] == 2).all()  # every edge between two faces: closed


def test_box_houses_keep_their_furniture():
    """The default, the shipped models' houses: none of the varied pieces, and the same rooms."""
    boxes, varied = generate_house(3, poses=10), generate_house(3, poses=10, clutter="varied")
    assert all(room.features[kind] == 0 for room in boxes.rooms for kind in KINDS)
    assert boxes.options["clutter"] == "boxes" and varied.options["clutter"] == "varied"
    first, again = boxes.rooms[0], varied.rooms[0]  # the first room's plan is drawn before any furniture
    assert first.layout["footprint"] == again.layout["footprint"]


def test_the_generator_refuses_an_unknown_clutter():
    with pytest.raises(InputError, match="unknown clutter 'plush'"):
        generate_house(0, poses=10, clutter="plush")
