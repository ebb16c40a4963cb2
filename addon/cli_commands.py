"""Headless commands, `blender -b house.blend -c permanent_structures export|reconstruct|floor-plan`
(registered with `bpy.utils.register_cli_command`, Blender 4.2+; docs/blender.md).

Each subcommand drives the operator an artist clicks, in background mode, where the operator waits
for its toolkit process and prints its progress; then the command prints a summary and returns
the exit status: 0 done, 1 the operator refused or failed (its message, one line), 2 bad
arguments (one line). Reconstruct Room and Floor Plan from Rooms keep their files in a temporary
folder and import them into the open file, so a headless run says where the results go:
`--out DIR` moves the files there, `--save` / `--save-as PATH` writes the .blend with them.
"""

import argparse
import json
import shutil
import sys
from pathlib import Path

import bpy

from ..dataset_tools.formats.floor_plans import PLAN_FILES
from .house_objects import room_collections
from .trajectory_objects import is_trajectory

COMMAND = "permanent_structures"
PROG = f"blender -c {COMMAND}"
STRUCTURES, FLOOR_PLAN = "pstruct_structures", "pstruct_floor_plan"  # an import's source file, on its collection
_handles = []


class UsageError(Exception):
    """Bad arguments: the one line the command prints before it exits with status 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise UsageError(f"{self.prog}: error: {message}")


def run(argv: list[str]) -> int:
    """The registered command: Blender calls it with the arguments after its id."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        return args.run(args)
    except SystemExit as done:  # --help
        return done.code or 0
    except UsageError as error:
        print(error, file=sys.stderr)
        return 2
    except RuntimeError as error:  # an operator's ERROR report, "Error: MESSAGE"
        message = str(error).strip().removeprefix("Error: ").splitlines()[0]
        print(f"{PROG} {args.command}: error: {message}", file=sys.stderr)
        return 1


def export(args) -> int:
    done = bpy.ops.pstruct.export_dataset(directory=str(args.out), voxel_sizes=args.voxel_sizes,
                                          pixel_stride=args.pixel_stride, scanner_model=args.scanner_model,
                                          sensors=set(args.sensor), overwrite=args.force)
    if done != {'FINISHED'}:
        raise RuntimeError("Export Dataset stopped")
    records = json.loads((args.out / "dataset.json").read_text())["records"]
    print(f"exported {len(records)} records of {len({(r['house_id'], r['room_id']) for r in records})} rooms "
          f"to {args.out}")
    return 0


def reconstruct(args) -> int:
    names = [args.room] if args.room else [c.name for c in room_collections(bpy.context.scene)
                                           if any(is_trajectory(o) for o in c.objects)]
    destinations = {name: args.out / bpy.path.clean_name(name) for name in names} if args.out else {}
    _refuse_existing(list(destinations.values()), args)
    if not names:
        raise RuntimeError("no room collection has a trajectory; import or generate one first")
    for number, name in enumerate(names, start=1):
        print(f"reconstructing {name} ({number} of {len(names)})", flush=True)
        imported = _imports(STRUCTURES, bpy.ops.pstruct.reconstruct, room=name, checkpoint=_text(args.checkpoint))
        folder = Path(imported[0]).parents[2]  # WORK/out/rooms/<record>/planes.json
        if args.out:
            _move(folder, destinations[name], STRUCTURES)
            folder = destinations[name]
        for room in json.loads((folder / "reconstruction.json").read_text())["rooms"]:
            print(f"{name}: {room['problem'] or 'a closed layout'}; {folder / room['planes']}")
    return _save(args)


def floor_plan(args) -> int:
    _refuse_existing([args.out / name for name in PLAN_FILES] if args.out else [], args)
    imported = _imports(FLOOR_PLAN, bpy.ops.pstruct.floor_plan_from_rooms, checkpoint=_text(args.checkpoint),
                        floor_plan_checkpoint=_text(args.floor_plan_checkpoint))
    folder = Path(imported[0]).parent  # WORK/out/floor_plan.json
    if args.out:
        _move(folder, args.out, FLOOR_PLAN)
    storeys = json.loads(((args.out or folder) / "floor_plan.json").read_text())["storeys"]
    for storey in storeys:
        print(f"{storey['name']}: floor at {storey['floor_z']} m, rooms: {storey['rooms']}")
    print(f"floor plan imported; files in {args.out or folder}")
    return _save(args)


def _imports(key: str, operator, **properties) -> list[str]:
    """Run `operator`; the source files of the collections it imported (their `key` property)."""
    before = {c.get(key) for c in bpy.data.collections}
    done = operator(**properties)
    imported = sorted({c[key] for c in bpy.data.collections if key in c} - before)
    if done != {'FINISHED'} or not imported:
        raise RuntimeError(f"{operator.get_rna_type().name} imported nothing")
    return imported


def _move(folder: Path, destination: Path, key: str) -> None:
    """Move a run's kept files from its temporary `folder` to `destination` (replacing what
    `--force` allowed), point the imports' collections at them and remove the emptied folders."""
    destination.mkdir(parents=True, exist_ok=True)
    for item in list(folder.iterdir()):
        target = destination / item.name
        if target.is_dir():
            shutil.rmtree(target)
        target.unlink(missing_ok=True)
        shutil.move(str(item), str(target))
    for collection in bpy.data.collections:
        source = Path(collection.get(key, ""))
        if folder in source.parents:
            collection[key] = str(destination / source.relative_to(folder))
    for emptied in (folder, folder.parent):  # WORK/out and the run's work folder hold nothing else
        emptied.rmdir()


def _refuse_existing(paths: list[Path], args) -> None:
    """Refuse, before any work, a run whose results would go nowhere or over earlier files."""
    if not (args.out or args.save or args.save_as):
        raise UsageError(f"{PROG} {args.command}: error: say where the results go: --out DIR (their files), "
                         "--save or --save-as PATH (the .blend with them imported)")
    if args.save and not bpy.data.filepath:
        raise UsageError(f"{PROG} {args.command}: error: --save writes the opened .blend, and none was opened; "
                         "give --save-as PATH")
    taken = [p for p in [*paths, args.save_as] if p and p.exists() and (p.is_file() or any(p.iterdir()))]
    if taken and not args.force:
        raise UsageError(f"{PROG} {args.command}: error: {taken[0]} exists; give --force to replace it "
                         "(only the files of this run), or another place")


def _text(path: Path | None) -> str:
    return str(path) if path else ""  # an operator's path property: "" for its default


def _save(args) -> int:
    if args.save or args.save_as:
        path = str(args.save_as or bpy.data.filepath)
        bpy.ops.wm.save_as_mainfile(filepath=path)
        print(f"saved {path}")
    return 0


def _path(text: str) -> Path:
    """A path of the command line: relative to the working folder (`//` to the opened .blend)."""
    return Path(bpy.path.abspath(text)).absolute()


def _results(command, what: str) -> None:
    command.add_argument("--out", type=_path, metavar="DIR", help=f"move {what} into this folder")
    command.add_argument("--save", action="store_true", help="save the opened .blend with the results imported")
    command.add_argument("--save-as", type=_path, metavar="PATH", help="save the .blend with the results here")
    command.add_argument("--force", action="store_true", help="replace the files of an earlier run in --out, "
                                                              "or the --save-as file")
    command.add_argument("--checkpoint", type=_path, help="the network that labels the rooms "
                                                          "(default: the shipped completion network)")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog=PROG, description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    options = bpy.ops.pstruct.export_dataset.get_rna_type().properties
    dataset = sub.add_parser("export", help="Export Dataset: a record per room and trajectory of the open file")
    dataset.add_argument("--out", type=_path, metavar="DIR", required=True,
                         help="the dataset folder (an export resumes there)")
    dataset.add_argument("--voxel-sizes", type=float, nargs=3, metavar="M",
                         default=tuple(options["voxel_sizes"].default_array),
                         help="coarse to fine, each half the previous (default %(default)s)")
    dataset.add_argument("--pixel-stride", type=int, default=options["pixel_stride"].default,
                         help="trace every n-th pixel each way (default %(default)s)")
    dataset.add_argument("--scanner-model", action="store_true", help="depth noise, dropout and pose drift")
    dataset.add_argument("--sensor", nargs="+", metavar="PROFILE", choices=[item.identifier for item in
                                                                           options["sensors"].enum_items],
                         default=sorted(options["sensors"].default_flag),
                         help="sensor profiles each record draws one of: %(choices)s (default %(default)s)")
    dataset.add_argument("--force", action="store_true", help="replace a finished dataset in --out")
    dataset.set_defaults(run=export)
    rooms = sub.add_parser("reconstruct", help="Reconstruct Room: scan, complete and extract a room's structures")
    rooms.add_argument("--room", help="the room collection (default: every room with a trajectory)")
    _results(rooms, "each room's files (DIR/<room>/: planes.json, layout.ply, the prediction)")
    rooms.set_defaults(run=reconstruct)
    plan = sub.add_parser("floor-plan", help="Floor Plan from Rooms: ArrangementNet's plan of every storey")
    _results(plan, "floor_plan.json, model.ply and floor_plan.png")
    plan.add_argument("--floor-plan-checkpoint", type=_path, metavar="PATH",
                      help="ArrangementNet's weights (default: the shipped model)")
    plan.set_defaults(run=floor_plan)
    return parser


def register_command() -> None:
    _handles.append(bpy.utils.register_cli_command(COMMAND, run))


def unregister_command() -> None:
    while _handles:
        bpy.utils.unregister_cli_command(_handles.pop())
