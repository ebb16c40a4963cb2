"""The command line's one rule for the network and its weights, in every command that runs one:
`--model` names it, `--checkpoint` gives its weights, either is enough, and a checkpoint of
another kind than `--model`, or of a kind the command does not run, is refused by name."""

import numpy as np
import pytest

from dataset_tools.scanning.building_scan import building_scan
from ml.cli import main
from ml.networks import NETWORKS

PREDICTION = "s0/s0_r0/s0_r0_prediction.npz"  # the scan's one room


@pytest.fixture(scope="module")
def points(tmp_path_factory):
    """A scan of one 5 x 4 m room."""
    path = tmp_path_factory.mktemp("cloud") / "room.xyz"
    np.savetxt(path, building_scan(0, storeys=1, size=(5.0, 4.0), points=30_000)[0], fmt="%.4f")
    return path


def test_model_alone_runs_its_shipped_weights_and_a_checkpoint_alone_its_own_kind(points, tmp_path):
    assert main(["predict", str(points), "--model", "voxelcnn", "--out", str(tmp_path / "model")]) == 0
    shipped = str(NETWORKS["voxelcnn"].shipped)
    assert main(["predict", str(points), "--checkpoint", shipped, "--out", str(tmp_path / "file")]) == 0
    for run in ("model", "file"):
        with np.load(tmp_path / run / PREDICTION, allow_pickle=False) as arrays:
            # the voxel CNN labels the finest level only
            assert sorted(arrays.files) == ["class_2", "origin_2", "to_scan", "voxel_size_2"]
    assert main(["predict", str(points), "--turns", "1", "--out", str(tmp_path / "default")]) == 0
    with np.load(tmp_path / "default" / PREDICTION, allow_pickle=False) as arrays:
        assert {"class_0", "tdf_0", "class_2", "tdf_2"} <= set(arrays.files)  # neither: the completion network


@pytest.mark.parametrize("command, message", [
    (["evaluate", "--data", "nowhere", "--model", "arrangement", "--checkpoint", "completion"],
     "holds the completion network (completion), not arrangement; give a --checkpoint of arrangement, "
     "or leave --model out"),
    (["predict", "in.ply", "--out", "out", "--model", "completion", "--checkpoint", "voxelcnn"],
     "holds the voxel-CNN baseline (voxelcnn), not completion"),
    (["score", "--data", "nowhere", "--checkpoint", "arrangement"],
     "holds ArrangementNet (arrangement); this command runs completion or voxelcnn"),
    (["reconstruct", "scene.npz", "--out", "out", "--checkpoint", "arrangement"],
     "holds ArrangementNet (arrangement); this command runs completion or voxelcnn"),
])
def test_a_checkpoint_of_the_wrong_kind_is_refused_before_any_work(command, message, capsys, tmp_path):
    shipped = {kind: str(network.shipped) for kind, network in NETWORKS.items()}
    argv = [shipped.get(word, word) if previous == "--checkpoint" else word
            for previous, word in zip(["", *command], command)]
    argv = [str(tmp_path / word) if word in ("out", "in.ply", "scene.npz") else word for word in argv]
    assert main(argv) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "out").exists()
