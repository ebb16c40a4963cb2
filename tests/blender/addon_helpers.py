"""Reach into the installed add-on's own modules (as installed from the zip)."""

import importlib

from conftest import EXTENSION_MODULE


def action_fcurves(obj):
    return importlib.import_module(f"{EXTENSION_MODULE}.addon.compat").action_fcurves(obj)
