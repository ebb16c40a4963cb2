"""`python -m ml extract`: permanent structures from a labeled grid or point cloud.

Clutter (the class table's non-permanent classes) is removed, planes are detected on what is
left, regularized and labeled by majority vote, and the room's layout is closed from them.
Writes planes.json, layout.ply (the labeled watertight layout) and planes.png (docs/formats.md).
"""

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.ndimage import binary_closing, binary_dilation, binary_fill_holes

from dataset_tools.classes import BY_ID, CEILING, FLOOR, PERMANENT_IDS, SLANTED_CEILING, WINDOW
from dataset_tools.dataset.grids import GridSpec, majority_vote
from dataset_tools.errors import InputError
from dataset_tools.files import check_output, refuse_overwrite, save_figure
from dataset_tools.formats.ply import write_polygon_mesh
from dataset_tools.formats.predictions import PredictionError, read_prediction
from dataset_tools.formats.scans import check_scan_size, read_scan_file
from dataset_tools.formats.structures import class_name, write_planes_json
from dataset_tools.geometry import similarity_scale, transform_plane, transform_points

from .layout import Layout, LayoutError, build_layout
from .planes import Plane, PlaneSettings, extract_planes, orient_into_room, plane_basis

VOXEL_SIZE = 0.05  # m: point clouds are voxelized at the dataset's finest level first
FILES = ("planes.json", "layout.ply", "planes.png")  # what write_extraction writes into its folder


class ExtractionError(InputError):
    """Input that extraction cannot use; the message says what and how to fix it."""


@dataclass
class Extraction:
    planes: list[Plane]
    points: np.ndarray  # (n, 3) voxel centres the planes were found on
    voxel_size: float
    layout: Layout | None
    problem: str | None  # why there is no layout


def read_labeled_voxels(path) -> tuple[np.ndarray, np.ndarray, float, np.ndarray]:
    """(voxel centres (n, 3), classes (n,), voxel size, to_scan (4, 4)) of a prediction npz (its
    finest level, and the matrix into its scan's frame) or a labeled scan file (SCAN_SUFFIXES:
    voxelized at VOXEL_SIZE, each voxel its points' majority class; read as it is: z up, metres)."""
    path = Path(path)
    if not path.is_file():
        raise ExtractionError(f"{path}: no such file (give a *_prediction.npz from `ml predict` or a scan file)")
    if path.suffix == ".npz":
        try:
            return read_prediction(path)
        except PredictionError as error:
            raise ExtractionError(str(error)) from None
    try:
        scan = read_scan_file(path)
        check_scan_size(scan.points, path)
    except ValueError as error:
        raise ExtractionError(str(error)) from None
    return *voxelize(scan.points, scan.class_ids().astype(np.int64), VOXEL_SIZE), VOXEL_SIZE, np.eye(4)


def voxelize(points: np.ndarray, classes: np.ndarray, voxel_size: float) -> tuple[np.ndarray, np.ndarray]:
    """One point per occupied voxel (its centre) with the majority class of its points."""
    if len(points) == 0:
        return np.zeros((0, 3)), np.zeros(0, np.int64)
    low = np.floor(points.min(axis=0) / voxel_size) * voxel_size
    spec = GridSpec(tuple(low), voxel_size, tuple(np.floor((points.max(axis=0) - low) / voxel_size).astype(int) + 1))
    ijk, _ = spec.indices(points)
    occupied = np.unique(ijk, axis=0)
    return low + (occupied + 0.5) * voxel_size, majority_vote(points, classes, spec)[tuple(occupied.T)].astype(np.int64)


def floor_area(planes: list[Plane], points: np.ndarray, voxel_size: float):
    """(m, 2) xy -> (m,) bool: where the room's floor is, from the floor and ceiling inliers seen
    from above, closed over 0.3 m and with holes filled (furniture hides floor, not room)."""
    horizontal = [p for p in planes if p.label in (FLOOR, CEILING, SLANTED_CEILING) and p.kind != "vertical"]
    xy = points[np.concatenate([p.inliers for p in horizontal])][:, :2] if horizontal else points[:0, :2]
    low = (xy.min(axis=0) if len(xy) else np.zeros(2)) - 1.0
    cells = np.floor((xy - low) / voxel_size).astype(int)
    raster = np.zeros(cells.max(axis=0) + int(2.0 / voxel_size) if len(cells) else (1, 1), bool)  # 1 m free all round
    raster[tuple(cells.T)] = True
    reach = max(1, int(round(0.3 / voxel_size)))
    disc = np.hypot(*np.mgrid[-reach:reach + 1, -reach:reach + 1]) <= reach
    raster = binary_fill_holes(binary_closing(binary_dilation(raster), disc))

    def inside(query: np.ndarray) -> np.ndarray:
        index = np.floor((query - low) / voxel_size).astype(int)
        valid = ((index >= 0) & (index < raster.shape)).all(axis=1)
        result = np.zeros(len(query), bool)
        result[valid] = raster[tuple(index[valid].T)]
        return result

    return inside


def extract(points: np.ndarray, classes: np.ndarray | None, voxel_size: float,
            settings: PlaneSettings = PlaneSettings()) -> Extraction:
    """Planes and layout of one room. `classes` None: a raw scan, labeled by geometry."""
    if classes is not None:
        keep = np.isin(classes, PERMANENT_IDS)
        points, classes = points[keep], classes[keep]
    if len(points) < 10:
        raise ExtractionError(f"only {len(points)} voxels of permanent structure (floor, ceiling, wall, window) "
                              "to extract planes from; is this a prediction of a room?")
    planes = extract_planes(points, classes, voxel_size, settings)
    inside = floor_area(planes, points, voxel_size)
    planes = orient_into_room(planes, points, inside)
    try:
        layout, problem = build_layout(planes, points, inside, voxel_size), None
    except LayoutError as error:
        layout, problem = None, str(error)
    return Extraction(planes, points, voxel_size, layout, problem)


def plane_record(plane: Plane, points: np.ndarray, voxel_size: float, number: int) -> dict:
    """planes.json's entry of one plane: equation, label, inliers and boundary polygon."""
    return {"id": number, "label": plane.label, "class": class_name(plane.label),
            "kind": plane.kind, "normal": np.round(plane.normal, 6).tolist(), "offset": round(float(plane.offset), 6),
            "inliers": int(len(plane.inliers)), "area": round(len(plane.inliers) * voxel_size**2, 4),
            "boundary": boundary_polygon(plane, points[plane.inliers]).round(4).tolist()}


def boundary_polygon(plane: Plane, inliers: np.ndarray) -> np.ndarray:
    """(m, 3) the convex hull of the inliers projected onto the plane, counter-clockwise seen
    from the side the normal points to."""
    from scipy.spatial import ConvexHull, QhullError

    projected = inliers - np.outer(inliers @ plane.normal - plane.offset, plane.normal)
    flat = projected @ plane_basis(plane.normal)
    try:
        ring = ConvexHull(flat).vertices
    except QhullError:  # all on a line
        ring = [int(np.argmin(flat[:, 0])), int(np.argmax(flat[:, 0]))]
    return projected[ring]


def write_extraction(result: Extraction, out, source: str, to_scan=None) -> dict:
    """planes.json, layout.ply (when the planes close a room) and planes.png into `out`. With
    `to_scan` (a 4x4 similarity from the extraction's frame to a scan's frame and units), the
    planes and the layout are written in the scan's frame, so they lie on the scan; a plane's
    `kind` stays what it is in the world (horizontal, vertical) and the picture in the room's frame."""
    planes_file, layout_file, picture = (Path(out) / name for name in FILES)
    to_scan = np.eye(4) if to_scan is None else np.asarray(to_scan, np.float64)
    scale = similarity_scale(to_scan)
    planes = [_moved(plane_record(p, result.points, result.voxel_size, k), to_scan, scale)
              for k, p in enumerate(result.planes)]
    if result.layout is not None:
        write_polygon_mesh(layout_file, transform_points(result.layout.vertices, to_scan), result.layout.polygons,
                           result.layout.labels, comment=f"layout of {source}")
    else:
        layout_file.unlink(missing_ok=True)  # a stale layout from an earlier run would contradict planes.json
    corners = np.array(np.meshgrid(*zip(result.points.min(axis=0) - result.voxel_size / 2,
                                        result.points.max(axis=0) + result.voxel_size / 2), indexing="ij"))
    moved = transform_points(corners.reshape(3, -1).T, to_scan)
    document = write_planes_json(planes_file, planes, source, result.voxel_size * scale,
                                 (moved.min(axis=0), moved.max(axis=0)),
                                 layout_file.name if result.layout is not None else None, result.problem)
    plot_planes(picture, result, source)
    return document


def _moved(record: dict, to_scan: np.ndarray, scale: float) -> dict:
    """A planes.json entry in the frame `to_scan` leads to (unchanged for the identity)."""
    if np.allclose(to_scan, np.eye(4)):
        return record
    normal, offset = transform_plane(record["normal"], record["offset"], to_scan)
    # 9 decimals: far from the file's origin (a site's coordinates) a 6-decimal normal misses its boundary
    return {**record, "normal": np.round(normal, 9).tolist(), "offset": round(offset, 6),
            "area": round(record["area"] * scale**2, 4),
            "boundary": transform_points(np.asarray(record["boundary"], float), to_scan).round(4).tolist()}


def plot_planes(path: Path, result: Extraction, title: str) -> None:
    """Top-down: the points in grey, each plane's boundary in its class colour, the layout's
    outline in black."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axis = plt.subplots(figsize=(7, 7))
    axis.scatter(result.points[:, 0], result.points[:, 1], s=0.3, c="0.75", linewidths=0)
    for plane in result.planes:
        ring = boundary_polygon(plane, result.points[plane.inliers])
        colour = BY_ID[plane.label].color if plane.label in BY_ID else (0, 0, 0)
        closed = np.vstack([ring, ring[:1]])
        axis.plot(closed[:, 0], closed[:, 1], color=colour, linewidth=2.5 if plane.kind == "vertical" else 1.0,
                  alpha=0.5 if plane.label == WINDOW else 0.9)
    if result.layout is not None:
        v = result.layout.vertices
        for polygon, label in zip(result.layout.polygons, result.layout.labels):
            if label == FLOOR and np.ptp(v[polygon, 2]) < 1e-6:
                ring = v[polygon + polygon[:1]]
                axis.plot(ring[:, 0], ring[:, 1], color="black", linewidth=1.0, linestyle="--")
    axis.set_aspect("equal")
    axis.set_title(f"{title}: {len(result.planes)} planes"
                   + ("" if result.layout is not None else f" ({result.problem})"), fontsize=8)
    handles = [plt.Line2D([], [], color=BY_ID[c].color, label=BY_ID[c].name)
               for c in sorted({p.label for p in result.planes}) if c in BY_ID]
    axis.legend(handles=handles, fontsize=7, loc="upper right")
    save_figure(figure, path.with_suffix(".png"), dpi=110)


def extract_file(source, out, semantics: bool = True, force: bool = False) -> dict:
    """The `extract` command: read, extract, write; returns planes.json's content. An earlier
    extraction in `out` is replaced only with `force`, and `out` is checked before the read."""
    refuse_overwrite([check_output(out) / name for name in FILES], force)
    points, classes, voxel_size, to_scan = read_labeled_voxels(source)
    result = extract(points, classes if semantics else None, voxel_size)
    return write_extraction(result, out, str(source), to_scan)


def summary(document: dict) -> str:
    kinds = {}
    for plane in document["planes"]:
        kinds[plane["class"]] = kinds.get(plane["class"], 0) + 1
    found = ", ".join(f"{n} {name}" for name, n in sorted(kinds.items()))
    return f"{len(document['planes'])} planes ({found}); " + (
        f"layout written to {document['layout']}" if document["layout"] else f"no layout: {document['problem']}")

