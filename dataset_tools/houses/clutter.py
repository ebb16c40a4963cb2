"""Clutter that is not a box: furniture of thin, round and many parts, and what hangs on walls and
before windows. Desks with monitors and office chairs, round tables with legged chairs, books on
shelves, floor lamps, plants, curtains, radiators, whiteboards and pictures. All labeled object.

Why: real rooms are full of these, and a network that learned clutter from boxes calls a curtain
before a window a wall and a whiteboard a door. They go in after the box furniture
(`furniture.furnish`), where they fit, and the camera walks around them as around the rest.
"""

import numpy as np

from ..classes import OBJECT
from ..mesh import LabeledMesh, box, concatenate, cylinder, ellipsoid
from .rooms import WallSegment

KINDS = ("desk", "office_chair", "round_table", "books", "floor_lamp", "plant", "curtain", "radiator", "whiteboard",
         "picture")


def _yaw(segment: WallSegment) -> float:
    return float(np.arctan2(segment.frame.along[1], segment.frame.along[0]))


def _at(segment: WallSegment, u: float, n: float, z: float) -> np.ndarray:
    """The point `u` along the wall, `n` into the room, `z` above the storey floor."""
    f = segment.frame
    return f.origin + f.along * u + f.normal * n + np.array([0.0, 0.0, z])


def _slab(segment, u, n, z, size, turn=0.0) -> LabeledMesh:
    """A box centred at wall coordinates (u, n, z) of `size` (along, into the room, up), turned by `turn` radians."""
    return box(size, OBJECT, _at(segment, u, n, z), _yaw(segment) + turn)


def _legged_chair(center, floor_z, facing, rng) -> LabeledMesh:
    """Four legs, a seat and a back, facing the unit (x, y) direction `facing`: a chair that a box
    would show as a block hiding the floor under it."""
    center, facing = np.asarray(center, float), np.asarray(facing, float)
    side, yaw = np.array([-facing[1], facing[0]]), float(np.arctan2(facing[1], facing[0]) + np.pi / 2)
    seat = float(rng.uniform(0.4, 0.46))
    legs = [box((0.03, 0.03, seat), OBJECT, (*(center + side * ds + facing * df), floor_z + seat / 2))
            for ds in (-0.19, 0.19) for df in (-0.19, 0.19)]
    return concatenate([*legs, box((0.42, 0.42, 0.03), OBJECT, (*center, floor_z + seat + 0.015), yaw),
                        box((0.42, 0.03, 0.42), OBJECT, (*(center - facing * 0.2), floor_z + seat + 0.22), yaw)])


def _office_chair(center, floor_z, facing) -> LabeledMesh:
    """A five-armed base, a column, a round seat and a back, facing the unit (x, y) direction `facing`."""
    center, facing = np.asarray(center, float), np.asarray(facing, float)
    yaw = float(np.arctan2(facing[1], facing[0]))
    arms = [box((0.3, 0.04, 0.03), OBJECT, (*(center + 0.15 * np.array([np.cos(a), np.sin(a)])), floor_z + 0.06), a)
            for a in yaw + np.arange(5) * 2 * np.pi / 5]
    return concatenate([*arms, cylinder(0.03, 0.4, OBJECT, (*center, floor_z + 0.27)),
                        cylinder(0.24, 0.07, OBJECT, (*center, floor_z + 0.5)),
                        box((0.42, 0.04, 0.45), OBJECT, (*(center - facing * 0.22), floor_z + 0.78), yaw + np.pi / 2)])


def _window_openings(segments):
    return [(segment, opening) for segment in segments for opening, source in segment.openings
            if source.kind == "window"]


def dress_windows(placer, segments: list[WallSegment], rng, add) -> None:
    """Radiators under sills and curtains before windows, calling `add(kind, mesh)` for each; they
    go in before the box furniture, which would otherwise fill the floor before the windows."""
    for segment, opening in _window_openings(segments):
        radiator = False
        if opening.v0 >= 0.55 and rng.random() < 0.5:  # radiator of fins under the sill
            width, height = min(opening.u1 - opening.u0, rng.uniform(0.6, 1.4)), min(0.6, opening.v0 - 0.2)
            u0 = (opening.u0 + opening.u1 - width) / 2
            radiator = placer.claim_at_wall(segment, u0, u0 + width, 0.0, 0.14, height + 0.15)
            if radiator:
                fins = [_slab(segment, u, 0.09, 0.12 + height / 2, (0.01, 0.08, height))
                        for u in np.arange(u0 + 0.02, u0 + width - 0.01, 0.05)]
                add("radiator", concatenate([*fins, _slab(segment, u0 + width / 2, 0.09, 0.12 + height - 0.02,
                                                          (width, 0.04, 0.04))]))
        if rng.random() < 0.6:  # curtains: folded panels hanging before the window (and its radiator)
            off, top = rng.uniform(0.08, 0.15) + (0.2 if radiator else 0.0), opening.v1 + 0.12
            bottom = 0.02 if rng.random() < 0.5 else max(0.02, opening.v0 - 0.1)
            for side in (-1, 1) if rng.random() < 0.7 else (int(rng.choice([-1, 1])),):
                width = rng.uniform(0.3, 0.8)
                u0 = opening.u0 - 0.1 if side < 0 else opening.u1 + 0.1 - width
                if not placer.claim_at_wall(segment, u0, u0 + width, off - 0.06, off + 0.06, top):
                    continue
                folds = max(2, int(width / 0.08))
                step = width / folds
                add("curtain", concatenate([
                    _slab(segment, u0 + (k + 0.5) * step, off, (bottom + top) / 2,
                          (np.hypot(step, 0.05), 0.01, top - bottom), (1 if k % 2 else -1) * np.arctan2(0.05, step))
                    for k in range(folds)]))


def add_clutter(placer, segments: list[WallSegment], floor_z: float, shelf_boards, rng, add) -> None:
    """Place the varied clutter in the room of `placer`, calling `add(kind, mesh)` for each piece;
    `shelf_boards`: (segment, u0, u1, depth, z, free height above) of the shelves' boards, for books."""
    if rng.random() < 0.5:  # desk with a monitor, a keyboard and an office chair
        width, depth, top = rng.uniform(1.0, 1.6), rng.uniform(0.6, 0.8), rng.uniform(0.72, 0.76)
        spot = placer.against_wall(width, depth, 1.3)
        if spot:
            segment, u, (rise, _, _) = spot
            z = rise + top
            legs = [_slab(segment, u + du, n, (rise + z - 0.03) / 2, (0.04, 0.04, z - 0.03 - rise))
                    for du in (0.04, width - 0.04) for n in (0.04, depth - 0.04)]
            screen = rng.uniform(0.5, 0.7)
            add("desk", concatenate([
                *legs, _slab(segment, u + width / 2, depth / 2, z - 0.015, (width, depth, 0.03)),
                cylinder(0.02, 0.12, OBJECT, _at(segment, u + width / 2, 0.15, z + 0.06)),
                _slab(segment, u + width / 2, 0.15, z + 0.01, (0.22, 0.16, 0.02)),
                _slab(segment, u + width / 2, 0.15, z + 0.1 + screen * 0.3, (screen, 0.02, screen * 0.6)),
                _slab(segment, u + width / 2, depth - 0.2, z + 0.01, (0.45, 0.15, 0.02))]))
            chair = _at(segment, u + width / 2, depth + 0.4, 0.0)[:2]
            if placer.claim(chair[0] - 0.33, chair[0] + 0.33, chair[1] - 0.33, chair[1] + 0.33, 1.05):
                add("office_chair", _office_chair(chair, floor_z + rise, -segment.frame.normal[:2]))
    if rng.random() < 0.5:  # round table on one leg, with legged chairs around it
        radius = rng.uniform(0.4, 0.6)
        size = 2 * radius + 0.9
        spot = placer.free_standing(size, size, 0.95, margin=0.1)
        if spot:
            (cx, cy), rise = spot
            z = floor_z + rise
            pieces = [cylinder(radius, 0.03, OBJECT, (cx, cy, z + 0.735), 20),
                      cylinder(0.04, 0.7, OBJECT, (cx, cy, z + 0.37)), cylinder(0.25, 0.02, OBJECT, (cx, cy, z + 0.01))]
            for angle in rng.uniform(0, 2 * np.pi) + np.arange(int(rng.integers(0, 4))) * 2 * np.pi / 3:
                at = (cx + (radius + 0.2) * np.cos(angle), cy + (radius + 0.2) * np.sin(angle))
                pieces.append(_legged_chair(at, z, (-np.cos(angle), -np.sin(angle)), rng))
            add("round_table", concatenate(pieces))
    for segment, u0, u1, depth, z, space in shelf_boards:  # a row of books standing on each board
        u, books = u0 + 0.03, []
        while space > 0.2 and u < u1 - 0.05 and rng.random() < 0.9:
            thick, tall = rng.uniform(0.02, 0.06), rng.uniform(0.15, min(0.3, space - 0.03))
            if u + thick > u1 - 0.03:
                break
            books.append(_slab(segment, u + thick / 2, depth / 2, z + tall / 2, (thick, depth * 0.8, tall),
                               rng.uniform(-0.05, 0.05)))
            u += thick + (rng.uniform(0.1, 0.4) if rng.random() < 0.1 else 0.002)
        if books:
            add("books", concatenate(books))
    if rng.random() < 0.4:  # floor lamp: a round base, a pole and a shade
        spot = placer.free_standing(0.4, 0.4, 1.75, margin=0.1)
        if spot:
            (cx, cy), rise = spot
            z = floor_z + rise
            add("floor_lamp", concatenate([cylinder(0.15, 0.03, OBJECT, (cx, cy, z + 0.015)),
                                           cylinder(0.015, 1.45, OBJECT, (cx, cy, z + 0.75)),
                                           ellipsoid((0.2, 0.2, 0.25), OBJECT, (cx, cy, z + 1.6), top=0.7)]))
    for _ in range(int(rng.integers(0, 3))):  # plants in pots
        pot, leaves = rng.uniform(0.12, 0.2), rng.uniform(0.25, 0.45)
        spot = placer.against_wall(2 * leaves, 2 * leaves, 1.4)
        if spot:
            segment, u, (rise, _, _) = spot
            height, bush = rng.uniform(0.25, 0.4), rng.uniform(0.3, 0.6)
            add("plant", concatenate([
                cylinder(pot, height, OBJECT, _at(segment, u + leaves, leaves, rise + height / 2)),
                ellipsoid((leaves, leaves, bush), OBJECT,
                          _at(segment, u + leaves, leaves, rise + height + 0.6 * bush))]))
    if rng.random() < 0.3:  # whiteboard with a pen tray
        width, height = rng.uniform(1.2, 2.4), rng.uniform(0.9, 1.2)
        spot = placer.on_wall(width, 0.9 + height)
        if spot:
            segment, u, rise = spot
            add("whiteboard", concatenate([_slab(segment, u + width / 2, 0.012, rise + 0.9 + height / 2,
                                                 (width, 0.02, height)),
                                           _slab(segment, u + width / 2, 0.04, rise + 0.9, (width * 0.8, 0.06, 0.03))]))
    for _ in range(int(rng.integers(0, 4))):  # pictures
        width, height = rng.uniform(0.3, 1.0), rng.uniform(0.3, 0.8)
        middle = rng.uniform(1.3, 1.7)
        spot = placer.on_wall(width, middle + height / 2)
        if spot:
            segment, u, rise = spot
            thick = rng.uniform(0.02, 0.04)
            add("picture", _slab(segment, u + width / 2, thick / 2 + 0.002, rise + middle, (width, thick, height)))
