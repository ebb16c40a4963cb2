"""The scan's frame: procedural houses and a two-storey building turned, tilted, axis-swapped
and rescaled come back within a degree and a centimetre; the real scans give their known
units, up axis and floor; the user's overrides are obeyed; scans no frame fits say which
option fixes them."""

from pathlib import Path

import numpy as np
import pytest

from dataset_tools.classes import CEILING, FLOOR, OBJECT, WALL
from dataset_tools.dataset.grids import sample_surface
from dataset_tools.formats.scans import read_scan_file
from dataset_tools.houses.generator import generate_house
from dataset_tools.mesh import box, concatenate, quad
from dataset_tools.scanning.building_scan import building_scan
from dataset_tools.scanning.frame import AXES, UNITS, FrameError, ScanFrame, dominant_yaw, estimate_frame, outside_rooms

REAL = Path(__file__).parent / "data" / "real_scans"
POINTS = 80_000  # a subsample of each synthetic scan: a voxel sample of 60,000 needs no more
NOISE = 0.005  # m


def house_scan(seed: int) -> tuple[np.ndarray, np.ndarray, float]:
    """(points, labels, the walls' yaw in degrees) of procedural house `seed`'s surfaces, in metres."""
    house = generate_house(seed, trajectories_per_room=0)
    mesh = concatenate([room.mesh for room in house.rooms])
    return *subsample(*sample_surface(mesh.triangles, mesh.labels, 0.04, seed=0)), house.rotation_deg


def two_storeys() -> tuple[np.ndarray, np.ndarray, float]:
    """Two 9 x 6 m storeys, 2.7 m high, a 0.3 m slab between them, each with a dividing wall, a
    doorway and furniture, and a stair between them; walls along the axes; seen from inside only."""
    corners = [(0, 0), (9, 0), (9, 6), (0, 6)]
    parts = [quad([(x, y, 0.0) for x, y in corners], FLOOR), quad([(x, y, 5.7) for x, y in corners[::-1]], CEILING),
             box((9.0, 6.0, 0.3), FLOOR, (4.5, 3.0, 2.85))]
    for floor in (0.0, 3.0):
        for (x0, y0), (x1, y1) in zip(corners, corners[1:] + corners[:1]):  # facing in
            parts.append(quad([(x0, y0, floor), (x1, y1, floor), (x1, y1, floor + 2.7), (x0, y0, floor + 2.7)], WALL))
        for centre, size in (((5.0, 1.5, 1.35), (0.15, 3.0, 2.7)), ((5.0, 5.0, 1.35), (0.15, 2.0, 2.7))):
            parts.append(box(size, WALL, np.add(centre, (0, 0, floor))))
        for x, y, size in ((2.0, 2.0, (1.4, 0.8, 0.75)), (7.0, 4.0, (1.4, 0.8, 0.75)), (1.0, 5.0, (2.0, 0.9, 0.45)),
                           (3.5, 0.5, (1.8, 0.4, 1.9)), (6.5, 1.0, (0.5, 0.5, 0.9)), (3.0, 4.5, (0.9, 2.0, 0.5))):
            parts.append(box(size, OBJECT, (x, y, floor + size[2] / 2)))
    parts += [box((1.0, 0.28, 0.2 * (k + 1)), OBJECT, (8.3, 0.4 + 0.28 * k, 0.1 * (k + 1))) for k in range(14)]
    mesh = concatenate(parts)
    return *subsample(*sample_surface(mesh.triangles, mesh.labels, 0.04, seed=0)), 0.0


def subsample(points: np.ndarray, labels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """POINTS of the surface points with a scanner's noise (5 mm)."""
    rng = np.random.default_rng(0)
    keep = rng.permutation(len(points))[:POINTS]
    return points[keep] + rng.normal(0, NOISE, (len(keep), 3)), labels[keep]


def file_from_canonical(up: str, units: str, yaw_deg: float, tilt_deg: float, seed: int) -> np.ndarray:
    """(4, 4) canonical metres -> a file's frame: turned by `yaw_deg` about z, tilted by `tilt_deg`
    about a random level axis, z laid on file axis `up` (a rotation, never a mirror), in `units`,
    moved far from the origin."""
    rng = np.random.default_rng(seed)
    c, s = np.cos(np.radians(yaw_deg)), np.sin(np.radians(yaw_deg))
    turn = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    axis = np.r_[rng.normal(size=2), 0.0]
    axis /= np.linalg.norm(axis)
    cross = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    angle = np.radians(tilt_deg)
    tilt = np.eye(3) + np.sin(angle) * cross + (1 - np.cos(angle)) * cross @ cross
    k, sign = "xyz".index(up[1]), 1.0 if up[0] == "+" else -1.0
    lay = np.zeros((3, 3))
    lay[k, 2] = sign  # canonical z -> the file's up axis
    lay[(k + 1) % 3, 0] = 1.0
    lay[(k + 2) % 3, 1] = sign  # a proper rotation either way
    matrix = np.eye(4)
    matrix[:3, :3] = lay @ tilt @ turn / UNITS[units]
    matrix[:3, 3] = rng.uniform(-50, 50, 3) / UNITS[units]
    return matrix


def frame_errors(frame: ScanFrame, truth: np.ndarray, points: np.ndarray, labels: np.ndarray,
                 walls_deg: float) -> tuple[float, float, float]:
    """(up, yaw modulo 90, floor) errors in degrees, degrees and metres of `frame` on a scan
    `truth` (canonical -> file) made from canonical `points`: their floor at z = 0, walls at `walls_deg`."""
    combined = frame.to_canonical @ truth  # the true canonical frame -> the estimated one: about a turn about z
    up_error = np.degrees(np.arccos(np.clip(combined[2, 2], -1, 1)))
    turned = np.degrees(np.arctan2(combined[1, 0], combined[0, 0])) + walls_deg
    yaw_error = abs((turned + 45) % 90 - 45)
    floor = points[(labels == FLOOR) & (np.abs(points[:, 2]) < 4 * NOISE)]
    floor_error = abs(np.median(floor @ combined[2, :3] + combined[2, 3]))
    return up_error, yaw_error, floor_error


CASES = [  # (scan, up, units, yaw, tilt)
    ("house 7", "+z", "m", 0.0, 0.0), ("house 7", "-z", "mm", 33.0, 4.0), ("house 2", "+y", "cm", -20.0, 2.5),
    ("house 2", "-y", "in", 12.0, 5.0), ("house 0", "+x", "ft", 71.0, 3.0), ("house 0", "-x", "mm", -8.0, 1.0),
    ("house 4", "+z", "ft", 44.0, 5.0), ("house 5", "+y", "m", 5.0, 0.0),
    ("two storeys", "+z", "mm", 27.0, 3.5), ("two storeys", "-y", "in", -61.0, 4.5),
    ("two storeys", "+x", "cm", 15.0, 2.0), ("two storeys", "-x", "ft", 0.0, 0.0),
]
SCANS = {}


def scan(name: str):
    if name not in SCANS:
        SCANS[name] = two_storeys() if name == "two storeys" else house_scan(int(name.split()[1]))
    return SCANS[name]


@pytest.mark.parametrize("name,up,units,yaw,tilt", CASES)
def test_a_turned_tilted_swapped_rescaled_scan_gets_its_frame_back(name, up, units, yaw, tilt):
    points, labels, walls_deg = scan(name)
    truth = file_from_canonical(up, units, yaw, tilt, seed=len(name) + abs(int(yaw)))
    file_points = points @ truth[:3, :3].T + truth[:3, 3]
    frame = estimate_frame(file_points)
    assert (frame.units, frame.up_axis, frame.scale) == (units, up, UNITS[units])
    up_error, yaw_error, floor_error = frame_errors(frame, truth, points, labels, walls_deg)
    assert up_error < 1.0 and yaw_error < 1.0 and floor_error < 0.01, (up_error, yaw_error, floor_error)
    assert np.allclose(frame.to_file(frame.canonical(file_points[:100])), file_points[:100])
    assert -45 <= frame.yaw_deg <= 45
    canonical = frame.canonical(file_points)
    assert outside_rooms(canonical).mean() < 0.01  # a sampled house has nothing outside its rooms
    assert abs(dominant_yaw(canonical)) < 1.0


def test_the_frame_is_json_and_lists_what_the_summary_says():
    points, _, _ = scan("house 7")
    summary = estimate_frame(points).to_dict()
    assert set(summary) == {"units", "scale", "up_axis", "yaw_deg", "to_canonical"}
    assert np.asarray(summary["to_canonical"]).shape == (4, 4) and summary["up_axis"] in AXES


def test_outside_rooms_answers_for_every_point_given_and_holes_are_outside():
    points, _, _ = scan("two storeys")
    holes = np.vstack([points, np.full((10, 3), np.nan)])
    outside = outside_rooms(holes)
    assert outside.shape == (len(holes),) and outside[-10:].all() and outside[:-10].mean() < 0.01


def test_given_units_and_up_are_obeyed():
    points, _, _ = scan("house 7")
    frame = estimate_frame(points, units="mm")
    assert (frame.units, frame.scale, frame.up_axis) == ("mm", 0.001, "+z")
    frame = estimate_frame(points, up="+y")
    assert frame.up_axis == "+y" and np.allclose(frame.to_canonical[2, :3] / frame.scale, [0, 1, 0], atol=0.15)


@pytest.mark.parametrize("points,option", [
    (np.random.default_rng(0).uniform(0, 3, (999, 3)), "points are too few"),
    (np.outer(np.linspace(0, 10, 5000), [1.0, 2.0, 0.5]), "--up"),
    (None, "--units"),
])
def test_a_scan_no_frame_fits_says_which_option_fixes_it(points, option):
    if points is None:  # a flat box 200 x 200 wide and 30 high: 30 m, 9 m (ft), 0.76 m (in): no unit fits
        mesh = box((200.0, 200.0, 30.0), WALL, (0, 0, 15.0))
        points = sample_surface(mesh.triangles, mesh.labels, 0.5, seed=0)[0]
    with pytest.raises(FrameError, match=option) as error:
        estimate_frame(points)
    assert "\n" not in str(error.value)


@pytest.mark.parametrize("units,up", [("yards", None), (None, "up")])
def test_unknown_overrides_are_refused_by_name(units, up):
    with pytest.raises(FrameError, match="--units" if units else "--up"):
        estimate_frame(np.zeros((2000, 3)), units=units, up=up)


def read_pcd(path: Path) -> np.ndarray:
    """(n, 3) points of a real scan, read as every command reads it."""
    return read_scan_file(path).points


def floor_plane(points: np.ndarray) -> np.ndarray:
    """(a, b, c) of the floor z = a x + b y + c fitted to the room scans' points near z = -1.25."""
    band = points[(np.abs(points[:, 2] + 1.25) < 0.15) & (np.hypot(points[:, 0], points[:, 1]) < 5)]
    for keep in (0.1, 0.05, 0.02):
        design = np.c_[band[:, :2], np.ones(len(band))]
        plane = np.linalg.lstsq(design, band[:, 2], rcond=None)[0]
        band = band[np.abs(design @ plane - band[:, 2]) < keep]
    return plane


WALLS = {  # (axis across, where) of the laser scans' walls in the canonical frame, measured
    "room_scan1": [(1, -1.51), (0, -2.58), (1, 3.09)],  # the scanner's rays reach 29 m beyond them
    "room_scan2": [(1, -1.62), (0, -4.54), (0, 6.05), (1, 3.08), (1, -6.43)],
}


def wall_leans(points: np.ndarray, walls: list[tuple[int, float]]) -> tuple[np.ndarray, np.ndarray]:
    """(degrees, points) by which each of `walls` leans off its axis in canonical `points`, from a
    line fitted to its points at wall height (a measure independent of the frame's), and how many."""
    leans, sizes = [], []
    for across, at in walls:
        band = points[(points[:, 2] > 0.3) & (points[:, 2] < 2.5) & (np.abs(points[:, across] - at) < 0.15)]
        for keep in (0.06, 0.03, 0.015):
            slope, offset = np.polyfit(band[:, 1 - across], band[:, across], 1)
            band = band[np.abs(band[:, 1 - across] * slope + offset - band[:, across]) < keep]
        leans.append(np.degrees(np.arctan(slope)))
        sizes.append(len(band))
    return np.array(leans), np.array(sizes)


@pytest.mark.parametrize("name", ["room_scan1", "room_scan2"])
def test_the_laser_scans_are_metres_z_up_with_the_floor_at_zero(name):
    points = read_pcd(REAL / f"{name}.pcd")
    frame = estimate_frame(points)
    assert (frame.units, frame.up_axis) == ("m", "+z")
    plane = floor_plane(points)
    assert abs(plane[2] + 1.27) < 0.02  # the floor under the scanner, measured: -1.270 and -1.276
    floor = points[np.abs(points[:, :2] @ plane[:2] + plane[2] - points[:, 2]) < 0.02]
    floor = floor[np.hypot(floor[:, 0], floor[:, 1]) < 5]
    assert abs(np.median(frame.canonical(floor)[:, 2])) < 0.02
    canonical = frame.canonical(points)
    leans, sizes = wall_leans(canonical, WALLS[name])
    # the walls, on average, along the axes; each of them is up to 1.6 degrees off (the scan's own distortion)
    assert abs(np.average(leans, weights=sizes)) < 0.5 and np.abs(leans).max() < 2.0


def test_the_far_rays_of_the_laser_scan_are_set_aside_and_the_room_kept():
    canonical = estimate_frame(points := read_pcd(REAL / "room_scan1.pcd")).canonical(points)
    outside = outside_rooms(canonical)
    # the room's walls in the canonical frame, measured: x from -2.6 to 8.2, y from -1.5 to 3.1
    beyond = np.maximum(np.maximum([-2.6, -1.5] - canonical[:, :2], canonical[:, :2] - [8.2, 3.1]), 0).max(axis=1)
    assert outside[beyond > 1.0].mean() > 0.95
    assert 1 - outside[beyond == 0].mean() >= 0.95


def test_the_kinect_frame_is_metres_minus_y_up():
    frame = estimate_frame(read_pcd(REAL / "office1.pcd"))
    assert (frame.units, frame.up_axis) == ("m", "-y")


def test_a_whole_buildings_sparse_walls_keep_its_rooms_inside():
    """0.8 M points over a 30 x 20 m two-storey building (under one point per 5 cm column): its
    sparse walls close few rings from above, its ceilings do; under 1 % of the rooms' points and
    the building's strays stay with it."""
    points, _, room = building_scan(0, storeys=2, size=(30.0, 20.0), points=800_000)
    outside = outside_rooms(estimate_frame(points).canonical(points))
    assert outside[room >= 0].mean() < 0.01
