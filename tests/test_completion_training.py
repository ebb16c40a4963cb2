"""Training the completion network on real records: masking, augmentation, loss going down, checkpoints."""

import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest
import torch

from dataset_tools.dataset.export import export
from dataset_tools.dataset.records import ExportSettings, read_record
from dataset_tools.errors import InputError
from dataset_tools.houses.files import write_house
from dataset_tools.houses.generator import generate_house
from ml import backends, checkpoints
from ml.completion.data import RecordDataset, augment, pad_batch
from ml.completion.inference import label_record
from ml.completion.inputs import column_channels, line_channels, model_inputs
from ml.completion.losses import hierarchy_loss, level_loss
from ml.completion.network import ModelConfig
from ml.completion.train import TrainConfig, train

SMALL = ModelConfig(scan_channels=16, scan_blocks=1, group_channels=4, prediction_channels=4)


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    root = tmp_path_factory.mktemp("completion")
    for index, seed in enumerate((6, 7)):
        write_house(generate_house(seed, poses=10), root / "houses" / f"house_{index:04d}", pictures=False)
    export(root / "houses", root / "data", ExportSettings(voxel_sizes=(0.4, 0.2, 0.1), tsdf_frames=3, pixel_stride=4))
    return root / "data"


def test_padding_never_counts_in_the_loss():
    torch.manual_seed(0)
    tdf, logits = torch.rand(1, 1, 4, 4, 4), torch.randn(1, 9, 4, 4, 4)
    target_tdf, target = torch.rand(1, 1, 4, 4, 4), torch.randint(0, 9, (1, 4, 4, 4))
    mask = torch.zeros(1, 4, 4, 4, dtype=torch.bool)
    mask[:, :2] = True
    weights = torch.ones(9)
    before, _, _ = level_loss(tdf, logits, target_tdf, target, mask, weights)
    tdf[:, :, 2:] += 100.0  # garbage in the padding
    logits[:, :, 2:] = torch.randn(1, 9, 2, 4, 4) * 50
    after, _, _ = level_loss(tdf, logits, target_tdf, target, mask, weights)
    assert torch.allclose(before, after)


def test_column_channels_by_hand():
    # a 2 x 1 x 5 box: the first column scanned at its top two voxels (a wall seen above a
    # wardrobe), the second column not at all (outside an L-shaped room)
    occupied = np.zeros((2, 1, 5), dtype=bool)
    occupied[0, 0, 3:] = True
    above, below, near = column_channels(occupied, (0, 0, 0), (1, 0, 4), reach=3)
    assert np.allclose(above[0, 0], [2 / 5, 2 / 4, 2 / 3, 2 / 2, 1 / 1])  # scanned share from z up to the top
    assert np.allclose(below[0, 0], [0, 0, 0, 1 / 4, 2 / 5])  # from the bottom up to z
    assert np.allclose(above[1], 0) and np.allclose(below[1], 0)
    assert np.allclose(near[0], 1.0) and np.allclose(near[1], 3 / 4)  # one column away, reach 3


def test_line_channels_by_hand():
    # a 4 x 2 x 1 box: along x, the line at y = 0 has three of its four voxels scanned (a wall
    # with a hidden stretch), the line at y = 1 one; along y, every line has one of its two
    occupied = np.zeros((4, 2, 1), dtype=bool)
    occupied[:3, 0, 0] = True
    occupied[3, 1, 0] = True
    larger, smaller = line_channels(occupied, (0, 0, 0), (3, 1, 0))
    assert np.allclose(larger[:, 0, 0], 3 / 4) and np.allclose(larger[:, 1, 0], 1 / 2)
    assert np.allclose(smaller[:, 0, 0], 1 / 2) and np.allclose(smaller[:, 1, 0], 1 / 4)
    turned = line_channels(np.rot90(occupied, 1, axes=(0, 1)), (0, 0, 0), (1, 3, 0))
    assert np.allclose(turned, np.rot90(np.stack([larger, smaller]), 1, axes=(1, 2)))  # quarter turns keep them


def test_batches_pad_to_the_largest_room_with_a_mask(dataset):
    records = RecordDataset(dataset, "all")
    samples = [records[i] for i in range(3)]
    batch = pad_batch(samples)
    for level in range(3):
        assert batch.inputs[level].shape[-3:] == tuple(np.max([s.inputs[level].shape[-3:] for s in samples], axis=0))
        for n, sample in enumerate(samples):
            assert int(batch.mask[level][n].sum()) == np.prod(sample.inputs[level].shape[-3:])
    assert all(b.shape[-1] == 2 * a.shape[-1] for a, b in zip(batch.inputs[:-1], batch.inputs[1:]))


@pytest.mark.parametrize("quarter_turns, flip, yaw", [(1, False, 0.0), (2, True, 0.0), (3, True, 4.0)])
def test_augmentation_moves_inputs_and_targets_together(dataset, quarter_turns, flip, yaw):
    sample = RecordDataset(dataset, "all")[0]
    moved = augment(sample, quarter_turns, flip, yaw, 3)
    for level in range(3):
        scanned = moved.inputs[level][0] >= 1 - 1e-6
        occupied = moved.classes[level] > 0
        # the scan is part of the room: after moving both, scanned voxels still mostly lie on target voxels
        near = torch.nn.functional.max_pool3d(occupied[None, None].float(), 3, 1, 1)[0, 0] > 0
        assert near[scanned].float().mean() > 0.95
        assert torch.equal(moved.tdf[level][0] == 0, occupied)  # the TDF is the targets' own
        assert moved.inputs[level].shape[-3:] == moved.classes[level].shape
        if quarter_turns % 2:
            assert moved.classes[level].shape[:2] == sample.classes[level].shape[:2][::-1]
    assert torch.equal(augment(sample, 0, False, 0.0, 3).classes[2], sample.classes[2])
    # the room-frame, column and line channels are those of the moved scan itself
    again = model_inputs([x[:2].numpy() for x in moved.inputs], moved.inputs[-1][1].numpy() >= 0.5, 3)
    assert all(torch.allclose(torch.from_numpy(a), b) for a, b in zip(again, moved.inputs))


@pytest.mark.slow
def test_a_short_training_run_lowers_the_loss_and_checkpoints_round_trip(dataset, tmp_path):
    config = TrainConfig(steps=40, batch_size=2, val_every=20, learning_rate=3e-3, augment=False)
    best = train(dataset, tmp_path / "run", config, SMALL, progress=False)
    rows = (tmp_path / "run" / "log.csv").read_text().splitlines()[1:]
    losses = [float(r.split(",")[1]) for r in rows]
    assert len(losses) == 40 and np.mean(losses[-10:]) < 0.8 * np.mean(losses[:5])
    assert (tmp_path / "run" / "curves.png").read_bytes()[:4] == b"\x89PNG"
    model, state = checkpoints.load(best)  # torch.load(..., weights_only=True)
    assert state["classes"][6]["name"] == "wall" and state["config"] == SMALL.to_dict()
    batch = pad_batch([RecordDataset(dataset, "all")[0]])
    model.eval()
    again, _ = checkpoints.load(best)
    again.eval()
    with torch.no_grad():
        logits = model(batch.inputs)[2][1]
        assert torch.equal(logits, again(batch.inputs)[2][1])
    # labels undo the empty class's loss weight (0.3 by default): a voxel is called occupied
    # only where its best class beats empty by log(1 / 0.3), not by the weighted margin
    assert float(model.empty_offset) == pytest.approx(-np.log(config.class_weights[0]))
    assert torch.equal(model.probabilities(logits).argmax(dim=1) > 0,
                       logits[:, 1:].max(dim=1).values > logits[:, 0] + np.log(1 / 0.3))
    leads = torch.zeros(1, 9, 3, 1, 1)
    leads[0, 6, :, 0, 0] = torch.tensor([0.5, 1.0, 1.5])  # wall's lead over empty; log(1 / 0.3) = 1.2
    assert model.probabilities(leads).argmax(dim=1).flatten().tolist() == [0, 0, 6]
    # resuming continues from the last checkpoint instead of starting over, and forgets the
    # steps an interrupted run logged after that checkpoint (here 41 to 43)
    with open(tmp_path / "run" / "log.csv", "a") as log:
        log.writelines(f"{step},1.0,0.1,0.1,,9.0\n" for step in (41, 42, 43))
    train(dataset, tmp_path / "run", replace(config, steps=50), SMALL, progress=False)
    steps = [int(r.split(",")[0]) for r in (tmp_path / "run" / "log.csv").read_text().splitlines()[1:]]
    assert steps == list(range(1, 51))


@pytest.mark.slow
def test_fine_tuning_starts_a_new_run_from_the_given_weights(dataset, tmp_path):
    """`init`: the weights and widths come from the checkpoint, the schedule, optimizer, log and
    best checkpoint are the new run's own. With a learning rate of 0 the weights stay exactly
    the given ones, so the new run's first validation loss is the given model's."""
    first = train(dataset, tmp_path / "first", TrainConfig(steps=4, batch_size=2, val_every=4, augment=False), SMALL,
                  progress=False)
    given, given_state = checkpoints.load(first)
    tuned_path = train(dataset, tmp_path / "tuned", TrainConfig(steps=2, batch_size=2, val_every=2, learning_rate=0.0),
                       ModelConfig(), progress=False, init=first)
    tuned, state = checkpoints.load(tuned_path)
    assert state["config"] == SMALL.to_dict() and state["step"] == 2 and state["initialized_from"] == str(first)
    assert all(torch.equal(a, b) for a, b in zip(given.state_dict().values(), tuned.state_dict().values()))
    rows = [r.split(",") for r in (tmp_path / "tuned" / "log.csv").read_text().splitlines()[1:]]
    assert [r[0] for r in rows] == ["1", "2"] and float(rows[1][4]) == pytest.approx(given_state["best_val"], rel=1e-5)
    with pytest.raises(FileNotFoundError, match="no such checkpoint"):
        train(dataset, tmp_path / "missing", TrainConfig(steps=1), SMALL, progress=False, init=tmp_path / "none.pt")
    command = [sys.executable, "-m", "ml", "train", "--data", str(dataset), "--init", str(first), "--steps", "1",
               "--val-every", "1"]
    done = subprocess.run([*command, "--out", str(tmp_path / "cli")], capture_output=True, text=True)
    assert done.returncode == 0 and "best checkpoint:" in done.stdout, done.stderr
    # the widths came with the weights
    assert checkpoints.load(tmp_path / "cli" / "best.pt")[1]["config"] == SMALL.to_dict()
    refused = subprocess.run([*command, "--out", str(tmp_path / "cnn"), "--model", "voxelcnn"],
                             capture_output=True, text=True)
    assert refused.returncode == 2 and "--init fine-tunes the completion network" in refused.stderr


@pytest.mark.slow
def test_fine_tuning_can_grow_dilated_blocks_that_start_as_identity(dataset, tmp_path):
    """`init` with more dilated blocks than the checkpoint has: the blocks are added with their
    last conv at zero, so the grown network's first validation loss is the given model's; with
    a learning rate they train like the rest."""
    first = train(dataset, tmp_path / "first", TrainConfig(steps=4, batch_size=2, val_every=4, augment=False), SMALL,
                  progress=False)
    given_state = checkpoints.load(first)[1]
    grown_path = train(dataset, tmp_path / "grown", TrainConfig(steps=1, batch_size=2, val_every=1, learning_rate=0.0),
                       ModelConfig(dilated_blocks=2), progress=False, init=first)
    grown, state = checkpoints.load(grown_path)
    assert state["config"] == {**SMALL.to_dict(), "dilated_blocks": 2}
    assert [len(level.scan) for level in grown.levels] == [SMALL.scan_blocks + 2] * SMALL.levels
    assert [level.scan[-1].body[2].dilation for level in grown.levels] == [(4, 4, 4)] * SMALL.levels
    assert (float((tmp_path / "grown" / "log.csv").read_text().splitlines()[1].split(",")[4])
            == pytest.approx(given_state["best_val"], rel=1e-5))
    trained = checkpoints.load(train(dataset, tmp_path / "trained", TrainConfig(steps=3, batch_size=2, val_every=3),
                                     ModelConfig(dilated_blocks=2), progress=False, init=first))[0]
    assert all(level.scan[-1].body[-1].weight.abs().sum() > 0 for level in trained.levels)


@pytest.mark.slow
def test_fine_tuning_can_move_a_network_to_the_floor_frame(dataset, tmp_path):
    """`frame` with `init` replaces the checkpoint's: with a learning rate of 0 the weights are the
    given ones, but its inputs are the floor frame's, so its first validation loss is not the given
    model's; labeling takes the frame from the network's config."""
    first = train(dataset, tmp_path / "first", TrainConfig(steps=4, batch_size=2, val_every=4, augment=False), SMALL,
                  progress=False)
    given_state = checkpoints.load(first)[1]
    moved = train(dataset, tmp_path / "floor", TrainConfig(steps=1, batch_size=2, val_every=1, learning_rate=0.0),
                  ModelConfig(frame="floor"), progress=False, init=first)
    assert checkpoints.load(moved)[1]["config"] == {**SMALL.to_dict(), "frame": "floor"}
    val = float((tmp_path / "floor" / "log.csv").read_text().splitlines()[1].split(",")[4])
    assert val != pytest.approx(given_state["best_val"], rel=1e-4)  # equal within 1e-5 in the same frame
    network = backends.load(moved, "completion", backend="torch")
    record = next((dataset / "records").iterdir())
    assert label_record(network, record, turns=1).finest.shape == read_record(record, ["target_class_2"])[1][
        "target_class_2"].shape
    with pytest.raises(InputError, match="unknown input frame 'room'"):
        label_record(replace(network, config={**network.config, "frame": "room"}), record, turns=1)
    done = subprocess.run([sys.executable, "-m", "ml", "train", "--data", str(dataset), "--init", str(first),
                           "--steps", "1", "--val-every", "1", "--frame", "floor", "--out", str(tmp_path / "cli")],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert checkpoints.load(tmp_path / "cli" / "best.pt")[1]["config"]["frame"] == "floor"


def test_teacher_forcing_and_crops_train_too(dataset, tmp_path):
    config = TrainConfig(steps=3, batch_size=2, val_every=3, teacher_forcing=True, preparation="crop", crop_metres=1.6)
    assert train(dataset, tmp_path / "forced", config, SMALL, progress=False).exists()


def test_hierarchy_loss_sums_levels(dataset):
    batch = pad_batch([RecordDataset(dataset, "all")[0]])
    perfect = [(tdf, torch.nn.functional.one_hot(classes, 9).permute(0, 4, 1, 2, 3).float() * 50)
               for tdf, classes in zip(batch.tdf, batch.classes)]
    loss, l1, ce = hierarchy_loss(perfect, batch, torch.ones(9))
    assert float(l1) == 0 and float(loss) < 1e-6


@pytest.mark.slow
def test_evaluate_writes_table_2_as_json_markdown_and_pictures(dataset, tmp_path):
    import json

    from ml.evaluate import evaluate

    best = train(dataset, tmp_path / "run", TrainConfig(steps=4, batch_size=2, val_every=4, augment=False), SMALL,
                 progress=False)
    results = evaluate(dataset, best, "all", tmp_path / "eval", tmp_path / "results.json", pictures=2, turns=1)
    written = json.loads((tmp_path / "results.json").read_text())
    assert set(written) >= {"completion", "class_iou", "mean_iou"}
    assert set(written["completion"]) == {"precision", "recall", "iou"}
    assert all(0 <= v <= 1 for v in [*written["completion"].values(), *written["class_iou"].values(),
                                     written["mean_iou"]])
    assert np.array(results["confusion"]).sum() > 0
    scan = written["scan_completion"]  # the scan alone lies on the target and misses part of it
    assert scan["precision"] > 0.9 and 0.2 < scan["recall"] < 1
    assert "| precision | recall | IoU |" in (tmp_path / "eval" / "results.md").read_text()
    assert len(list((tmp_path / "eval").glob("*.png"))) == 3  # confusion matrix and two rooms
    tsdf = evaluate(dataset, best, "all", encoding="tsdf", turns=1)  # the scan is the scan, whatever the network reads
    assert tsdf["scan_completion"] == results["scan_completion"]


@pytest.mark.slow
def test_predict_on_a_record_and_on_its_scan_file(dataset, tmp_path):
    """A record runs as it is; its scan.ply, as a user's file, through the front end, room by room."""
    from ml.cli import main
    from ml.predict import predict

    best = train(dataset, tmp_path / "run", TrainConfig(steps=2, batch_size=1, val_every=2, augment=False), SMALL,
                 progress=False)
    record = next((dataset / "records").iterdir())
    assert main(["predict", str(record / "scan.ply"), "--checkpoint", str(best), "--turns", "1",
                 "--out", str(tmp_path / "scan")]) == 0
    predictions = [predict(record, best, tmp_path / "record")["npz"],
                   *sorted((tmp_path / "scan").glob("s0/s0_r*/s0_r*_prediction.npz"))]
    assert len(predictions) >= 2
    for npz in predictions:
        with np.load(npz, allow_pickle=False) as arrays:
            assert (arrays["class_2"].shape == arrays["tdf_2"].shape
                    and arrays["class_2"].shape[0] == 2 * arrays["class_1"].shape[0])
        assert npz.with_suffix(".ply").exists() and npz.with_suffix(".png").exists()


@pytest.mark.slow
def test_ablation_runs_every_variant_and_prints_the_papers_rows(dataset, tmp_path):
    from ml.completion.ablate import VARIANTS, ablate

    rows = ablate(dataset, tmp_path / "ablation", steps=2, split="all", base=TrainConfig(batch_size=1, crop_metres=1.6),
                  model_config=SMALL, progress=False, turns=1)
    assert [r["variant"] for r in rows] == [v[0] for v in VARIANTS]
    text = (tmp_path / "ablation" / "ablation.md").read_text()
    assert "| pad, augmentation, FTDF | paper | 99.6 | 99.5 | 99.1 |" in text and text.count("ours, 2 steps") == 5
