"""Pure-Python toolkit (numpy only at import time): class table, labeled rooms, geometry rules.

Nothing here imports bpy: the Blender add-on gathers arrays from the scene and calls these
functions, and the same functions run in notebooks, command-line tools and tests.
"""

__version__ = "0.1.0"
