"""The shipped default completion model on a house it never saw: it loads safely, completes and
labels a freshly exported room, `predict` uses it when no checkpoint is given, and tiled
inference under a small memory budget agrees with the whole-room pass."""

import subprocess
import sys

import numpy as np
import pytest
import torch

from dataset_tools.dataset.export import export
from dataset_tools.dataset.records import ExportSettings
from dataset_tools.houses.files import write_house
from dataset_tools.houses.generator import generate_house
from ml import backends, checkpoints
from ml.completion.data import RecordDataset
from ml.completion.inference import RoomTooLarge, complete, needed_bytes
from ml.completion.network import ModelConfig
from ml.metrics import confusion, table_2
from ml.networks import NETWORKS

HELD_OUT_SEED = 6  # the demo's house; the default model trained on `build --seed 100`, whose house seeds are hashes


def _arrays(inputs) -> list[np.ndarray]:
    return [x.numpy() for x in inputs]


@pytest.fixture(scope="module")
def room(tmp_path_factory):
    root = tmp_path_factory.mktemp("default_model")
    write_house(generate_house(HELD_OUT_SEED, poses=150), root / "houses" / "house_0000", pictures=False)
    export(root / "houses", root / "data", ExportSettings())
    dataset = RecordDataset(root / "data", "all")
    return root / "data", dataset


def test_the_shipped_checkpoint_is_small_and_loads_with_weights_only():
    path = NETWORKS["completion"].shipped
    assert path.stat().st_size <= 20 * 2**20
    state = torch.load(path, map_location="cpu", weights_only=True)
    shipped = ModelConfig(dilated_blocks=3)  # the defaults, grown by the recipe's last run (docs/results.md)
    # a config of a field's default may lack it (written before `frame` was one): it reads as the default
    assert ModelConfig(**state["config"]) == shipped and [c["name"] for c in state["classes"]][1] == "floor"
    model, _ = checkpoints.load(path)
    assert sum(p.numel() for p in model.parameters()) == sum(p.numel() for p in type(model)(shipped).parameters())


@pytest.mark.slow
def test_the_default_model_completes_a_house_it_never_saw(room):
    _, dataset = room
    network = backends.load(NETWORKS["completion"].shipped)
    matrix = sum(confusion(dataset[i].classes[-1].numpy(), complete(network, _arrays(dataset[i].inputs))[-1][1])
                 for i in range(len(dataset)))
    results = table_2(matrix)
    seen = sum(int(((dataset[i].inputs[-1][1] >= 0.5) & (dataset[i].classes[-1] > 0)).sum())
               for i in range(len(dataset)))
    # measured on this house: completion IoU 0.900, floor 0.922, ceiling 0.965, wall 0.924, mean
    # 0.804 (the test split's figures, against the targets: docs/results.md)
    assert results["completion"]["iou"] >= 0.80, results
    assert matrix[1:, 1:].sum() > 1.10 * seen  # finds 1.184 x the true voxels the scan shows (the scan: 82%)
    for name in ("floor", "ceiling", "wall"):
        assert results["class_iou"][name] >= 0.78, results
    assert results["mean_iou"] >= 0.55, results


@pytest.mark.slow
def test_predict_uses_the_default_model_on_a_scan_ply(room, tmp_path):
    data, dataset = room
    scan = next((data / "records").iterdir()) / "scan.ply"
    done = subprocess.run([sys.executable, "-m", "ml", "predict", str(scan), "--out", str(tmp_path)],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    predictions = sorted(tmp_path.glob("s0/s0_r*/s0_r*_prediction.npz"))  # the scan's rooms, found by the front end
    assert predictions and (tmp_path / "scan_points.ply").exists()
    finest = []
    for npz in predictions:
        with np.load(npz, allow_pickle=False) as arrays:
            finest.append(arrays["class_2"].ravel())
        assert npz.with_suffix(".png").stat().st_size > 0
    finest = np.concatenate(finest)
    assert (finest == 1).sum() > 500 and (finest == 6).sum() > 500  # floor and walls completed


@pytest.mark.slow
def test_tiles_agree_with_the_whole_room(room):
    _, dataset = room
    sample = max((dataset[i] for i in range(len(dataset))), key=lambda s: s.inputs[-1][0].numel())
    network, inputs = backends.load(NETWORKS["completion"].shipped), _arrays(sample.inputs)
    whole = complete(network, inputs, turns=1)  # one pass each: tiling is the same for every turn of the average
    budget = needed_bytes(sample.inputs[-1].shape[-3:]) // 3  # forces several tiles
    tiled = complete(network, inputs, budget, turns=1)
    # measured (one pass): 99.2%, 99.8% and 99.9% of the voxels agree at 20, 10 and 5 cm (four turns: 99.6, 99.9, 99.95)
    for (_, classes_a), (_, classes_b), least in zip(whole, tiled, (0.97, 0.99, 0.99)):
        assert classes_a.shape == classes_b.shape
        assert np.mean(classes_a == classes_b) >= least
    occupied = (whole[-1][1] > 0) | (tiled[-1][1] > 0)
    assert np.mean(whole[-1][1][occupied] == tiled[-1][1][occupied]) >= 0.95  # measured 98.8% (four turns: 99.0%)
    with pytest.raises(RoomTooLarge, match=r"needs \d+ MB for its smallest tile, over the 1 MB budget; "
                                           r"raise --memory-budget"):
        complete(network, inputs, 2**20)


@pytest.mark.slow
def test_averaging_four_turns_is_equivariant_and_one_turn_is_the_single_pass(room):
    """A room turned by a quarter gets its prediction turned by a quarter (the average over the
    four turns is a function of the room, not of its grid's axes); one turn is the network's
    own pass."""
    _, dataset = room
    sample = min((dataset[i] for i in range(len(dataset))), key=lambda s: s.inputs[-1][0].numel())
    network, inputs = backends.load(NETWORKS["completion"].shipped), _arrays(sample.inputs)
    straight = complete(network, inputs)
    turned = complete(network, [np.rot90(x, 1, axes=(1, 2)) for x in inputs])
    for (tdf, classes), (turned_tdf, turned_classes) in zip(straight, turned):
        assert np.allclose(np.rot90(tdf, 1, axes=(0, 1)), turned_tdf, atol=1e-5)
        # ties aside, summed in another order
        assert np.mean(np.rot90(classes, 1, axes=(0, 1)) == turned_classes) > 0.9999
    single = complete(network, [np.rot90(x, 1, axes=(1, 2)) for x in inputs], turns=1)
    assert np.mean(single[-1][1] == turned[-1][1]) < 1  # the average is not any one pass
    model, _ = checkpoints.load(NETWORKS["completion"].shipped)
    with torch.inference_mode():
        tdf, logits = model.eval()([x[None] for x in sample.inputs])[-1]
    assert np.array_equal(complete(network, inputs, turns=1)[-1][1],
                          model.probabilities(logits)[0].argmax(dim=0).numpy())
    with pytest.raises(ValueError, match="turns is 1, 2 or 4"):
        complete(network, inputs, turns=3)


@pytest.mark.slow
def test_structures_from_the_default_models_predictions(room, tmp_path):
    """The whole chain on the held-out house: predict, remove clutter, extract, close, score."""
    from ml.score_split import score_split

    data, _ = room
    predicted = score_split(data, "all", "predicted", tmp_path / "predicted")
    true = score_split(data, "all", "true", tmp_path / "true")
    # measured on this house: predicted 0.992 / 0.991, true 0.993 / 0.991 (completeness / correctness)
    assert true["completeness"] >= 0.97 and true["correctness"] >= 0.97, true
    assert predicted["completeness"] >= 0.93 and predicted["correctness"] >= 0.93, predicted
    assert all((tmp_path / "predicted" / r["record"] / "planes.json").exists() for r in predicted["rooms"])
