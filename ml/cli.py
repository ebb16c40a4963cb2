"""Command line of the networks: train, evaluate, predict, ablate, extract, score, reconstruct,
export-onnx (`python -m ml --help`).

One rule for the network and its weights, in every command that runs one: `--model` names the
network (completion, voxelcnn, arrangement) and `--checkpoint` its weights. Either is enough:
the checkpoint's own kind is the default model, and the shipped weights of the model
(ml/models/<model>.pt, or .onnx for the onnx backend) are the default checkpoint; with neither,
the shipped completion network. `--backend` runs it with torch or onnxruntime (default: onnx for
an .onnx checkpoint, else torch where it can be imported, else onnx).
"""

import argparse
import json
import sys
import tempfile
from pathlib import Path

from dataset_tools.dataset.records import SPLITS
from dataset_tools.errors import InputError
from dataset_tools.files import check_output, refuse_overwrite, write_json
from dataset_tools.formats.scans import SCAN_SUFFIXES
from dataset_tools.options import non_negative_float, non_negative_int, positive_float, positive_int, share

from . import backends
from .completion.config import FRAMES, ModelConfig, TrainConfig
from .completion.inference import DEFAULT_BUDGET, TURN_CHOICES, TURNS
from .floorplan.config import ArrangementTrainConfig
from .floorplan.graphs import WALL_SOURCES
from .networks import GRID_LABELERS, NETWORKS
from .voxelcnn.config import VoxelCNNConfig, VoxelCNNTrainConfig

# ModelConfig's, as options
WIDTHS = ("scan_channels", "scan_blocks", "group_channels", "prediction_channels", "blocks_per_group")


def network_of(args, allowed) -> backends.LoadedNetwork:
    """The network by the module docstring's rule, loaded once, refusing a checkpoint of another
    kind than --model or of a kind this command does not run."""
    network = backends.load(args.checkpoint, None, args.backend, kind=args.model)
    kind = network.kind
    if args.model not in (None, kind):
        raise InputError(f"{args.checkpoint} holds {NETWORKS[kind].title} ({kind}), not {args.model}; "
                         f"give a --checkpoint of {args.model}, or leave --model out")
    if kind not in allowed:
        raise InputError(f"{args.checkpoint} holds {NETWORKS[kind].title} ({kind}); "
                         f"this command runs {' or '.join(allowed)}")
    return network


def cmd_train(args) -> int:
    given = {k: v for k, v in (("steps", args.steps), ("batch_size", args.batch_size),
                                ("learning_rate", args.learning_rate), ("val_every", args.val_every)) if v is not None}
    if args.init and args.model != "completion":
        raise InputError("--init fine-tunes the completion network; "
                         f"the {args.model} trainer starts from random weights")
    if args.model == "arrangement" and args.frame != "box":
        raise InputError("--frame is for the networks that read a scan's voxels; ArrangementNet reads floor plans")
    if args.model == "voxelcnn" and args.frame == "none":
        raise InputError("--frame none is the completion network's; the voxel CNN without a frame is --density-only")
    if args.model == "arrangement":
        from .floorplan.train import train_arrangement

        walls = WALL_SOURCES if args.walls == "both" else (args.walls,)
        best = train_arrangement(args.data, args.out, ArrangementTrainConfig(**given, augment=not args.no_augment,
                                                                             walls=walls, seed=args.seed))
    elif args.model == "voxelcnn":
        from .voxelcnn.train import train_voxelcnn

        best = train_voxelcnn(args.data, args.out,
                              VoxelCNNTrainConfig(**given, augment=not args.no_augment, seed=args.seed),
                              VoxelCNNConfig(height=not args.density_only, frame=args.frame))
    else:
        from .completion.train import train

        config = TrainConfig(**given, teacher_forcing=args.teacher_forcing, augment=not args.no_augment,
                             yaw_fraction=args.yaw_fraction, preparation="crop" if args.crop else "pad",
                             encoding=args.encoding, seed=args.seed, class_weights=args.class_weights,
                             tdf_weight=args.tdf_weight)
        model_config = ModelConfig(**{name: getattr(args, name) for name in (*WIDTHS, "dilated_blocks", "frame")})
        best = train(args.data, args.out, config, model_config, init=args.init)
    print(f"best checkpoint: {best}")
    return 0


def cmd_evaluate(args) -> int:
    network = network_of(args, tuple(NETWORKS))
    if network.kind == "arrangement":
        from .floorplan.evaluate import evaluate_floor_plans, report

        print(report(evaluate_floor_plans(args.data, network, args.split, args.out, args.json, args.cache,
                                          args.walls, force=args.force)))
        return 0
    from .evaluate import evaluate, report

    print(report(evaluate(args.data, network, args.split, args.out, args.json, turns=args.turns, force=args.force)))
    return 0


def cmd_predict(args) -> int:
    network = network_of(args, tuple(NETWORKS))
    if network.kind == "arrangement":
        from .floorplan.predict import predict_floor_plan

        plan = predict_floor_plan(args.input, network, args.out, args.storey, force=args.force)
        for storey in plan["storeys"]:
            print(f"{storey['name']}: {storey['rooms']} rooms")
        print(f"wrote {plan['path']}, model.ply and floor_plan.png")
        return 0
    budget = int(args.memory_budget * 2**20)
    if _is_scan(args.input):
        from .scan_predict import predict_scan

        result = predict_scan(args.input, network, args.out, args.units, args.up, budget, args.turns, force=args.force)
        print(f"{len(result.rooms)} rooms labeled; wrote {result.points_file} and each room's prediction")
        return 0
    from .predict import predict

    result = predict(args.input, network, args.out, budget, args.turns, force=args.force)
    print(f"{result['voxels']} occupied voxels predicted; wrote {result['npz']} and its .ply and .png")
    return 0


def _is_scan(source) -> bool:
    """A scan file (any format we read), as opposed to a record folder or a scene bundle."""
    return Path(source).suffix.lower() in SCAN_SUFFIXES and not Path(source).is_dir()


def cmd_ablate(args) -> int:
    from .completion.ablate import ablate, table

    print(table(ablate(args.data, args.out, args.steps, args.split, force=args.force)))
    return 0


def cmd_extract(args) -> int:
    from .structures.extract import extract_file, summary

    document = extract_file(args.input, args.out, semantics=not args.no_semantics, force=args.force)
    print(summary(document))
    return 0 if document["layout"] else 1


def cmd_score(args) -> int:
    if (args.data is None) == (args.layout is None) or (args.layout is not None and args.truth is None):
        args.parser.error("give either LAYOUT --truth ROOM, or --data DIR")
    if args.data is None:
        from .structures.score import score_layout

        if args.json:
            refuse_overwrite([check_output(args.json, folder=False, option="--json")], args.force, "--json")
        result = score_layout(args.layout, args.truth)
        if args.json:
            write_json(args.json, result)
    else:
        from .score_split import score_split

        network = network_of(args, GRID_LABELERS) if args.labels == "predicted" else None
        with tempfile.TemporaryDirectory(prefix="pstruct-score-") as scratch:
            result = score_split(args.data, args.split, args.labels, args.out or scratch, network, args.json,
                                 force=args.force)
    print(json.dumps({k: v for k, v in result.items() if k != "rooms"}, indent=1))
    return 0


def cmd_reconstruct(args) -> int:
    network = network_of(args, GRID_LABELERS)
    plans = args.floor_plan_checkpoint or args.floor_plan  # a checkpoint, True (the shipped one) or False
    if _is_scan(args.source):
        if plans:
            raise InputError(f"{args.source} is a scan: its storeys get plans anyway (OUT/s<k>/); no --floor-plan")
        from .scan_reconstruct import reconstruct_scan

        summary = reconstruct_scan(args.source, args.out, network, args.units, args.up, turns=args.turns,
                                   force=args.force, progress_file=args.progress_file, progress=_print_progress)
        for storey in summary["storeys"]:
            rooms = ", ".join(f"{room['id']} ({'' if room['layout'] else 'no '}layout)" for room in storey["rooms"])
            print(f"storey {storey['index']}: {rooms}; plan {storey['floor_plan'] or storey['problem']}")
        return 0
    from .reconstruct import reconstruct

    result = reconstruct(args.source, args.out, network, progress_file=args.progress_file, force=args.force,
                         progress=_print_progress, turns=args.turns, floor_plan=plans)
    for room in result["rooms"]:
        print(f"{room['room_id']}: {room['planes']}" + (f" ({room['problem']})" if room["problem"] else ""))
    if plans:
        print(f"floor plan: {result['floor_plan'] or 'none'}", *(f"warning: {w}" for w in result["warnings"]), sep="\n")
    return 0


def cmd_export_onnx(args) -> int:
    from .export_onnx import export_networks

    for result in export_networks(args.model, args.checkpoint, args.out, force=args.force):
        print(f"wrote {result['path']} ({NETWORKS[result['kind']].title}, {result['bytes'] / 2**20:.1f} MB; "
              f"onnxruntime within {result['difference']:.1e} of torch)")
    return 0


def _print_progress(step: dict) -> None:
    print(f"{step['done']}/{step['total'] or '?'} {step['stage']}", flush=True)


def _add_scan_frame(parser) -> None:
    from dataset_tools.scanning.frame import AXES, UNITS

    scans = parser.add_argument_group("scans (their frame is found; these override it)")
    scans.add_argument("--units", choices=list(UNITS), help="the file's unit of length")
    scans.add_argument("--up", choices=AXES, help="the file's axis that points up")


def _add_network(parser, kinds, what: str) -> None:
    parser.add_argument("--model", choices=kinds,
                        help=f"the network {what} (default: the --checkpoint's own, else completion)")
    parser.add_argument("--checkpoint",
                        help="its weights (default: the shipped model of --model, ml/models/<model>.pt, "
                             "or .onnx for the onnx backend)")
    parser.add_argument("--backend", choices=backends.BACKENDS,
                        help="run it with torch (a .pt) or onnxruntime (an .onnx of `export-onnx`, no torch needed); "
                             "default: onnx for an .onnx checkpoint, else torch where it can be imported, else onnx")


def _add_split(parser, default: str, why: str) -> None:
    parser.add_argument("--split", choices=SPLITS, default=default,
                        help=f"records of this split (default {default}: {why})")


def _add_turns(group) -> None:
    group.add_argument("--turns", type=int, choices=TURN_CHOICES, default=TURNS,
                       help=f"quarter turns about the vertical averaged per room (default {TURNS}; "
                            "1 is about three times faster)")


def _add_force(parser, what: str) -> None:
    parser.add_argument("--force", action="store_true",
                        help=f"replace {what} of an earlier run (only those; nothing else is deleted)")


def _add_train(sub) -> None:
    command = sub.add_parser("train", help="train a network on a dataset (resumed if --out holds an interrupted run)")
    command.add_argument("--model", choices=tuple(NETWORKS), default="completion",
                         help="the completion network (default), the voxel-CNN baseline (docs/voxelcnn.md) "
                              "or ArrangementNet for floor plans (docs/floor-plans.md)")
    command.add_argument("--data", required=True, help="dataset folder (dataset.json)")
    command.add_argument("--out", required=True,
                         help="run folder: checkpoints, log.csv, curves.png (resumed if present)")
    defaults, baseline, plans = TrainConfig(), VoxelCNNTrainConfig(), ArrangementTrainConfig()
    command.add_argument("--steps", type=positive_int,
                         help=f"default {defaults.steps} (voxelcnn: {baseline.steps}, arrangement: {plans.steps})")
    command.add_argument("--batch-size", type=positive_int,
                         help=f"default {defaults.batch_size} (voxelcnn: {baseline.batch_size} cubes, "
                              f"arrangement: {plans.batch_size} storeys)")
    command.add_argument("--learning-rate", type=positive_float,
                         help=f"default {defaults.learning_rate} (voxelcnn: {baseline.learning_rate}, "
                              f"arrangement: {plans.learning_rate})")
    command.add_argument("--val-every", type=positive_int,
                         help=f"default {defaults.val_every} (voxelcnn: {baseline.val_every}, "
                              f"arrangement: {plans.val_every})")
    command.add_argument("--no-augment", action="store_true", help="no turns, flips or yaw of the training samples")
    command.add_argument("--seed", type=non_negative_int, default=0)
    completion = command.add_argument_group("completion network")
    completion.add_argument("--init", metavar="CHECKPOINT",
                            help="start from this checkpoint's weights and widths (fine-tuning)")
    completion.add_argument("--teacher-forcing", action="store_true", help="feed later groups the truth (ablation)")
    completion.add_argument("--yaw-fraction", type=share, default=defaults.yaw_fraction,
                            help=f"share of samples also turned by a small random yaw "
                                 f"(default {defaults.yaw_fraction})")
    completion.add_argument("--crop", action="store_true", help="random crops instead of padding (ablation)")
    completion.add_argument("--encoding", choices=["ftdf", "tsdf"], default="ftdf")
    completion.add_argument("--class-weights", type=non_negative_float, nargs=len(defaults.class_weights),
                            default=defaults.class_weights, metavar="W",
                            help="cross-entropy weight per class id 0 (empty) to 8 (default %(default)s)")
    completion.add_argument("--tdf-weight", type=non_negative_float, default=defaults.tdf_weight,
                            help="weight of the TDF's L1 loss")
    widths = ModelConfig()
    for name in WIDTHS:
        completion.add_argument(f"--{name.replace('_', '-')}", type=positive_int, default=getattr(widths, name),
                                help=f"network width (default {getattr(widths, name)}; docs/model.md)")
    completion.add_argument("--dilated-blocks", type=non_negative_int, default=widths.dilated_blocks,
                            help=f"scan encoder blocks with dilated convs, for context across the room "
                                 f"(default {widths.dilated_blocks}); with --init, the blocks the checkpoint lacks "
                                 "are added, starting as identity (docs/model.md)")
    command.add_argument("--frame", choices=FRAMES, default=widths.frame,
                         help="what the inputs know of the room beside the scan's voxels: the scan's bounding box "
                              "(default), only the floor (and, for the completion network, the scan's "
                              "footprint), or nothing (completion network); with --init it replaces the "
                              "checkpoint's (docs/model.md)")
    command.add_argument_group("voxel CNN").add_argument(
        "--density-only", action="store_true",
        help="the paper's density input alone, without the relative-height channel")
    command.add_argument_group("ArrangementNet").add_argument(
        "--walls", choices=["both", *WALL_SOURCES], default="both",
        help="learn from the arrangements of the true walls, of walls extracted from the scans, or both (default)")
    command.set_defaults(run=cmd_train)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m ml", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    _add_train(sub)

    evaluation = sub.add_parser("evaluate", help="Table 2 metrics of a checkpoint on a dataset split "
                                                 "(arrangement: floor-plan metrics)")
    _add_network(evaluation, tuple(NETWORKS), "to evaluate")
    evaluation.add_argument("--data", required=True)
    _add_split(evaluation, "test", "held-out houses")
    evaluation.add_argument("--json", help="write {completion, class_iou, mean_iou} here")
    evaluation.add_argument("--out", help="folder for results.json, results.md, confusion.png and top-down comparisons")
    _add_force(evaluation, "--json and the files in --out")
    _add_turns(evaluation.add_argument_group("completion network"))
    plans = evaluation.add_argument_group("ArrangementNet")
    plans.add_argument("--cache", help="folder to keep the storeys' graphs in between runs")
    plans.add_argument("--walls", choices=WALL_SOURCES, default="true",
                       help="the rooms' true wall planes (default) or planes extracted from the scans' wall points")
    evaluation.set_defaults(run=cmd_evaluate)

    prediction = sub.add_parser("predict", help="complete and label a record or a raw point cloud (PLY, XYZ); "
                                                "with ArrangementNet, a floor plan")
    prediction.add_argument("input", help=f"a record folder, or a scan ({' '.join(SCAN_SUFFIXES)}); "
                                          "arrangement: a dataset folder (with --storey) or a storey's labeled point "
                                          "cloud (.ply with semantic_class)")
    _add_network(prediction, tuple(NETWORKS), "to run")
    prediction.add_argument("--out", required=True)
    _add_force(prediction, "the prediction's files (arrangement: floor_plan.json, model.ply, floor_plan.png)")
    completion = prediction.add_argument_group("completion network")
    completion.add_argument("--memory-budget", type=positive_float, default=DEFAULT_BUDGET / 2**20,
                            help=f"MB of working memory; larger rooms run in tiles (default {DEFAULT_BUDGET // 2**20})")
    _add_turns(completion)
    prediction.add_argument_group("ArrangementNet").add_argument(
        "--storey", help="on a dataset: the house (house_0003) or one storey (house_0003__s1)")
    _add_scan_frame(prediction)
    prediction.set_defaults(run=cmd_predict)

    ablation = sub.add_parser("ablate", help="the paper's ablations at a small scale "
                                             "(FTDF/TSDF, pad/crop, augmentation, teacher forcing)")
    ablation.add_argument("--data", required=True)
    ablation.add_argument("--out", required=True)
    ablation.add_argument("--steps", type=positive_int, default=300, help="training steps per variant (default 300)")
    _add_split(ablation, "val", "choosing between variants never looks at the test houses")
    ablation.add_argument("--force", action="store_true", help="replace an earlier ablation.json and ablation.md")
    ablation.set_defaults(run=cmd_ablate)

    extraction = sub.add_parser("extract", help="planes and room layout from a prediction or a labeled point cloud")
    extraction.add_argument("input", help="a *_prediction.npz of `predict`, "
                                          "or a point cloud (.ply with semantic_class, .xyz)")
    extraction.add_argument("--out", required=True, help="folder for planes.json, layout.ply and planes.png")
    _add_force(extraction, "planes.json, layout.ply and planes.png")
    extraction.add_argument("--no-semantics", action="store_true",
                            help="ignore the labels: all points, labeled by geometry "
                                 "(the paper's Figure 14 without completion)")
    extraction.set_defaults(run=cmd_extract)

    scoring = sub.add_parser("score", help="completeness and correctness of layouts against the truth")
    scoring.add_argument("layout", nargs="?", help="an extraction folder, its planes.json or its layout.ply")
    scoring.add_argument("--truth", help="the room: a dataset record folder or its labeled mesh (.ply)")
    scoring.add_argument("--data", help="instead: score every room of a dataset split through the whole chain")
    _add_split(scoring, "test", "held-out houses")
    scoring.add_argument("--labels", choices=["raw", "rule", "predicted", "true"], default="predicted",
                         help="where the labels come from: none (raw scan), the geometric rule, a network, "
                              "or the truth")
    _add_network(scoring, GRID_LABELERS, "for --labels predicted")
    scoring.add_argument("--out", help="folder for each room's extraction (with --data; default: a temporary one)")
    scoring.add_argument("--json", help="write the figures here")
    _add_force(scoring, "--json and the rooms' extractions in --out")
    scoring.set_defaults(run=cmd_score, parser=scoring)

    rebuild = sub.add_parser("reconstruct", help="scan, complete, extract: rooms with trajectories to structures "
                                                 "(Blender's button)")
    rebuild.add_argument("source", help=f"a scan ({' '.join(SCAN_SUFFIXES)}), a scene bundle (.npz) "
                                        "from the add-on, or a folder of generated houses")
    rebuild.add_argument("--out", required=True, help="folder for scans, predictions, planes.json per room")
    _add_force(rebuild, "reconstruction.json (a scan: summary.json), the scans and the rooms' files")
    _add_network(rebuild, GRID_LABELERS, "that labels the rooms")
    _add_turns(rebuild.add_argument_group("completion network"))
    plan = rebuild.add_argument_group("ArrangementNet's plan of the rooms' storeys (a scan's always get theirs)")
    plan.add_argument("--floor-plan", action="store_true", help="OUT/floor_plan.json, model.ply and floor_plan.png")
    plan.add_argument("--floor-plan-checkpoint", metavar="PATH", help="its weights (implies --floor-plan)")
    rebuild.add_argument("--progress-file", metavar="PATH",
                         help="keep {done, total, stage} in this JSON file, replaced atomically at each step, "
                              "for a program that watches (the Blender add-on)")
    _add_scan_frame(rebuild)
    rebuild.set_defaults(run=cmd_reconstruct)

    exporting = sub.add_parser("export-onnx", help="a network as ONNX, for the onnx backend (inference without torch)")
    exporting.add_argument("--model", choices=tuple(NETWORKS),
                           help="export this network's shipped checkpoint (default: all three)")
    exporting.add_argument("--checkpoint", help="export this checkpoint (.pt) instead")
    exporting.add_argument("--out", help="the .onnx file (default: beside the checkpoint, ml/models/<model>.onnx)")
    _add_force(exporting, "the .onnx file")
    exporting.set_defaults(run=cmd_export_onnx)
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.run(args)
    except (InputError, FileNotFoundError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
