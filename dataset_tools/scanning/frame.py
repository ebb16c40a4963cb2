"""The frame of a scan: which of the file's axes points up, the file's unit, the lowest floor and
the walls' direction, from the points alone; and the points far outside the rooms.

Up is the file axis (within a few degrees of tilt) along which the scan's largest planes lie
(floors and ceilings), pointing the way its objects stand; the unit is the one that puts a
ceiling 2.1 to 4.5 m above the floor; the walls' direction is fitted to the big vertical planes.
Surfaces and planes come from `surfaces`, on a voxel subsample, so any unit works the same.
"""

from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from .outside import beyond_rooms
from .surfaces import (
    FIT_DEGREES,
    Planes,
    Sample,
    basis,
    big_planes,
    fit_direction,
    fit_offset,
    refine_direction,
    standing,
    voxel_sample,
    wall_azimuth,
)

UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254, "ft": 0.3048}  # metres per file unit
AXES = ("+x", "-x", "+y", "-y", "+z", "-z")
ROOM_HEIGHT = (2.1, 4.5)  # m from a room's floor to its ceiling
WALL_HEIGHT = (1.2, 4.5)  # m of wall a scan without ceilings shows: the unit's fallback
MIN_POINTS = 1000
TILT_DEGREES = 8.0  # a floor's normal may lean this far from the file's axis
CANDIDATE_SHARE = 0.01  # of the voxels the largest plane across an axis holds, for that axis to be up
CAMERA_SHARE = 0.005  # the same in a camera frame: one view sees the floor aslant, its normals noisy
AXIS_PREFERENCE = (1.0, 1.0, 1.5)  # x, y, z: when the walls lie along file axes too, z up unless clearly not
CAMERA_PREFERENCE = 2.0  # a camera frame's up: y where it looks along z (x right, y down), else z
VIEW_MARGIN = 0.1  # of a camera frame's depth: how far before the nearest points its origin (the camera) lies
OPEN_SIDE = 0.2  # of the points beyond the last big plane on one side only: a scan without ceilings
STANDING_VOTE = 0.05  # `standing`'s least vote that tells up from down
WALL_SHARE = 0.1  # of the largest wall, for a wall to be structure (not an object) in `standing`
CEILING_SHARE = 0.15  # of the floor's voxels a ceiling holds
UNIT_TIE = 0.6  # ceilings within this of the best one: the lowest wins (storeys above fit feet too)
LOW_SLAB_SHARE = 0.5  # of the floor's voxels: a plane this big lower than a room fits is a ceiling, not a table


class FrameError(InputError):
    """A scan whose frame its points cannot tell; the message says why and which option fixes it."""


@dataclass
class ScanFrame:
    """The file's frame. `to_canonical` maps file coordinates to canonical metres: z up, the
    dominant walls along x and y, the lowest storey's floor at z = 0."""

    scale: float  # file units -> metres (0.001 for millimetres)
    units: str  # "m", "cm", "mm", "in", "ft"
    up_axis: str  # the file's axis that points up: "+x" "-x" "+y" "-y" "+z" "-z"
    yaw_deg: float  # the turn about the up axis that lays the dominant walls along x and y
    to_canonical: np.ndarray  # (4, 4) float64, the scale included
    how: dict = field(default_factory=dict)  # how each part was found, in words, for the summary

    def canonical(self, points) -> np.ndarray:
        """(n, 3) file coordinates -> canonical metres."""
        return np.asarray(points, np.float64) @ self.to_canonical[:3, :3].T + self.to_canonical[:3, 3]

    def to_file(self, points) -> np.ndarray:
        """(n, 3) canonical metres -> file coordinates."""
        rotation = self.to_canonical[:3, :3] / self.scale
        return (np.asarray(points, np.float64) - self.to_canonical[:3, 3]) @ rotation / self.scale

    def to_dict(self) -> dict:
        """The summary's "input" part (units, scale, up axis, yaw) and "to_canonical" as lists."""
        return {"units": self.units, "scale": self.scale, "up_axis": self.up_axis, "yaw_deg": round(self.yaw_deg, 4),
                "to_canonical": self.to_canonical.tolist()}


def estimate_frame(points, units: str | None = None, up: str | None = None) -> ScanFrame:
    """The frame of (n, 3) file `points`. `units` ("m", "cm", "mm", "in", "ft") and `up` ("+z",
    "-y", ...) given are taken as they are; the tilt and yaw are still measured.

    Up: the file axis whose largest planes (floors and ceilings) lie across it, its sign the way
    the objects stand (furniture, doors and frames rest on floors) or, in a scan without
    ceilings, the side of the one open end. Where the walls lie along file axes too (an aligned
    scan) each axis is a candidate: the largest planes times (1 + the objects' vote) squared
    win, z preferred 1.5 times; in a camera frame (every point ahead of the origin along one
    axis) never the axis it looks along, and y preferred where that is z. The floor's fitted
    normal levels the tilt. Units: the one that puts a big plane (a ceiling) 2.1 to 4.5 m above
    the lowest floor and no plane half the floor's size under 2.1 m; in a scan without ceilings
    the one that puts the walls' top 1.2 to 4.5 m above it, metres where metres or feet both fit
    (and centimetres before inches). Raises FrameError for too few points, no horizontal plane
    or no fitting unit, naming --up or --units."""
    scale = None if units is None else _unit_scale(units)
    given = None if up is None else _axis_vector(up)
    points = _checked(points)
    sample = voxel_sample(points)
    how = {}
    if given is None:
        up_vector, direction, how["up"] = _find_up(sample)
    else:
        up_vector, direction, how["up"] = given, _refined_or(sample, given), "given"
    for _ in range(2):  # the planes across the fitted direction are sharper: fit them again
        direction = fit_direction(sample, big_planes(sample, direction, refine=False))
    rotation = _tilt_to_z(_turn_to_z(up_vector) @ direction) @ _turn_to_z(up_vector)
    azimuth = wall_azimuth(_turned(sample, rotation), np.array([0.0, 0.0, 1.0]))
    yaw = 0.0 if azimuth is None else -azimuth  # basis(z) starts at +y: the same walls modulo 90 degrees
    rotation = _about_z(yaw) @ rotation
    how["yaw"] = "no walls: not turned" if azimuth is None else "walls"
    level = _turned(sample, rotation)
    inside = np.ones(len(level.points), bool)
    for _ in range(2):  # again without the points outside the walls (ground seen through windows)
        floor, floor_mass, planes = _floor(level, inside, up)
        if scale is None:
            name, how["units"] = _units(level, inside, floor, floor_mass, planes)
            unit_scale = UNITS[name]
        else:
            name, unit_scale, how["units"] = units, scale, "given"
        metres = Sample(unit_scale * (level.points - [0, 0, floor]), level.normals, level.index, level.voxel)
        outside = beyond_rooms(metres, metres.points)
        if not (outside & inside).any():
            break
        inside &= ~outside
    heights = points @ rotation[2]
    floor = fit_offset(heights, floor, sample.voxel)
    how["floor"] = "lowest big horizontal plane with the scan above it"
    matrix = np.eye(4)
    matrix[:3, :3] = unit_scale * rotation
    matrix[2, 3] = -unit_scale * floor
    axis_name = ("+" if up_vector.sum() > 0 else "-") + "xyz"[int(np.abs(up_vector).argmax())]
    return ScanFrame(unit_scale, name, axis_name, float(np.degrees(yaw)), matrix, how)


def dominant_yaw(points_canonical) -> float:
    """Degrees in [-45, 45): the direction (counter-clockwise from x, modulo 90) of the walls of
    these z-up points (a room's, a storey's); 0 where there are no walls. A turn by minus this
    lays them along x and y."""
    points = _checked(points_canonical)
    azimuth = wall_azimuth(voxel_sample(points), np.array([0.0, 0.0, 1.0]))
    if azimuth is None:
        return 0.0
    return float((np.degrees(azimuth) + 45.0) % 90.0 - 45.0)


def outside_rooms(points_canonical) -> np.ndarray:
    """(n,) bool: the points more than 0.5 m beyond the building's walls seen from above (a
    top-down grid of the wall points, gaps of a door closed, filled inside), or beyond an
    outermost wall with only sparse points behind it: a laser scanner's rays through doors and
    windows. Walls seen outside (a facade across the street) enclose nothing. Points that are
    not finite are outside too. Canonical metres, z up."""
    points = np.asarray(points_canonical, dtype=np.float64)
    finite = np.isfinite(points).all(axis=1) if points.ndim == 2 else np.zeros(0, bool)
    kept = _checked(points)
    beyond = np.ones(len(points), bool)
    beyond[finite] = beyond_rooms(voxel_sample(kept), kept)
    return beyond


def _unit_scale(units: str) -> float:
    if units not in UNITS:
        raise FrameError(f"unknown unit {units!r}: pass --units one of {', '.join(UNITS)}")
    return UNITS[units]


def _axis_vector(up: str) -> np.ndarray:
    if up not in AXES:
        raise FrameError(f"unknown up axis {up!r}: pass --up one of {' '.join(AXES)}")
    vector = np.zeros(3)
    vector["xyz".index(up[1])] = 1.0 if up[0] == "+" else -1.0
    return vector


def _checked(points) -> np.ndarray:
    points = np.asarray(points, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 3:
        raise FrameError(f"points must be an (n, 3) array, not one of shape {points.shape}")
    finite = np.isfinite(points).all(axis=1)
    if finite.sum() < MIN_POINTS:
        raise FrameError(f"{int(finite.sum())} points are too few to tell the scan's frame (at least {MIN_POINTS}; "
                         "neither --units nor --up stands in for them): pass the whole scan")
    return points if finite.all() else points[finite]


def _find_up(sample: Sample) -> tuple[np.ndarray, np.ndarray, str]:
    """(file axis, the true up direction, how): see estimate_frame."""
    view = _view_axis(sample.points)
    preference = AXIS_PREFERENCE if view is None else [
        0.0 if k == view else CAMERA_PREFERENCE if k == (1 if view == 2 else 2) else 1.0 for k in range(3)]
    candidates = []
    for k in range(3):
        if preference[k] == 0:
            continue  # the camera's view: the wall ahead, never the floor
        axis = np.eye(3)[k]
        direction, _ = refine_direction(sample.normals, axis, TILT_DEGREES)
        for _ in range(2):  # a voxel grid's normals lean to its axes: fit the planes themselves
            direction = fit_direction(sample, big_planes(sample, direction, refine=False))
        if direction @ axis < np.cos(np.radians(TILT_DEGREES)):
            continue  # drawn off to walls a few degrees further round
        planes = big_planes(sample, direction, refine=False)
        share = CANDIDATE_SHARE if view is None else CAMERA_SHARE
        if len(planes.masses) and planes.masses[0] >= max(20, share * len(sample.points)):
            candidates.append((k, planes))
    if not candidates:
        raise FrameError("no horizontal plane found (no floor or ceiling across any of the file's axes, within "
                         f"{TILT_DEGREES:g} degrees); pass --up")
    if len(candidates) == 1:
        k, planes = candidates[0]
        frames = [planes] + _wall_planes(sample, planes.direction)
        vote = standing(sample, frames)[0]
        how = "planes"
    else:
        frames = [planes for _, planes in candidates]
        if len(frames) == 2:
            frames.append(big_planes(sample, np.cross(frames[0].direction, frames[1].direction)))
        votes = standing(sample, frames)
        scores = [planes.masses.sum() * (1 + abs(vote)) ** 2 * preference[k]  # a clear vote outweighs z's preference
                  for (k, planes), vote in zip(candidates, votes)]
        chosen = int(np.argmax(scores))
        (k, planes), vote = candidates[chosen], votes[chosen]
        how = "planes (walls along the file's axes too: the largest planes, " + (
            "z preferred)" if view is None else f"a camera frame looking along {'xyz'[view]})")
    sign, why = _up_or_down(sample, planes, vote)
    axis = np.eye(3)[k] * sign
    return axis, planes.direction * sign, f"{how}; {why}"


def _view_axis(points: np.ndarray) -> int | None:
    """The axis a camera frame looks along (its points all ahead of the origin along it, and
    around the origin along the other two: one view from a camera at the origin), or None. Its
    largest plane is the wall ahead, which in a single view outweighs the floor seen aslant."""
    low, high = np.percentile(points, [1, 99], axis=0)
    ahead = (low > VIEW_MARGIN * (high - low)) | (high < -VIEW_MARGIN * (high - low))
    around = (low < 0) & (high > 0)
    return int(np.flatnonzero(ahead)[0]) if ahead.sum() == 1 and around.sum() == 2 else None


def _wall_planes(sample: Sample, up: np.ndarray) -> list[Planes]:
    azimuth = wall_azimuth(sample, up)
    if azimuth is None:
        return []
    u, w = basis(up)
    turns = (azimuth, azimuth + np.pi / 2)
    return [big_planes(sample, np.cos(turn) * u + np.sin(turn) * w, share=WALL_SHARE) for turn in turns]


def _up_or_down(sample: Sample, planes: Planes, vote: float) -> tuple[int, str]:
    """+1 where `planes.direction` points up: a scan open on one side only (no ceilings) has its
    floor on the closed side; otherwise things stand on floors; otherwise as the file says."""
    heights = sample.points @ planes.direction
    beyond_low = np.mean(heights < planes.offsets.min() - 2 * sample.voxel)
    beyond_high = np.mean(heights > planes.offsets.max() + 2 * sample.voxel)
    if abs(beyond_high - beyond_low) > OPEN_SIDE:
        return (1 if beyond_high > beyond_low else -1), "the open side (no ceilings) is up"
    if abs(vote) >= STANDING_VOTE:
        return (1 if vote > 0 else -1), "objects stand on the floors"
    return 1, "the file's axis as it points (nothing tells up from down)"


def _refined_or(sample: Sample, axis: np.ndarray) -> np.ndarray:
    direction, along = refine_direction(sample.normals, axis, TILT_DEGREES)
    return direction if along.sum() >= 20 and direction @ axis >= np.cos(np.radians(TILT_DEGREES)) else axis


def _turn_to_z(axis: np.ndarray) -> np.ndarray:
    """The quarter or half turn (a rotation, not a mirror) that takes the file axis `axis` to +z."""
    k, sign = int(np.abs(axis).argmax()), float(np.sign(axis[np.abs(axis).argmax()]))
    if k == 2:
        return np.diag([1.0, sign, sign])
    if k == 1:
        return np.array([[1.0, 0, 0], [0, 0, -sign], [0, sign, 0]])
    return np.array([[0, 0, -sign], [0, 1.0, 0], [sign, 0, 0]])


def _tilt_to_z(direction: np.ndarray) -> np.ndarray:
    """The smallest rotation that takes the unit `direction` (near +z) to +z."""
    axis = np.cross(direction, [0.0, 0.0, 1.0])
    sine, cosine = np.linalg.norm(axis), float(direction[2])
    if sine < 1e-15:
        return np.eye(3)
    k = axis / sine
    cross = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + sine * cross + (1 - cosine) * cross @ cross


def _about_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def _turned(sample: Sample, rotation: np.ndarray) -> Sample:
    return Sample(sample.points @ rotation.T, sample.normals @ rotation.T, sample.index, sample.voxel)


def _floor(level: Sample, inside: np.ndarray, up: str | None) -> tuple[float, float, Planes]:
    """(height, voxels) of the lowest big horizontal plane with most of the points above it, and
    the horizontal planes (down to CEILING_SHARE of the floor) to find a ceiling among."""
    part = Sample(level.points[inside], level.normals[inside], level.index[inside], level.voxel)
    planes = big_planes(part, np.array([0.0, 0.0, 1.0]), share=0.05, refine=False)  # levelled: exactly z
    if len(planes.offsets) == 0:
        raise FrameError("no horizontal plane found (no floor): pass --up" if up is None else
                         f"no horizontal plane across the given up axis {up} (no floor): is --up {up} the scan's up?")
    heights = part.points[:, 2]
    big = np.flatnonzero(planes.masses >= 0.25 * planes.masses[0])
    big = big[np.argsort(planes.offsets[big])]
    for j in big:
        if np.mean(heights > planes.offsets[j]) > 0.5:
            return float(planes.offsets[j]), float(planes.masses[j]), planes
    j = big[0]
    return float(planes.offsets[j]), float(planes.masses[j]), planes


def _units(level: Sample, inside: np.ndarray, floor: float, floor_mass: float, planes: Planes) -> tuple[str, str]:
    """The unit that puts a ceiling (a big plane above the floor) 2.1 to 4.5 m above it, or the
    walls' top 1.2 to 4.5 m above it (see estimate_frame). A unit that puts a plane half the
    floor's size under 2.1 m above it is out (in centimetres a two-storey building in inches has
    its middle slab a metre up) unless every fitting unit is."""
    rise = planes.offsets - floor
    fitting = []
    for name, scale in UNITS.items():
        fits = (rise * scale >= ROOM_HEIGHT[0]) & (rise * scale <= ROOM_HEIGHT[1]) & (
            planes.masses >= CEILING_SHARE * floor_mass)
        if fits.any():
            j = np.flatnonzero(fits)[np.argmax(planes.masses[fits])]
            fitting.append((float(planes.masses[j]), float(rise[j]), name))
    slab = (planes.masses >= LOW_SLAB_SHARE * floor_mass) & (rise > 2 * level.voxel)
    plausible = [f for f in fitting if not (slab & (rise * UNITS[f[2]] < ROOM_HEIGHT[0])).any()]
    fitting = plausible or fitting  # a floor step lowers every unit's room alike: then none is ruled out
    if fitting:
        best = max(mass for mass, _, _ in fitting)
        mass, distance, name = min((f for f in fitting if f[0] >= UNIT_TIE * best), key=lambda f: f[1])
        return name, f"a ceiling {distance:.4g} file units ({distance * UNITS[name]:.2f} m) above the floor"
    vertical = inside & (np.abs(level.normals[:, 2]) < np.sin(np.radians(FIT_DEGREES)))
    above = level.points[vertical, 2] - floor
    top = float(np.percentile(above[above > 0], 99)) if (above > 0).sum() >= 20 else 0.0
    fits = [name for name, scale in UNITS.items() if WALL_HEIGHT[0] <= top * scale <= WALL_HEIGHT[1]]
    for name in ("m", "cm", "mm", "ft", "in"):  # metres before feet, centimetres before inches
        if name in fits:
            return name, (f"no ceiling: walls {top:.4g} file units high, {'taken as' if len(fits) > 1 else 'in'} "
                          f"{name} ({', '.join(fits)} fit)")
    measured = f"{rise[np.argmax(np.where(rise > 0, planes.masses, -1))]:.4g}" if (rise > 0).any() else f"{top:.4g}"
    raise FrameError(f"no unit puts a ceiling 2.1 to 4.5 m above the floor (measured: {measured} file units from "
                     f"the floor to the largest plane above it, walls {top:.4g} high); pass --units")
