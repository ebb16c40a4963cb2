"""Command line of the toolkit: generate, inspect, stats (`python -m dataset_tools --help`)."""

import argparse
import shutil
import sys
from multiprocessing import get_context
from pathlib import Path

from tqdm import tqdm

from .errors import InputError
from .files import check_output, refuse_overwrite, write_json
from .houses.files import house_problem, remove_house
from .houses.furniture import CLUTTER
from .houses.generator import house_seed
from .options import HalvingSizes, fraction, non_negative_int, positive_float, positive_int
from .scanning.camera import Intrinsics
from .scanning.sensors import SENSORS

CLUTTER_HELP = ("the furniture: boxes (default, the shipped models' houses) or varied (also desks, office chairs, "
                "round tables, books, lamps, plants, curtains, radiators, whiteboards, pictures; docs/houses.md)")


def _generate_one(job):
    index, seed, out, options = job
    from .houses.files import write_house
    from .houses.generator import generate_house

    house = generate_house(seed, options["trajectories"], options["poses"], options["coverage"],
                           Intrinsics(**options["intrinsics"]), options["clutter"])
    write_house(house, Path(out) / f"house_{index:04d}", pictures=options["pictures"])
    return len(house.rooms)


def cmd_generate(args) -> int:
    out = check_output(args.out)
    if out.exists() and any(out.iterdir()):
        if not args.force:
            raise InputError(f"{out} exists and is not empty; choose another --out, or pass --force to replace "
                             "the houses generate wrote there (nothing else is deleted)")
        for folder in sorted(out.glob("house_[0-9]*")):
            remove_house(folder)
    rooms = _generate(out, args.seed, range(args.houses), _generator_options(args), not args.no_pictures, args.jobs)
    print(f"wrote {args.houses} houses ({rooms} rooms) to {out}")
    return 0


def _generator_options(args) -> dict:
    """The options of `generate_house` a house folder records, beside its seed."""
    return {"trajectories": args.trajectories, "poses": args.poses, "coverage": args.coverage,
            "intrinsics": Intrinsics().to_dict(), "clutter": args.clutter}


def _generate(out: Path, seed: int, indices, options: dict, pictures: bool, jobs: int) -> int:
    """Write houses `indices` of the set `seed` into `out`; returns how many rooms they have."""
    out.mkdir(parents=True, exist_ok=True)
    work = [(i, house_seed(seed, i), str(out), {**options, "pictures": pictures}) for i in indices]
    rooms = 0
    if jobs > 1:
        with get_context("fork").Pool(jobs) as pool:
            for count in tqdm(pool.imap(_generate_one, work), total=len(work), desc="houses", unit="house"):
                rooms += count
    else:
        for job in tqdm(work, desc="houses", unit="house"):
            rooms += _generate_one(job)
    return rooms


def _export_settings(args):
    from .dataset.records import ExportSettings
    from .scanning.scanner import ScannerModel

    return ExportSettings(voxel_sizes=tuple(args.voxel_sizes), d_max=args.d_max, max_range=args.max_range,
                          scanner=ScannerModel.realistic() if args.scanner_model else ScannerModel(),
                          memory_budget=args.memory_budget * 2**20, pixel_stride=args.pixel_stride,
                          sensors=tuple(args.sensor))


def _run_export(source, out, args) -> int:
    from .dataset.export import export

    with tqdm(desc="records", unit="record") as bar:  # closed (its line ended) before an error is printed
        records, warnings = export(source, out, _export_settings(args), jobs=args.jobs, force=args.force,
                                   progress=lambda entry: bar.update(1), splits_from=args.splits_from,
                                   progress_file=args.progress_file)
    for warning in warnings:
        print(f"warning: {warning}", file=sys.stderr)
    print(f"wrote {len(records)} records to {out} (dataset.json: classes, levels, splits by house)")
    return 0


def cmd_export(args) -> int:
    source = Path(args.source)
    if source.suffix == ".blend":
        return _export_blend(source, Path(args.out), args)
    return _run_export(source, Path(args.out), args)


def _export_blend(blend: Path, out: Path, args) -> int:
    """Gather the .blend with the add-on's own code (in a Python with bpy), then export the bundle."""
    import importlib.util
    import subprocess
    import tempfile

    if not blend.exists():
        print(f"error: {blend}: no such file", file=sys.stderr)
        return 2
    if importlib.util.find_spec("bpy") is None:
        print("error: exporting a .blend needs the bpy module in this Python (make install puts it in .venv)",
              file=sys.stderr)
        return 2
    bridge = Path(__file__).resolve().parent.parent / "addon" / "blend_to_bundle.py"
    bundle = Path(tempfile.mkdtemp(prefix="pstruct-blend-")) / "scene.npz"
    try:  # the bundle is the export's input only: gone after the export, whatever its end
        result = subprocess.run([sys.executable, str(bridge), str(blend.resolve()), str(bundle)],
                                capture_output=True, text=True)
        sys.stderr.write("".join(line + "\n" for line in result.stderr.splitlines()
                                 if line.startswith(("warning:", "error:"))))
        if result.returncode != 0:
            return 2
        return _run_export(bundle, out, args)
    finally:
        shutil.rmtree(bundle.parent, ignore_errors=True)


def cmd_build(args) -> int:
    """Generate the houses into OUT/houses (reusing those already there when they are the houses
    asked for), then export them; `--force` replaces what build wrote, nothing else."""
    out = Path(args.out)
    houses = out / "houses"
    if (out / "dataset.json").exists() and not args.force:
        raise InputError(f"{out} already holds a dataset; choose another --out or pass --force")
    if args.splits_from is not None:
        from .dataset.records import read_splits

        read_splits(args.splits_from)  # a wrong folder fails now, not after the houses are generated
    options = _generator_options(args)
    wanted = {f"house_{i:04d}": house_seed(args.seed, i) for i in range(args.houses)}
    stale = {folder: "it is not one of the houses asked for (--houses)"
             for folder in sorted(houses.glob("house_[0-9]*")) if folder.name not in wanted}
    stale.update({houses / name: problem for name, seed in wanted.items() if (houses / name / "house.json").exists()
                  and (problem := house_problem(houses / name, seed, options)) is not None})
    if stale and not args.force:
        folder, problem = next(iter(stale.items()))
        raise InputError(f"{folder}: {problem}; pass --force to generate the houses again, or choose another --out")
    for folder in stale:
        remove_house(folder)
    missing = [i for i, name in enumerate(wanted) if not (houses / name / "house.json").exists()]
    for i in missing:
        remove_house(houses / f"house_{i:04d}")  # an interrupted one: what it wrote goes first
    if missing:
        _generate(houses, args.seed, missing, options, not args.no_pictures, args.jobs)
    return _run_export(houses, out, args)


def _add_export_options(parser) -> None:
    parser.add_argument("--voxel-sizes", type=positive_float, nargs="+", action=HalvingSizes,
                        default=[0.2, 0.1, 0.05],
                        help="metres per level, coarse to fine, each half the previous (default 0.2 0.1 0.05)")
    parser.add_argument("--d-max", type=positive_int, default=3,
                        help="truncation of FTDF and TDF in voxels (default 3)")
    parser.add_argument("--max-range", type=positive_float, default=8.0, help="scanner range in metres (default 8)")
    parser.add_argument("--pixel-stride", type=positive_int, default=2,
                        help="trace every n-th pixel each way (default 2; 1 = all)")
    parser.add_argument("--scanner-model", action="store_true",
                        help="add depth noise, dropout at grazing angles and on glass, and pose drift")
    parser.add_argument("--sensor", nargs="+", choices=list(SENSORS), default=["camera"], metavar="PROFILE",
                        help="sensor profiles each record draws one of, with its point spacing (0.5-5 cm) and height "
                             "crop: " + "; ".join(f"{kind}: {what}" for kind, what in SENSORS.items())
                             + " (default camera)")
    parser.add_argument("--memory-budget", type=positive_float, default=2048,
                        help="MB of grids allowed per record (default 2048)")
    parser.add_argument("--jobs", type=positive_int, default=1,
                        help="processes (default 1; each record also uses 2 threads)")
    parser.add_argument("--force", action="store_true", help="replace an existing dataset in --out")
    parser.add_argument("--progress-file", metavar="PATH",
                        help="keep {done, total, stage} of the export in this JSON file, replaced atomically at each "
                             "record, for a program that watches (the Blender add-on)")
    parser.add_argument("--splits-from", metavar="DATASET",
                        help="houses of this earlier dataset folder keep their split there; the other houses are split "
                             "among themselves (grow a dataset without moving a trained-on house into test)")


def cmd_stats(args) -> int:
    from .houses.stats import feature_stats, format_stats

    if args.json:
        refuse_overwrite([args.json], args.force, "--json")
    stats = feature_stats(args.folder)
    print(format_stats(stats))
    if args.json:
        write_json(args.json, stats)
    return 0


def cmd_inspect(args) -> int:
    from .inspect import describe

    print(describe(Path(args.path), slices=Path(args.slices) if args.slices else None, force=args.force))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m dataset_tools", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    generate = sub.add_parser("generate", help="write procedural labeled houses with trajectories")
    generate.add_argument("--houses", type=positive_int, required=True, help="how many houses")
    generate.add_argument("--seed", type=non_negative_int, default=0,
                          help="seed of the set (default 0); same seed, same houses")
    generate.add_argument("--out", required=True, help="output folder (must be new or empty)")
    generate.add_argument("--trajectories", type=non_negative_int, default=1,
                          help="trajectories per room (default 1; 0: houses alone)")
    generate.add_argument("--poses", type=positive_int, default=300, help="poses per trajectory (default 300)")
    generate.add_argument("--coverage", type=fraction, default=1.0,
                          help="fraction of the loop walked, in (0, 1] (default 1)")
    generate.add_argument("--clutter", choices=CLUTTER, default="boxes", help=CLUTTER_HELP)
    generate.add_argument("--jobs", type=positive_int, default=1, help="processes to use (default 1)")
    generate.add_argument("--no-pictures", action="store_true", help="skip the top-down PNG per storey")
    generate.add_argument("--force", action="store_true", help="replace a non-empty --out folder")
    generate.set_defaults(run=cmd_generate)
    stats = sub.add_parser("stats", help="how often each feature appears in generated houses")
    stats.add_argument("folder", help="folder written by generate")
    stats.add_argument("--json", help="also write the figures to this JSON file")
    stats.add_argument("--force", action="store_true", help="replace an existing --json file")
    stats.set_defaults(run=cmd_stats)
    export = sub.add_parser("export", help="write training records (scan inputs, labeled targets) from houses "
                                           "or a Blender bundle")
    export.add_argument("source", help="folder of generated houses, one house folder, a .blend with room collections "
                                       "and trajectories, or a scene bundle (.npz) from the add-on")
    export.add_argument("--out", required=True, help="dataset folder (an interrupted export here is resumed)")
    _add_export_options(export)
    export.set_defaults(run=cmd_export)
    build = sub.add_parser("build", help="generate houses and export them in one go")
    build.add_argument("--houses", type=positive_int, required=True)
    build.add_argument("--seed", type=non_negative_int, default=0)
    build.add_argument("--out", required=True, help="dataset folder; the houses go to OUT/houses")
    build.add_argument("--trajectories", type=positive_int, default=1)
    build.add_argument("--poses", type=positive_int, default=300)
    build.add_argument("--coverage", type=fraction, default=1.0)
    build.add_argument("--clutter", choices=CLUTTER, default="boxes", help=CLUTTER_HELP)
    build.add_argument("--no-pictures", action="store_true")
    _add_export_options(build)
    build.set_defaults(run=cmd_build)
    inspect = sub.add_parser("inspect", help="summarise any file or folder the toolkit writes")
    inspect.add_argument("path")
    inspect.add_argument("--slices", help="for a record: write PNG slices of its grids into this folder")
    inspect.add_argument("--force", action="store_true", help="replace the record's earlier slices in --slices")
    inspect.set_defaults(run=cmd_inspect)
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.run(args)
    except (InputError, FileNotFoundError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
