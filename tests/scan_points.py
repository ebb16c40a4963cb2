"""The points of the real test scans, read for the storey and room tests without the toolkit's
scan readers: an x y z float32 PCD (binary_compressed, as tests/data/real_scans/ holds)."""

from pathlib import Path

import lzf
import numpy as np

REAL_SCANS = Path(__file__).parent / "data" / "real_scans"


def pcd_xyz(path: Path) -> np.ndarray:
    """(n, 3) float64 points of an x y z float32 binary_compressed PCD file, NaNs dropped."""
    data = path.read_bytes()
    header_end = data.index(b"DATA binary_compressed\n") + len(b"DATA binary_compressed\n")
    header = dict(line.split(" ", 1) for line in data[:header_end].decode().splitlines() if not line.startswith("#"))
    count = int(header["POINTS"])
    packed, size = np.frombuffer(data, "<u4", 2, header_end)
    fields = np.frombuffer(lzf.decompress(data[header_end + 8:header_end + 8 + packed], size), "<f4")
    points = fields[:3 * count].reshape(3, count).T.astype(np.float64)  # stored field by field
    return points[np.isfinite(points).all(axis=1)]
