"""Furniture and clutter that fakes walls and floors: closets flush against walls, wardrobes up
to the ceiling, beds, tables with chairs, sofas, shelves, small objects. All labeled object.

Pieces are placed against a room's walls (or free-standing) where they fit: inside the room,
on flat floor, under the ceiling, clear of door swings and of each other.
"""

from dataclasses import dataclass

import numpy as np

from ..classes import OBJECT
from ..errors import InputError
from ..mesh import LabeledMesh, box, concatenate
from .clutter import KINDS, add_clutter, dress_windows
from .plan import StoreyPlan, ceiling_height, floor_rise, room_contains
from .rooms import WallSegment

# the furniture a house gets: boxes only (the shipped models' training houses), or with `clutter`'s pieces too
CLUTTER = ("boxes", "varied")


@dataclass
class Footprint:
    """An axis-aligned rectangle on the floor, in the house's own (unrotated) frame."""

    x0: float
    x1: float
    y0: float
    y1: float

    def overlaps(self, other: "Footprint", gap: float = 0.0) -> bool:
        return (self.x0 < other.x1 + gap and other.x0 < self.x1 + gap
                and self.y0 < other.y1 + gap and other.y0 < self.y1 + gap)

    def samples(self, inset: float = 0.01) -> np.ndarray:
        xs = np.linspace(self.x0 + inset, self.x1 - inset, 4)
        ys = np.linspace(self.y0 + inset, self.y1 - inset, 4)
        return np.stack(np.meshgrid(xs, ys), axis=-1).reshape(-1, 2)


class Placer:
    """Finds free spots in one room and remembers what is taken."""

    def __init__(self, storey: StoreyPlan, index: int, segments: list[WallSegment], rng):
        self.storey, self.index, self.room = storey, index, storey.rooms[index]
        self.segments, self.rng = segments, rng
        self.taken: list[Footprint] = []
        for segment in segments:  # keep door swings free
            for opening, source in segment.openings:
                if source.kind == "door":
                    width = opening.u1 - opening.u0
                    self.taken.append(self._rect(segment, opening.u0 - 0.1, opening.u1 + 0.1, 0.0, width + 0.15))

    @staticmethod
    def _rect(segment, u0, u1, n0, n1) -> Footprint:
        f = segment.frame
        corners = np.array([f.origin[:2] + f.along[:2] * u + f.normal[:2] * n for u in (u0, u1) for n in (n0, n1)])
        return Footprint(corners[:, 0].min(), corners[:, 0].max(), corners[:, 1].min(), corners[:, 1].max())

    def _fits(self, rect: Footprint, height: float | None):
        """(floor rise, free height above it) if `rect` is usable, else None. height None: any."""
        points = rect.samples()
        if not room_contains(self.storey, self.index, points).all():
            return None
        if any(rect.overlaps(other, 0.05) for other in self.taken):
            return None
        rises = floor_rise(self.room, points[:, 0], points[:, 1])
        if np.ptp(rises) > 1e-9:
            return None
        ceilings = ceiling_height(self.storey, self.room, points[:, 0], points[:, 1])
        room_height = float(ceilings.min() - rises[0])
        if height is not None and room_height < height + 0.05:
            return None
        return float(rises[0]), room_height, float(np.ptp(ceilings))

    def against_wall(self, width, depth, height, tries=25):
        """A spot flush against some wall: (segment, u, rise, free height), or None."""
        for _ in range(tries):
            segment = self.segments[self.rng.integers(0, len(self.segments))]
            if segment.length < width + 0.1:
                continue
            u = self.rng.uniform(0.05, segment.length - width - 0.05)
            rect = self._rect(segment, u, u + width, 0.0, depth)
            fit = self._fits(rect, height)
            if fit is not None:
                self.taken.append(rect)
                return segment, u, fit
        return None

    def claim(self, x0, x1, y0, y1, height) -> bool:
        """Take the floor rectangle [x0, x1] x [y0, y1] for a piece `height` tall if it is free."""
        rect = Footprint(x0, x1, y0, y1)
        if self._fits(rect, height) is None:
            return False
        self.taken.append(rect)
        return True

    def claim_at_wall(self, segment, u0, u1, n0, n1, height) -> bool:
        """`claim` in wall coordinates: u along `segment`, n into the room."""
        rect = self._rect(segment, u0, u1, n0, n1)
        return self.claim(rect.x0, rect.x1, rect.y0, rect.y1, height)

    def on_wall(self, width, top, tries=25):
        """A stretch of wall `width` long, clear of doors and windows, on flat floor and reaching at
        least `top` above it, for something hung on the wall that takes no floor: (segment, u,
        floor rise), or None."""
        for _ in range(tries):
            segment = self.segments[self.rng.integers(0, len(self.segments))]
            if segment.length < width + 0.2:
                continue
            u = self.rng.uniform(0.1, segment.length - width - 0.1)
            if any(opening.u0 < u + width + 0.1 and u - 0.1 < opening.u1 for opening, _ in segment.openings):
                continue
            points = self._rect(segment, u, u + width, 0.0, 0.05).samples()
            if not room_contains(self.storey, self.index, points).all():
                continue
            rises = floor_rise(self.room, points[:, 0], points[:, 1])
            ceilings = ceiling_height(self.storey, self.room, points[:, 0], points[:, 1])
            if np.ptp(rises) < 1e-9 and ceilings.min() - rises[0] >= top + 0.05:
                return segment, u, float(rises[0])
        return None

    def free_standing(self, size_x, size_y, height, margin=0.5, tries=25):
        """A spot away from the walls: (centre (x, y), rise), or None."""
        cells = np.array(self.room.cells)
        x_lo, x_hi = self.storey.xs[cells[:, 0].min()], self.storey.xs[cells[:, 0].max() + 1]
        y_lo, y_hi = self.storey.ys[cells[:, 1].min()], self.storey.ys[cells[:, 1].max() + 1]
        for _ in range(tries):
            cx, cy = self.rng.uniform(x_lo, x_hi), self.rng.uniform(y_lo, y_hi)
            rect = Footprint(cx - size_x / 2, cx + size_x / 2, cy - size_y / 2, cy + size_y / 2)
            grown = Footprint(rect.x0 - margin, rect.x1 + margin, rect.y0 - margin, rect.y1 + margin)
            if not room_contains(self.storey, self.index, grown.samples()).all():
                continue
            fit = self._fits(rect, height)
            if fit is not None:
                self.taken.append(rect)
                return (cx, cy), fit[0]
        return None


def _wall_box(segment: WallSegment, u0, u1, n0, n1, z0, z1) -> LabeledMesh:
    """A box aligned with a wall: u along it, n away from it into the room, z above the storey floor."""
    f = segment.frame
    center = f.origin + f.along * (u0 + u1) / 2 + f.normal * (n0 + n1) / 2 + np.array([0, 0, (z0 + z1) / 2])
    yaw = np.arctan2(f.along[1], f.along[0])
    return box((u1 - u0, n1 - n0, z1 - z0), OBJECT, center, yaw)


def furnish(storey: StoreyPlan, index: int, segments: list[WallSegment], rng,
            clutter: str = "boxes") -> tuple[dict, dict, list[Footprint]]:
    """Named furniture meshes for one room, counts per kind, and the floor they occupy. `clutter`
    "varied" adds `clutter.dress_windows` before the box furniture and `clutter.add_clutter` after it."""
    if clutter not in CLUTTER:
        raise InputError(f"unknown clutter {clutter!r} ({' or '.join(CLUTTER)})")
    placer = Placer(storey, index, segments, rng)
    parts, counts = {}, dict.fromkeys(("closet_flush", "wardrobe_to_ceiling", "bed", "table", "sofa", "shelf",
                                       "small_objects", *KINDS), 0)
    small_spots = []  # (x, y, z) tops where small objects can stand
    shelf_boards = []  # (segment, u0, u1, depth, z, free height above) for books

    def add(kind, mesh):
        counts[kind] += 1
        parts[f"{kind.replace('_', ' ').capitalize()} {counts[kind]}"] = mesh

    if clutter == "varied":
        dress_windows(placer, segments, rng, add)

    if rng.random() < 0.6:  # closet flush against a wall
        width, depth, height = rng.uniform(0.8, 2.0), rng.uniform(0.5, 0.65), rng.uniform(1.8, 2.1)
        spot = placer.against_wall(width, depth, height)
        if spot:
            segment, u, (rise, _, _) = spot
            body = _wall_box(segment, u, u + width, 0.0, depth, rise, rise + height)
            handles = [_wall_box(segment, u + width * k - 0.02, u + width * k + 0.02, depth, depth + 0.03,
                                 rise + 1.0, rise + 1.15) for k in (0.45, 0.55)]
            add("closet_flush", concatenate([body] + handles))
    if rng.random() < 0.5:  # wardrobe up to a flat ceiling
        width, depth = rng.uniform(0.9, 1.8), rng.uniform(0.55, 0.65)
        spot = placer.against_wall(width, depth, 2.0)
        if spot:
            segment, u, (rise, room_height, ceiling_ptp) = spot
            if ceiling_ptp < 1e-9:
                add("wardrobe_to_ceiling", _wall_box(segment, u, u + width, 0.0, depth, rise, rise + room_height))
            else:
                placer.taken.pop()
    if rng.random() < 0.5:  # bed, head against a wall
        width, length = rng.choice([0.9, 1.4, 1.6, 1.8]), rng.uniform(1.9, 2.1)
        spot = placer.against_wall(width, length, 1.0)
        if spot:
            segment, u, (rise, _, _) = spot
            add("bed", concatenate([
                _wall_box(segment, u, u + width, 0.0, length, rise, rise + 0.3),
                _wall_box(segment, u + 0.02, u + width - 0.02, 0.05, length - 0.02, rise + 0.3, rise + 0.5),
                _wall_box(segment, u, u + width, 0.0, 0.06, rise, rise + 0.9),
            ]))
    if rng.random() < 0.5:  # sofa against a wall
        width, depth = rng.uniform(1.6, 2.4), rng.uniform(0.8, 0.95)
        spot = placer.against_wall(width, depth, 0.85)
        if spot:
            segment, u, (rise, _, _) = spot
            add("sofa", concatenate([
                _wall_box(segment, u, u + width, 0.0, depth, rise, rise + 0.42),
                _wall_box(segment, u, u + width, 0.0, 0.22, rise + 0.42, rise + 0.85),
                _wall_box(segment, u, u + 0.18, 0.22, depth, rise + 0.42, rise + 0.62),
                _wall_box(segment, u + width - 0.18, u + width, 0.22, depth, rise + 0.42, rise + 0.62),
            ]))
    if rng.random() < 0.5:  # shelf with boards
        width, depth, height = rng.uniform(0.6, 1.5), rng.uniform(0.25, 0.4), rng.uniform(0.9, 2.0)
        spot = placer.against_wall(width, depth, height)
        if spot:
            segment, u, (rise, _, _) = spot
            boards = [_wall_box(segment, u, u + width, 0.0, depth, rise + z, rise + z + 0.02)
                      for z in np.linspace(0.1, height - 0.02, max(2, int(height / 0.4)))]
            sides = [_wall_box(segment, u + du, u + du + 0.02, 0.0, depth, rise, rise + height)
                     for du in (0.0, width - 0.02)]
            add("shelf", concatenate(boards + sides))
            f = segment.frame
            levels = np.linspace(0.1, height - 0.02, max(2, int(height / 0.4)))
            shelf_boards += [(segment, u + 0.02, u + width - 0.02, depth, rise + z + 0.02, gap - 0.02)
                             for z, gap in zip(levels[:-1], np.diff(levels))]
            for z in levels[:-1]:
                point = f.origin + f.along * (u + width / 2) + f.normal * depth / 2
                small_spots.append((point[0], point[1], rise + z + 0.02, min(width, 0.6) / 2, depth / 2))
    if rng.random() < 0.7:  # table with chairs
        size_x, size_y = rng.uniform(0.8, 1.8), rng.uniform(0.6, 1.0)
        spot = placer.free_standing(size_x, size_y, 0.8)
        if spot:
            (cx, cy), rise = spot
            top = rise + 0.74
            pieces = [box((size_x, size_y, 0.04), OBJECT, (cx, cy, storey.floor_z + top - 0.02))]
            pieces += [box((0.05, 0.05, top - 0.04 - rise), OBJECT,
                           (cx + sx * (size_x / 2 - 0.05), cy + sy * (size_y / 2 - 0.05),
                            storey.floor_z + rise + (top - 0.04 - rise) / 2))
                       for sx in (-1, 1) for sy in (-1, 1)]
            for side in range(int(rng.integers(0, 5))):  # chairs along the long sides
                sy = -1 if side % 2 == 0 else 1
                chair_x = cx + (side // 2 - 0.5) * size_x / 2
                chair_y = cy + sy * (size_y / 2 + 0.25)
                pieces.append(box((0.42, 0.42, 0.45), OBJECT, (chair_x, chair_y, storey.floor_z + rise + 0.225)))
                pieces.append(box((0.42, 0.05, 0.45), OBJECT,
                                  (chair_x, chair_y + sy * 0.2, storey.floor_z + rise + 0.675)))
            add("table", concatenate(pieces))
            small_spots.append((cx, cy, top, size_x / 2 - 0.1, size_y / 2 - 0.1))
    for x, y, z, reach_x, reach_y in small_spots:  # small objects on tops
        for _ in range(int(rng.integers(0, 4))):
            size = rng.uniform(0.06, 0.3, 3) * [1, 1, 0.8]
            ox = rng.uniform(-1, 1) * max(0.0, reach_x - size[0] / 2)
            oy = rng.uniform(-1, 1) * max(0.0, reach_y - size[1] / 2)
            add("small_objects", box(size, OBJECT, (x + ox, y + oy, storey.floor_z + z + size[2] / 2)))
    for _ in range(int(rng.integers(0, 3))):  # and on the floor
        size = rng.uniform(0.2, 0.5, 3)
        spot = placer.free_standing(size[0], size[1], size[2], margin=0.0)
        if spot:
            (x, y), rise = spot
            add("small_objects", box(size, OBJECT, (x, y, storey.floor_z + rise + size[2] / 2)))
    if clutter == "varied":
        add_clutter(placer, segments, storey.floor_z, shelf_boards, rng, add)
    return parts, counts, placer.taken
