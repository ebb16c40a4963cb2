"""Storeys and rooms of a canonical scan (metres, z up, walls roughly along x and y): rooms are the
storey's free space seen from above, cut at walls and doorways.

Free space is where a horizontal surface is seen from above (a floor, a ceiling, a table top:
storeys.py's horizontal voxels), on a raster aligned to the storey's walls. A wall is a column
with points at many heights from low down to near its top (a sparse scan's wall voxels may look
horizontal one by one); furniture is no wall (its top stays below the ceiling seen beside it),
nor is a beam over floor the scan missed. Far from a laser scanner, where its rings of points lie
farther apart than a cell, floors are also read on a coarser raster. The free space is cut into
rooms at its narrow places: a room is the space within half a doorway of its core, the cells
farther than that from any wall.
"""

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from ..geometry import polygon_area
from .storeys import LEVEL_BIN, StoreyError, StoreySplit, split_storeys, voxelize

__all__ = ["RoomSplit", "StoreyError", "StoreySplit", "split_rooms", "split_storeys", "wall_yaw"]

ROOM_CELL = 0.05  # m: the top-down raster
DOORWAY = 1.2  # m: rooms joined by an opening narrower than this are two rooms (doors: 0.7-1.0 m)
CORRIDOR = 0.8  # m: a narrow place is a room of its own (a corridor) only this wide; a seam in a sparse wall is not
MIN_ROOM_AREA = 1.5  # m^2: smaller pieces (a closet, a stair well) join the neighbour they share most border with
MAX_HOLE_AREA = 4.0  # m^2: a wardrobe up to the ceiling or a bed seen from the side inside a room is part of it,
MIN_HOLE_RADIUS = 0.25  # m: when it is this thick; a piece of wall between two doors is thinner
UNSEEN_WIDTH = 8  # cells (0.4 m): empty places at least this wide are no wall's inside
UNSEEN_RIM = 0.3  # an unseen piece of floor has seen floor around this much of it; a wardrobe's inside has faces
COARSE = 4  # cells (20 cm): the coarse raster of far, sparse floors
MIN_FREE_AREA = 0.25  # m^2: free specks (a window sill seen alone) are dropped
FURNITURE_GAP = 0.4  # m: an obstacle whose top is this far below every ceiling seen beside it is no wall
FURNITURE_REACH = 5  # cells: how near those ceilings (25 cm; a wall always reaches the lowest ceiling beside it)
WALL_BAND = 0.15  # m above the floor and below a column's top: the heights where only walls and furniture stand
WALL_HEIGHTS = 6  # height bins (of LEVEL_BIN) of a column in that band: a wall's face or furniture's side
CEILING_GAPS = 5  # cells: the ceiling over a cell is the highest seen this near it
HEADROOM = 1.0  # m above the floor: the tops seen above this are ceilings (a roof near its eaves too)
YAW_POINTS = 40_000  # wall points a yaw is measured on (evenly taken)
WALL_REACH = 0.35  # m: points this near a room's free floor (its walls' faces) are the room's
OUTLINE_TOLERANCE = 1.5  # cells: footprints are simplified this far from the raster's outline


@dataclass
class RoomSplit:
    id: str  # "s0_r0": storey and room index, rooms in order of their lowest-left corner
    storey: int
    mask: np.ndarray  # (n,) bool over the points given
    footprint: np.ndarray  # (m, 2) float64: the outline of its free floor (up to its walls), counter-clockwise
    yaw_deg: float  # the direction of its walls, degrees in [-45, 45) (wall_yaw of its points)


def split_rooms(points, storey: StoreySplit) -> list[RoomSplit]:
    """The rooms of `storey` among canonical (n, 3) `points`: each room gets the storey's points
    over its footprint, and the wall points it faces (up to WALL_REACH from its free floor)."""
    points = np.asarray(points, dtype=np.float64)
    members = np.flatnonzero(storey.mask)
    if len(members) == 0:
        return []
    own = points[members]
    unturned = voxelize(own, ROOM_CELL, LEVEL_BIN)
    upright = ~unturned.horizontal[unturned.of_point]  # walls show their direction; floors seen through a door not
    yaw = wall_yaw(own[upright, :2]) if upright.sum() >= 100 else 0.0
    aligned = np.column_stack([_rotate(own[:, :2], -yaw), own[:, 2]])
    voxels = voxelize(aligned, ROOM_CELL, LEVEL_BIN)  # columns of the raster's cells
    flat = voxels.horizontal[voxels.of_point]
    origin = voxels.origin[:2]
    cell = voxels.ijk[voxels.of_point, :2]
    shape = voxels.shape2d
    seen, occupied = np.zeros(shape, dtype=bool), np.zeros(shape, dtype=bool)
    seen[cell[flat, 0], cell[flat, 1]] = True
    occupied[cell[:, 0], cell[:, 1]] = True
    top = np.full(shape, -np.inf)
    np.maximum.at(top, (cell[:, 0], cell[:, 1]), own[:, 2])
    seen &= ~_wall_faces(voxels, top, storey)
    ceilings = seen & (top > storey.floor_z + HEADROOM)
    # a sparse scan misses the ceiling over many cells: a furniture top there would pass for a low ceiling
    ceiling = ndimage.maximum_filter(np.where(ceilings, top, -np.inf), size=CEILING_GAPS)
    lowest_ceiling = ndimage.minimum_filter(np.where(ceiling > -np.inf, ceiling, np.inf), size=2 * FURNITURE_REACH + 1)
    furniture = occupied & ~seen & (top < lowest_ceiling - FURNITURE_GAP)  # walls reach the ceilings beside them
    bottom = np.full(shape, np.inf)
    np.minimum.at(bottom, (cell[:, 0], cell[:, 1]), own[:, 2])
    overhead = occupied & ~seen & (bottom > storey.floor_z + HEADROOM)  # a beam or a lamp over floor not seen
    rooms = _merge_small(_cut_rooms(_clean_free(seen | furniture | overhead, occupied)))
    gap, nearest = ndimage.distance_transform_edt(rooms == 0, return_indices=True)
    reach = np.where(gap * ROOM_CELL <= WALL_REACH, rooms[nearest[0], nearest[1]], 0)
    point_room = reach[cell[:, 0], cell[:, 1]]
    order = sorted(range(1, rooms.max() + 1), key=lambda r: tuple(np.argwhere(rooms == r).min(axis=0)[::-1]))
    splits = []
    for k, label in enumerate(r for r in order if (rooms == r).any()):
        mine = point_room == label
        mask = np.zeros(len(points), dtype=bool)
        mask[members[mine]] = True
        walls = own[mine & ~flat, :2]
        outline = _rotate(origin + _outline(rooms == label) * ROOM_CELL, yaw)
        splits.append(RoomSplit(f"s{storey.index}_r{k}", storey.index, mask, outline,
                                wall_yaw(walls) if len(walls) >= 100 else yaw))
    return splits


def _wall_faces(voxels, top: np.ndarray, storey: StoreySplit) -> np.ndarray:
    """(nx, ny) bool: the columns that are a wall's face: points at WALL_HEIGHTS heights or more
    between floor and ceiling (not counting the column's top, its ceiling), from below HEADROOM (a
    beam's side starts higher) up to less than FURNITURE_GAP below that top (furniture stops
    lower). A sparse scan leaves a wall's voxels
    lone enough to look horizontal, so its columns would pass as seen floor."""
    i, j = voxels.ijk[:, 0], voxels.ijk[:, 1]
    z = voxels.origin[2] + (voxels.ijk[:, 2] + 0.5) * voxels.dz
    below_top = (z > storey.floor_z + WALL_BAND) & (z < top[i, j] - WALL_BAND)
    heights = np.bincount(i[below_top] * top.shape[1] + j[below_top], minlength=top.size).reshape(top.shape)
    highest, lowest = np.full(top.shape, -1e9), np.full(top.shape, 1e9)
    np.maximum.at(highest, (i[below_top], j[below_top]), z[below_top])
    np.minimum.at(lowest, (i[below_top], j[below_top]), z[below_top])
    return ((heights >= WALL_HEIGHTS) & (top - highest < FURNITURE_GAP + WALL_BAND)
            & (lowest < storey.floor_z + HEADROOM))


def wall_yaw(xy: np.ndarray, bin_size: float = 0.03) -> float:
    """The direction of the walls of (n, 2) points of vertical surfaces, degrees in [-45, 45):
    walls run along it and at right angles to it. First the mean direction (modulo 90 degrees)
    of the edges of their top-down density, then the angle near it whose projections on both
    axes are sharpest (the largest sum of squared histogram counts), to 0.05 degrees."""
    xy = np.asarray(xy, dtype=np.float64)[:, :2]
    if len(xy) < 2:
        return 0.0
    xy = xy[:: max(1, len(xy) // YAW_POINTS)] - xy.mean(axis=0)
    cells = np.floor((xy - xy.min(axis=0)) / bin_size).astype(np.int64)
    density = np.zeros(tuple(cells.max(axis=0) + 1))
    np.add.at(density, (cells[:, 0], cells[:, 1]), 1.0)
    density = ndimage.gaussian_filter(density, 1.0)
    gx, gy = ndimage.sobel(density, axis=0), ndimage.sobel(density, axis=1)
    weight = gx**2 + gy**2
    coarse = np.degrees(np.angle(np.sum(weight * np.exp(4j * np.arctan2(gy, gx))))) / 4

    def sharpness(degrees: float) -> float:
        c, s = np.cos(np.radians(degrees)), np.sin(np.radians(degrees))
        total = 0.0
        for along in (xy @ [c, s], xy @ [-s, c]):
            counts = np.bincount(np.floor((along - along.min()) / bin_size).astype(np.int64))
            total += float(np.dot(counts, counts))
        return total

    best = coarse
    for reach, step in ((1.5, 0.25), (0.25, 0.05)):
        around = best + np.arange(-reach, reach + step / 2, step)
        best = float(around[np.argmax([sharpness(a) for a in around])])
    return (best + 45.0) % 90.0 - 45.0


def _rotate(xy: np.ndarray, degrees: float) -> np.ndarray:
    c, s = np.cos(np.radians(degrees)), np.sin(np.radians(degrees))
    return xy @ np.array([[c, s], [-s, c]])


def _clean_free(seen: np.ndarray, occupied: np.ndarray) -> np.ndarray:
    """Free space from where horizontal surfaces were `seen`, without the gaps of sparse sampling
    (a cell or two), with small thick enclosed obstacles filled, without specks, and with the unseen
    floor of its rooms: blobs of empty cells wider than a wall is thick (the inside of a wall
    never is), walled in (the outside reaches the raster's border) and with seen floor around
    much of them (not a wardrobe's inside, nor an unseen courtyard)."""
    pad = lambda a: np.pad(a, UNSEEN_WIDTH)  # noqa: E731
    walls = pad(occupied & ~seen)
    free = ndimage.binary_closing(pad(seen), np.ones((3, 3), bool)) & ~walls  # a 10 cm wall is two cells
    obstacles = ndimage.maximum_filter(walls, size=3)  # closes gaps in a wall's face
    free |= _coarse_seen(pad(seen)) & ~ndimage.maximum_filter(walls, size=COARSE + 1)  # far from a scanner
    specks, count = ndimage.label(_enclosed(~free) & ~obstacles)  # floor a sparse scan missed, away from walls
    free |= (np.bincount(specks.ravel(), minlength=count + 1) * ROOM_CELL**2 <= MAX_HOLE_AREA)[specks] & (specks > 0)
    empty = ndimage.maximum_filter(ndimage.minimum_filter(~pad(occupied) & ~obstacles, size=UNSEEN_WIDTH),
                                   size=UNSEEN_WIDTH)
    blobs, count = ndimage.label(_enclosed(empty))
    rim = ndimage.maximum_filter(blobs, size=3) * (blobs == 0)  # the cells around each blob (most of them)
    rim_size = np.maximum(np.bincount(rim.ravel(), minlength=count + 1), 1)
    seen_rim = np.bincount(rim[free], minlength=count + 1) / rim_size
    free |= (seen_rim >= UNSEEN_RIM)[blobs] & (blobs > 0)
    parts, count = ndimage.label(_enclosed(~free))
    if count:
        thickness = ndimage.maximum(ndimage.distance_transform_edt(parts > 0), parts, np.arange(1, count + 1))
        area = np.bincount(parts.ravel(), minlength=count + 1)[1:] * ROOM_CELL**2
        filled = np.r_[False, (area <= MAX_HOLE_AREA) & (np.asarray(thickness) * ROOM_CELL >= MIN_HOLE_RADIUS)]
        free |= filled[parts]
    free = ndimage.binary_opening(free, np.ones((3, 3), bool))  # no seams inside a sparsely seen wall
    parts, count = ndimage.label(free)
    free &= (np.bincount(parts.ravel(), minlength=count + 1) * ROOM_CELL**2 >= MIN_FREE_AREA)[parts]
    return free[UNSEEN_WIDTH:-UNSEEN_WIDTH, UNSEEN_WIDTH:-UNSEEN_WIDTH]


def _coarse_seen(seen: np.ndarray) -> np.ndarray:
    """Where horizontal surfaces were seen at COARSE times the raster's cell, gaps of a coarse cell
    closed: far from a laser scanner its rings of points lie farther apart than a cell."""
    nx, ny = -(-seen.shape[0] // COARSE), -(-seen.shape[1] // COARSE)
    blocks = np.pad(seen, ((0, nx * COARSE - seen.shape[0]), (0, ny * COARSE - seen.shape[1])))
    blocks = ndimage.binary_closing(blocks.reshape(nx, COARSE, ny, COARSE).any(axis=(1, 3)), np.ones((3, 3), bool))
    return np.repeat(np.repeat(blocks, COARSE, axis=0), COARSE, axis=1)[:seen.shape[0], :seen.shape[1]]


def _enclosed(cells: np.ndarray) -> np.ndarray:
    """The cells of pieces of `cells` that do not reach the raster's border."""
    parts, _ = ndimage.label(cells)
    border = np.unique(np.concatenate([parts[0], parts[-1], parts[:, 0], parts[:, -1]]))
    return cells & ~np.isin(parts, border)


def _cut_rooms(free: np.ndarray) -> np.ndarray:
    """(nx, ny) int room labels (0: no room). Cores are where the clearance (the distance to the
    nearest wall) exceeds half a doorway, so two cores only touch through openings wider than
    DOORWAY; a room is its core and every free cell within half a doorway of it (the disks the
    core's cells hold). What is left are narrow places: doorways and room corners go to the room
    nearest them; narrow places larger than MIN_ROOM_AREA and CORRIDOR wide are rooms of their own
    when they join several rooms (a corridor) or none, else part of the one they open into (an alcove)
    or, cut off from every room by no more than a cell of obstacles, of the one room beside them."""
    reach = DOORWAY / 2 / ROOM_CELL
    clearance = ndimage.distance_transform_edt(np.pad(free, 1))[1:-1, 1:-1]
    cores, count = ndimage.label(clearance > reach)
    rooms = _nearest_label(cores, free, reach)
    narrow, narrow_count = ndimage.label(free & (rooms == 0))
    sizes = np.bincount(narrow.ravel(), minlength=narrow_count + 1) * ROOM_CELL**2
    neighbours = np.bincount(np.unique(_touching(narrow, rooms), axis=0)[:, 0], minlength=narrow_count + 1)
    widest = np.r_[0.0, ndimage.maximum(clearance, narrow, np.arange(1, narrow_count + 1))] if narrow_count else [0.0]
    own = (sizes >= MIN_ROOM_AREA) & (neighbours != 1) & (2 * np.asarray(widest) * ROOM_CELL >= CORRIDOR)
    own[0] = False
    new_label = np.zeros(narrow_count + 1, dtype=np.int64)
    near = np.unique(_touching(narrow, ndimage.maximum_filter(rooms, size=3)), axis=0)  # across a cell
    near = near[(neighbours[near[:, 0]] == 0) & (np.bincount(near[:, 0], minlength=narrow_count + 1)[near[:, 0]] == 1)]
    new_label[near[:, 0]] = near[:, 1]  # a stair's treads cut off by its risers belong to the room beside them
    own &= new_label == 0
    new_label[own] = rooms.max() + 1 + np.arange(own.sum())
    rooms = np.where(narrow > 0, new_label[narrow], rooms)
    parts, part_count = ndimage.label(free)
    reached = np.zeros(part_count + 1, dtype=bool)
    reached[parts[rooms > 0]] = True
    return _grow(rooms, free & reached[parts])


def _nearest_label(labels: np.ndarray, where: np.ndarray, reach: float) -> np.ndarray:
    """`labels` grown into the cells of `where` within `reach` cells of a labeled cell, each
    cell taking the label of the nearest."""
    if not labels.any():
        return labels
    distance, (i, j) = ndimage.distance_transform_edt(labels == 0, return_indices=True)
    return np.where(where & (distance <= reach), labels[i, j], labels)


def _grow(labels: np.ndarray, where: np.ndarray) -> np.ndarray:
    """`labels` grown through the cells of `where` a cell a step (never across a wall, as the
    nearest label by straight distance would), until every cell of `where` they reach has one."""
    labels = labels.copy()
    while True:  # inherently sequential: a front moving a cell a step
        front = where & (labels == 0) & (ndimage.maximum_filter(labels, size=3) > 0)
        if not front.any():
            return labels
        labels[front] = ndimage.maximum_filter(labels, size=3)[front]


def _merge_small(rooms: np.ndarray) -> np.ndarray:
    """Rooms under MIN_ROOM_AREA joined to the neighbour they share most border with (dropped when
    they have none), smallest first; labels renumbered 1..k."""
    rooms = rooms.copy()
    while True:
        sizes = np.bincount(rooms.ravel(), minlength=rooms.max() + 1) * ROOM_CELL**2
        small = [r for r in np.argsort(sizes) if r > 0 and 0 < sizes[r] < MIN_ROOM_AREA]
        if not small:
            break
        room = small[0]
        pairs = _touching(rooms, rooms)
        touching = np.concatenate([pairs[pairs[:, 0] == room, 1], pairs[pairs[:, 1] == room, 0]])
        rooms[rooms == room] = np.bincount(touching).argmax() if len(touching) else 0
    _, compact = np.unique(rooms, return_inverse=True)
    return compact.reshape(rooms.shape) if rooms.min() == 0 else compact.reshape(rooms.shape) + 1


def _touching(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(k, 2) the label pairs (of a, of b) of side-by-side cells, both labeled (and different
    where a is b), once per shared cell side."""
    pairs = np.concatenate([np.column_stack([x.ravel(), y.ravel()]) for x, y in
                            ((a[:-1], b[1:]), (a[1:], b[:-1]), (a[:, :-1], b[:, 1:]), (a[:, 1:], b[:, :-1]))])
    keep = (pairs[:, 0] > 0) & (pairs[:, 1] > 0)
    return pairs[keep & (pairs[:, 0] != pairs[:, 1])] if a is b else pairs[keep]


def _outline(region: np.ndarray) -> np.ndarray:
    """(m, 2) counter-clockwise outline, in cells from the raster's corner, of the largest piece
    of a raster region with its holes filled: the cell edges between it and the rest, chained
    (turning left at a corner two pieces share) and simplified (Douglas-Peucker)."""
    parts, count = ndimage.label(region)
    if count == 0:
        return np.zeros((0, 2))
    inside = np.pad(ndimage.binary_fill_holes(parts == np.bincount(parts.ravel())[1:].argmax() + 1), 1)
    starts, ends = [], []
    for (di, dj), start, end in (((0, -1), (0, 0), (1, 0)), ((1, 0), (1, 0), (1, 1)),
                                 ((0, 1), (1, 1), (0, 1)), ((-1, 0), (0, 1), (0, 0))):
        i, j = np.nonzero(inside & ~np.roll(inside, (-di, -dj), axis=(0, 1)))
        starts.append(np.column_stack([i + start[0], j + start[1]]))
        ends.append(np.column_stack([i + end[0], j + end[1]]))
    starts, ends = np.concatenate(starts) - 1, np.concatenate(ends) - 1
    leaving: dict = {}
    for e, vertex in enumerate(map(tuple, starts)):
        leaving.setdefault(vertex, []).append(e)
    used = np.zeros(len(starts), dtype=bool)
    loops = []
    for first in range(len(starts)):  # inherently sequential: walking a chain of edges
        if used[first]:
            continue
        loop, e = [], first
        while not used[e]:
            used[e] = True
            loop.append(starts[e])
            heading = ends[e] - starts[e]
            options = [o for o in leaving[tuple(ends[e])] if not used[o] or o == first]
            e = max(options, key=lambda o: np.cross(heading, ends[o] - starts[o]))  # the leftmost turn
        loops.append(np.array(loop, dtype=float))
    loop = max(loops, key=polygon_area)
    return _simplify(loop, OUTLINE_TOLERANCE)


def _simplify(loop: np.ndarray, tolerance: float) -> np.ndarray:
    """A closed polygon's vertices within `tolerance` of it (Douglas-Peucker from its two most
    distant vertices)."""
    far = int(np.argmax(np.linalg.norm(loop - loop[0], axis=1)))
    keep = np.zeros(len(loop), dtype=bool)
    keep[[0, far]] = True
    stack = [(0, far), (far, len(loop))]
    while stack:
        a, b = stack.pop()
        end = loop[b % len(loop)]
        if b - a < 2:
            continue
        middle = loop[a + 1:b]
        chord = end - loop[a]
        length = np.linalg.norm(chord)
        offset = middle - loop[a]
        distance = (np.abs(np.cross(chord, offset)) / length if length > 0 else np.linalg.norm(offset, axis=1))
        k = int(np.argmax(distance))
        if distance[k] > tolerance:
            keep[a + 1 + k] = True
            stack += [(a, a + 1 + k), (a + 1 + k, b)]
    simple = loop[keep]
    return simple if polygon_area(simple) > 0 else simple[::-1]
