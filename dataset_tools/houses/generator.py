"""Procedural labeled houses: storeys of rooms with everything that makes real rooms hard.

`generate_house(seed)` is deterministic for a seed. Each room is one labeled triangle mesh
(named parts, every face labeled), its ground-truth layout (footprint, floor and ceiling
heights, permanent planes) and one or more scanner trajectories. With some probability the
whole house stands a few degrees off the axes.
"""

from dataclasses import dataclass, field

import numpy as np

from .. import __version__
from ..classes import BY_ID, CEILING, FLOOR, PERMANENT_IDS, SLANTED_CEILING
from ..geometry import triangle_normals_and_areas
from ..mesh import LabeledMesh, concatenate
from ..scanning.camera import Intrinsics, Trajectory
from .furniture import furnish
from .plan import StoreyPlan, plan_openings, plan_step, plan_storey
from .rooms import footprint_loop, room_surfaces
from .walks import walk_trajectory

SLAB = 0.3  # m between a storey's highest ceiling and the next floor


@dataclass
class Room:
    room_id: str
    storey: int
    parts: dict  # name -> LabeledMesh, one Blender object each
    layout: dict  # ground truth: footprint, heights, permanent planes (docs/formats.md)
    features: dict  # what this room contains, for `stats`
    trajectories: list[Trajectory] = field(default_factory=list)

    @property
    def mesh(self) -> LabeledMesh:
        return concatenate(self.parts.values())


@dataclass
class House:
    seed: int
    rotation_deg: float
    wall_thickness: float
    rooms: list[Room]
    generator_version: str = __version__
    options: dict = field(default_factory=dict)  # generate_house's options: what else, with the seed, makes the house

    def storeys(self) -> list[int]:
        return sorted({room.storey for room in self.rooms})


def house_seed(seed: int, index: int) -> int:
    """The seed of house `index` of a set generated with `seed`: independent of how many houses
    are asked for, so house 3 is the same whether 5 or 500 are generated."""
    return int(np.random.SeedSequence([seed, index]).generate_state(1)[0])


def generate_house(seed: int, trajectories_per_room: int = 1, poses: int = 300, coverage: float = 1.0,
                   intrinsics: Intrinsics = Intrinsics(), clutter: str = "boxes") -> House:
    """One house from `seed` (an int >= 0), furnished with `clutter` (furniture.CLUTTER)."""
    rng = np.random.default_rng(seed)
    nx, ny = int(rng.integers(2, 4)), int(rng.integers(1, 3))
    xs = np.r_[0.0, np.cumsum(rng.uniform(2.3, 5.0, nx))]
    ys = np.r_[0.0, np.cumsum(rng.uniform(2.3, 5.0, ny))]
    thickness = float(rng.uniform(0.1, 0.3))
    storey_count = int(rng.integers(1, 3))
    attic = rng.random() < 0.5
    rotation = float(rng.uniform(1.0, 6.0) * rng.choice([-1, 1])) if rng.random() < 0.5 else 0.0
    rooms, floor_z = [], 0.0
    for index in range(storey_count + int(attic)):
        storey = plan_storey(index, floor_z, xs, ys, thickness, attic and index == storey_count, rng)
        plan_openings(storey, rng, front_door=index == 0)
        for k in range(len(storey.rooms)):
            if rng.random() < 0.2:
                plan_step(storey, k, rng)
        for k in range(len(storey.rooms)):
            rooms.append(_build_room(storey, k, rng, trajectories_per_room, poses, coverage, intrinsics, rotation,
                                     clutter))
        floor_z += max(storey.ceiling_height.values()) + SLAB
    options = {"trajectories": trajectories_per_room, "poses": poses, "coverage": coverage,
               "intrinsics": intrinsics.to_dict(), "clutter": clutter}
    return House(seed, rotation, thickness, rooms, options=options)


def _build_room(storey: StoreyPlan, k: int, rng, trajectories_per_room, poses, coverage, intrinsics, rotation,
                clutter: str = "boxes") -> Room:
    plan = storey.rooms[k]
    parts, segments = room_surfaces(storey, k)
    furniture, counts, taken = furnish(storey, k, segments, rng, clutter)
    parts.update(furniture)
    trajectories = [walk_trajectory(storey, k, taken, rng, poses, coverage, intrinsics)
                    for _ in range(trajectories_per_room)]
    footprint = footprint_loop(segments)
    matrix = _rotation(rotation)
    parts = {name: mesh.transformed(matrix) for name, mesh in parts.items()}
    for trajectory in trajectories:
        trajectory.camera_to_world = matrix @ trajectory.camera_to_world
    footprint = footprint @ matrix[:2, :2].T
    mesh = concatenate(parts.values())
    layout = {
        "room_id": plan.room_id,
        "storey": plan.storey,
        "shape": plan.shape,
        "footprint": footprint.round(6).tolist(),
        "floor_z": storey.floor_z,
        "floor_levels": sorted({round(float(z), 6) for z in mesh.triangles[mesh.labels == FLOOR][..., 2].ravel()}),
        "ceiling_range": [float(mesh.triangles[np.isin(mesh.labels, [CEILING, SLANTED_CEILING])][..., 2].min()),
                          float(mesh.triangles[np.isin(mesh.labels, [CEILING, SLANTED_CEILING])][..., 2].max())],
        "wall_thickness": storey.thickness,
        "planes": permanent_planes(mesh),
    }
    extent = np.ptp(footprint @ matrix[:2, :2], axis=0)  # in the house's own frame
    openings = [o for s in segments for _, o in s.openings]
    features = {
        "shape": plan.shape,
        "size_m": [round(float(e), 3) for e in extent],
        "ceiling_m": [round(layout["ceiling_range"][0] - storey.floor_z, 3),
                      round(layout["ceiling_range"][1] - storey.floor_z, 3)],
        "slanted_ceiling": bool((mesh.labels == SLANTED_CEILING).any()),
        "dormers": len(plan.dormers),
        "floor_step": plan.step is not None,
        "windows": sum(o.kind == "window" for o in openings),
        "doors_closed": sum(o.kind == "door" and o.owner == plan.room_id and o.open_angle_deg == 0 for o in openings),
        "doors_open": sum(o.kind == "door" and o.owner == plan.room_id and o.open_angle_deg > 0 for o in openings),
        "door_frames": sum(o.kind == "door" for o in openings),
        "rotated_deg": rotation,
        "wall_thickness_m": round(storey.thickness, 3),
        **counts,
    }
    assert (mesh.labels > 0).all() and (np.isin(mesh.labels, list(BY_ID))).all()
    return Room(plan.room_id, plan.storey, parts, layout, features, trajectories)


def _rotation(degrees: float) -> np.ndarray:
    c, s = np.cos(np.radians(degrees)), np.sin(np.radians(degrees))
    matrix = np.eye(4)
    matrix[:2, :2] = [[c, -s], [s, c]]
    return matrix


def permanent_planes(mesh: LabeledMesh) -> list[dict]:
    """The planes of a room's permanent faces: label, unit normal (into the room), offset d
    (n . x = d) and area, merged per label to 1e-4."""
    keep = np.isin(mesh.labels, PERMANENT_IDS)
    triangles, labels = mesh.triangles[keep], mesh.labels[keep]
    normals, areas = triangle_normals_and_areas(triangles)
    offsets = np.einsum("ij,ij->i", normals, triangles[:, 0])
    keys = np.column_stack([labels, np.round(normals, 4), np.round(offsets, 4)])
    unique, inverse = np.unique(keys, axis=0, return_inverse=True)
    totals = np.bincount(inverse.reshape(-1), weights=areas)
    planes = []
    for key, area in zip(unique, totals):
        if area < 1e-6:
            continue
        normal = key[1:4] / np.linalg.norm(key[1:4])
        planes.append({"label": int(key[0]), "class": BY_ID[int(key[0])].name, "normal": normal.round(6).tolist(),
                       "offset": round(float(key[4]), 6), "area": round(float(area), 6)})
    return planes
