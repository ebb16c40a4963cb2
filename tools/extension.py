"""Build and validate the extension zip with Blender's own extension tool (blender_ext.py).

Usage: python -m tools.extension build [--out dist] | validate
The tool ships inside the bpy package, so the zip is made exactly as Blender's
`blender --command extension build` would make it.
"""

import argparse
import importlib.util
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def blender_ext_tool() -> Path:
    """Path of blender_ext.py inside the installed bpy package (found without importing bpy)."""
    spec = importlib.util.find_spec("bpy")
    if spec is None or spec.origin is None:
        raise SystemExit("bpy is not installed in this Python; run `make install` first")
    found = sorted(Path(spec.origin).parent.glob("*/scripts/addons_core/bl_pkg/cli/blender_ext.py"))
    if not found:
        raise SystemExit(f"no blender_ext.py inside {Path(spec.origin).parent}")
    return found[0]


def _run(*args: str) -> str:
    result = subprocess.run([sys.executable, str(blender_ext_tool()), *args], capture_output=True, text=True)
    if result.returncode != 0:
        raise RuntimeError(f"blender_ext.py {args[0]} failed:\n{result.stdout}{result.stderr}")
    return result.stdout


def validate() -> str:
    """Validate the manifest and source tree; raises RuntimeError with Blender's message."""
    return _run("validate", str(ROOT))


def build(out_dir: Path) -> Path:
    """Build the extension zip into `out_dir` and return its path."""
    out_dir = Path(out_dir).resolve()
    out_dir.mkdir(parents=True, exist_ok=True)
    validate()
    _run("build", "--source-dir", str(ROOT), "--output-dir", str(out_dir))
    return max(out_dir.glob("permanent_structures-*.zip"), key=lambda p: p.stat().st_mtime)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("validate", help="validate the manifest")
    build_parser = sub.add_parser("build", help="build the extension zip")
    build_parser.add_argument("--out", default="dist", type=Path, help="output folder (default: dist)")
    args = parser.parse_args(argv)
    if args.command == "validate":
        print(validate().strip() or "valid")
    else:
        print(build(args.out))


if __name__ == "__main__":
    main()
