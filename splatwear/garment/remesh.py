"""Isotropic remeshing of an open triangle surface (Botsch & Kobbelt 2004).

Each iteration, for a target edge length L:

1. split every edge longer than 4/3 L at its midpoint (vectorised red–green refinement);
2. collapse edges shorter than 4/5 L when the collapse keeps the mesh manifold (link
   condition), keeps the boundary (an interior edge between two boundary vertices is never
   collapsed; a boundary vertex never moves inward), creates no edge longer than 4/3 L and
   flips no triangle;
3. flip edges that bring the valences of the four vertices involved closer to 6 (4 on the
   boundary) without folding the surface;
   (after the last iteration, a final collapse pass and Delaunay flips clean up what the
   relaxation squeezed);
4. tangential relaxation: move each vertex towards the centroid of its neighbours within its
   tangent plane (boundary vertices along the boundary), then project back with ``project``.

``project(points, on_boundary) -> points`` puts vertices back on the surface being remeshed
(:func:`surface_projection` makes one for a reference mesh and its boundary polyline).
The result has near-equilateral triangles; :func:`splatwear.garment.geometry.mesh_quality`
reports the minimum angle and the area spread.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np
from scipy.spatial import cKDTree

from splatwear.garment.geometry import (
    SurfaceProjector,
    boundary_edges,
    closest_points_on_segments,
    compact,
    unique_edges,
    vertex_normals,
)

__all__ = ["isotropic_remesh", "tangential_relax", "surface_projection", "target_edge_length", "boundary_vertex_mask"]

Projection = Callable[[np.ndarray, np.ndarray], np.ndarray]


def target_edge_length(area: float, vertices: int) -> float:
    """Edge length L of an equilateral mesh with ``vertices`` vertices covering ``area`` m²
    (each vertex owns two triangles of area √3/4 · L²)."""
    return float(np.sqrt(2.0 * area / (np.sqrt(3.0) * vertices)))


def boundary_vertex_mask(num_vertices: int, triangles: np.ndarray) -> np.ndarray:
    mask = np.zeros(num_vertices, dtype=bool)
    mask[boundary_edges(triangles).ravel()] = True
    return mask


def surface_projection(vertices: np.ndarray, triangles: np.ndarray) -> Projection:
    """Projection onto a reference mesh: interior points to the nearest surface point,
    boundary points to the nearest point of the reference boundary polyline."""
    surface = SurfaceProjector(vertices, triangles)
    seg = boundary_edges(triangles)
    a, b = vertices[seg[:, 0]], vertices[seg[:, 1]]
    seg_tree = cKDTree(0.5 * (a + b)) if len(seg) else None

    def project(points: np.ndarray, on_boundary: np.ndarray) -> np.ndarray:
        out, _, _ = surface.project(points)
        if seg_tree is not None and on_boundary.any():
            p = points[on_boundary]
            k = min(6, len(seg))
            _, cand = seg_tree.query(p, k=k)
            cand = cand.reshape(len(p), k)
            best = np.full(len(p), np.inf)
            res = np.empty_like(p)
            for j in range(k):
                q = closest_points_on_segments(p, a[cand[:, j]], b[cand[:, j]])
                d = np.einsum("ij,ij->i", q - p, q - p)
                better = d < best
                best[better], res[better] = d[better], q[better]
            out[on_boundary] = res
        return out

    return project


# --------------------------------------------------------------------------- split
def _split_long_edges(v: np.ndarray, f: np.ndarray, high: float) -> tuple[np.ndarray, np.ndarray, bool]:
    edges, fe, _ = unique_edges(f)
    length = np.linalg.norm(v[edges[:, 0]] - v[edges[:, 1]], axis=1)
    split = length > high
    if not split.any():
        return v, f, False
    mid_index = np.full(len(edges), -1, dtype=np.int64)
    mid_index[split] = len(v) + np.arange(split.sum())
    v = np.concatenate([v, 0.5 * (v[edges[split, 0]] + v[edges[split, 1]])])
    mask = split[fe]  # (F, 3): local edge k = (v_k, v_{k+1}) is split
    count = mask.sum(axis=1)
    out = [f[count == 0]]
    # Rotate each face so that its pattern is canonical: one split → edge 0; two → edge 2 unsplit.
    for n_split in (1, 2, 3):
        sel = np.flatnonzero(count == n_split)
        if len(sel) == 0:
            continue
        m = mask[sel]
        if n_split == 1:
            rot = np.argmax(m, axis=1)
        elif n_split == 2:
            rot = (np.argmin(m, axis=1) + 1) % 3  # unsplit edge k → rotate by k+1 so it becomes edge 2
        else:
            rot = np.zeros(len(sel), dtype=np.int64)
        idx = (rot[:, None] + np.arange(3)[None, :]) % 3
        tri = np.take_along_axis(f[sel], idx, axis=1)
        mids = np.take_along_axis(mid_index[fe[sel]], idx, axis=1)  # midpoint of local edge k
        v0, v1, v2 = tri[:, 0], tri[:, 1], tri[:, 2]
        m0, m1, m2 = mids[:, 0], mids[:, 1], mids[:, 2]
        if n_split == 1:
            out += [np.stack([v0, m0, v2], 1), np.stack([m0, v1, v2], 1)]
        elif n_split == 2:
            out.append(np.stack([m0, v1, m1], 1))
            d_a = np.linalg.norm(v[v0] - v[m1], axis=1)  # diagonal v0–m1
            d_b = np.linalg.norm(v[m0] - v[v2], axis=1)  # diagonal m0–v2
            use_a = d_a <= d_b
            out += [
                np.stack([v0, m0, m1], 1)[use_a],
                np.stack([v0, m1, v2], 1)[use_a],
                np.stack([v0, m0, v2], 1)[~use_a],
                np.stack([m0, m1, v2], 1)[~use_a],
            ]
        else:
            out += [np.stack([v0, m0, m2], 1), np.stack([m0, v1, m1], 1), np.stack([m2, m1, v2], 1), np.stack([m0, m1, m2], 1)]
    return v, np.concatenate(out), True


# --------------------------------------------------------------------------- collapse
def _normal(p0, p1, p2) -> np.ndarray:
    """(p1 − p0) × (p2 − p0) for single points (np.cross is slow on 3-vectors)."""
    u, w = p1 - p0, p2 - p0
    return np.array((u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0]))


def _len(x: np.ndarray) -> float:
    return math.sqrt(float(x.dot(x)))


def _dot(x: np.ndarray, y: np.ndarray) -> float:
    return float(x.dot(y))


def _collapse_short_edges(v: np.ndarray, f: np.ndarray, low: float, high: float) -> tuple[np.ndarray, np.ndarray, int]:
    v = v.copy()
    f = f.copy()
    nv = len(v)
    on_boundary = boundary_vertex_mask(nv, f)
    faces_of: list[set[int]] = [set() for _ in range(nv)]
    for i, tri in enumerate(f):
        for x in tri:
            faces_of[x].add(i)
    alive = np.ones(len(f), dtype=bool)
    edges, _, _ = unique_edges(f)
    length = np.linalg.norm(v[edges[:, 0]] - v[edges[:, 1]], axis=1)
    collapsed = 0

    def neighbours(x: int) -> set[int]:
        out: set[int] = set()
        for fi in faces_of[x]:
            out.update(int(y) for y in f[fi])
        out.discard(x)
        return out

    for e in np.argsort(length):
        if length[e] >= low:
            break
        a, b = int(edges[e, 0]), int(edges[e, 1])
        shared = faces_of[a] & faces_of[b]
        if not shared:
            continue  # the edge no longer exists
        if _len(v[a] - v[b]) >= low:
            continue
        boundary_edge = len(shared) == 1
        if on_boundary[a] and on_boundary[b] and not boundary_edge:
            continue
        # keep = the vertex that survives, gone = the one merged into it
        if on_boundary[b] and not on_boundary[a]:
            keep, gone = b, a
            target = v[b].copy()
        elif on_boundary[a] and not on_boundary[b]:
            keep, gone = a, b
            target = v[a].copy()
        else:
            keep, gone = a, b
            target = 0.5 * (v[a] + v[b])
        na, nb = neighbours(keep), neighbours(gone)
        opposite = set()
        for fi in shared:
            opposite.update(int(y) for y in f[fi])
        opposite -= {a, b}
        if (na & nb) != opposite:
            continue  # link condition: the collapse would make the mesh non-manifold
        ring = (na | nb) - {a, b}
        # A tiny edge (< L/10) barely changes the geometry when collapsed: only the topology
        # checks apply. Otherwise no edge may grow beyond 4/3 L (longer ones may stay as long)
        # and no triangle of the two rings may flip or become degenerate.
        tiny = _len(v[a] - v[b]) < 0.125 * low
        if not tiny and any(
            _len(v[w] - target) > max(high, _len(v[w] - v[keep]) if w in na else 0.0, _len(v[w] - v[gone]) if w in nb else 0.0)
            for w in ring
        ):
            continue
        bad = False
        moved = (faces_of[keep] | faces_of[gone]) - shared if not tiny else ()
        for fi in moved:
            tri = [int(y) for y in f[fi]]
            before = _normal(v[tri[0]], v[tri[1]], v[tri[2]])
            pts = [target if y in (a, b) else v[y] for y in tri]
            after = _normal(*pts)
            nb_, na_ = _len(before), _len(after)
            if na_ < 1e-12 or _dot(before, after) < 0.3 * nb_ * na_:
                bad = True
                break
        if bad:
            continue
        # Boundary vertices with only boundary neighbours left would make a dangling triangle.
        if boundary_edge and len(ring) < 2:
            continue
        for fi in shared:
            alive[fi] = False
            for y in f[fi]:
                faces_of[int(y)].discard(fi)
        for fi in list(faces_of[gone]):
            f[fi][f[fi] == gone] = keep
            faces_of[keep].add(fi)
        faces_of[gone] = set()
        v[keep] = target
        on_boundary[keep] = on_boundary[keep] or on_boundary[gone]
        collapsed += 1
    v, f, _ = compact(v, f, alive)
    return v, f, collapsed


# --------------------------------------------------------------------------- ears
def _remove_ears(v: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Drop triangles with a corner used by no other triangle (an "ear" on the boundary: its
    lone corner has valence 2, which no collapse or flip can improve and which relaxation
    flattens into a sliver)."""
    while True:
        uses = np.bincount(f.ravel(), minlength=len(v))
        ear = (uses[f] == 1).any(axis=1)
        if not ear.any() or ear.all():
            return v, f
        v, f, _ = compact(v, f, ~ear)


# --------------------------------------------------------------------------- flip
def _angle(p: np.ndarray, x: np.ndarray, y: np.ndarray) -> float:
    """Angle (radians) at p of the triangle (p, x, y)."""
    u, w = x - p, y - p
    return math.acos(min(1.0, max(-1.0, float(u.dot(w)) / max(_len(u) * _len(w), 1e-30))))


def _flip_edges(v: np.ndarray, f: np.ndarray, delaunay: bool = False) -> tuple[np.ndarray, int]:
    """One pass of edge flips. Valence mode (Botsch–Kobbelt): flip when it brings the four
    valences closer to 6 (4 on the boundary). Delaunay mode: flip when the two angles opposite
    the edge sum to more than π (this removes flat "cap" triangles). Never folds the surface."""
    f = f.copy()
    nv = len(v)
    on_boundary = boundary_vertex_mask(nv, f)
    target = np.where(on_boundary, 4, 6)
    valence = np.zeros(nv, dtype=np.int64)
    edges, _, _ = unique_edges(f)
    np.add.at(valence, edges.ravel(), 1)
    edge_faces: dict[tuple[int, int], list[int]] = {}
    for fi, tri in enumerate(f):
        for k in range(3):
            x, y = int(tri[k]), int(tri[(k + 1) % 3])
            edge_faces.setdefault((min(x, y), max(x, y)), []).append(fi)
    flips = 0
    for a, b in list(edge_faces):
        faces = edge_faces.get((a, b))
        if faces is None or len(faces) != 2:
            continue
        f1, f2 = faces
        t1, t2 = [int(x) for x in f[f1]], [int(x) for x in f[f2]]
        # orient: f1 holds the directed edge a→b
        k1 = t1.index(a)
        if t1[(k1 + 1) % 3] != b:
            a, b = b, a
            k1 = t1.index(a)
        c = t1[(k1 + 2) % 3]
        d = [x for x in t2 if x not in (a, b)][0]
        if c == d or (min(c, d), max(c, d)) in edge_faces:
            continue
        if valence[a] <= 3 or valence[b] <= 3:
            continue
        if delaunay:
            if _angle(v[c], v[a], v[b]) + _angle(v[d], v[a], v[b]) <= np.pi + 1e-6:
                continue
        else:
            dev_before = sum(abs(valence[x] - target[x]) for x in (a, b, c, d))
            dev_after = (
                abs(valence[a] - 1 - target[a]) + abs(valence[b] - 1 - target[b]) + abs(valence[c] + 1 - target[c]) + abs(valence[d] + 1 - target[d])
            )
            if dev_after >= dev_before:
                continue
        n_old = _normal(v[a], v[b], v[c]) + _normal(v[b], v[a], v[d])
        new1, new2 = (a, d, c), (d, b, c)
        n1, n2 = _normal(*v[list(new1)]), _normal(*v[list(new2)])
        l1, l2, lo = _len(n1), _len(n2), _len(n_old)
        if l1 < 1e-12 or l2 < 1e-12 or _dot(n1, n2) < 0.5 * l1 * l2 or _dot(n1, n_old) < 0.5 * l1 * lo or _dot(n2, n_old) < 0.5 * l2 * lo:
            continue
        f[f1] = new1
        f[f2] = new2
        del edge_faces[(min(a, b), max(a, b))]
        edge_faces[(min(c, d), max(c, d))] = [f1, f2]
        # the edge (b, c) moves from f1 to f2 and (a, d) from f2 to f1
        bc = edge_faces[(min(b, c), max(b, c))]
        bc[bc.index(f1)] = f2
        ad = edge_faces[(min(a, d), max(a, d))]
        ad[ad.index(f2)] = f1
        valence[a] -= 1
        valence[b] -= 1
        valence[c] += 1
        valence[d] += 1
        flips += 1
    return f, flips


# --------------------------------------------------------------------------- relax
def tangential_relax(v: np.ndarray, f: np.ndarray, project: Projection, strength: float = 0.5) -> np.ndarray:
    """One step of tangential smoothing: each vertex moves ``strength`` of the way to the mean of
    its neighbours (boundary vertices: of their boundary neighbours), interior vertices only
    within their tangent plane; then ``project`` puts them back on the surface."""
    nv = len(v)
    edges, _, count = unique_edges(f)
    on_boundary = boundary_vertex_mask(nv, f)
    # interior vertices: all neighbours; boundary vertices: their two boundary neighbours
    bnd_edge = count == 1
    centroid = np.zeros_like(v)
    weight = np.zeros(nv)
    for col, other in ((0, 1), (1, 0)):
        i, j = edges[:, col], edges[:, other]
        ok = ~on_boundary[i] | bnd_edge
        np.add.at(centroid, i[ok], v[j[ok]])
        np.add.at(weight, i[ok], 1.0)
    centroid /= np.maximum(weight, 1.0)[:, None]
    delta = centroid - v
    n = vertex_normals(v, f)
    interior = ~on_boundary
    delta[interior] -= np.einsum("ij,ij->i", delta[interior], n[interior])[:, None] * n[interior]
    moved = v + strength * np.where(weight[:, None] > 0, delta, 0.0)
    return project(moved, on_boundary)


def isotropic_remesh(
    vertices: np.ndarray,
    triangles: np.ndarray,
    edge_length: float,
    iterations: int = 6,
    project: Projection | None = None,
    relax_steps: int = 2,
) -> tuple[np.ndarray, np.ndarray]:
    """Remesh towards uniform edges of length ``edge_length`` (m); see the module docstring.

    ``project`` defaults to :func:`surface_projection` of the input mesh.
    Returns (vertices (V', 3), triangles (F', 3)) with the input's orientation.
    """
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(triangles, dtype=np.int64)
    if project is None:
        project = surface_projection(v, f)
    low, high = 0.8 * edge_length, 4.0 / 3.0 * edge_length
    for _ in range(iterations):
        v, f, _ = _split_long_edges(v, f, high)
        v, f, _ = _collapse_short_edges(v, f, low, high)
        v, f = _remove_ears(v, f)
        f, _ = _flip_edges(v, f)
        for _ in range(relax_steps):
            v = tangential_relax(v, f, project)
    # Relaxation can pull boundary vertices together (onto a corner of the reference boundary,
    # or into a crease): a last collapse pass removes the edges it made too short.
    v, f, _ = _collapse_short_edges(v, f, low, high)
    v, f = _remove_ears(v, f)
    for _ in range(10):  # Delaunay flips remove the flat triangles that are left
        f, flips = _flip_edges(v, f, delaunay=True)
        if flips == 0:
            break
    return v, f
