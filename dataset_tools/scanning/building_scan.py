"""Synthetic scans of whole buildings with their truth, for the storey and room tests and the
benchmark: a footprint cut into rooms (the same walls on every storey), doorways between them,
windows, furniture, a staircase up through a stairwell, floors and ceilings, sampled as a scanner
inside sees them (the rooms' own faces, none of a wall's inside or outside) with some noise.
Canonical metres, z up, the lowest floor at z = 0. `house_scan` samples the procedural houses of
dataset_tools.houses the same way."""

from dataclasses import dataclass, field

import numpy as np

from ..dataset.grids import sample_surface
from ..geometry import point_in_polygon
from ..houses.generator import generate_house
from ..mesh import concatenate

WALL = 0.15  # m: wall thickness
DOOR_WIDTH, DOOR_HEIGHT = 0.9, 2.1  # m
MIN_ROOM_SIDE = 3.0  # m: rooms are cut no smaller than this
MAX_ROOM_SIDE = 8.0  # m: and cut again when larger
SLAB = 0.3  # m between a storey's ceiling and the floor above
TREADS, TREAD_RUN, STAIR_WIDTH = 14, 0.28, 1.0  # m: a straight staircase
NOISE = 0.005  # m: the scanner's range noise (standard deviation)
WALL_SIDE = 0.3  # m: a house's wall points this near a room's footprint are the room's (its walls' thickness)
STRAY = 0.002  # of the points: strays anywhere in a storey (dust, reflections)


@dataclass
class Room:
    storey: int
    box: tuple[float, float, float, float]  # (x0, y0, x1, y1) of its free floor in its own frame
    yaw_deg: float = 0.0  # its walls' turn about the box's centre
    doors: list = field(default_factory=list)  # (side 0-3: -y, +x, +y, -x; the x or y of its centre)

    @property
    def footprint(self) -> np.ndarray:
        """(4, 2) counter-clockwise corners of its free floor."""
        x0, y0, x1, y1 = self.box
        return self.to_world(np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]]))

    def to_world(self, xy: np.ndarray) -> np.ndarray:
        centre = np.array([self.box[0] + self.box[2], self.box[1] + self.box[3]]) / 2
        c, s = np.cos(np.radians(self.yaw_deg)), np.sin(np.radians(self.yaw_deg))
        return (xy - centre) @ np.array([[c, s], [-s, c]]) + centre


@dataclass
class BuildingPlan:
    rooms: list[Room]  # index = the room number of building_scan's truth
    floors: list[float]  # m: each storey's floor z
    ceilings: list[float]  # m: each storey's ceiling z
    stair: tuple[float, float, float, float]  # (x0, y0, x1, y1) of the staircase (on storey 0 to 1)


def building_plan(seed: int, storeys: int = 2, size=(30.0, 20.0), turned_deg: float = 0.0) -> BuildingPlan:
    """The rooms of a building of `storeys` on a `size` footprint: the footprint cut in two again
    and again (the same cells on every storey), each room's doors a spanning tree of its
    neighbours plus a few more. With `turned_deg`, one ground-floor room has its own walls
    turned that far, inside its cell (no doors: a room of its own)."""
    rng = np.random.default_rng(seed)
    cells = _cut([(0.0, 0.0, float(size[0]), float(size[1]))], rng)
    heights = rng.uniform(2.6, 3.0, storeys)
    floors = [0.0]
    for h in heights[:-1]:
        floors.append(floors[-1] + h + SLAB)
    ceilings = [f + h for f, h in zip(floors, heights)]
    stair_cell = max(range(len(cells)), key=lambda k: cells[k][2] - cells[k][0])
    x0, y0 = cells[stair_cell][0] + WALL / 2 + 0.3, cells[stair_cell][1] + WALL / 2
    stair = (x0, y0, x0 + (TREADS - 1) * TREAD_RUN, y0 + STAIR_WIDTH)  # its last tread is the floor above
    turned = -1
    if turned_deg:
        turned = max((k for k in range(len(cells)) if k != stair_cell),
                     key=lambda k: min(cells[k][2] - cells[k][0], cells[k][3] - cells[k][1]))
    rooms = []
    for s in range(storeys):
        doors = _doors(cells, rng, {turned} if s == 0 else set(), stair)
        for k, (cx0, cy0, cx1, cy1) in enumerate(cells):
            box = (cx0 + WALL / 2, cy0 + WALL / 2, cx1 - WALL / 2, cy1 - WALL / 2)
            if s == 0 and k == turned:
                rooms.append(Room(s, _inscribed(box, turned_deg), turned_deg))
            else:
                rooms.append(Room(s, box, 0.0, doors[k]))
    return BuildingPlan(rooms, floors, ceilings, stair)


def building_scan(seed: int, storeys: int = 2, size=(30.0, 20.0), points: int = 800_000,
                  turned_deg: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(points (n, 3) float64, storey (n,) int, room (n,) int): a scan of building_plan(seed, ...)
    with about `points` points; each point's true storey and room (an index into the plan's
    rooms), -1 for the stairs within the slab, the doorways' reveals and strays."""
    plan = building_plan(seed, storeys, size, turned_deg)
    rng = np.random.default_rng(seed + 1)
    faces = []  # (origin (3,), u (3,), v (3,), storey, room)
    for k in range(len(plan.rooms)):
        faces += _room_faces(plan, k, rng)
    faces += _stair_faces(plan)
    areas = np.array([np.linalg.norm(np.cross(u, v)) for _, u, v, _, _ in faces])
    counts = rng.multinomial(int(points * (1 - STRAY)), areas / areas.sum())
    origin = np.repeat(np.array([f[0] for f in faces]), counts, axis=0)
    a, b = rng.random((2, counts.sum(), 1))
    xyz = origin + a * np.repeat(np.array([f[1] for f in faces]), counts, axis=0) \
        + b * np.repeat(np.array([f[2] for f in faces]), counts, axis=0)
    storey = np.repeat([f[3] for f in faces], counts)
    room = np.repeat([f[4] for f in faces], counts)
    for k, r in enumerate(plan.rooms):  # turned rooms: their faces were made in the room's own frame
        if r.yaw_deg:
            xyz[room == k, :2] = r.to_world(xyz[room == k, :2])
    xyz += rng.normal(0.0, NOISE, xyz.shape)
    strays = points - len(xyz)
    stray = rng.random((strays, 3)) * [size[0], size[1], plan.ceilings[-1]]
    order = rng.permutation(len(xyz) + strays)  # a scan's order says nothing of its rooms
    return (np.concatenate([xyz, stray])[order], np.r_[storey, -np.ones(strays, int)][order],
            np.r_[room, -np.ones(strays, int)][order])


def _cut(cells: list, rng: np.random.Generator) -> list:
    """Cells cut across their longer side at a random place until none is longer than MAX_ROOM_SIDE
    (and some smaller ones too), none shorter than MIN_ROOM_SIDE."""
    done = []
    while cells:
        x0, y0, x1, y1 = cells.pop()
        along_x = x1 - x0 >= y1 - y0
        length = x1 - x0 if along_x else y1 - y0
        if length < 2 * MIN_ROOM_SIDE or (length <= MAX_ROOM_SIDE and rng.random() < 0.5):
            done.append((x0, y0, x1, y1))
            continue
        at = rng.uniform(MIN_ROOM_SIDE, length - MIN_ROOM_SIDE)
        cells += [(x0, y0, x0 + at, y1), (x0 + at, y0, x1, y1)] if along_x else \
            [(x0, y0, x1, y0 + at), (x0, y0 + at, x1, y1)]
    return done


def _doors(cells: list, rng: np.random.Generator, closed: set, stair: tuple) -> list[list]:
    """Each cell's doors (side, centre along its free floor's side): a random spanning tree of the
    cells that share a wall of at least 1.8 m, then a quarter of the other pairs; none onto the stairs."""
    pairs = []
    for a, (ax0, ay0, ax1, ay1) in enumerate(cells):
        for b, (bx0, by0, bx1, by1) in enumerate(cells):
            if a in closed or b in closed:
                continue
            if np.isclose(ax1, bx0) and min(ay1, by1) - max(ay0, by0) >= 1.8:
                pairs.append((a, b, 1, max(ay0, by0), min(ay1, by1)))
            if np.isclose(ay1, by0) and min(ax1, bx1) - max(ax0, bx0) >= 1.8:
                pairs.append((a, b, 2, max(ax0, bx0), min(ax1, bx1)))
    group = list(range(len(cells)))

    def root(k):
        while group[k] != k:
            k = group[k]
        return k

    doors: list[list] = [[] for _ in cells]
    for p in rng.permutation(len(pairs)):
        a, b, side, lo, hi = pairs[p]
        if root(a) == root(b) and rng.random() > 0.25:
            continue
        at = rng.uniform(lo + 0.4 + DOOR_WIDTH / 2, hi - 0.4 - DOOR_WIDTH / 2)
        wall = cells[a][3] if side == 2 else cells[a][2]
        floor = (at - DOOR_WIDTH / 2, wall - 1.0, at + DOOR_WIDTH / 2, wall + 1.0)
        if _overlap(floor if side == 2 else (floor[1], floor[0], floor[3], floor[2]), stair, 0.3):
            continue  # no door opens onto the stairs
        group[root(a)] = root(b)
        doors[a].append((side, at))
        doors[b].append(((side + 2) % 4, at))
    return doors


def _inscribed(box, degrees: float) -> tuple:
    """The largest box of `box`'s proportions that fits in it when turned by `degrees`, less 0.3 m."""
    w, h = box[2] - box[0] - 0.6, box[3] - box[1] - 0.6
    c, s = abs(np.cos(np.radians(degrees))), abs(np.sin(np.radians(degrees)))
    scale = min(w / (w * c + h * s), h / (w * s + h * c))
    cx, cy = (box[0] + box[2]) / 2, (box[1] + box[3]) / 2
    return (cx - w * scale / 2, cy - h * scale / 2, cx + w * scale / 2, cy + h * scale / 2)


def _rect(origin, u, v, storey: int, room: int) -> tuple:
    return np.asarray(origin, float), np.asarray(u, float), np.asarray(v, float), storey, room


def _room_faces(plan: BuildingPlan, k: int, rng: np.random.Generator) -> list:
    """A room's floor (less under its furniture and the stairwell), ceiling (less the stairwell),
    the inner faces of its walls with their doorways and windows cut out, the doorways' sides and
    its furniture's tops and sides."""
    room = plan.rooms[k]
    s, (x0, y0, x1, y1) = room.storey, room.box
    floor, ceiling = plan.floors[s], plan.ceilings[s]
    faces = []
    corners = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]
    for side in range(4):
        start, end = np.array(corners[side]), np.array(corners[(side + 1) % 4])
        length = np.linalg.norm(end - start)
        along = (end - start) / length
        gaps = [(at - DOOR_WIDTH / 2, at + DOOR_WIDTH / 2, 0.0, DOOR_HEIGHT) for at in
                (abs(c - [x0, y0, x1, y1][sd]) for sd, c in room.doors if sd == side)]
        for at in rng.uniform(1.0, max(length - 1.0, 1.0), rng.integers(0, 2) if length > 3.0 else 0):
            if all(abs(at - g[0] - DOOR_WIDTH / 2) > 1.6 for g in gaps):
                gaps.append((at - 0.6, at + 0.6, 0.9, 2.1))  # a window
        for a, b, lo, hi in _wall_pieces(length, ceiling - floor, gaps):
            faces.append(_rect([*(start + a * along), floor + lo], [*((b - a) * along), 0], [0, 0, hi - lo], s, k))
        outward = np.array([along[1], -along[0]]) * WALL
        for a, b, lo, hi in gaps:  # the reveals of its openings, to the wall's middle
            for t in (a, b):
                faces.append(_rect([*(start + t * along), floor + lo], [*(outward / 2), 0], [0, 0, hi - lo], s, k))
            faces.append(_rect([*(start + a * along), floor + hi], [*((b - a) * along), 0], [*(outward / 2), 0], s, k))
            if lo == 0.0:  # the threshold of a doorway belongs to neither room
                faces.append(_rect([*(start + a * along), floor], [*((b - a) * along), 0], [*outward, 0], s, -1))
    holes = _furniture(room, floor, faces, k, rng, plan.stair if s == 0 else None)
    holes_above = [plan.stair] if s == 0 and len(plan.floors) > 1 and room.yaw_deg == 0 else []
    holes_below = [plan.stair] if s == 1 else []  # the stairs rise from the ground floor to the first
    faces += [_rect([a, b, floor], [c - a, 0, 0], [0, d - b, 0], s, k) for a, b, c, d in
              _minus((x0, y0, x1, y1), holes + holes_below)]
    faces += [_rect([a, b, ceiling], [c - a, 0, 0], [0, d - b, 0], s, k) for a, b, c, d in
              _minus((x0, y0, x1, y1), holes_above)]
    if s == 1:  # a railing along the stairwell's open side and its low end; the stairs arrive at its high end
        a, b, c, d = plan.stair
        for start, u in (((a, d), (c - a, 0)), ((a, b), (0, d - b))):
            if x0 <= start[0] <= x1 and y0 <= start[1] <= y1:
                faces.append(_rect([*start, floor], [*u, 0], [0, 0, 1.0], s, k))
    return faces


def _wall_pieces(length: float, height: float, gaps: list) -> list:
    """(a, b, lo, hi) rectangles of a wall `length` x `height` less its (a, b, lo, hi) openings:
    full-height strips between them, and the pieces below and above each."""
    pieces, at = [], 0.0
    for a, b, lo, hi in sorted(gaps):
        pieces.append((at, a, 0.0, height))
        pieces += [(a, b, 0.0, lo)] if lo > 0 else []
        pieces.append((a, b, hi, height))
        at = b
    pieces.append((at, length, 0.0, height))
    return [p for p in pieces if p[1] > p[0] and p[3] > p[2]]


def _furniture(room: Room, floor: float, faces: list, k: int, rng: np.random.Generator, stair) -> list:
    """Up to four boxes (beds, tables, cabinets, wardrobes) against the room's walls, clear of its
    doorways and the stairs, their tops and sides added to `faces`; returns their footprints (the
    floor under them is not seen)."""
    x0, y0, x1, y1 = room.box
    boxes = []
    for _ in range(rng.integers(1, 5)):
        w, d = rng.uniform(0.5, 2.0, 2)
        h = float(rng.choice([0.45, 0.75, 0.9, 2.0]))
        if w > x1 - x0 - 1.0 or d > y1 - y0 - 1.0:
            continue
        bx = rng.uniform(x0 + 0.05, x1 - w - 0.05)
        by = y1 - d - 0.02 if rng.random() < 0.5 else y0 + 0.02  # against the +y or the -y wall
        box = (bx, by, bx + w, by + d)
        if (stair is not None and _overlap(box, stair, 0.5)) or any(
                _overlap(box, _door_box(room, side, at), 0.0) for side, at in room.doors):
            continue
        boxes.append(box)
        a, b, c, d = box
        faces.append(_rect([a, b, floor + h], [c - a, 0, 0], [0, d - b, 0], room.storey, k))
        faces += [_rect([*p, floor], [*u, 0], [0, 0, h], room.storey, k) for p, u in
                  (((a, b), (c - a, 0)), ((c, b), (0, d - b)), ((a, d), (c - a, 0)), ((a, b), (0, d - b)))]
    return boxes


def _door_box(room: Room, side: int, at: float) -> tuple:
    """The 1 m deep floor in front of a door, kept clear."""
    x0, y0, x1, y1 = room.box
    half = DOOR_WIDTH / 2 + 0.1
    return [(at - half, y0, at + half, y0 + 1.0), (x1 - 1.0, at - half, x1, at + half),
            (at - half, y1 - 1.0, at + half, y1), (x0, at - half, x0 + 1.0, at + half)][side]


def _overlap(a, b, margin: float) -> bool:
    return a[0] < b[2] + margin and b[0] < a[2] + margin and a[1] < b[3] + margin and b[1] < a[3] + margin


def _minus(box, holes: list) -> list:
    """`box` less the `holes` (all (x0, y0, x1, y1)) as disjoint boxes: cut into the grid of the
    holes' edges, the cells outside every hole kept."""
    xs = np.unique(np.clip([box[0], box[2], *[h[0] for h in holes], *[h[2] for h in holes]], box[0], box[2]))
    ys = np.unique(np.clip([box[1], box[3], *[h[1] for h in holes], *[h[3] for h in holes]], box[1], box[3]))
    return [(a, b, c, d) for a, c in zip(xs[:-1], xs[1:]) for b, d in zip(ys[:-1], ys[1:])
            if not any(h[0] <= a and c <= h[2] and h[1] <= b and d <= h[3] for h in holes)]


def _stair_faces(plan: BuildingPlan) -> list:
    """The treads and risers of the staircase from storey 0 up to storey 1, in the room under it;
    treads inside the slab belong to no storey."""
    if len(plan.floors) < 2:
        return []
    x0, y0, x1, y1 = plan.stair
    room = next(k for k, r in enumerate(plan.rooms) if r.storey == 0 and r.yaw_deg == 0 and
                r.box[0] <= x0 and x1 <= r.box[2] and r.box[1] <= y0 and y1 <= r.box[3])
    rise = plan.floors[1] / TREADS
    faces = []
    for t in range(TREADS):
        x, z = x0 + t * TREAD_RUN, t * rise
        inside = z + rise <= plan.ceilings[0] + 0.05
        owner = (0, room) if inside else (-1, -1)
        faces.append(_rect([x, y0, z], [0, 0, rise], [0, y1 - y0, 0], *owner))
        if t < TREADS - 1:  # the last tread is the upper floor
            faces.append(_rect([x, y0, z + rise], [TREAD_RUN, 0, 0], [0, y1 - y0, 0], *owner))
    return faces


def house_scan(seed: int, spacing: float = 0.03, rooms=None):
    """(points, storey, room, rooms): the surfaces of generated house `seed` (its rooms named in
    `rooms`, all when None) sampled every `spacing`, hidden faces too, each point's true storey
    and room (index into the rooms returned) the one whose footprint holds it or whose footprint
    is nearest within WALL_SIDE (its walls), between that storey's floor and highest ceiling."""
    house = generate_house(seed, poses=2)
    chosen = [room for room in house.rooms if rooms is None or room.room_id in rooms]
    scene = concatenate([room.mesh for room in chosen])
    points = sample_surface(scene.triangles, scene.labels, spacing, seed)[0].astype(np.float64)
    floors = sorted({room.layout["floor_z"] for room in chosen})
    ceilings = [max(room.layout["ceiling_range"][1] for room in chosen if room.layout["floor_z"] == floor)
                for floor in floors]
    storey, truth = -np.ones(len(points), dtype=int), -np.ones(len(points), dtype=int)
    for s, (floor, top) in enumerate(zip(floors, ceilings)):
        storey[(points[:, 2] > floor - 0.1) & (points[:, 2] < top + 0.1)] = s
    nearest, held = np.full(len(points), WALL_SIDE), np.zeros(len(points), dtype=bool)
    for k, room in enumerate(chosen):
        footprint = np.asarray(room.layout["footprint"], float)
        near = np.flatnonzero((storey == floors.index(room.layout["floor_z"]))
                              & (points[:, :2] >= footprint.min(axis=0) - WALL_SIDE).all(axis=1)
                              & (points[:, :2] <= footprint.max(axis=0) + WALL_SIDE).all(axis=1))
        inside = point_in_polygon(points[near, :2], footprint)
        truth[near[inside]], held[near[inside]] = k, True
        near, gap = near[~inside], _edge_distance(points[near[~inside], :2], footprint)
        closer = (gap < nearest[near]) & ~held[near]
        nearest[near[closer]] = gap[closer]
        truth[near[closer]] = k  # its walls' faces and insides, up to WALL_SIDE out, belong to it
    return points, storey, truth, chosen


def _edge_distance(xy: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """(n,) distance of (n, 2) points to the nearest edge of an (m, 2) polygon."""
    a, b = polygon, np.roll(polygon, -1, axis=0)
    ab = b - a
    t = np.clip(np.einsum("nmk,mk->nm", xy[:, None] - a, ab) / np.maximum((ab**2).sum(axis=1), 1e-12), 0, 1)
    return np.linalg.norm(xy[:, None] - (a + t[..., None] * ab), axis=2).min(axis=1)
