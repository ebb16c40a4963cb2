"""The semantic class table: the one source of truth for ids, names, colours and vote priority.

Ids follow the paper's Table 2 order and never change (docs/formats.md). Everything that needs a
class (labeling UI, voxel votes, clutter removal, colours in plots) reads it from here.
"""

from dataclasses import dataclass


@dataclass(frozen=True)
class SemanticClass:
    id: int
    name: str
    color: tuple[float, float, float]  # linear RGB in [0, 1], as Blender colour properties store it
    priority: int  # higher wins a voxel's priority vote
    permanent: bool  # permanent structure (kept for plane extraction) or clutter (removed)


UNLABELED = 0
FLOOR, CEILING, SLANTED_CEILING, WINDOW, DOOR_FRAME, WALL, DOOR, OBJECT = range(1, 9)

# Priority (highest first): window, door frame, door, slanted ceiling, ceiling, floor, wall, object.
# Thin parts come first because a voxel that touches a 4 cm window frame or a door leaf also
# touches the wall around it; if the wall won, windows and doors would vanish at 5-20 cm voxels.
# Ceilings and floors beat walls so the room's corners stay on the horizontal planes that bound
# it (they are what plane extraction needs to close the layout). Object comes last: a closet
# flush against a wall must not eat the wall behind it, or the target would teach the network
# that walls stop where furniture stands - the indentation the paper removes (section 3.5).
CLASSES: tuple[SemanticClass, ...] = (
    SemanticClass(UNLABELED, "unlabeled", (0.0, 0.0, 0.0), 0, False),
    SemanticClass(FLOOR, "floor", (0.50, 0.26, 0.08), 4, True),
    SemanticClass(CEILING, "ceiling", (0.80, 0.80, 0.20), 5, True),
    SemanticClass(SLANTED_CEILING, "slanted ceiling", (0.95, 0.45, 0.05), 6, True),
    SemanticClass(WINDOW, "window", (0.10, 0.55, 0.95), 9, True),
    SemanticClass(DOOR_FRAME, "door frame", (0.55, 0.10, 0.60), 8, False),
    SemanticClass(WALL, "wall", (0.75, 0.75, 0.75), 3, True),
    SemanticClass(DOOR, "door", (0.05, 0.60, 0.25), 7, False),
    SemanticClass(OBJECT, "object", (0.85, 0.10, 0.10), 2, False),
)

BY_ID = {c.id: c for c in CLASSES}
BY_NAME = {c.name: c for c in CLASSES}
NUM_CLASSES = len(CLASSES)  # including 0 = empty/unlabeled
PERMANENT_IDS = tuple(c.id for c in CLASSES if c.permanent)
CLUTTER_IDS = tuple(c.id for c in CLASSES if c.id != UNLABELED and not c.permanent)

# The mesh face attribute that carries labels, in Blender and in our files.
LABEL_ATTRIBUTE = "semantic_class"


def priority_order() -> tuple[SemanticClass, ...]:
    """Labeled classes from highest to lowest vote priority."""
    return tuple(sorted((c for c in CLASSES if c.id != UNLABELED), key=lambda c: -c.priority))


def class_colors():
    """(NUM_CLASSES, 3) float32 array of class colours indexed by id; unknown ids use unlabeled."""
    import numpy as np

    return np.array([c.color for c in CLASSES], dtype=np.float32)
