"""Blender extension entry point: the add-on itself lives in `addon/`.

This file exists because Blender loads an extension as a package from the directory holding
blender_manifest.toml; the toolkit (`dataset_tools/`, `ml/`) never imports it.
"""

from .addon import register, unregister  # noqa: F401
