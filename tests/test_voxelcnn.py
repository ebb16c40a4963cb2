"""The voxel-CNN baseline: cubes at the borders, the fully convolutional twin, majority labels,
its metrics, a short real training run and predict on a PLY."""

import subprocess
import sys

import numpy as np
import pytest
import torch

from dataset_tools.classes import FLOOR, NUM_CLASSES, WALL, WINDOW
from dataset_tools.dataset.export import export
from dataset_tools.dataset.grids import GridSpec, majority_vote
from dataset_tools.dataset.records import ExportSettings
from dataset_tools.errors import InputError
from dataset_tools.houses.files import write_house
from dataset_tools.houses.generator import generate_house
from ml import backends, checkpoints
from ml.metrics import confusion, segmentation
from ml.networks import NETWORKS, kind_of
from ml.training_loop import Run, run_training
from ml.voxelcnn.inputs import CUBE, cubes_at, input_channels
from ml.voxelcnn.network import VoxelCNN, VoxelCNNConfig
from ml.voxelcnn.train import VoxelCNNTrainConfig, train_voxelcnn


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    root = tmp_path_factory.mktemp("voxelcnn")
    for index, seed in enumerate((6, 7)):
        write_house(generate_house(seed, poses=12), root / "houses" / f"house_{index:04d}", pictures=False)
    export(root / "houses", root / "data", ExportSettings(voxel_sizes=(0.2, 0.1, 0.05), tsdf_frames=3, pixel_stride=4))
    return root / "data"


def test_cubes_are_centred_and_zero_padded_at_the_borders():
    grid = np.arange(5 * 6 * 7, dtype=np.float32).reshape(5, 6, 7) + 1
    corner, far, middle = cubes_at(grid[None], np.array([[0, 0, 0], [4, 5, 6], [2, 3, 3]]))[:, 0]
    half = CUBE // 2
    assert corner.shape == (CUBE, CUBE, CUBE)
    assert corner[half, half, half] == grid[0, 0, 0] and far[half, half, half] == grid[4, 5, 6]
    assert (corner[:half] == 0).all() and (corner[:, :half] == 0).all() and (corner[:, :, :half] == 0).all()
    assert np.array_equal(corner[half:half + 5, half:half + 6, half:half + 7], grid)
    assert ((far[half + 1:] == 0).all()
            and np.array_equal(far[half - 4:half + 1, half - 5:half + 1, half - 6:half + 1], grid))
    assert np.array_equal(middle[half - 2:half + 3, half - 3:half + 3, half - 3:half + 4], grid)
    assert corner.sum() == middle.sum() == far.sum() == grid.sum(), \
        "every cube holds the whole small grid, nothing more"


def test_the_fully_convolutional_twin_gives_each_cubes_answer():
    torch.manual_seed(0)
    model = VoxelCNN(VoxelCNNConfig(channels=(8, 8, 16, 16))).eval()
    rng = np.random.default_rng(0)
    density = (rng.random((13, 17, 9)) * (rng.random((13, 17, 9)) > 0.6)).astype(np.float32)  # odd sizes on purpose
    voxels = np.argwhere(np.ones(density.shape, bool))
    inputs = input_channels(density, height=True)
    with torch.no_grad():
        dense = model.dense(torch.from_numpy(inputs)[None])
        one_by_one = model(torch.from_numpy(cubes_at(inputs, voxels)))
    assert dense.shape == (NUM_CLASSES, 13, 17, 9)
    assert torch.allclose(dense[:, voxels[:, 0], voxels[:, 1], voxels[:, 2]].T, one_by_one, atol=1e-5)


def test_relative_height_runs_from_the_lowest_to_the_highest_occupied_voxel():
    density = np.zeros((3, 3, 8), np.float32)
    density[1, 1, 2] = density[0, 2, 6] = 1.0  # the scan spans z = 2 to 6
    inputs = input_channels(density, height=True)
    assert inputs.shape == (2, 3, 3, 8) and np.array_equal(inputs[0], density)
    assert np.allclose(inputs[1, 2, 0], (np.arange(8) - 2) / 4), \
        "0 at the lowest, 1 at the highest, the same in every column"
    assert input_channels(density, height=False).shape == (1, 3, 3, 8)


def test_height_above_the_floor_ignores_where_the_scan_stops():
    """The "floor" frame: the height from the floor's layer (ROOM_MARGIN, 1 here) in units of
    OPEN_TOP_HEIGHT, the same for a scan cut at 1.3 m as for the whole room."""
    whole = np.zeros((3, 3, 60), np.float32)
    whole[:, :, 1] = whole[:, :, 53] = 1.0  # floor and ceiling, 2.6 m apart at 5 cm
    cut = whole.copy()
    cut[:, :, 27:] = 0.0
    heights = [input_channels(d, True, frame="floor", voxel_size=0.05)[1, 0, 0] for d in (whole, cut)]
    assert np.array_equal(*heights) and heights[0][1] == 0.0 and np.isclose(heights[0][53], 1.0)
    assert not np.allclose(input_channels(whole, True)[1], input_channels(cut, True)[1])  # the box frame's moves
    with pytest.raises(InputError, match="unknown input frame"):
        input_channels(whole, True, frame="room")


def test_majority_labels_per_voxel():
    points = np.array([[0.01, 0.01, 0.01], [0.02, 0.02, 0.02], [0.03, 0.01, 0.04],  # voxel 0: wall, wall, window
                       [0.06, 0.01, 0.01], [0.07, 0.02, 0.01]])  # voxel (1, 0, 0): a tie, floor against wall
    classes = np.array([WALL, WALL, WINDOW, WALL, FLOOR])
    labels = majority_vote(points, classes, GridSpec((0, 0, 0), 0.05, (2, 2, 1)))
    assert labels[0, 0, 0] == WALL and labels[1, 0, 0] == FLOOR, "a tie goes to the lower id"
    assert labels[0, 1, 0] == 0 and labels[1, 1, 0] == 0, "no points, no label"


def test_segmentation_metrics_by_hand():
    true = np.array([0, 1, 1, 1, 6, 6, 6, 6, 4])
    predicted = np.array([6, 1, 1, 6, 6, 6, 6, 0, 6])
    results = segmentation(confusion(true, predicted))
    # labeled voxels: 8 (the empty one does not count); correct: floor 2, wall 3
    assert results["overall_accuracy"] == pytest.approx(5 / 8)
    assert results["recall"]["floor"] == pytest.approx(2 / 3) and results["recall"]["wall"] == pytest.approx(3 / 4)
    assert results["precision"]["floor"] == 1.0 and results["precision"]["wall"] == pytest.approx(3 / 5)
    assert results["recall"]["window"] == 0.0 and "window" not in results["precision"], "never predicted: no precision"


@pytest.mark.slow
def test_short_training_run_lowers_the_loss_and_predicts_on_a_ply(dataset, tmp_path):
    config = VoxelCNNTrainConfig(steps=40, batch_size=64, val_every=20, val_rooms=2)
    best = train_voxelcnn(dataset, tmp_path / "run", config, VoxelCNNConfig(channels=(8, 16, 16, 16), frame="floor"),
                          progress=False)
    rows = [line.split(",") for line in (tmp_path / "run" / "log.csv").read_text().splitlines()[1:]]
    losses = [float(r[1]) for r in rows]
    assert np.mean(losses[-10:]) < np.mean(losses[:10])
    state = torch.load(best, map_location="cpu", weights_only=True)
    assert state["kind"] == "voxelcnn" and state["config"]["channels"] == [8, 16, 16, 16]
    assert state["config"]["frame"] == "floor"  # predict and evaluate below read their inputs in it
    model, _ = checkpoints.load(best)
    assert kind_of(model) == "voxelcnn"
    scan = sorted((dataset / "records").iterdir())[0] / "scan.ply"
    done = subprocess.run([sys.executable, "-m", "ml", "predict", str(scan), "--checkpoint", str(best),
                           "--out", str(tmp_path / "p")], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    classes = []
    for npz in sorted((tmp_path / "p").glob("s0/s0_r*/s0_r*_prediction.npz")):  # the scan's rooms
        with np.load(npz, allow_pickle=False) as arrays:
            classes.append(arrays["class_2"].ravel())
            assert float(arrays["voxel_size_2"]) == 0.05
    assert classes and (np.concatenate(classes) > 0).sum() > 1000, "every scanned voxel gets a class"
    evaluation = subprocess.run([sys.executable, "-m", "ml", "evaluate", "--data", str(dataset),
                                 "--checkpoint", str(best), "--split", "all", "--json", str(tmp_path / "e.json")],
                                capture_output=True, text=True)
    assert evaluation.returncode == 0, evaluation.stderr
    assert "overall accuracy" in evaluation.stdout
    import json

    figures = json.loads((tmp_path / "e.json").read_text())
    assert {"completion", "class_iou", "mean_iou", "overall_accuracy", "precision", "recall"} <= set(figures)
    assert 0 <= figures["overall_accuracy"] <= 1 and figures["model"] == "voxelcnn"


def test_the_shipped_checkpoint_loads_and_labels_a_grid():
    model, state = checkpoints.load(NETWORKS["voxelcnn"].shipped)
    assert state["kind"] == "voxelcnn" and model.config.height, "the default model reads density and relative height"
    from ml.voxelcnn.scans import classify

    density = np.zeros((30, 30, 30), np.float32)
    density[:, :, 1] = 1.0  # a floor slab
    density[:, 0, :] = 1.0  # and a wall standing on it
    classes = classify(backends.load(NETWORKS["voxelcnn"].shipped), density, 0.05)
    assert (classes[density > 0] > 0).all() and (classes[density == 0] == 0).all()


def test_a_run_killed_before_its_first_checkpoint_leaves_no_headless_log(tmp_path):
    """Killed before its first validation, a run leaves log.csv empty (its header was still in
    the buffer) and no last.pt; the next run from step 0 writes the log afresh, header first."""
    out = tmp_path / "run"
    out.mkdir()
    (out / "log.csv").write_text("")
    run = Run(out, steps=4, val_every=2, seed=0, description="training")
    run_training(run, VoxelCNN(VoxelCNNConfig(channels=(4, 4, 4, 4))), lambda m: torch.optim.Adam(m.parameters()),
                 lambda model, optimizer, index, rng: (1.0 / (index + 1),), lambda model: 0.5, progress=False)
    rows = (out / "log.csv").read_text().splitlines()
    assert rows[0] == "step,train_loss,val_loss,seconds" and [r.split(",")[0] for r in rows[1:]] == ["1", "2", "3", "4"]
    assert (out / "curves.png").stat().st_size > 0
