"""Rest-pose layering check: does an inner garment lie inside an outer one where it is covered?

For every vertex p of the inner garment, b is its nearest point on the body and the ray
b + t·d, d = (p − b)/|p − b|, leaves the body through p. The outer garment *covers* p when
the ray hits it within ``reach`` of the body; p is nested when that first hit lies beyond p
(t_hit > |p − b|) and penetrates otherwise, by |p − b| − t_hit metres. Rays through
openings (a sleeve under a sleeveless vest, a hem below a shorter outer garment) hit
nothing and do not count.
"""

from __future__ import annotations

import numpy as np

from splatwear.garment.geometry import SurfaceProjector

__all__ = ["nesting_report", "first_ray_hits"]


def first_ray_hits(origins: np.ndarray, directions: np.ndarray, vertices: np.ndarray, triangles: np.ndarray, chunk: int = 128) -> np.ndarray:
    """Distance t ≥ 0 (N,) along each unit ray to the nearest triangle it crosses (either side),
    ``inf`` for a miss (Möller–Trumbore, vectorised over rays × triangles)."""
    a = vertices[triangles[:, 0]]
    e1 = vertices[triangles[:, 1]] - a
    e2 = vertices[triangles[:, 2]] - a
    out = np.full(len(origins), np.inf)
    for s in range(0, len(origins), chunk):
        o = origins[s : s + chunk, None, :]
        d = directions[s : s + chunk, None, :]
        pvec = np.cross(d, e2[None])
        det = np.einsum("rfk,fk->rf", pvec, e1)
        ok = np.abs(det) > 1e-14
        inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
        tvec = o - a[None]
        u = np.einsum("rfk,rfk->rf", tvec, pvec) * inv
        qvec = np.cross(tvec, e1[None])
        v = np.einsum("rfk,rfk->rf", d, qvec) * inv
        t = np.einsum("fk,rfk->rf", e2, qvec) * inv
        hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t >= 0)
        out[s : s + chunk] = np.where(hit, t, np.inf).min(axis=1)
    return out


def nesting_report(
    inner_vertices: np.ndarray,
    outer_vertices: np.ndarray,
    outer_triangles: np.ndarray,
    body_vertices: np.ndarray,
    body_triangles: np.ndarray,
    reach: float = 0.15,
) -> dict:
    """``{"covered", "penetrating", "max_penetration_m", "min_gap_m"}``: how many inner vertices
    the outer garment covers, how many of those it does not enclose, the deepest of those (m)
    and the smallest gap between a covered vertex and the outer garment (m; negative when one
    penetrates)."""
    inner = np.asarray(inner_vertices, dtype=np.float64)
    b, _, _ = SurfaceProjector(np.asarray(body_vertices, dtype=np.float64), np.asarray(body_triangles, dtype=np.int64), k=10).project(inner)
    offset = inner - b
    depth = np.linalg.norm(offset, axis=1)
    d = offset / np.maximum(depth, 1e-12)[:, None]
    t = first_ray_hits(b, d, np.asarray(outer_vertices, dtype=np.float64), np.asarray(outer_triangles, dtype=np.int64))
    covered = t <= reach
    gap = t[covered] - depth[covered]
    return {
        "covered": int(covered.sum()),
        "penetrating": int((gap <= 0).sum()),
        "max_penetration_m": float(max(0.0, -gap.min())) if len(gap) else 0.0,
        "min_gap_m": float(gap.min()) if len(gap) else float("inf"),
    }
