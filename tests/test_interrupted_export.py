"""Fault injection: an export or a build interrupted at random points, by Ctrl-C (SIGINT to the
process group) or by kill -9 of the whole group, then run again, ends byte for byte the dataset
an uninterrupted run writes."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from dataset_tools.houses.files import write_house
from dataset_tools.houses.generator import generate_house, house_seed

ROOT = Path(__file__).resolve().parents[1]
FAST = ["--voxel-sizes", "0.4", "0.2", "0.1", "--pixel-stride", "4"]
BUILD = ["--houses", "2", "--seed", "3", "--poses", "30", "--no-pictures"]
ATTEMPTS = 3  # interruptions per signal and command


def tree(folder: Path) -> dict[str, bytes]:
    """Every file below `folder` (relative name -> bytes), the folder's own path (which records
    name as their provenance) written as OUT."""
    return {path.relative_to(folder).as_posix(): path.read_bytes().replace(str(folder).encode(), b"OUT")
            for path in sorted(folder.rglob("*")) if path.is_file()}


def toolkit(*arguments) -> list[str]:
    return [sys.executable, "-m", "dataset_tools", *map(str, arguments)]


def interrupted(command: list[str], after: float, sig: int) -> None:
    """Run `command` in a process group of its own and send `sig` to the whole group `after`
    seconds in (Ctrl-C reaches every process of a terminal's group; a killed session takes them all)."""
    process = subprocess.Popen(command, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                               start_new_session=True)
    time.sleep(after)
    try:
        os.killpg(process.pid, sig)
    except ProcessLookupError:
        pass  # it had finished
    process.wait(timeout=60)
    if sig == signal.SIGINT:  # Pool workers end with their parent; wait for the group to be gone
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            try:
                os.killpg(process.pid, 0)
            except ProcessLookupError:
                break
            time.sleep(0.05)


def uninterrupted(command: list[str]) -> float:
    started = time.perf_counter()
    done = subprocess.run(command, cwd=ROOT, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    return time.perf_counter() - started


@pytest.fixture(scope="module")
def houses(tmp_path_factory):
    folder = tmp_path_factory.mktemp("interrupted") / "houses"
    for index in range(2):
        write_house(generate_house(house_seed(3, index), poses=30), folder / f"house_{index:04d}", pictures=False)
    return folder


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL], ids=["sigint", "kill-9"])
def test_an_interrupted_export_resumes_to_the_same_bytes(houses, tmp_path, sig):
    reference = tmp_path / "reference"
    seconds = uninterrupted(toolkit("export", houses, "--out", reference, "--jobs", "2", *FAST))
    expected = tree(reference)
    rng, cut = np.random.default_rng(sig), 0
    for attempt in range(ATTEMPTS):
        out = tmp_path / f"attempt_{attempt}"
        for after in rng.uniform(0.3, 0.9 * seconds, 2):  # twice into the same folder
            interrupted(toolkit("export", houses, "--out", out, "--jobs", "2", *FAST), after, sig)
            cut += not (out / "dataset.json").exists()
        if not (out / "dataset.json").exists():
            uninterrupted(toolkit("export", houses, "--out", out, "--jobs", "2", *FAST))
        assert tree(out) == expected, f"interrupted at {after:.2f} s of {seconds:.2f} s"
    assert cut >= 1, "no interruption came before the end"  # a loaded machine's runs vary by a third or more


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL], ids=["sigint", "kill-9"])
def test_an_interrupted_build_resumes_to_the_same_bytes(tmp_path, sig):
    reference = tmp_path / "reference"
    seconds = uninterrupted(toolkit("build", *BUILD, "--out", reference, *FAST))
    expected = tree(reference)
    rng, cut = np.random.default_rng(10 + sig), 0
    for attempt in range(ATTEMPTS):
        out = tmp_path / f"attempt_{attempt}"
        after = rng.uniform(0.3, 0.9 * seconds)
        interrupted(toolkit("build", *BUILD, "--out", out, *FAST), after, sig)
        cut += not (out / "dataset.json").exists()
        if not (out / "dataset.json").exists():
            uninterrupted(toolkit("build", *BUILD, "--out", out, *FAST))
        got = tree(out)
        assert sorted(got) == sorted(expected), f"interrupted at {after:.2f} s of {seconds:.2f} s"
        assert got == expected, f"interrupted at {after:.2f} s of {seconds:.2f} s"
    assert cut >= 1, "no interruption came before the end"  # a loaded machine's runs vary by a third or more
