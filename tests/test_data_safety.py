"""Nothing lost, nothing silently wrong: `--force` deletes only what the tools wrote, a finished
build rebuilt with `--force` ends complete, and a resume reuses only what it checked (a record of
the same options and scene, whole; a house of the asked seed and options; a training run of the
same options), saying why it refuses anything else."""

import json
import shutil

import numpy as np
import pytest

from dataset_tools.cli import main as toolkit
from ml.cli import main as networks

FAST = ["--voxel-sizes", "0.4", "0.2", "0.1", "--pixel-stride", "4"]
BUILD = ["build", "--houses", "2", "--seed", "3", "--poses", "10", "--no-pictures", *FAST]


def files(folder, *aliases):
    """Every file below `folder` (name -> bytes); the paths of `folder` and `aliases` (copies of it),
    which records keep as their provenance, read as OUT."""
    def plain(data):
        for path in (folder, *aliases):
            data = data.replace(str(path).encode(), b"OUT")
        return data

    return {p.relative_to(folder).as_posix(): plain(p.read_bytes()) for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """A finished build, and its files."""
    out = tmp_path_factory.mktemp("safety") / "data"
    assert toolkit([*BUILD, "--out", str(out)]) == 0
    return out, files(out)


@pytest.fixture
def build(built, tmp_path):
    """A copy of the finished build to change."""
    out = tmp_path / "data"
    shutil.copytree(built[0], out)
    return out


@pytest.mark.slow
def test_force_keeps_what_the_tools_did_not_write_and_a_forced_build_ends_complete(built, build, capsys):
    (build / "notes.txt").write_text("mine")
    (build / "houses" / "house_0000" / "photo.jpg").write_bytes(b"mine")
    assert toolkit([*BUILD, "--out", str(build)]) == 2  # finished: not without --force
    assert "already holds a dataset" in capsys.readouterr().err
    assert toolkit([*BUILD, "--out", str(build), "--force"]) == 0
    after = files(build, built[0])
    assert after.pop("notes.txt") == b"mine" and after.pop("houses/house_0000/photo.jpg") == b"mine"
    assert after == built[1]
    assert toolkit(["export", str(build / "houses"), "--out", str(build), "--force", *FAST]) == 0
    assert (build / "notes.txt").read_text() == "mine" and (build / "houses" / "house_0000" / "house.json").exists()
    assert toolkit(["generate", "--houses", "1", "--seed", "3", "--poses", "10", "--no-pictures", "--force",
                    "--out", str(build / "houses")]) == 0
    assert (build / "houses" / "house_0000" / "photo.jpg").read_bytes() == b"mine"
    assert not (build / "houses" / "house_0001").exists()  # generate's own house, replaced by the one asked for


def test_a_resume_refuses_records_of_other_options_or_another_scene_and_says_which(build, capsys):
    (build / "dataset.json").unlink()  # as if interrupted before the end
    assert toolkit([*BUILD, "--out", str(build), "--d-max", "2"]) == 2
    assert "it was exported with d_max 3, not 2; pass --force" in capsys.readouterr().err
    records = sorted((build / "records").iterdir())
    trajectory = build / "houses" / "house_0000" / "trajectories" / "s0_r0_t0.txt"
    lines = trajectory.read_text().splitlines()
    numbers = lines[-1].split()
    numbers[1] = f"{float(numbers[1]) + 0.01:.6f}"  # the last pose moves by a centimetre
    trajectory.write_text("\n".join([*lines[:-1], " ".join(numbers)]) + "\n")
    assert toolkit(["export", str(build / "houses"), "--out", str(build), *FAST]) == 2
    assert "made from another scene than" in capsys.readouterr().err
    assert sorted((build / "records").iterdir()) == records  # refused, nothing deleted


def test_a_resume_redoes_a_record_without_its_last_file_and_refuses_a_truncated_one(built, build, capsys):
    (build / "dataset.json").unlink()
    first, second = sorted((build / "records").iterdir())[:2]
    (first / "record.json").unlink()  # its writing never finished
    grids = second / "grids.npz"
    grids.write_bytes(grids.read_bytes()[:-100])
    assert toolkit([*BUILD, "--out", str(build)]) == 2
    assert f"{second}: its grids.npz is missing or truncated" in capsys.readouterr().err
    shutil.rmtree(second)
    assert toolkit([*BUILD, "--out", str(build)]) == 0
    assert files(build, built[0]) == built[1]


def test_a_build_reuses_only_the_houses_asked_for(build, capsys):
    (build / "dataset.json").unlink()
    assert toolkit([*BUILD[:4], "4", *BUILD[5:], "--out", str(build)]) == 2  # --seed 4
    message = capsys.readouterr().err
    assert "house_0000: it holds the house of seed" in message
    assert "pass --force to generate the houses again" in message
    assert toolkit([*BUILD, "--poses", "12", "--out", str(build)]) == 2
    assert "it was generated with poses 10, not 12" in capsys.readouterr().err
    assert toolkit([*BUILD[:2], "1", *BUILD[3:], "--out", str(build)]) == 2  # one house asked, two there
    assert "house_0001: it is not one of the houses asked for" in capsys.readouterr().err


def two_records(built, folder):
    """A dataset of the build's first two records, to train on quickly."""
    document = json.loads((built[0] / "dataset.json").read_text())
    document["records"] = document["records"][:2]
    for entry in document["records"]:
        shutil.copytree(built[0] / entry["path"], folder / entry["path"])
    (folder / "dataset.json").write_text(json.dumps(document))
    return folder


@pytest.mark.slow
def test_training_resumes_only_with_its_options(built, tmp_path, capsys):
    run, data = tmp_path / "run", two_records(built, tmp_path / "data")
    command = ["train", "--data", str(data), "--out", str(run), "--steps", "2", "--val-every", "2",
               "--scan-channels", "8", "--scan-blocks", "1"]
    assert networks(command) == 0
    assert networks([*command, "--learning-rate", "0.01"]) == 2
    assert "holds a run trained with learning_rate 0.002, not 0.01" in capsys.readouterr().err
    assert networks([*command[:-2], "--scan-blocks", "2"]) == 2
    assert "of a network with scan_blocks 1, not 2" in capsys.readouterr().err
    assert networks([*command[:5], "--steps", "3", *command[7:]]) == 0  # a longer run resumes
    log = (run / "log.csv").read_text().splitlines()
    assert [row.split(",")[0] for row in log[1:]] == ["1", "2", "3"]


@pytest.mark.slow
def test_a_record_with_a_non_finite_value_stops_training_with_an_error(built, tmp_path, capsys):
    data = two_records(built, tmp_path / "data")
    entry = json.loads((data / "dataset.json").read_text())["records"][0]
    grids = data / entry["path"] / "grids.npz"
    with np.load(grids, allow_pickle=False) as arrays:
        changed = {key: arrays[key] for key in arrays.files}
    changed["target_tdf_2"] = changed["target_tdf_2"].astype(np.float32)
    changed["target_tdf_2"].flat[0] = np.nan
    np.savez_compressed(grids, **changed)
    command = ["train", "--data", str(data), "--out", str(tmp_path / "run"), "--steps", "3", "--val-every", "3",
               "--scan-channels", "8", "--scan-blocks", "1", "--batch-size", "2"]
    assert networks(command) == 2
    message = capsys.readouterr().err.lower()
    assert "nan" in message or "finite" in message, message
    assert not (tmp_path / "run" / "best.pt").exists()


@pytest.mark.parametrize("command, scale, count, message", [
    ("predict", 1.0, 3, "3 points are too few to tell the scan's frame"),
    ("predict", 1000.0, 2000, "no horizontal plane found"),  # noise: no floor whatever its units
    ("extract", 1.0, 3, "3 points; a scan of a room has thousands"),
    ("extract", 1000.0, 2000, "if the file is in millimetres or centimetres, scale it by 0.001 or 0.01"),
    ("extract", 0.01, 2000, "less than a room's 0.5 m"),
])
def test_a_scan_that_cannot_be_a_room_is_refused_before_any_work(tmp_path, capsys, command, scale, count, message):
    """`predict` finds a scan's frame (any units, any up) and says which option fixes what it cannot
    find; `extract` takes a labeled cloud as it is, in metres with z up."""
    cloud = tmp_path / "scan.xyz"
    np.savetxt(cloud, np.random.default_rng(0).uniform(0, 4, (count, 3)) * scale)
    assert networks([command, str(cloud), "--out", str(tmp_path / "out")]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_generate_into_a_file_is_refused(tmp_path, capsys):
    (tmp_path / "houses").write_text("mine")
    assert toolkit(["generate", "--houses", "1", "--out", str(tmp_path / "houses")]) == 2
    assert "is a file, not a folder; choose another --out" in capsys.readouterr().err
    assert (tmp_path / "houses").read_text() == "mine"


def test_stats_inspect_and_ablate_never_replace_their_results_unasked(built, tmp_path, capsys):
    out, record = built[0], sorted((built[0] / "records").iterdir())[0]
    (tmp_path / "stats.json").write_text("mine")
    assert toolkit(["stats", str(out / "houses"), "--json", str(tmp_path / "stats.json")]) == 2
    assert "stats.json exists; pass --force to replace it, or choose another --json" in capsys.readouterr().err
    assert (tmp_path / "stats.json").read_text() == "mine"
    assert toolkit(["inspect", str(record), "--slices", str(tmp_path / "slices")]) == 0
    assert toolkit(["inspect", str(record), "--slices", str(tmp_path / "slices")]) == 2
    assert "_level0.png exists; pass --force to replace it" in capsys.readouterr().err
    assert toolkit(["inspect", str(record), "--slices", str(tmp_path / "slices"), "--force"]) == 0
    (tmp_path / "ablation").mkdir()
    (tmp_path / "ablation" / "ablation.md").write_text("mine")
    assert networks(["ablate", "--data", str(out), "--out", str(tmp_path / "ablation"), "--steps", "1"]) == 2
    assert "ablation.md exists; pass --force to replace it" in capsys.readouterr().err
    assert sorted(p.name for p in (tmp_path / "ablation").iterdir()) == ["ablation.md"]  # refused before training
