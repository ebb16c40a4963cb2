"""Brute-force ray/triangle tests in numpy (Moller-Trumbore), chunked to bound memory.

Cost is rays x triangles, so callers cull triangles first (auto-label tests each face only
against faces of similar orientation). Pure numpy so it also runs in Blender's bundled Python.
"""

import numpy as np

_PAIRS_PER_CHUNK = 2_000_000  # ~100 MB of float64 temporaries per chunk


def rays_hit_any(origins: np.ndarray, directions: np.ndarray, triangles: np.ndarray,
                 min_distance: float = 1e-6, pair_filter=None) -> np.ndarray:
    """Whether each ray hits any triangle (either side) farther than `min_distance`.

    origins, directions : (r, 3) float; triangles : (t, 3, 3) float. Returns (r,) bool.
    pair_filter : optional (ray_normals (r, 3), triangle_normals (t, 3), min_cos): a pair counts
    only where the two normals' dot product exceeds min_cos.
    """
    origins = np.asarray(origins, float)
    directions = np.asarray(directions, float)
    hit = np.zeros(len(origins), dtype=bool)
    if len(origins) == 0 or len(triangles) == 0:
        return hit
    v0 = triangles[:, 0]
    e1 = triangles[:, 1] - v0
    e2 = triangles[:, 2] - v0
    step = max(1, _PAIRS_PER_CHUNK // len(triangles))
    for start in range(0, len(origins), step):
        o = origins[start:start + step, None, :]
        d = directions[start:start + step, None, :]
        p = np.cross(d, e2)
        det = np.einsum("rtk,tk->rt", p, e1)
        parallel = np.abs(det) < 1e-12
        inv_det = 1.0 / np.where(parallel, 1.0, det)
        s = o - v0
        u = np.einsum("rtk,rtk->rt", s, p) * inv_det
        q = np.cross(s, e1)
        v = np.einsum("rtk,rtk->rt", d, q) * inv_det
        t = np.einsum("rtk,tk->rt", q, e2) * inv_det
        inside = ~parallel & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > min_distance)
        if pair_filter is not None:
            ray_normals, triangle_normals, min_cos = pair_filter
            inside &= ray_normals[start:start + step] @ triangle_normals.T > min_cos
        hit[start:start + step] = inside.any(axis=1)
    return hit
