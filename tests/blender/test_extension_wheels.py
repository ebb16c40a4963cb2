"""The scan readers' third-party modules (laspy, lazrs, pye57) travel in the extension zip as wheels:
Blender installs them with the extension, and a Blender started afterwards imports them from the
extension's own site-packages and reads LAZ and E57 files with them.

The import check runs in a second Blender process on the same user directory: this session's bpy
runs in a Python environment that may already hold these packages (the toolkit's .venv does), and
Blender puts the extensions' site-packages ahead of the environment's only when it starts."""

import json
import subprocess
import sys
from pathlib import Path

import bpy
from conftest import EXTENSION_MODULE

ROOT = Path(__file__).resolve().parents[2]
E57_SCAN = ROOT / "tests" / "data" / "real_scans" / "pumpAVisualReferenceImage.e57"
PINNED = {"laspy": "2.7.0", "lazrs": "0.8.2", "pye57": "0.4.19", "pyquaternion": "0.9.9"}

# Run by a fresh Blender: enable the installed extension as a user would, then use its wheels.
IN_BLENDER = r"""
import json, sys
import bpy
import numpy as np

extension, laz_path, e57_path = sys.argv[1:]
bpy.ops.preferences.addon_enable(module=extension)
import laspy, lazrs, pye57

header = laspy.LasHeader(point_format=3, version="1.2")
header.scales, header.offsets = np.full(3, 0.001), np.zeros(3)
written = laspy.LasData(header)
points = np.random.default_rng(0).uniform(-5.0, 5.0, (1000, 3))
written.x, written.y, written.z = points.T
written.write(laz_path, laz_backend=laspy.LazBackend.Lazrs)
with laspy.open(laz_path) as reader:
    compressed = reader.header.are_points_compressed
read = laspy.read(laz_path, laz_backend=laspy.LazBackend.Lazrs)
scan = pye57.E57(e57_path).read_scan(0, ignore_missing_fields=True, colors=True)
print(json.dumps({
    "files": {module.__name__: module.__file__ for module in (laspy, lazrs, pye57)},
    "site_packages": bpy.utils.user_resource('EXTENSIONS', path=".local/lib/python3.11/site-packages"),
    "laz_compressed": compressed,
    "laz_error": float(np.abs(np.c_[read.x, read.y, read.z] - points).max()),
    "e57_points": len(scan["cartesianX"]),
    "e57_has_colours": "colorRed" in scan,
}))
"""


def test_blender_installed_the_zips_wheels_into_the_extensions_site_packages():
    site_packages = Path(bpy.utils.user_resource('EXTENSIONS', path=".local/lib/python3.11/site-packages"))
    installed = {path.name.removesuffix(".dist-info") for path in site_packages.glob("*.dist-info")}
    assert installed == {f"{name}-{version}" for name, version in PINNED.items()}


def test_a_started_blender_imports_the_wheels_and_reads_laz_and_e57(tmp_path):
    result = subprocess.run([sys.executable, "-c", IN_BLENDER, EXTENSION_MODULE, str(tmp_path / "points.laz"),
                             str(E57_SCAN)], capture_output=True, text=True)  # inherits BLENDER_USER_RESOURCES
    assert result.returncode == 0, result.stderr
    found = json.loads(result.stdout.strip().splitlines()[-1])
    for module, path in found["files"].items():
        assert path.startswith(found["site_packages"]), f"{module} came from {path}, not from the extension"
    assert found["laz_compressed"] and found["laz_error"] <= 0.0005 + 1e-9
    assert found["e57_points"] == 155_201 and found["e57_has_colours"]
