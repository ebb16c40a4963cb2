"""Command line of the networks: train, evaluate, predict, ablate."""

import argparse
import sys

from .checkpoints import DEFAULT_CHECKPOINT
from .inference import DEFAULT_BUDGET
from .model import ModelConfig
from .train import TrainConfig, train


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m ml", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    command = sub.add_parser("train", help="train the completion network on a dataset")
    command.add_argument("--data", required=True, help="dataset folder (dataset.json)")
    command.add_argument("--out", required=True, help="run folder: checkpoints, log.csv, curves.png (resumed if present)")
    defaults = TrainConfig()
    command.add_argument("--steps", type=int, default=defaults.steps)
    command.add_argument("--batch-size", type=int, default=defaults.batch_size)
    command.add_argument("--learning-rate", type=float, default=defaults.learning_rate)
    command.add_argument("--val-every", type=int, default=defaults.val_every)
    command.add_argument("--teacher-forcing", action="store_true", help="feed later groups the truth (ablation)")
    command.add_argument("--no-augment", action="store_true")
    command.add_argument("--yaw-fraction", type=float, default=defaults.yaw_fraction,
                         help=f"share of samples also turned by a small random yaw (default {defaults.yaw_fraction})")
    command.add_argument("--crop", action="store_true", help="random crops instead of padding (ablation)")
    command.add_argument("--encoding", choices=["ftdf", "tsdf"], default="ftdf")
    command.add_argument("--seed", type=int, default=0)
    command.add_argument("--class-weights", type=float, nargs=len(defaults.class_weights), default=defaults.class_weights,
                         metavar="W", help="cross-entropy weight per class id 0 (empty) to 8 (default %(default)s)")
    command.add_argument("--tdf-weight", type=float, default=defaults.tdf_weight, help="weight of the TDF's L1 loss")
    widths = ModelConfig()
    for name in ("scan_channels", "scan_blocks", "group_channels", "prediction_channels", "blocks_per_group"):
        command.add_argument(f"--{name.replace('_', '-')}", type=int, default=getattr(widths, name),
                             help=f"network width (default {getattr(widths, name)}; docs/model.md)")
    evaluation = sub.add_parser("evaluate", help="Table 2 metrics of a checkpoint on a dataset split")
    evaluation.add_argument("--data", required=True)
    evaluation.add_argument("--checkpoint", required=True)
    evaluation.add_argument("--split", choices=["train", "val", "test", "all"], default="test")
    evaluation.add_argument("--json", help="write {completion, class_iou, mean_iou} here")
    evaluation.add_argument("--out", help="folder for results.json, results.md, confusion.png and top-down comparisons")
    prediction = sub.add_parser("predict", help="complete and label a record or a raw point cloud (PLY, XYZ)")
    prediction.add_argument("input", help="a record folder, or a point cloud (.ply, .xyz/.txt)")
    prediction.add_argument("--checkpoint", default=str(DEFAULT_CHECKPOINT),
                            help="completion network checkpoint (default: the shipped model, ml/models/completion.pt)")
    prediction.add_argument("--out", required=True)
    prediction.add_argument("--memory-budget", type=float, default=DEFAULT_BUDGET / 2**20,
                            help=f"MB of working memory; larger rooms run in tiles (default {DEFAULT_BUDGET // 2**20})")
    ablation = sub.add_parser("ablate", help="the paper's ablations at a small scale (FTDF/TSDF, pad/crop, augmentation, teacher forcing)")
    ablation.add_argument("--data", required=True)
    ablation.add_argument("--out", required=True)
    ablation.add_argument("--steps", type=int, default=300, help="training steps per variant (default 300)")
    ablation.add_argument("--split", choices=["train", "val", "test", "all"], default="val")
    args = parser.parse_args(argv)
    if args.command == "ablate":
        from .ablate import ablate, table

        print(table(ablate(args.data, args.out, args.steps, args.split)))
        return 0
    if args.command == "predict":
        from dataset_tools.grids import GridTooLarge
        from dataset_tools.ply import PlyError

        from .predict import predict

        try:
            result = predict(args.input, args.checkpoint, args.out, int(args.memory_budget * 2**20))
        except (ValueError, FileNotFoundError, PlyError, GridTooLarge) as error:
            print(f"error: {error}", file=sys.stderr)
            return 2
        print(f"{result['voxels']} occupied voxels predicted; wrote {result['npz']} and its .ply and .png")
        return 0
    if args.command == "evaluate":
        from .evaluate import evaluate
        from .metrics import markdown

        try:
            results = evaluate(args.data, args.checkpoint, args.split, args.out, args.json)
        except (ValueError, FileNotFoundError) as error:
            print(f"error: {error}", file=sys.stderr)
            return 2
        print(markdown(results))
        return 0
    config = TrainConfig(steps=args.steps, batch_size=args.batch_size, learning_rate=args.learning_rate, val_every=args.val_every,
                         teacher_forcing=args.teacher_forcing, augment=not args.no_augment, yaw_fraction=args.yaw_fraction,
                         preparation="crop" if args.crop else "pad", encoding=args.encoding, seed=args.seed,
                         class_weights=args.class_weights, tdf_weight=args.tdf_weight)
    model_config = ModelConfig(scan_channels=args.scan_channels, scan_blocks=args.scan_blocks, group_channels=args.group_channels,
                               prediction_channels=args.prediction_channels, blocks_per_group=args.blocks_per_group)
    try:
        best = train(args.data, args.out, config, model_config)
    except (ValueError, FileNotFoundError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    print(f"best checkpoint: {best}")
    return 0
