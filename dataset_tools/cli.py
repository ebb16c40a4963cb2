"""Command line of the toolkit: generate, inspect, stats (`python -m dataset_tools --help`)."""

import argparse
import json
import shutil
import sys
from multiprocessing import get_context
from pathlib import Path

from tqdm import tqdm

from .camera import Intrinsics
from .house_generator import house_seed


def _generate_one(job):
    index, seed, out, options = job
    from .house_files import write_house
    from .house_generator import generate_house

    house = generate_house(seed, options["trajectories"], options["poses"], options["coverage"], Intrinsics())
    write_house(house, Path(out) / f"house_{index:04d}", pictures=options["pictures"])
    return len(house.rooms)


def cmd_generate(args) -> int:
    out = Path(args.out)
    if out.exists() and any(out.iterdir()):
        if not args.force:
            print(f"error: {out} exists and is not empty; choose another --out or pass --force to replace it",
                  file=sys.stderr)
            return 2
        shutil.rmtree(out)
    out.mkdir(parents=True, exist_ok=True)
    options = {"trajectories": args.trajectories, "poses": args.poses, "coverage": args.coverage, "pictures": not args.no_pictures}
    jobs = [(i, house_seed(args.seed, i), str(out), options) for i in range(args.houses)]
    rooms = 0
    if args.jobs > 1:
        with get_context("fork").Pool(args.jobs) as pool:
            for count in tqdm(pool.imap(_generate_one, jobs), total=len(jobs), desc="houses", unit="house"):
                rooms += count
    else:
        for job in tqdm(jobs, desc="houses", unit="house"):
            rooms += _generate_one(job)
    print(f"wrote {args.houses} houses ({rooms} rooms) to {out}")
    return 0


def cmd_stats(args) -> int:
    from .stats import feature_stats, format_stats

    stats = feature_stats(args.folder)
    print(format_stats(stats))
    if args.json:
        Path(args.json).write_text(json.dumps(stats, indent=1) + "\n")
    return 0


def cmd_inspect(args) -> int:
    from .inspect import describe

    print(describe(Path(args.path)))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m dataset_tools", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    generate = sub.add_parser("generate", help="write procedural labeled houses with trajectories")
    generate.add_argument("--houses", type=int, required=True, help="how many houses")
    generate.add_argument("--seed", type=int, default=0, help="seed of the set (default 0); same seed, same houses")
    generate.add_argument("--out", required=True, help="output folder (must be new or empty)")
    generate.add_argument("--trajectories", type=int, default=1, help="trajectories per room (default 1)")
    generate.add_argument("--poses", type=int, default=300, help="poses per trajectory (default 300)")
    generate.add_argument("--coverage", type=float, default=1.0, help="fraction of the loop walked, in (0, 1] (default 1)")
    generate.add_argument("--jobs", type=int, default=1, help="processes to use (default 1)")
    generate.add_argument("--no-pictures", action="store_true", help="skip the top-down PNG per storey")
    generate.add_argument("--force", action="store_true", help="replace a non-empty --out folder")
    generate.set_defaults(run=cmd_generate)
    stats = sub.add_parser("stats", help="how often each feature appears in generated houses")
    stats.add_argument("folder", help="folder written by generate")
    stats.add_argument("--json", help="also write the figures to this JSON file")
    stats.set_defaults(run=cmd_stats)
    inspect = sub.add_parser("inspect", help="summarise any file or folder the toolkit writes")
    inspect.add_argument("path")
    inspect.set_defaults(run=cmd_inspect)
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    if getattr(args, "houses", 1) < 1 or getattr(args, "poses", 1) < 1 or not 0 < getattr(args, "coverage", 1) <= 1:
        print("error: --houses and --poses must be at least 1 and --coverage in (0, 1]", file=sys.stderr)
        return 2
    from .house_files import HouseFileError
    from .ply import PlyError
    from .trajectory_io import TrajectoryError

    try:
        return args.run(args)
    except (FileNotFoundError, HouseFileError, PlyError, TrajectoryError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
