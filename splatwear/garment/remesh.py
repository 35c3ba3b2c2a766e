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
   relaxation squeezed, and :func:`improve_slivers` removes what is left under a minimum
   angle: sliver collapses that must raise the local minimum angle, flips and guarded
   smoothing, in a bounded number of rounds);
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

from splatwear.core import triangle_areas, vertex_normals
from splatwear.garment.geometry import (
    SurfaceProjector,
    boundary_edges,
    closest_points_on_segments,
    compact,
    triangle_angles,
    unique_edges,
)
from splatwear.progress import progress

__all__ = ["isotropic_remesh", "improve_slivers", "drop_slivers", "tangential_relax", "surface_projection", "target_edge_length", "boundary_vertex_mask"]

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


def _min_angle(p0: np.ndarray, p1: np.ndarray, p2: np.ndarray) -> float:
    """Smallest interior angle (radians) of one triangle."""
    return min(_angle(p0, p1, p2), _angle(p1, p2, p0), _angle(p2, p0, p1))


class _CollapseState:
    """Incidence bookkeeping for a sequence of edge collapses on (v, f), in place."""

    def __init__(self, v: np.ndarray, f: np.ndarray):
        self.v = v.copy()
        self.f = f.copy()
        self.on_boundary = boundary_vertex_mask(len(v), f)
        self.faces_of: list[set[int]] = [set() for _ in range(len(v))]
        for i, tri in enumerate(self.f):
            for x in tri:
                self.faces_of[x].add(i)
        self.alive = np.ones(len(f), dtype=bool)

    def neighbours(self, x: int) -> set[int]:
        out: set[int] = set()
        for fi in self.faces_of[x]:
            out.update(int(y) for y in self.f[fi])
        out.discard(x)
        return out

    def plan(self, a: int, b: int) -> tuple[int, int, np.ndarray, set[int]] | None:
        """(keep, gone, target position, shared faces) of collapsing edge a–b, or None when the
        edge is gone or the collapse would break the boundary or the manifold (link condition)."""
        v, on_boundary = self.v, self.on_boundary
        shared = self.faces_of[a] & self.faces_of[b]
        if not shared:
            return None  # the edge no longer exists
        boundary_edge = len(shared) == 1
        if on_boundary[a] and on_boundary[b] and not boundary_edge:
            return None
        if on_boundary[b] and not on_boundary[a]:
            keep, gone, target = b, a, v[b].copy()
        elif on_boundary[a] and not on_boundary[b]:
            keep, gone, target = a, b, v[a].copy()
        else:
            keep, gone, target = a, b, 0.5 * (v[a] + v[b])
        opposite: set[int] = set()
        for fi in shared:
            opposite.update(int(y) for y in self.f[fi])
        opposite -= {a, b}
        na, nb = self.neighbours(keep), self.neighbours(gone)
        if (na & nb) != opposite:
            return None
        # Boundary vertices with only boundary neighbours left would make a dangling triangle.
        if boundary_edge and len((na | nb) - {a, b}) < 2:
            return None
        return keep, gone, target, shared

    def moved_triangles(self, keep: int, gone: int, target: np.ndarray, shared: set[int]):
        """(before, after) corner positions of the triangles a collapse moves."""
        for fi in (self.faces_of[keep] | self.faces_of[gone]) - shared:
            tri = [int(y) for y in self.f[fi]]
            yield [self.v[y] for y in tri], [target if y in (keep, gone) else self.v[y] for y in tri]

    def apply(self, keep: int, gone: int, target: np.ndarray, shared: set[int]) -> None:
        for fi in shared:
            self.alive[fi] = False
            for y in self.f[fi]:
                self.faces_of[int(y)].discard(fi)
        for fi in list(self.faces_of[gone]):
            self.f[fi][self.f[fi] == gone] = keep
            self.faces_of[keep].add(fi)
        self.faces_of[gone] = set()
        self.v[keep] = target
        self.on_boundary[keep] = self.on_boundary[keep] or self.on_boundary[gone]

    def result(self) -> tuple[np.ndarray, np.ndarray]:
        v, f, _ = compact(self.v, self.f, self.alive)
        return v, f


def _folds(before: list[np.ndarray], after: list[np.ndarray]) -> bool:
    """Whether moving a triangle from ``before`` to ``after`` flips it, turns it by more than
    ~73° or makes it degenerate."""
    n0, n1 = _normal(*before), _normal(*after)
    l0, l1 = _len(n0), _len(n1)
    return l1 < 1e-12 or _dot(n0, n1) < 0.3 * l0 * l1


def _collapse_short_edges(v: np.ndarray, f: np.ndarray, low: float, high: float, show_progress: bool | None = False) -> tuple[np.ndarray, np.ndarray, int]:
    """Collapse edges shorter than ``low``, shortest first, where the collapse keeps the mesh
    manifold and its boundary, creates no edge longer than ``high`` and folds no triangle.
    ``show_progress``: a bar over the short edges (see :func:`splatwear.progress.progress`)."""
    state = _CollapseState(v, f)
    edges, _, _ = unique_edges(f)
    length = np.linalg.norm(v[edges[:, 0]] - v[edges[:, 1]], axis=1)
    order = np.argsort(length)
    short = order[: np.searchsorted(length[order], low)]
    collapsed = 0
    for e in progress(short, "remeshing: collapsing short edges", enabled=show_progress):
        a, b = int(edges[e, 0]), int(edges[e, 1])
        if _len(state.v[a] - state.v[b]) >= low:
            continue
        plan = state.plan(a, b)
        if plan is None:
            continue
        keep, gone, target, shared = plan
        # A tiny edge (< L/10) barely changes the geometry when collapsed: only the topology
        # checks apply. Otherwise no edge may grow beyond 4/3 L (longer ones may stay as long)
        # and no triangle of the two rings may flip or become degenerate.
        if _len(state.v[a] - state.v[b]) >= 0.125 * low:
            na, nb = state.neighbours(keep), state.neighbours(gone)
            if any(
                _len(state.v[w] - target) > max(high, _len(state.v[w] - state.v[keep]) if w in na else 0.0, _len(state.v[w] - state.v[gone]) if w in nb else 0.0)
                for w in (na | nb) - {a, b}
            ):
                continue
            if any(_folds(before, after) for before, after in state.moved_triangles(*plan)):
                continue
        state.apply(*plan)
        collapsed += 1
    v, f = state.result()
    return v, f, collapsed


def _collapse_slivers(v: np.ndarray, f: np.ndarray, threshold: float) -> tuple[np.ndarray, np.ndarray, int]:
    """Remove triangles whose smallest angle is under ``threshold`` (radians), worst first, by
    collapsing one of their edges (shortest first): a needle loses its short edge, a cap's
    obtuse corner merges into a neighbour. A collapse is taken only if every triangle it moves
    keeps a smallest angle above the sliver's and does not fold, so each one is a strict local
    improvement."""
    state = _CollapseState(v, f)
    worst = np.radians(triangle_angles(v, f).min(axis=1))
    collapsed = 0
    for fi in np.argsort(worst):
        if worst[fi] >= threshold:
            break
        if not state.alive[fi]:
            continue
        tri = [int(x) for x in state.f[fi]]
        p = [state.v[x] for x in tri]
        floor = _min_angle(*p)
        if floor >= threshold:
            continue  # improved by an earlier collapse
        pairs = sorted(((tri[k], tri[(k + 1) % 3]) for k in range(3)), key=lambda e: _len(state.v[e[0]] - state.v[e[1]]))
        for a, b in pairs:
            plan = state.plan(a, b)
            if plan is None:
                continue
            if all(not _folds(before, after) and _min_angle(*after) > floor for before, after in state.moved_triangles(*plan)):
                state.apply(*plan)
                collapsed += 1
                break
    v, f = state.result()
    return v, f, collapsed


def _smooth_slivers(v: np.ndarray, f: np.ndarray, project: Projection, threshold: float) -> tuple[np.ndarray, int]:
    """Move the interior corners of triangles under ``threshold`` (radians) towards the centroid
    of their neighbours (projected back onto the surface), keeping a move only where it raises
    the smallest angle of the vertex's triangles. Returns the vertices and the moves kept."""
    v = v.copy()
    worst = np.radians(triangle_angles(v, f).min(axis=1))
    on_boundary = boundary_vertex_mask(len(v), f)
    candidates = np.unique(f[worst < threshold])
    candidates = candidates[~on_boundary[candidates]]
    if not len(candidates):
        return v, 0
    faces_of = [[] for _ in range(len(v))]
    for fi, tri in enumerate(f):
        for x in tri:
            faces_of[int(x)].append(fi)
    kept = 0
    for x in candidates:
        ring = np.unique(f[faces_of[x]])
        ring = ring[ring != x]
        start = v[x].copy()
        before = min(_min_angle(*v[f[fi]]) for fi in faces_of[x])
        proposal = project((0.5 * start + 0.5 * v[ring].mean(axis=0))[None], np.zeros(1, dtype=bool))[0]
        v[x] = proposal
        if min(_min_angle(*v[f[fi]]) for fi in faces_of[x]) > before and not any(
            _folds([start if y == x else v[y] for y in f[fi]], list(v[f[fi]])) for fi in faces_of[x]
        ):
            kept += 1
        else:
            v[x] = start
    return v, kept


def improve_slivers(
    v: np.ndarray, f: np.ndarray, project: Projection, min_angle_deg: float, rounds: int = 20
) -> tuple[np.ndarray, np.ndarray]:
    """Final quality pass: rounds of sliver collapses, Delaunay flips and guarded smoothing
    until no triangle has an angle under ``min_angle_deg`` or a round changes nothing; at most
    ``rounds`` rounds, so it always terminates."""
    threshold = math.radians(min_angle_deg)
    for _ in range(rounds):
        if triangle_angles(v, f).min() >= min_angle_deg:
            break
        v, f, collapsed = _collapse_slivers(v, f, threshold)
        v, f = _remove_ears(v, f)
        f, flips = _flip_edges(v, f, delaunay=True)
        v, moved = _smooth_slivers(v, f, project, threshold)
        if collapsed + flips + moved == 0:
            break
    return v, f


def drop_slivers(v: np.ndarray, f: np.ndarray, min_angle_deg: float) -> tuple[np.ndarray, np.ndarray, int]:
    """The guard behind :func:`improve_slivers`: drop every triangle with an angle under
    ``min_angle_deg`` (or a NaN angle: zero-length edges) or a vanishing area (under 1e-6 of the
    median: it rounds to zero in float32) and the vertices no triangle uses any more, so that what is left passes the asset checks whatever the input. Returns
    (vertices, triangles, triangles dropped)."""
    area = triangle_areas(v, f)
    good = (triangle_angles(v, f).min(axis=1) >= min_angle_deg) & (area > 1e-6 * np.median(area))  # NaN compares False: dropped
    if good.all():
        return v, f, 0
    if not good.any():
        raise ValueError(f"every triangle has an angle under {min_angle_deg}°")
    v, f, _ = compact(v, f, good)
    return v, f, int((~good).sum())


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
    min_angle_deg: float = 15.0,
    show_progress: bool | None = False,
) -> tuple[np.ndarray, np.ndarray]:
    """Remesh towards uniform edges of length ``edge_length`` (m); see the module docstring.

    ``project`` defaults to :func:`surface_projection` of the input mesh. The final
    :func:`improve_slivers` pass removes triangles with an angle under ``min_angle_deg``.
    ``show_progress`` shows a bar over the first collapse pass, the long part for a fine input
    (see :func:`splatwear.progress.progress`; False: none).
    Returns (vertices (V', 3), triangles (F', 3)) with the input's orientation.
    """
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(triangles, dtype=np.int64)
    if project is None:
        project = surface_projection(v, f)
    low, high = 0.8 * edge_length, 4.0 / 3.0 * edge_length
    for iteration in range(iterations):
        v, f, _ = _split_long_edges(v, f, high)
        v, f, _ = _collapse_short_edges(v, f, low, high, show_progress if iteration == 0 else False)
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
    return improve_slivers(v, f, project, min_angle_deg)
