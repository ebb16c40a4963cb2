"""The synthetic export's sensor profiles scan a generated room the way their real kinds do."""

import json

import numpy as np
import pytest
from scipy.spatial import cKDTree

from dataset_tools.classes import CEILING, FLOOR
from dataset_tools.dataset.export import export
from dataset_tools.dataset.grids import sample_surface
from dataset_tools.dataset.records import ExportSettings, read_record, scan_top
from dataset_tools.geometry import one_point_per_cube
from dataset_tools.houses.files import write_house
from dataset_tools.houses.generator import generate_house
from dataset_tools.scanning.scanner import Scanner
from dataset_tools.scanning.sensors import LASER_MIN_STEP, SensorDraw, SensorError, check_sensors, draw, sense
from ml.completion.inputs import record_inputs

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def room():
    """A generated house's scanner and its first room with a trajectory: (scanner, trajectory, room mesh)."""
    house = generate_house(7, poses=60)
    triangles = np.concatenate([r.mesh.triangles for r in house.rooms])
    labels = np.concatenate([r.mesh.labels for r in house.rooms])
    room = next(r for r in house.rooms if r.trajectories)
    return Scanner(triangles, labels), room.trajectories[0], room.mesh


def bounds(mesh):
    corners = mesh.triangles.reshape(-1, 3)
    return corners.min(axis=0), corners.max(axis=0)


def surface_distance(mesh, points):
    truth, _ = sample_surface(mesh.triangles, mesh.labels, 0.01, 0)
    return cKDTree(truth).query(points)[0]


@pytest.mark.parametrize("kind", ["rgbd", "laser", "mobile"])
def test_every_profile_puts_its_points_on_the_rooms_surfaces_at_its_spacing(room, kind):
    scanner, trajectory, mesh = room
    sensor = SensorDraw(kind, spacing=0.03, stations=2, tilt_deg=20.0)
    points, classes = sense(scanner, trajectory, sensor, *bounds(mesh), np.random.default_rng(0))
    assert len(points) > 2000 and points.dtype == np.float32 and len(classes) == len(points)
    near = surface_distance(mesh, points) < 0.05  # noise: mm (laser), 1.5 cm (mobile), fused (rgbd)
    assert near.mean() > 0.9
    assert len(one_point_per_cube(points, classes, 0.03)[0]) == len(points)  # one point per 3 cm cube already
    assert len(points) < 0.5 * len(one_point_per_cube(points, classes, 0.015)[0]) * 4  # and no finer
    assert {FLOOR} <= set(np.unique(classes).tolist())


def test_a_height_crop_stops_the_scan_above_the_floor(room):
    scanner, trajectory, mesh = room
    low, high = bounds(mesh)
    points, classes = sense(scanner, trajectory, SensorDraw("rgbd", spacing=0.02, top=1.3), low, high,
                            np.random.default_rng(0))
    assert points[:, 2].max() <= low[2] + 1.3 + 1e-4 and not (classes == CEILING).any()
    assert (points[:, 2] > low[2] + 1.0).any()  # walls up to the crop


def test_the_rgbd_profile_is_a_fused_surface_with_holes_where_nothing_was_seen(room):
    """ScanNet's points are a fused mesh's vertices: one layer on each surface (not a slab of
    noisy depth samples), and nothing where the camera never looked."""
    scanner, trajectory, mesh = room
    few = type(trajectory)(trajectory.timestamps[:5], trajectory.camera_to_world[:5], trajectory.intrinsics)
    points, _ = sense(scanner, few, SensorDraw("rgbd", spacing=0.02), *bounds(mesh), np.random.default_rng(0))
    distance = surface_distance(mesh, points)
    assert np.median(distance) < 0.01  # the zero crossing lies on the surface, within the Kinect-like noise
    truth, _ = sample_surface(mesh.triangles, mesh.labels, 0.05, 0)
    covered = cKDTree(points).query(truth)[0] < 0.1
    assert 0.05 < covered.mean() < 0.8  # five poses see part of the room, not all of it


def test_a_laser_station_leaves_rings_on_the_floor(room):
    """Rays on equal elevation steps meet the floor on circles around the station: the floor's
    points' elevation angles, seen from the station, fall on the step's multiples."""
    scanner, trajectory, mesh = room
    low, high = bounds(mesh)
    points, classes = sense(scanner, trajectory, SensorDraw("laser", spacing=0.001, stations=1), low, high,
                            np.random.default_rng(0))
    station = trajectory.positions[len(trajectory) // 2]
    floor = points[classes == FLOOR]
    reach = np.linalg.norm(floor[:, :2] - station[:2], axis=1)
    elevation = np.arctan2(floor[:, 2] - station[2], reach)
    steps = (elevation - np.radians(-60)) / LASER_MIN_STEP
    assert np.abs(steps - steps.round()).mean() < 0.1  # uniform phases would give 0.25


def test_a_noisy_laser_spreads_its_points_off_the_surfaces_by_its_range_noise(room):
    """A robot's tilting 2D laser (3 cm) scatters a wall's points over several 5 cm voxels, as
    docs/results.md's real laser rooms show; a survey scanner (2 mm) keeps them on it."""
    scanner, trajectory, mesh = room
    spread = {}
    for noise in (None, 0.03):
        sensor = SensorDraw("laser", spacing=0.02, stations=1, range_noise=noise)
        points, _ = sense(scanner, trajectory, sensor, *bounds(mesh), np.random.default_rng(0))
        spread[noise] = np.percentile(surface_distance(mesh, points), 75)
    assert spread[None] < 0.01 and 0.02 < spread[0.03] < 0.045  # 75th percentiles; 1 cm truth samples


def test_the_mobile_profile_sees_the_ceiling_sparsely(room):
    scanner, trajectory, mesh = room
    low, high = bounds(mesh)
    counts = {}
    for kind in ("mobile", "laser"):
        _, classes = sense(scanner, trajectory, SensorDraw(kind, spacing=0.02, stations=2, tilt_deg=20.0), low, high,
                           np.random.default_rng(0))
        counts[kind] = (classes == CEILING).sum() / len(classes)
    assert counts["mobile"] < 0.5 * counts["laser"]


def test_profiles_are_drawn_per_record_and_unknown_ones_refused():
    draws = [draw(("camera", "rgbd", "laser", "mobile"), np.random.default_rng(seed)) for seed in range(200)]
    assert {d.kind for d in draws} == {"camera", "rgbd", "laser", "mobile"}
    spacings = [d.spacing for d in draws if d.kind != "camera"]
    assert 0.005 <= min(spacings) < 0.008 and 0.035 < max(spacings) <= 0.05
    crops = [d.top for d in draws if d.kind == "rgbd"]
    assert 0.3 < np.mean([c is not None for c in crops]) < 0.7
    assert all(1.0 <= c <= 2.2 for c in crops if c is not None)
    noises = [d.range_noise for d in draws if d.kind == "laser"]
    assert 0.002 <= min(noises) < 0.003 and 0.02 < max(noises) <= 0.03  # a survey scanner to a robot's 2D laser
    assert all(d.range_noise is None for d in draws if d.kind != "laser")
    assert draws[0] == draw(("camera", "rgbd", "laser", "mobile"), np.random.default_rng(0))
    with pytest.raises(SensorError, match="unknown sensor profile 'kinect'; choose among camera, rgbd, laser, mobile"):
        check_sensors(["rgbd", "kinect"])


def test_a_cropped_records_inputs_take_the_rooms_top_above_the_floor(tmp_path):
    """A record whose scan stopped below the ceiling gets the top the real-scan front end would
    guess (2.6 m above the floor), not its scan's highest point."""
    write_house(generate_house(8, poses=20), tmp_path / "houses" / "house_0000", pictures=False)
    settings = ExportSettings(voxel_sizes=(0.4, 0.2, 0.1), pixel_stride=8, sensors=("rgbd",))
    records, _ = export(tmp_path / "houses", tmp_path / "data", settings)
    cropped = 0
    for entry in records:
        metadata, arrays = read_record(tmp_path / "data" / entry["path"])
        assert metadata["sensor"]["kind"] == "rgbd"
        top = scan_top(metadata)
        if metadata["sensor"]["top"] is None:
            assert top is None
            continue
        cropped += 1
        layers = arrays["ftdf_2"].shape[2]
        assert top == min(int((1.5 * 0.1 + 2.6) / 0.1), layers - 1)  # 2.6 m above the floor, 1.5 voxels up
        below_top = record_inputs(metadata, arrays)[-1][3]  # the frame channel of the distance below the top
        assert below_top[..., top].max() == pytest.approx(1 / 4) and below_top[..., top - 3].min() == 1.0
    assert cropped and json.loads((tmp_path / "data" / "dataset.json").read_text())["settings"]["sensors"] == ["rgbd"]
