"""Training the completion network: a plain loop you can read in one sitting.

All levels train end to end, each group on the previous groups' predictions (paper 4.1.1;
`teacher_forcing` feeds the truth instead, for the ablation). Rooms are padded to the largest
in the batch with a mask (4.1.4; `crop` for the ablation), augmented 8 x plus small yaw (4.1.6).
Validation every `val_every` steps; the best checkpoint (lowest validation loss) is kept; an
interrupted run resumes from `last.pt`; `log.csv` and `curves.png` follow the run
(`training_loop`, shared with the other networks).
"""

import math
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np
import torch

from dataset_tools.classes import NUM_CLASSES

from ..checkpoints import load
from ..training_loop import Run, descend, run_training
from .config import ModelConfig, TrainConfig
from .data import RecordDataset, crop_batch, pad_batch
from .losses import hierarchy_loss
from .network import CompletionNetwork


def teachers_of(batch):
    """Ground-truth (tdf, one-hot classes) per level, for teacher forcing."""
    return [torch.cat([tdf, torch.nn.functional.one_hot(classes, NUM_CLASSES).permute(0, 4, 1, 2, 3).float()], dim=1)
            for tdf, classes in zip(batch.tdf, batch.classes)]


def make_batch(dataset, indices, config: TrainConfig, rng):
    samples = [dataset[i] for i in indices]
    if config.preparation == "crop":
        edge = max(1, round(config.crop_metres / dataset.voxel_sizes[0]))  # in the coarsest level's voxels
        return crop_batch(samples, (edge, edge, edge), rng)
    return pad_batch(samples)


def evaluate_loss(model, dataset, config: TrainConfig, weights) -> float:
    model.eval()
    losses = []
    with torch.no_grad():
        for start in range(0, len(dataset), config.batch_size):
            batch = pad_batch([dataset[i] for i in range(start, min(len(dataset), start + config.batch_size))])
            loss, _, _ = hierarchy_loss(model(batch.inputs), batch, weights, config.tdf_weight)
            losses.append(float(loss))
    model.train()
    return float(np.mean(losses))


def train(data, out, config: TrainConfig = TrainConfig(), model_config: ModelConfig = ModelConfig(),
          progress: bool = True, init=None):
    """Train on `data`/train, validate on `data`/val (or train when there is none); returns the
    path of the best checkpoint. `init`: a completion checkpoint whose weights (and widths) a new
    run starts from instead of random ones, to fine-tune a model on a grown or another dataset
    with its own schedule, optimizer and best checkpoint; a run that resumes ignores it. Of
    `model_config` a run from `init` takes only `dilated_blocks`, to grow the network, and
    `frame`, to teach it inputs of another frame."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    torch.manual_seed(config.seed)
    rng = np.random.default_rng(config.seed)
    model = CompletionNetwork(model_config) if init is None else _initial_weights(init, model_config)
    frame = model.config.frame
    train_set = RecordDataset(data, "train", config.encoding, augment=config.augment, yaw_fraction=config.yaw_fraction,
                              seed=config.seed, frame=frame)
    try:
        val_set = RecordDataset(data, "val", config.encoding, frame=frame)
    except ValueError:
        val_set = RecordDataset(data, "train", config.encoding, frame=frame)
    weights = torch.tensor(config.class_weights, dtype=torch.float32)

    def make_optimizer(network):
        return torch.optim.AdamW(network.parameters(), lr=config.learning_rate, weight_decay=config.weight_decay)

    def step(network, optimizer, index, rng):
        for group in optimizer.param_groups:  # cosine decay to a tenth, a function of the step so resuming keeps it
            group["lr"] = config.learning_rate * (0.55 + 0.45 * math.cos(math.pi * index / config.steps))
        batch = make_batch(train_set, rng.integers(0, len(train_set), config.batch_size), config, rng)
        outputs = network(batch.inputs, teachers=teachers_of(batch) if config.teacher_forcing else None)
        loss, l1, ce = hierarchy_loss(outputs, batch, weights, config.tdf_weight)
        return descend(optimizer, loss), float(l1), float(ce)

    run = Run(out, config.steps, config.val_every, config.seed, "training", ("train_loss", "train_l1", "train_ce"),
              "loss (L1 + cross-entropy, all levels)",
              {"train_config": asdict(config), **({"initialized_from": str(init)} if init is not None else {})},
              fresh_rng=rng)
    return run_training(run, model, make_optimizer, step,
                        lambda network: evaluate_loss(network, val_set, config, weights), progress)


def _initial_weights(checkpoint, model_config: ModelConfig) -> CompletionNetwork:
    """The checkpoint's network in `model_config`'s frame, grown by the dilated blocks it lacks.
    A new block's last conv starts at zero, so the block passes its input through and the grown
    network computes what the checkpoint's did: fine-tuning widens the context without
    unlearning the rest."""
    model, _ = load(checkpoint, "completion")
    had, dilated_blocks = model.config.dilated_blocks, model_config.dilated_blocks
    if dilated_blocks <= had:
        model.config = replace(model.config, frame=model_config.frame)
        return model
    grown = CompletionNetwork(replace(model.config, dilated_blocks=dilated_blocks, frame=model_config.frame))
    with torch.no_grad():
        for level in grown.levels:
            for block in level.scan[grown.config.scan_blocks + had:]:  # the new blocks
                block.body[-1].weight.zero_()
                block.body[-1].bias.zero_()
    given = model.state_dict()
    missing, unexpected = grown.load_state_dict(given, strict=False)
    assert not unexpected and set(missing) == set(grown.state_dict()) - set(given), (missing, unexpected)
    return grown
