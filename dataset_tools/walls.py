"""Wall surfaces with rectangular openings, sloped tops, reveals, windows and doors.

Walls are modelled as the room-side surface plus the reveals of their openings (the opening's
sides, `thickness` deep), which is what a scanner inside the room can see.
"""

from dataclasses import dataclass

import numpy as np

from .classes import DOOR, DOOR_FRAME, WALL, WINDOW
from .mesh import LabeledMesh, box, concatenate


@dataclass(frozen=True)
class Opening:
    """A rectangular hole in wall-local coordinates: u along the wall, v up from the floor."""

    u0: float
    u1: float
    v0: float
    v1: float


@dataclass(frozen=True)
class WallFrame:
    """Where a wall stands: `origin` is its bottom end at u = 0, `along` the horizontal unit
    direction of growing u, `normal` the horizontal unit normal pointing into the room."""

    origin: np.ndarray
    along: np.ndarray
    normal: np.ndarray

    def point(self, u, v, depth=0.0):
        """World point at wall coordinates (u, v), `depth` behind the surface (away from the room)."""
        return self.origin + u * self.along + v * np.array([0.0, 0.0, 1.0]) - depth * self.normal


def oriented_polygon(corners, normal, label: int) -> LabeledMesh:
    """Fan-triangulated convex polygon whose winding is flipped, if needed, to face `normal`."""
    corners = np.asarray(corners, float)
    faces = np.array([[0, i, i + 1] for i in range(1, len(corners) - 1)])
    face_normal = np.cross(corners[1] - corners[0], corners[2] - corners[0])
    if np.dot(face_normal, normal) < 0:
        faces = faces[:, ::-1]
    return LabeledMesh(corners, faces, [label] * len(faces))


def wall_surface(frame: WallFrame, top_profile, openings=(), label: int = WALL) -> LabeledMesh:
    """The wall's room-side surface between u = top_profile[0][0] and top_profile[-1][0].

    top_profile : [(u, v_top), ...] piecewise-linear top edge (sloped under a slanted ceiling).
    The surface is cut into columns at every profile and opening break, so each column has a
    straight top and the openings are left out exactly.
    """
    profile = np.asarray(top_profile, float)
    us = set(profile[:, 0].tolist())
    for o in openings:
        us.update((o.u0, o.u1))
    us = sorted(us)
    pieces = []
    for ua, ub in zip(us[:-1], us[1:]):
        if ub - ua < 1e-9:
            continue
        top_a, top_b = np.interp([ua, ub], profile[:, 0], profile[:, 1])
        mid = (ua + ub) / 2
        holes = [o for o in openings if o.u0 <= mid <= o.u1]
        vs = sorted({0.0, *[o.v0 for o in holes], *[o.v1 for o in holes]})
        if vs[-1] > min(top_a, top_b) + 1e-9:
            raise ValueError(f"an opening reaches above the wall's top at u = {mid:.2f} m")
        for va, vb in zip(vs[:-1], vs[1:]):
            if vb - va < 1e-9 or any(o.v0 <= (va + vb) / 2 <= o.v1 for o in holes):
                continue
            cell = [frame.point(ua, va), frame.point(ub, va), frame.point(ub, vb), frame.point(ua, vb)]
            pieces.append(oriented_polygon(cell, frame.normal, label))
        top = [frame.point(ua, vs[-1]), frame.point(ub, vs[-1]), frame.point(ub, top_b), frame.point(ua, top_a)]
        pieces.append(oriented_polygon(top, frame.normal, label))
    return concatenate(pieces)


def reveals(frame: WallFrame, opening: Opening, thickness: float) -> LabeledMesh:
    """The opening's sides through the wall, labeled wall; no sill quad for a door (v0 = 0)."""
    o, t = opening, thickness
    up = np.array([0.0, 0.0, 1.0])
    sides = [
        ([(o.u0, o.v0), (o.u0, o.v1)], frame.along),  # left side faces the opening's centre
        ([(o.u1, o.v0), (o.u1, o.v1)], -frame.along),
        ([(o.u0, o.v1), (o.u1, o.v1)], -up),  # lintel faces down
    ]
    if o.v0 > 0:
        sides.append(([(o.u0, o.v0), (o.u1, o.v0)], up))  # sill faces up
    pieces = []
    for (a, b), normal in sides:
        corners = [frame.point(*a), frame.point(*b), frame.point(*b, t), frame.point(*a, t)]
        pieces.append(oriented_polygon(corners, normal, WALL))
    return concatenate(pieces)


def window(frame: WallFrame, opening: Opening, thickness: float, frame_width: float = 0.05) -> LabeledMesh:
    """Glass pane halfway into the opening and a frame ring just in front of it, labeled window."""
    o, depth = opening, thickness / 2
    pane = [frame.point(o.u0, o.v0, depth), frame.point(o.u1, o.v0, depth),
            frame.point(o.u1, o.v1, depth), frame.point(o.u0, o.v1, depth)]
    pieces = [oriented_polygon(pane, frame.normal, WINDOW)]
    w, d = frame_width, depth - 0.005
    for u0, u1, v0, v1 in ((o.u0, o.u1, o.v0, o.v0 + w), (o.u0, o.u1, o.v1 - w, o.v1),
                           (o.u0, o.u0 + w, o.v0 + w, o.v1 - w), (o.u1 - w, o.u1, o.v0 + w, o.v1 - w)):
        ring = [frame.point(u0, v0, d), frame.point(u1, v0, d), frame.point(u1, v1, d), frame.point(u0, v1, d)]
        pieces.append(oriented_polygon(ring, frame.normal, WINDOW))
    return concatenate(pieces)


def door(frame: WallFrame, opening: Opening, open_angle_deg: float, casing: float = 0.06,
         casing_depth: float = 0.02, leaf_thickness: float = 0.04) -> LabeledMesh:
    """Door frame casing around the opening on the room side, and a leaf hinged at u0.

    The closed leaf sits 2 cm inside the opening; `open_angle_deg` swings it into the room.
    """
    o = opening
    along, normal = frame.along, frame.normal
    yaw_along = np.arctan2(along[1], along[0])

    def casing_box(u0, u1, v0, v1):
        center = frame.point((u0 + u1) / 2, (v0 + v1) / 2, -casing_depth / 2)
        return box((u1 - u0, casing_depth, v1 - v0), DOOR_FRAME, center, yaw_along)

    pieces = [
        casing_box(o.u0 - casing, o.u0, 0.0, o.v1 + casing),
        casing_box(o.u1, o.u1 + casing, 0.0, o.v1 + casing),
        casing_box(o.u0, o.u1, o.v1, o.v1 + casing),
    ]
    angle = np.radians(open_angle_deg)
    leaf_along = np.cos(angle) * along + np.sin(angle) * normal
    leaf_across = -np.sin(angle) * along + np.cos(angle) * normal
    width, height = o.u1 - o.u0 - 0.01, o.v1 - 0.01
    hinge = frame.point(o.u0 + 0.005, 0.0, 0.02)
    center = hinge + leaf_along * width / 2 - leaf_across * leaf_thickness / 2 + np.array([0, 0, height / 2 + 0.005])
    yaw = np.arctan2(leaf_along[1], leaf_along[0])
    pieces.append(box((width, leaf_thickness, height), DOOR, center, yaw))
    return concatenate(pieces)
