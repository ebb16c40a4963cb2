"""What the completion network reads: per level the scan's two channels and the channels that
hand a network of a few layers what lies metres away.

Per level (coarse to fine) the input is (10, x, y, z): FTDF / d_max and the surface channel (or
the projective TSDF / d_max and a known-space channel for the baseline encoding), then the three
room-frame channels of `frame_channels`, the three column channels of `column_channels` and the
two line channels of `line_channels`, all computed from the scan's occupied voxels and its
bounding box; or, in the "floor" frame, the same eight from the floor and the scan's footprint
(`footprint_channels`); in the "none" frame all eight are zero. A raw point cloud is encoded with
exactly the export's code (`encode_points`), a record's scan by `record_inputs`. All numpy,
float32: the onnx backend reads these without torch.
"""

import numpy as np
from scipy import ndimage

from dataset_tools.dataset.grids import ROOM_MARGIN, occupancy, room_specs, scan_fields, surface_channel
from dataset_tools.dataset.records import ExportSettings, scan_top
from dataset_tools.errors import InputError
from dataset_tools.scanning.storeys import OPEN_TOP_HEIGHT

from .config import FRAMES, INPUT_CHANNELS


def scan_box(occupied: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) inclusive voxel indices of the bounding box of a scan's occupied voxels
    (the whole grid when nothing is occupied)."""
    occupied = np.asarray(occupied, dtype=bool)
    if not occupied.any():
        return np.zeros(3, int), np.array(occupied.shape) - 1
    index = np.argwhere(occupied)
    return index.min(axis=0), index.max(axis=0)


def frame_channels(shape, low, high, reach: float) -> np.ndarray:
    """(3, x, y, z): how far each voxel lies above the bottom, below the top and inside the
    nearest side of the box [low, high] (voxel indices), in voxels clipped to [0, reach],
    scaled to (0, 1] (0 only in a batch's padding).

    The box is the scan's own bounding box, known for a raw point cloud as for a record, and
    floors, flat ceilings and most walls of a room lie on it. The paper's network learns where
    the room's outer boundary is from its whole spatial extent (4.1.4), with a receptive field
    as big as the room; these channels hand a network of a few layers the same knowledge. Turns
    and flips about the vertical axis move them with the grid."""
    x, y, z = np.meshgrid(*[np.arange(n, dtype=np.float32) for n in shape], indexing="ij")
    low, high = [np.float32(v) for v in low], [np.float32(v) for v in high]
    side = np.minimum(np.minimum(x - low[0], high[0] - x), np.minimum(y - low[1], high[1] - y))
    reach = np.float32(reach)
    return np.stack([(np.clip(d, 0, reach) + 1) / (reach + 1) for d in (z - low[2], high[2] - z, side)])


def column_channels(occupied: np.ndarray, low, high, reach: float) -> np.ndarray:
    """(3, x, y, z): the share of scanned voxels in each voxel's column from it up to the top of
    the box [low, high] and from the bottom of the box up to it, and how near the column lies to
    a column with anything scanned (1 on one, falling to 1 / (reach + 1) from reach voxels away).

    Why: a wall behind a wardrobe is hidden from every pose but seen above it, so its column is
    densely scanned above the hidden part, while a room's inside has only floor and ceiling in
    its columns; and the part of an L-shaped room's bounding box outside the room has no
    scanned column at all. Both lie metres away from the voxel in question, beyond what a few
    layers see. Turns and flips about the vertical axis move these channels with the grid."""
    occupied = np.asarray(occupied, dtype=bool)
    count = occupied.astype(np.float32)
    z = np.arange(occupied.shape[2], dtype=np.float32)
    above = np.cumsum(count[..., ::-1], axis=2)[..., ::-1] / np.maximum(float(high[2]) - z + 1, 1)
    below = np.cumsum(count, axis=2) / np.maximum(z - float(low[2]) + 1, 1)
    return np.stack([above, below, near_channel(occupied, reach)]).astype(np.float32)


def near_channel(occupied: np.ndarray, reach: float) -> np.ndarray:
    """(x, y, z): how near each voxel's column lies to a column with anything scanned (1 on one,
    falling to 1 / (reach + 1) from reach voxels away), the same up the whole column."""
    seen = occupied.any(axis=2)
    distance = ndimage.distance_transform_edt(~seen) if seen.any() else np.full(seen.shape, reach)
    near = (reach + 1 - np.clip(distance, 0, reach)) / (reach + 1)
    return np.broadcast_to(near[..., None], occupied.shape)


def line_channels(occupied: np.ndarray, low, high) -> np.ndarray:
    """(2, x, y, z): the larger and the smaller of the scanned shares of the voxel's two
    horizontal lines through the box [low, high] (the x line at its y and z, the y line at its x
    and z: scanned voxels over the box's length).

    Why: a wall hidden behind a wardrobe as high as the room is seen nowhere in its columns,
    but the rest of the wall is seen along the same line, which a room's inside is not. The
    larger and smaller share, not the x and y ones, so that quarter turns keep the channels."""
    occupied = np.asarray(occupied, dtype=np.float32)
    along_x = occupied.sum(axis=0, keepdims=True) / max(float(high[0] - low[0] + 1), 1.0)
    along_y = occupied.sum(axis=1, keepdims=True) / max(float(high[1] - low[1] + 1), 1.0)
    along_x, along_y = np.broadcast_arrays(along_x, along_y)
    return np.stack([np.maximum(along_x, along_y), np.minimum(along_x, along_y)]).astype(np.float32)


def footprint_channels(occupied: np.ndarray, floor: int, open_top: int, reach: float) -> np.ndarray:
    """(8, x, y, z): the frame, column and line channels of the "floor" inputs, which know the
    floor's layer and the scan's own voxels but nothing of its bounding box.

    Frame: how far each voxel lies above the floor (clipped to `reach`), its height above the
    floor up to `open_top` layers, and how far it lies inside the scan's footprint (its scanned
    columns, holes filled), clipped to `reach`. Columns: the share of scanned voxels from the
    voxel up to `open_top` layers above the floor and from the floor up to it, and the nearness
    to a scanned column (`near_channel`). Lines: the larger and smaller share of scanned
    voxels along the voxel's x and y lines, over the footprint's length on that line.

    Why: a scan that stops at 1.3 m, or sees half a room, has a bounding box that is not the
    room's, and the box channels then put a ceiling on the tops of wardrobes or a wall through
    the middle of the room. The floor is what the real-scan front end finds on every scan, and
    the footprint of an L-shaped room is the L, not its box."""
    occupied = np.asarray(occupied, dtype=bool)
    shape = occupied.shape
    count = occupied.astype(np.float32)
    z = np.arange(shape[2], dtype=np.float32) - floor
    reach = np.float32(reach)
    footprint = ndimage.binary_fill_holes(occupied.any(axis=2))
    inside = ndimage.distance_transform_edt(np.pad(footprint, 1))[1:-1, 1:-1] - 1  # the grid's edge is outside
    above = np.cumsum(count[..., ::-1], axis=2)[..., ::-1] / np.maximum(open_top - z + 1, 1)
    below = np.cumsum(count, axis=2) / np.maximum(z + 1, 1)
    near = near_channel(occupied, reach)
    along_x = count.sum(axis=0, keepdims=True) / np.maximum(footprint.sum(axis=0), 1)[None, :, None]
    along_y = count.sum(axis=1, keepdims=True) / np.maximum(footprint.sum(axis=1), 1)[:, None, None]
    along_x, along_y = np.broadcast_arrays(along_x, along_y)
    channels = [(np.clip(z, 0, reach) + 1) / (reach + 1), (np.clip(z, 0, open_top) + 1) / (open_top + 1),
                (np.clip(inside, 0, reach)[..., None] + 1) / (reach + 1), above, below, near,
                np.maximum(along_x, along_y), np.minimum(along_x, along_y)]
    return np.stack([np.broadcast_to(np.minimum(c, 1), shape) for c in channels]).astype(np.float32)


def model_inputs(scan_channels: list[np.ndarray], occupied_finest: np.ndarray, d_max: float,
                 top: int | None = None, frame: str = "box", voxel_size: float = 0.05) -> list[np.ndarray]:
    """Per level (10, x, y, z) float32: the level's two scan channels followed by its frame,
    column and line channels, from the finest level's occupied voxels (levels coarse to fine; a
    coarser voxel counts as scanned when any finest voxel inside it is).

    `frame` "box": the channels' box is the scan's own, its top at finest voxel `top` if given.
    "floor": `footprint_channels`, from the floor at the grids' ROOM_MARGIN (where records and
    the real-scan front end both put it) and OPEN_TOP_HEIGHT above it, with finest voxels of
    `voxel_size` metres; `top` is not used. "none": the eight are zero, so the network sees the
    scan's two channels alone (the ablation that tells what the others are worth)."""
    if frame not in FRAMES:
        raise InputError(f"unknown input frame {frame!r} ({' or '.join(FRAMES)})")
    occupied_finest = np.asarray(occupied_finest, dtype=bool)
    if frame == "box":
        low, high = scan_box(occupied_finest)
        if top is not None:
            high = np.r_[high[:2], top]
    inputs = []
    for level, channels in enumerate(scan_channels):
        factor = 2 ** (len(scan_channels) - 1 - level)
        scan = np.asarray(channels, dtype=np.float32)
        shape = scan.shape[-3:]
        if frame == "none":
            inputs.append(np.concatenate([scan, np.zeros((INPUT_CHANNELS - len(scan), *shape), np.float32)]))
            continue
        occupied = occupied_finest.reshape(shape[0], factor, shape[1], factor, shape[2], factor).any(axis=(1, 3, 5))
        if frame == "floor":
            open_top = int(round(OPEN_TOP_HEIGHT / (voxel_size * factor)))
            inputs.append(np.concatenate([scan, footprint_channels(occupied, int(ROOM_MARGIN // factor), open_top,
                                                                   d_max)]))
            continue
        box = low // factor, high // factor
        inputs.append(np.concatenate([scan, frame_channels(shape, *box, d_max), column_channels(occupied, *box, d_max),
                                      line_channels(occupied, *box)]))
    return inputs


def record_inputs(metadata: dict, arrays: dict, encoding: str = "ftdf", frame: str = "box") -> list[np.ndarray]:
    """Per level (10, x, y, z) of a record (`read_record`'s metadata and arrays), its scan
    encoded as `encoding`: "ftdf", or "tsdf" (the baseline's), its other channels in `frame`."""
    d_max = metadata["d_max"]
    channels = []
    for level in range(len(metadata["levels"])):
        if encoding == "ftdf":
            channels.append(np.stack([arrays[f"ftdf_{level}"] / d_max, arrays[f"surface_{level}"]]))
        elif encoding == "tsdf":
            tsdf = arrays[f"tsdf_{level}"]
            channels.append(np.stack([tsdf / d_max, (tsdf > -d_max).astype(np.float32)]))
        else:
            raise InputError(f"unknown input encoding {encoding!r} (ftdf or tsdf)")
    finest = len(metadata["levels"]) - 1
    return model_inputs(channels, arrays[f"surface_{finest}"] >= 0.5, d_max, scan_top(metadata), frame,
                        metadata["levels"][-1]["voxel_size"])


def encode_points(points: np.ndarray, box, settings: ExportSettings = ExportSettings(), frame: str = "box"):
    """(inputs per level (10, x, y, z), specs): the export's encoding of a scanned room whose
    floor, walls and ceiling span `box` ((low, high), m), with the room-frame, column and line
    channels of that box, as a record gets them from its room: their top is the box's (the
    voxel of its top), not the highest point, which lies below the ceiling in a scan that never
    reached it."""
    if len(points) == 0:
        raise InputError("the point cloud is empty")
    specs = room_specs(*box, settings.voxel_sizes, settings.memory_budget)
    occupied = occupancy(points, specs[-1])
    channels = [np.stack([field / settings.d_max, surface_channel(field, settings.d_max)])
                for field in scan_fields(occupied, len(specs), settings.d_max)]
    return model_inputs(channels, occupied, settings.d_max, specs[-1].layer(box[1][2]), frame,
                        settings.voxel_sizes[-1]), specs
