"""The command lines refuse bad options and never overwrite results: a numeric option out of its
range exits 2 naming the option (argparse, before any work); a command that writes results
refuses an earlier run's files unless --force, and then replaces exactly those; the expensive
commands check their checkpoint and their output paths before they read anything."""

import argparse

import numpy as np
import pytest
import torch

from dataset_tools import options
from dataset_tools.classes import CEILING, FLOOR, WALL
from dataset_tools.cli import build_parser as dataset_tools_parser
from dataset_tools.cli import main as dataset_tools_main
from dataset_tools.files import save_figure
from dataset_tools.formats.ply import write_point_cloud
from dataset_tools.houses.files import write_house
from dataset_tools.houses.generator import generate_house
from dataset_tools.scanning.building_scan import building_scan
from ml.cli import build_parser as ml_parser
from ml.cli import main as ml_main

MAINS = {"dataset_tools": dataset_tools_main, "ml": ml_main}
PARSERS = {"dataset_tools": dataset_tools_parser, "ml": ml_parser}
REQUIRED = {  # the least each command needs besides the option under test
    "dataset_tools": {"generate": ["--out", "o", "--houses", "1"], "export": ["src", "--out", "o"],
                      "build": ["--out", "o", "--houses", "1"]},
    "ml": {"train": ["--data", "d", "--out", "o"], "predict": ["in.xyz", "--out", "o"],
           "ablate": ["--data", "d", "--out", "o"], "evaluate": ["--data", "d"],
           "reconstruct": ["scan.ply", "--out", "o"]},
}
WEIGHTS = "1 1 1 1 1 1 1 1"  # eight of --class-weights' nine
BAD = [  # (command line, command, option, a value out of range)
    *[("dataset_tools", command, option, value) for command in ("generate", "build") for option, value in (
        ("--houses", "0"), ("--houses", "two"), ("--seed", "-1"), ("--poses", "0"), ("--coverage", "0"),
        ("--coverage", "1.5"), ("--jobs", "0"))],
    ("dataset_tools", "generate", "--trajectories", "-1"),
    ("dataset_tools", "build", "--trajectories", "0"),  # build exports the houses: they need trajectories
    *[("dataset_tools", command, option, value) for command in ("export", "build") for option, value in (
        ("--d-max", "0"), ("--pixel-stride", "0"), ("--voxel-sizes", "0.2 0 0"), ("--voxel-sizes", "-0.1"),
        ("--voxel-sizes", "0.2 0.1 0.04"), ("--voxel-sizes", "0.1 0.2"), ("--memory-budget", "0"),
        ("--memory-budget", "-5"), ("--max-range", "0"), ("--max-range", "nan"), ("--jobs", "0"))],
    *[("ml", "train", option, value) for option, value in (
        ("--steps", "0"), ("--batch-size", "0"), ("--learning-rate", "0"), ("--learning-rate", "-1e-3"),
        ("--learning-rate", "inf"), ("--val-every", "0"), ("--seed", "-1"), ("--yaw-fraction", "-0.1"),
        ("--yaw-fraction", "1.5"), ("--class-weights", f"{WEIGHTS} -1"), ("--tdf-weight", "-1"),
        ("--scan-channels", "0"), ("--scan-blocks", "0"), ("--group-channels", "0"), ("--prediction-channels", "0"),
        ("--blocks-per-group", "0"), ("--dilated-blocks", "-1"))],
    ("ml", "predict", "--memory-budget", "0"),
    ("ml", "predict", "--turns", "3"),
    ("ml", "evaluate", "--turns", "0"),
    ("ml", "reconstruct", "--turns", "2.5"),
    ("ml", "ablate", "--steps", "0"),
]
EARLIER = b"an earlier run's result"
FORCE_HINT = "exists; pass --force to replace it, or choose another"


@pytest.mark.parametrize("cli, command, option, value", BAD, ids=[f"{c} {o} {v}" for _, c, o, v in BAD])
def test_an_option_out_of_range_exits_2_naming_it(cli, command, option, value, capsys):
    with pytest.raises(SystemExit) as exited:
        MAINS[cli]([command, *REQUIRED[cli][command], option, *value.split()])
    assert exited.value.code == 2
    err = capsys.readouterr().err
    assert f"argument {option}: " in err and err.startswith("usage: ")


def _numeric_options(parser, command=""):
    """(command, option) of every option of the parser and its subcommands that takes a number."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _numeric_options(sub, name)
        elif action.type is not None and action.option_strings:
            yield command, action.option_strings[-1], action


@pytest.mark.parametrize("cli", PARSERS)
def test_every_numeric_option_has_a_range_and_a_test_above(cli):
    ranged = {getattr(options, name) for name in ("positive_int", "non_negative_int", "positive_float",
                                                   "non_negative_float", "fraction", "share")}
    tested = {(command, option) for c, command, option, _ in BAD if c == cli}
    for command, option, action in _numeric_options(PARSERS[cli]()):
        assert action.type in ranged or action.choices, f"{command} {option} takes any {action.type.__name__}"
        assert (command, option) in tested, f"BAD has no value of {command} {option}"


def test_save_figure_writes_whole_pictures_only(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axis = plt.subplots()
    axis.plot([0, 1], [1, 0])
    save_figure(figure, tmp_path / "line.png", dpi=50)
    assert (tmp_path / "line.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and not plt.get_fignums()
    figure, _ = plt.subplots()
    with pytest.raises(TypeError):
        save_figure(figure, tmp_path / "broken.png", no_such_option=1)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["line.png"] and not plt.get_fignums()


@pytest.fixture(scope="module")
def cloud(tmp_path_factory):
    """A scan of one 5 x 4 m room: `predict` runs on it in seconds."""
    path = tmp_path_factory.mktemp("cloud") / "room.xyz"
    np.savetxt(path, building_scan(0, storeys=1, size=(5.0, 4.0), points=30_000)[0], fmt="%.4f")
    return path


@pytest.fixture(scope="module")
def box_room(tmp_path_factory):
    """The labeled 5 cm voxel centres of a 3 x 4 x 2.5 m room's floor, ceiling and walls (PLY)."""
    shape = (60, 80, 50)
    index = np.argwhere(np.ones(shape, bool))
    shell = ((index == 0) | (index == np.array(shape) - 1)).any(axis=1)
    index = index[shell]
    classes = np.where(index[:, 2] == 0, FLOOR, np.where(index[:, 2] == shape[2] - 1, CEILING, WALL))
    path = tmp_path_factory.mktemp("room") / "room.ply"
    write_point_cloud(path, (index + 0.5) * 0.05, classes)
    return path


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    """One small house of two rooms, coarse voxels: its houses/ and records."""
    out = tmp_path_factory.mktemp("dataset") / "dataset"
    assert dataset_tools_main(["build", "--houses", "1", "--poses", "5", "--out", str(out), "--no-pictures",
                               "--voxel-sizes", "0.4", "0.2", "0.1", "--pixel-stride", "4"]) == 0
    return out


def earlier_run(out, *names) -> dict:
    """Files of an earlier run in `out` (their names hold EARLIER), beside a file of the user's."""
    out.mkdir(parents=True, exist_ok=True)
    (out / "notes.txt").write_text("the user's own")
    for name in names:
        (out / name).parent.mkdir(parents=True, exist_ok=True)
        (out / name).write_bytes(EARLIER)
    return {name: out / name for name in names}


def refused_then_forced(argv, out, earlier: dict, capsys) -> None:
    """The command refuses the earlier files, leaving them byte for byte; with --force it
    replaces every one of them and deletes nothing else (the user's notes.txt beside them)."""
    assert ml_main(argv) == 2
    err = capsys.readouterr().err
    assert f"error: {next(iter(earlier.values()))} {FORCE_HINT}" in err, err
    assert all(path.read_bytes() == EARLIER for path in earlier.values())
    assert ml_main([*argv, "--force"]) == 0
    assert all(path.read_bytes() != EARLIER for path in earlier.values())
    assert (out / "notes.txt").read_text() == "the user's own"


def test_predict_refuses_an_earlier_prediction(cloud, tmp_path, capsys):
    out = tmp_path / "out"
    room = "s0/s0_r0/s0_r0_prediction"
    earlier = earlier_run(out, "room_points.ply", f"{room}.npz", f"{room}.png")
    refused_then_forced(["predict", str(cloud), "--turns", "1", "--out", str(out)], out, earlier, capsys)
    with np.load(out / f"{room}.npz", allow_pickle=False) as arrays:
        assert "class_2" in arrays.files
    assert sorted(p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file()) == [
        "notes.txt", "room_points.ply", *(f"{room}.{s}" for s in ("npz", "ply", "png"))]


def test_predict_of_a_floor_plan_refuses_an_earlier_plan_before_reading(tmp_path, capsys):
    earlier = earlier_run(tmp_path / "out", "model.ply")
    assert ml_main(["predict", str(tmp_path / "nowhere.ply"), "--model", "arrangement", "--out",
                    str(tmp_path / "out")]) == 2
    assert f"error: {earlier['model.ply']} {FORCE_HINT} --out" in capsys.readouterr().err
    assert earlier["model.ply"].read_bytes() == EARLIER


def test_extract_refuses_an_earlier_extraction(box_room, tmp_path, capsys):
    out = tmp_path / "x"
    earlier = earlier_run(out, "planes.json", "layout.ply", "planes.png")
    refused_then_forced(["extract", str(box_room), "--out", str(out)], out, earlier, capsys)
    assert b'"format": "permanent-structures/planes"' in (out / "planes.json").read_bytes()


def test_score_refuses_an_earlier_json_before_scoring(tmp_path, capsys):
    earlier = earlier_run(tmp_path, "score.json")
    assert ml_main(["score", str(tmp_path / "x"), "--truth", str(tmp_path / "truth.ply"), "--json",
                    str(earlier["score.json"])]) == 2
    assert f"error: {earlier['score.json']} {FORCE_HINT} --json" in capsys.readouterr().err
    assert earlier["score.json"].read_bytes() == EARLIER


def test_score_of_a_split_refuses_earlier_extractions_and_json(dataset, tmp_path, capsys):
    out = tmp_path / "rooms"
    room = "house_0000__s0_r0__t0"
    earlier = earlier_run(out, f"{room}/planes.json")
    argv = ["score", "--data", str(dataset), "--split", "all", "--labels", "true"]
    refused_then_forced([*argv, "--out", str(out)], out, earlier, capsys)
    json_path = earlier_run(tmp_path, "score.json")["score.json"]
    refused_then_forced([*argv, "--json", str(json_path)], tmp_path, {"score.json": json_path}, capsys)
    assert b'"completeness"' in json_path.read_bytes()


def test_evaluate_refuses_earlier_results_json_and_pictures(dataset, tmp_path, capsys):
    out = tmp_path / "evaluation"
    earlier = earlier_run(out, "results.md", "confusion.png", "house_0000__s0_r1__t0.png")
    argv = ["evaluate", "--data", str(dataset), "--split", "all", "--turns", "1", "--out", str(out)]
    refused_then_forced(argv, out, earlier, capsys)
    json_path = earlier_run(tmp_path, "table.json")["table.json"]
    refused_then_forced([*argv, "--json", str(json_path)], tmp_path, {"table.json": json_path}, capsys)


@pytest.mark.slow
def test_reconstruct_refuses_an_earlier_reconstruction(dataset, tmp_path, capsys):
    out = tmp_path / "reconstruction"
    earlier = earlier_run(out, "reconstruction.json")
    refused_then_forced(["reconstruct", str(dataset / "houses"), "--out", str(out)], out, earlier, capsys)
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt", "reconstruction.json", "rooms", "scans"]


@pytest.mark.parametrize("leftover", ["scans", "rooms"])
def test_reconstruct_refuses_an_interrupted_reconstruction_before_scanning(leftover, tmp_path, capsys):
    (tmp_path / "out" / leftover / "house_0000__s0_r0__t0").mkdir(parents=True)
    assert ml_main(["reconstruct", str(tmp_path / "nowhere"), "--out", str(tmp_path / "out")]) == 2
    assert f"error: {tmp_path / 'out' / leftover} {FORCE_HINT} --out" in capsys.readouterr().err


@pytest.fixture
def a_file(tmp_path):
    path = tmp_path / "a_file"
    path.write_bytes(EARLIER)
    return path


@pytest.mark.parametrize("argv, message", [
    (["predict", "nowhere.xyz", "--out", "FILE"], "FILE is a file, not a folder; choose another --out"),
    (["predict", "nowhere.xyz", "--out", "FILE/sub"], "FILE/sub cannot be made: FILE is a file"),
    (["predict", "nowhere", "--model", "arrangement", "--out", "FILE"], "FILE is a file, not a folder"),
    (["extract", "nowhere.npz", "--out", "FILE"], "FILE is a file, not a folder; choose another --out"),
    (["evaluate", "--data", "nowhere", "--out", "FILE"], "FILE is a file, not a folder; choose another --out"),
    (["evaluate", "--data", "nowhere", "--json", "FILE/results.json"], "FILE is a file; choose another --json"),
    (["evaluate", "--data", "nowhere", "--model", "arrangement", "--out", "FILE"], "FILE is a file, not a folder"),
    (["score", "--data", "nowhere", "--labels", "true", "--out", "FILE"], "FILE is a file, not a folder"),
    (["score", "--data", "nowhere", "--labels", "true", "--json", "TMP"], "TMP is a folder, not a file; "
                                                                            "choose another --json"),
    (["reconstruct", "nowhere", "--out", "FILE"], "FILE is a file, not a folder; choose another --out"),
])
def test_an_output_path_that_cannot_be_written_fails_before_the_input_is_read(argv, message, a_file, capsys):
    """`nowhere` does not exist: had the command read it first, it would say so instead."""
    paths = {"FILE": str(a_file), "TMP": str(a_file.parent)}
    for name, path in paths.items():
        argv, message = [word.replace(name, path) for word in argv], message.replace(name, path)
    before = sorted(a_file.parent.rglob("*"))
    assert ml_main(argv) == 2
    assert message in capsys.readouterr().err
    assert sorted(a_file.parent.rglob("*")) == before and a_file.read_bytes() == EARLIER


@pytest.fixture
def broken_checkpoint(tmp_path):
    """A checkpoint file of ours on its face (a torch archive with weights) that no network loads."""
    path = tmp_path / "broken.pt"
    torch.save({"model": {}, "kind": "completion"}, path)
    return path


@pytest.mark.parametrize("argv", [
    ["reconstruct", "HOUSES", "--out", "OUT"],
    ["predict", "nowhere.xyz", "--out", "OUT"],
    ["evaluate", "--data", "nowhere", "--out", "OUT"],
    ["score", "--data", "nowhere", "--out", "OUT"],
])
def test_weights_that_do_not_load_fail_before_any_scan_or_read(argv, broken_checkpoint, tmp_path, capsys):
    write_house(generate_house(7, poses=8), tmp_path / "houses" / "house_0000", pictures=False)
    paths = {"HOUSES": str(tmp_path / "houses"), "OUT": str(tmp_path / "out")}
    argv = [paths.get(word, word) for word in argv]
    assert ml_main([*argv, "--checkpoint", str(broken_checkpoint)]) == 2
    assert f"{broken_checkpoint}: its 'config' is not a config of the completion network" in capsys.readouterr().err
    assert not (tmp_path / "out").exists(), "no scan, no record, no folder"
