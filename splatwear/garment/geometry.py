"""Triangle-mesh helpers shared by the garment generator, the sampler and the validator (normals
and areas: :mod:`splatwear.core.geometry`).

All arrays are numpy, float64 positions (V, 3) in metres and int64 triangles (F, 3) with
outward (counter-clockwise seen from outside) winding.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from splatwear.core import closest_points_on_triangles, triangle_areas, triangle_normals

__all__ = [
    "unique_edges",
    "boundary_edges",
    "boundary_loops",
    "triangle_angles",
    "mesh_quality",
    "closest_points_on_segments",
    "SurfaceProjector",
    "tangent_frames",
    "connected_components",
    "compact",
]


def unique_edges(triangles: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Undirected edges.

    Returns ``edges`` (E, 2) sorted per row, ``face_edge`` (F, 3) the edge index of the local
    edge (v_k, v_{k+1}) of each triangle, and ``count`` (E,) the number of incident triangles
    (1 on the boundary, 2 inside, more on a non-manifold edge).
    """
    directed = np.concatenate([triangles[:, [0, 1]], triangles[:, [1, 2]], triangles[:, [2, 0]]]).astype(np.int64)
    lo, hi = directed.min(axis=1), directed.max(axis=1)
    base = int(hi.max()) + 1 if len(hi) else 1
    keys, inverse, count = np.unique(lo * base + hi, return_inverse=True, return_counts=True)
    edges = np.stack([keys // base, keys % base], axis=1)
    face_edge = inverse.reshape(3, -1).T
    return edges, face_edge, count


def boundary_edges(triangles: np.ndarray) -> np.ndarray:
    """(B, 2) directed boundary edges, oriented as in their one triangle."""
    directed = np.concatenate([triangles[:, [0, 1]], triangles[:, [1, 2]], triangles[:, [2, 0]]]).astype(np.int64)
    _, face_edge, count = unique_edges(triangles)
    return directed[count[face_edge.T.ravel()] == 1]


def boundary_loops(triangles: np.ndarray) -> list[np.ndarray]:
    """The boundary of a mesh as closed vertex loops (each (n,), in boundary-edge order); a
    vertex where two loops touch is walked through once per loop."""
    edges = boundary_edges(triangles)
    if len(edges) == 0:
        return []
    order = np.argsort(edges[:, 0], kind="stable")
    starts = {}
    for i in order:
        starts.setdefault(int(edges[i, 0]), []).append(int(i))
    used = np.zeros(len(edges), dtype=bool)
    loops = []
    for first in range(len(edges)):
        if used[first]:
            continue
        loop, e = [], first
        while not used[e]:
            used[e] = True
            loop.append(int(edges[e, 0]))
            nxt = [k for k in starts.get(int(edges[e, 1]), []) if not used[k]]
            if not nxt:
                break
            e = nxt[0]
        loops.append(np.array(loop, dtype=np.int64))
    return loops


def triangle_angles(vertices: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """(F, 3) interior angles in degrees at each corner."""
    p = vertices[triangles]
    out = np.empty(triangles.shape, dtype=np.float64)
    for k in range(3):
        u = p[:, (k + 1) % 3] - p[:, k]
        w = p[:, (k + 2) % 3] - p[:, k]
        cos = np.einsum("ij,ij->i", u, w) / np.maximum(np.linalg.norm(u, axis=1) * np.linalg.norm(w, axis=1), 1e-30)
        out[:, k] = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
    return out


def mesh_quality(vertices: np.ndarray, triangles: np.ndarray) -> dict:
    """Simulation-mesh statistics: counts, minimum / 1st-percentile angle (degrees), edge
    lengths (m) and the area spread max/min and the coefficient of variation of areas."""
    angles = triangle_angles(vertices, triangles).min(axis=1)
    areas = triangle_areas(vertices, triangles)
    edges, _, _ = unique_edges(triangles)
    lengths = np.linalg.norm(vertices[edges[:, 0]] - vertices[edges[:, 1]], axis=1)
    return {
        "vertices": int(len(vertices)),
        "triangles": int(len(triangles)),
        "min_angle_deg": float(angles.min()),
        "p01_angle_deg": float(np.percentile(angles, 1)),
        "mean_min_angle_deg": float(angles.mean()),
        "mean_edge_m": float(lengths.mean()),
        "area_max_over_min": float(areas.max() / max(areas.min(), 1e-30)),
        "area_cv": float(areas.std() / areas.mean()),
        "area_m2": float(areas.sum()),
    }


def closest_points_on_segments(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Closest point of segment [a_i, b_i] to p_i, all (N, 3)."""
    ab = b - a
    t = np.einsum("ij,ij->i", p - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-30)
    return a + np.clip(t, 0.0, 1.0)[:, None] * ab


class SurfaceProjector:
    """Nearest point on a triangle mesh for many query points near the surface.

    Candidate triangles are the ``k`` whose centroids are nearest to the query (a KD-tree on
    centroids); the exact closest point on each candidate is computed and the nearest kept.
    Exact when the closest triangle is among the candidates, which holds for points within
    about one triangle size of a reasonably uniform mesh (the use here: snapping and offsets).
    """

    def __init__(self, vertices: np.ndarray, triangles: np.ndarray, k: int = 8):
        self.vertices = np.asarray(vertices, dtype=np.float64)
        self.triangles = np.asarray(triangles, dtype=np.int64)
        self.k = int(min(k, len(self.triangles)))
        self.tree = cKDTree(self.vertices[self.triangles].mean(axis=1))
        self.normals = triangle_normals(self.vertices, self.triangles)

    def project(self, points: np.ndarray, chunk: int = 200_000) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(closest points (N, 3), triangle index (N,), barycentrics (N, 3))."""
        points = np.asarray(points, dtype=np.float64)
        out_q = np.empty_like(points)
        out_t = np.empty(len(points), dtype=np.int64)
        out_b = np.empty_like(points)
        for s in range(0, len(points), chunk):
            p = points[s : s + chunk]
            _, cand = self.tree.query(p, k=self.k)
            cand = cand.reshape(len(p), self.k)
            best_d = np.full(len(p), np.inf)
            for j in range(self.k):
                tri = self.triangles[cand[:, j]]
                q, bary = closest_points_on_triangles(p, self.vertices[tri[:, 0]], self.vertices[tri[:, 1]], self.vertices[tri[:, 2]])
                d = np.einsum("ij,ij->i", q - p, q - p)
                better = d < best_d
                best_d[better] = d[better]
                out_q[s : s + chunk][better] = q[better]
                out_t[s : s + chunk][better] = cand[better, j]
                out_b[s : s + chunk][better] = bary[better]
        return out_q, out_t, out_b


def tangent_frames(normals: np.ndarray, rng: np.random.Generator | None = None) -> np.ndarray:
    """Rotation matrices (N, 3, 3) with columns (t1, t2, n): a right-handed frame whose third
    axis is the unit normal; t1 is random about n when ``rng`` is given, else deterministic."""
    n = normals / np.linalg.norm(normals, axis=1, keepdims=True)
    helper = np.where(np.abs(n[:, 1:2]) < 0.9, np.array([[0.0, 1.0, 0.0]]), np.array([[1.0, 0.0, 0.0]]))
    t1 = np.cross(helper, n)
    t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
    t2 = np.cross(n, t1)
    if rng is not None:
        phi = rng.uniform(0.0, 2.0 * np.pi, size=(len(n), 1))
        t1, t2 = np.cos(phi) * t1 + np.sin(phi) * t2, -np.sin(phi) * t1 + np.cos(phi) * t2
    return np.stack([t1, t2, n], axis=2)


def connected_components(num_vertices: int, triangles: np.ndarray) -> np.ndarray:
    """(F,) component label of each triangle (triangles sharing a vertex are connected)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components as cc

    f = len(triangles)
    rows = np.repeat(np.arange(f), 3)
    incidence = coo_matrix((np.ones(3 * f), (rows, triangles.ravel())), shape=(f, num_vertices)).tocsr()
    adjacency = incidence @ incidence.T
    _, labels = cc(adjacency, directed=False)
    return labels


def compact(vertices: np.ndarray, triangles: np.ndarray, keep: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Drop triangles not in ``keep`` (bool (F,)) and vertices no triangle uses.

    Returns (vertices, triangles, old index of each kept vertex)."""
    if keep is not None:
        triangles = triangles[keep]
    used = np.unique(triangles)
    remap = np.full(len(vertices), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    return vertices[used], remap[triangles], used
