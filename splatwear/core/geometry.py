"""Triangle-mesh geometry, one implementation for every stage: face normals, areas, vertex
normals and the exact closest point on a triangle.

Each function takes numpy arrays or torch tensors and returns the same kind (numpy in float64
for :func:`closest_points_on_triangles`, otherwise in the input's dtype). Triangles are (F, 3)
integer vertex indices with outward (counter-clockwise seen from outside) winding; normals are
(b − a) × (c − a). The Warp twins that kernels call are in :mod:`splatwear.core.kernels`.
"""

from __future__ import annotations

import numpy as np
import torch

__all__ = ["cross3", "triangle_normals", "triangle_areas", "vertex_normals", "closest_points_on_triangles"]


def cross3(a, b) -> np.ndarray:
    """a × b of numpy (…,3) vectors (broadcast), float64: ``np.cross``'s values without its
    axis handling, which dominates for the few small vectors of per-frame Python code (IK)."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def triangle_normals(vertices, triangles, normalize: bool = True, vertex_dim: int = -2):
    """(F, 3) normals (b − a) × (c − a), unit length when ``normalize`` (zero for degenerate).

    numpy: ``vertices`` (V, 3), ``triangles`` (F, 3). torch: ``vertices`` has its vertex axis at
    ``vertex_dim`` and xyz last, e.g. (…, V, 3) → (…, F, 3); with ``vertex_dim=0``, (V, …, 3) →
    (F, …, 3), the fast layout (whole rows are gathered).
    """
    if isinstance(vertices, torch.Tensor):
        corners = vertices.index_select(vertex_dim, triangles.reshape(-1))
        corners = corners.unflatten(vertex_dim, (-1, 3))  # the corner axis right after the triangle axis
        dim = vertex_dim + 1 if vertex_dim >= 0 else vertex_dim
        a, b, c = corners.unbind(dim)
        normal = torch.linalg.cross(b - a, c - a, dim=-1)
        return normal / normal.norm(dim=-1, keepdim=True).clamp_min(1e-20) if normalize else normal
    a, b, c = (vertices[triangles[:, i]] for i in range(3))
    n = np.cross(b - a, c - a)
    if normalize:
        length = np.linalg.norm(n, axis=1, keepdims=True)
        n = np.divide(n, length, out=np.zeros_like(n), where=length > 0)
    return n


def triangle_areas(vertices, triangles):
    """(F,) triangle areas in m² (numpy (V, 3) or torch (…, V, 3) vertices)."""
    n = triangle_normals(vertices, triangles, normalize=False)
    if isinstance(n, torch.Tensor):
        return 0.5 * n.norm(dim=-1)
    return 0.5 * np.linalg.norm(n, axis=1)


def vertex_normals(vertices: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """(V, 3) unit area-weighted vertex normals (zero for isolated vertices), numpy."""
    fn = triangle_normals(vertices, triangles, normalize=False)
    n = np.zeros_like(vertices, dtype=np.float64)
    for i in range(3):
        np.add.at(n, triangles[:, i], fn)
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return np.divide(n, length, out=np.zeros_like(n), where=length > 0)


def closest_points_on_triangles(p, a, b, c):
    """Closest points on triangles (a, b, c) to points p, all (…, 3) and broadcast together.

    Voronoi regions of the vertices, edges and face (Ericson, *Real-Time Collision Detection*
    §5.1.5); on a region border the first of a, b, c, ab, ac, bc, face wins. Degenerate
    triangles fall back to a vertex or edge region (barycentrics that are 0/0 become 1/3).
    Returns (points (…, 3), barycentrics (…, 3) w.r.t. (a, b, c)), as tensors, or as float64
    numpy arrays when ``p`` is a numpy array.
    """
    as_numpy = isinstance(p, np.ndarray)
    p, a, b, c = (torch.as_tensor(x, dtype=torch.float64) if as_numpy else x for x in (p, a, b, c))
    ab, ac, ap = b - a, c - a, p - a
    d1, d2 = (ab * ap).sum(-1), (ac * ap).sum(-1)
    bp = p - b
    d3, d4 = (ab * bp).sum(-1), (ac * bp).sum(-1)
    cp = p - c
    d5, d6 = (ab * cp).sum(-1), (ac * cp).sum(-1)
    va, vb, vc = d3 * d6 - d5 * d4, d5 * d2 - d1 * d6, d1 * d4 - d3 * d2
    zero, one = torch.zeros_like(d1), torch.ones_like(d1)
    denom = va + vb + vc
    v, w = vb / denom, vc / denom
    bary = torch.stack([1 - v - w, v, w], -1)  # face
    # Regions from the last to the first, each overriding the ones before it.
    t = (d4 - d3) / ((d4 - d3) + (d5 - d6))
    regions = [
        ((va <= 0) & ((d4 - d3) >= 0) & ((d5 - d6) >= 0), (zero, 1 - t, t)),  # edge bc
        ((vb <= 0) & (d2 >= 0) & (d6 <= 0), (1 - d2 / (d2 - d6), zero, d2 / (d2 - d6))),  # edge ac
        ((vc <= 0) & (d1 >= 0) & (d3 <= 0), (1 - d1 / (d1 - d3), d1 / (d1 - d3), zero)),  # edge ab
        ((d6 >= 0) & (d5 <= d6), (zero, zero, one)),  # vertex c
        ((d3 >= 0) & (d4 <= d3), (zero, one, zero)),  # vertex b
        ((d1 <= 0) & (d2 <= 0), (one, zero, zero)),  # vertex a
    ]
    for mask, weights in regions:
        bary = torch.where(mask[..., None], torch.stack(weights, -1), bary)
    bary = torch.nan_to_num(bary, nan=1.0 / 3.0)
    q = bary[..., :1] * a + bary[..., 1:2] * b + bary[..., 2:3] * c
    return (q.numpy(), bary.numpy()) if as_numpy else (q, bary)
