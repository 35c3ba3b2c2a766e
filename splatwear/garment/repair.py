"""Repairing garment meshes as people have them, before anything else is done with them.

CAD exports carry duplicate vertices, slivers and seams where three panels meet; scans carry
zero-area faces, holes, stray pieces, a second wall and millions of triangles. :func:`repair_mesh`
turns such a :class:`~splatwear.garment.mesh_io.SourceMesh` (file units) into one surface the
import can place, in this order:

1. **weld** vertices nearer than ``importer.weld_distance`` (m; at least 1e-7 of the extent):
   UV seams, per-face exports and near-duplicates become one surface;
2. **decimate** a mesh of more than ``importer.working_triangles`` by surface clustering (connected
   patches about a spacing apart, grown along the surface; positions, colours averaged per patch,
   corner UVs kept);
3. **drop** zero-area (collinear, repeated-vertex) and duplicate triangles; **split** boundary
   edges at the T-junction vertices lying on them (a crack along a seam);
4. **split** non-manifold edges (3+ triangles: the two that continue each other most smoothly
   stay joined, the others get their own copy of the edge) and bow-tie vertices (one vertex
   per fan of triangles);
5. **drop** small loose pieces (under ``min_piece_fraction`` of the area) and **inner shells**
   (a piece lying within ``inner_shell_distance`` of a larger one: a scan's double wall);
6. make the **winding** consistent (dropping what a non-orientable piece leaves conflicting);
7. **close** tiny holes (simple boundary loops shorter than ``max_hole_perimeter`` and than half
   the longest opening) with a fan around the loop's centroid.

Each step's count is in :class:`Repairs` (one summary line for the user). Only a mesh with
nothing usable left is refused (:class:`~splatwear.errors.InputError`, with the reason): no
valid triangle, or a closed surface (no opening to put it on by).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from splatwear.config import ImportConfig
from splatwear.core import triangle_areas, triangle_normals
from splatwear.errors import InputError
from splatwear.garment.geometry import SurfaceProjector, boundary_edges, boundary_loops, compact, connected_components, unique_edges

__all__ = ["Repairs", "repair_mesh", "weld", "cluster_decimate", "split_t_junctions", "split_non_manifold", "close_small_holes"]


@dataclass
class Repairs:
    """What :func:`repair_mesh` changed: counts (0: nothing), ``decimated_from`` the triangle
    count before decimation (0: not decimated), ``first_split`` where the first non-manifold edge
    or bow-tie vertex was (file units)."""

    merged_vertices: int = 0
    decimated_from: int = 0
    decimated_to: int = 0
    zero_area: int = 0
    duplicates: int = 0
    t_junctions: int = 0
    non_manifold_edges: int = 0
    split_vertices: int = 0
    dropped_fin_triangles: int = 0
    small_pieces: int = 0
    small_piece_triangles: int = 0
    inner_shells: int = 0
    inner_shell_triangles: int = 0
    closed_holes: int = 0
    flipped: int = 0
    unorientable: int = 0
    first_split: str = ""

    def line(self) -> str:
        """One summary line, e.g. ``repairs: merged 120 duplicate vertices, dropped 30 zero-area triangles``."""
        split_what = (f"{_count(self.non_manifold_edges, 'non-manifold edge')} (3+ triangles; the first at {self.first_split}): "
                      f"{_count(self.split_vertices, 'vertex', 'vertices')} split, one per fan of triangles") if self.non_manifold_edges else (
                      f"{_count(self.split_vertices, 'bow-tie vertex', 'bow-tie vertices')} (the first at {self.first_split}), one per fan of triangles")  # fmt: skip
        parts = [
            self.merged_vertices and f"merged {_count(self.merged_vertices, 'duplicate vertex', 'duplicate vertices')}",
            self.decimated_from and f"decimated {self.decimated_from:,} → {self.decimated_to:,} triangles",
            self.zero_area and f"dropped {_count(self.zero_area, 'zero-area triangle')}",
            self.duplicates and f"dropped {_count(self.duplicates, 'duplicate triangle')}",
            self.t_junctions and f"closed {_count(self.t_junctions, 'T-junction crack')} (an edge split at the vertex on it)",
            self.split_vertices + self.non_manifold_edges and f"split {split_what}",
            self.dropped_fin_triangles and f"dropped {_count(self.dropped_fin_triangles, 'triangle')} left on non-manifold edges",
            self.small_pieces and f"dropped {_count(self.small_pieces, 'small loose piece')} ({_count(self.small_piece_triangles, 'triangle')})",
            self.inner_shells and f"dropped {_count(self.inner_shells, 'inner shell')} ({_count(self.inner_shell_triangles, 'triangle')})",
            self.closed_holes and f"closed {_count(self.closed_holes, 'small hole')}",
            self.flipped and f"made the winding consistent ({_count(self.flipped, 'triangle')} flipped)",
            self.unorientable and f"dropped {_count(self.unorientable, 'triangle')} of non-orientable pieces",
        ]
        return "repairs: " + (", ".join(p for p in parts if p) or "none needed")

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def _count(n: int, one: str, many: str | None = None) -> str:
    return f"{n:,} {one if n == 1 else (many or one + 's')}"


# --------------------------------------------------------------------------- weld
def weld(v: np.ndarray, f: np.ndarray, colours: np.ndarray | None, tolerance: float) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, int]:
    """Join vertices nearer than ``tolerance`` (file units): each group of near vertices (by a
    KD-tree, then a rounding grid) becomes its first vertex. Triangle order and corners are
    kept. Returns (vertices, triangles, colours, vertices merged)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components as components
    from scipy.spatial import cKDTree

    tolerance = max(tolerance, 1e-300)
    near = cKDTree(v).query_pairs(tolerance, output_type="ndarray")
    if len(near):  # each group of near vertices onto its first one's position
        _, group = components(coo_matrix((np.ones(len(near)), (near[:, 0], near[:, 1])), shape=(len(v), len(v))), directed=False)
        leader = np.full(group.max() + 1, len(v))
        np.minimum.at(leader, group, np.arange(len(v)))
        v = v[leader[group]]
    key = np.round((v - v.min(axis=0)) / tolerance).astype(np.int64)
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.ravel()
    return v[first], inverse[f], None if colours is None else colours[first], len(v) - len(first)


# --------------------------------------------------------------------------- decimate
def _surface_regions(v: np.ndarray, f: np.ndarray, edges: np.ndarray, spacing: float) -> np.ndarray:
    """(V,) region of each vertex: seeds about ``spacing`` apart (one per piece of surface in each
    cube of that side: the vertex nearest the cube's centre), each vertex joining the seed nearest
    along the surface (Dijkstra over the mesh edges from all seeds at once), so a region is one
    connected patch and two sheets close together (a sleeve's front and back) never share one."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components as components, dijkstra

    origin = v.min(axis=0)
    key = np.floor((v - origin) / spacing).astype(np.int64)
    _, cell = np.unique(key, axis=0, return_inverse=True)
    cell = cell.ravel()
    inside = edges[cell[edges[:, 0]] == cell[edges[:, 1]]]  # edges within one cube join its pieces
    n = len(v)
    _, piece = components(coo_matrix((np.ones(len(inside)), (inside[:, 0], inside[:, 1])), shape=(n, n)), directed=False)
    off_centre = np.linalg.norm(v - (origin + (key + 0.5) * spacing), axis=1)
    order = np.lexsort((off_centre, piece))
    seeds = order[np.r_[True, piece[order][1:] != piece[order][:-1]]]  # per piece of a cube, the vertex nearest its centre
    length = np.linalg.norm(v[edges[:, 0]] - v[edges[:, 1]], axis=1)
    length = np.maximum(length, 1e-9 * spacing)  # a zero weight would be no edge
    graph = coo_matrix((length, (edges[:, 0], edges[:, 1])), shape=(n, n)).tocsr()
    _, _, source = dijkstra(graph, directed=False, indices=seeds, min_only=True, return_predecessors=True)
    rank = np.full(n, -1, dtype=np.int64)
    rank[seeds] = np.arange(len(seeds))
    return rank[source]


def cluster_decimate(v: np.ndarray, f: np.ndarray, corner_uv: np.ndarray | None, colours: np.ndarray | None, target: int):
    """Decimation by surface clustering to about ``target`` triangles (at most 1.25 × it), the
    dual of a Voronoi partition on the surface (as ACVD): vertices are grouped in connected
    patches about a spacing apart (:func:`_surface_regions`), each patch becomes one vertex (mean
    position and colour, of its boundary vertices where it has some, so openings do not shrink),
    and each triangle whose corners lie in three patches becomes one triangle (its winding and
    corner UVs kept; one per triple of patches). Patches that follow the surface leave no cracks
    where a cubic grid's cells cut across it. The spacing is sized from the area (~1.5 area / h²
    seeds, two triangles each) and resized until the count lies within 0.6–1.25 × the target (at
    most six tries). Returns (vertices, triangles, corner UVs, colours)."""
    edges, _, _ = unique_edges(f)
    area = float(triangle_areas(v, f).sum())
    spacing = np.sqrt(3.0 * area / max(target, 1))
    for _ in range(6):
        label = _surface_regions(v, f, edges, spacing)
        g = label[f]
        keep = (g[:, 0] != g[:, 1]) & (g[:, 1] != g[:, 2]) & (g[:, 2] != g[:, 0])
        count = len(np.unique(np.sort(g[keep], axis=1), axis=0))
        if 0.6 * target <= count <= 1.25 * target:
            break
        spacing *= np.sqrt(count / target)  # a noisy scan's area overstates its size: the first spacing can be too large
    n = label.max() + 1
    on_boundary = np.zeros(len(v), dtype=bool)
    on_boundary[boundary_edges(f).ravel()] = True
    cell_on_boundary = np.bincount(label, weights=on_boundary, minlength=n) > 0
    counted = (on_boundary | ~cell_on_boundary[label]).astype(np.float64)  # a cell with boundary vertices: their mean (the hem stays put)
    weight = np.bincount(label, weights=counted, minlength=n)[:, None]
    merged = np.stack([np.bincount(label, weights=counted * v[:, k], minlength=n) for k in range(3)], axis=1) / weight
    merged_colours = None
    if colours is not None:
        merged_colours = np.stack([np.bincount(label, weights=counted * colours[:, k], minlength=n) for k in range(3)], axis=1) / weight
    _, first, inverse, support = np.unique(np.sort(g[keep], axis=1), axis=0, return_index=True, return_inverse=True, return_counts=True)
    order = np.argsort(first)
    chosen = np.flatnonzero(keep)[first[order]]
    folded = np.einsum("ij,ij->i", triangle_normals(merged, g[chosen]), triangle_normals(v, f[chosen])) <= 0.0  # turned over by the merge
    chosen = chosen[~folded]
    junk = _cluster_junk(g[chosen], support[order][~folded])
    chosen = chosen[~junk]
    return merged, g[chosen], None if corner_uv is None else corner_uv[chosen], merged_colours


def _cluster_junk(f: np.ndarray, support: np.ndarray) -> np.ndarray:
    """(F,) bool: clustered triangles to drop. Where cells meet at a corner, fine triangles there
    cross both diagonals, so clustering makes overlapping triangles (a tetrahedron's faces): two
    on one side of an edge, or 3+ on an edge. The most ``support`` (source triangles mapped onto
    them) marks the surface: on each side of an edge the most supported triangle, on each edge the
    two most supported are kept; a triangle kept by none of its crowded edges is dropped."""
    directed = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])  # row k · F + t: edge k of triangle t
    _, key = np.unique(directed, axis=0, return_inverse=True)
    t = np.arange(len(directed)) % len(f)
    junk = _least_supported(key.ravel(), t, support, 1, len(f))  # two on one side of an edge overlap
    _, face_edge, count = unique_edges(f)
    t, k = np.nonzero((count[face_edge] > 2) & ~junk[:, None])
    return junk | _least_supported(face_edge[t, k], t, support, 2, len(f))


def _least_supported(edge: np.ndarray, t: np.ndarray, support: np.ndarray, keep: int, n: int) -> np.ndarray:
    """(n,) bool: triangles ``t`` (one entry per edge of theirs in ``edge``) that are among the
    ``keep`` most supported of none of their edges that have more than ``keep`` triangles."""
    order = np.lexsort((-support[t], edge))  # by edge, most supported first
    t, edge = t[order], edge[order]
    start = np.searchsorted(edge, edge)
    crowded = (np.searchsorted(edge, edge, side="right") - start) > keep
    kept = np.zeros(n, dtype=bool)
    kept[t[crowded & (np.arange(len(edge)) - start < keep)]] = True
    on_crowded = np.zeros(n, dtype=bool)
    on_crowded[t[crowded]] = True
    return on_crowded & ~kept


# --------------------------------------------------------------------------- T-junctions
def _t_junctions(v: np.ndarray, f: np.ndarray, tolerance: float) -> list[tuple[int, int, list[tuple[float, int]]]]:
    """(triangle, local edge k, [(t along the edge, vertex), …]) for boundary edges with boundary
    vertices of other triangles lying on them (within ``tolerance``, strictly between the ends):
    a crack where one side of a seam has a vertex the other lacks. One edge per triangle."""
    from scipy.spatial import cKDTree

    _, face_edge, count = unique_edges(f)
    t, k = np.nonzero(count[face_edge] == 1)
    if not len(t):
        return []
    ends = np.stack([f[t, k], f[t, (k + 1) % 3]], axis=1)
    on_boundary = np.unique(ends)
    tree = cKDTree(v[on_boundary])
    a, b = v[ends[:, 0]], v[ends[:, 1]]
    half = 0.5 * np.linalg.norm(b - a, axis=1)
    near = tree.query_ball_point(0.5 * (a + b), half + tolerance)
    found, seen = [], set()
    for i, candidates in enumerate(near):
        if t[i] in seen or len(candidates) <= 2:
            continue
        w = on_boundary[np.asarray(candidates)]
        w = w[(w != ends[i, 0]) & (w != ends[i, 1])]
        ab = b[i] - a[i]
        s = (v[w] - a[i]) @ ab / max(float(ab @ ab), 1e-300)
        off = np.linalg.norm(a[i] + s[:, None] * ab - v[w], axis=1)
        on = (s > 1e-9) & (s < 1 - 1e-9) & (off <= tolerance)
        if on.any():
            seen.add(int(t[i]))
            found.append((int(t[i]), int(k[i]), sorted(zip(s[on].tolist(), w[on].tolist()))))
    return found


def split_t_junctions(v: np.ndarray, f: np.ndarray, corner_uv: np.ndarray | None, tolerance: float, rounds: int = 3):
    """Close T-junction cracks: a boundary edge with another triangle's vertex on it is split at
    that vertex (the triangle becomes a fan from its opposite corner; corner UVs interpolated along
    the edge), so both sides of the seam share it. Returns (triangles, corner UVs, edges split)."""
    split = 0
    for _ in range(rounds):
        found = _t_junctions(v, f, tolerance)
        if not found:
            break
        drop = np.zeros(len(f), dtype=bool)
        new_f, new_uv = [], []
        for tri, k, points in found:
            a, b, c = f[tri, k], f[tri, (k + 1) % 3], f[tri, (k + 2) % 3]
            chain = [a] + [w for _, w in points] + [b]
            new_f += [(chain[j], chain[j + 1], c) for j in range(len(chain) - 1)]
            if corner_uv is not None:
                ua, ub, uc = corner_uv[tri, k], corner_uv[tri, (k + 1) % 3], corner_uv[tri, (k + 2) % 3]
                along = [ua] + [ua + s * (ub - ua) for s, _ in points] + [ub]
                new_uv += [(along[j], along[j + 1], uc) for j in range(len(along) - 1)]
            drop[tri] = True
        split += len(found)
        f = np.concatenate([f[~drop], np.asarray(new_f, dtype=np.int64)])
        if corner_uv is not None:
            corner_uv = np.concatenate([corner_uv[~drop], np.asarray(new_uv, dtype=np.float64)])
    return f, corner_uv, split


# --------------------------------------------------------------------------- non-manifold edges and bow-ties
def _side_pairs(v: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, ...]:
    """The joined sides of every edge as (t1, k1, t2, k2): local edge k of triangle t (corners k,
    k + 1). An edge of two triangles joins them; on an edge of three or more, the pair that
    continues each other most smoothly (normals, the second's as wound consistently with the
    first, most aligned) is joined and the others are left on their own."""
    _, face_edge, count = unique_edges(f)
    t, k = np.nonzero(count[face_edge] >= 2)
    e = face_edge[t, k]
    order = np.argsort(e, kind="stable")
    t, k, e = t[order], k[order], e[order]
    two = count[e] == 2
    (t1, t2), (k1, k2) = t[two].reshape(-1, 2).T, k[two].reshape(-1, 2).T
    many = np.flatnonzero(~two)
    if len(many):
        normals = triangle_normals(v, f)
        extra = [[], [], [], []]
        starts = many[np.r_[True, e[many][1:] != e[many][:-1]]]
        for s in starts:
            sides = np.arange(s, s + count[e[s]])
            ts, ks = t[sides], k[sides]
            start = f[ts, ks]  # the vertex each side starts the edge at
            best, pair = -np.inf, (0, 1)
            for i in range(len(sides)):
                for j in range(i + 1, len(sides)):
                    sign = 1.0 if start[i] != start[j] else -1.0  # same start: wound against each other
                    score = sign * float(normals[ts[i]] @ normals[ts[j]])
                    if score > best:
                        best, pair = score, (i, j)
            for lst, val in zip(extra, (ts[pair[0]], ks[pair[0]], ts[pair[1]], ks[pair[1]])):
                lst.append(val)
        t1, k1, t2, k2 = (np.concatenate([a, np.asarray(b, dtype=np.int64)]) for a, b in zip((t1, k1, t2, k2), extra))
    return t1, k1, t2, k2


def _split_fans(v: np.ndarray, f: np.ndarray, colours: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray]:
    """Give each fan of triangles around a vertex (triangles joined through the edges
    :func:`_side_pairs` joins) its own vertex: the first fan keeps the vertex, every other gets
    a copy (same position and colour). Returns (vertices, triangles, colours, the split vertices)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components as components

    t1, k1, t2, k2 = _side_pairs(v, f)
    same = f[t1, k1] == f[t2, k2]  # both sides start the edge at the same vertex (inconsistent winding)
    c1, c1n = 3 * t1 + k1, 3 * t1 + (k1 + 1) % 3
    c2, c2n = 3 * t2 + k2, 3 * t2 + (k2 + 1) % 3
    rows = np.concatenate([c1, c1n])
    cols = np.concatenate([np.where(same, c2, c2n), np.where(same, c2n, c2)])  # the corner at the same vertex across the edge
    corners = 3 * len(f)
    _, fan = components(coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(corners, corners)), directed=False)
    vertex = f.ravel()
    pairs, corner_pair = np.unique(np.stack([vertex, fan], axis=1), axis=0, return_inverse=True)
    extra = np.r_[False, pairs[1:, 0] == pairs[:-1, 0]]  # a vertex's fans after its first
    if not extra.any():
        return v, f, colours, np.zeros(0, dtype=np.int64)
    index = pairs[:, 0].copy()
    index[extra] = len(v) + np.arange(int(extra.sum()))
    v = np.concatenate([v, v[pairs[extra, 0]]])
    colours = None if colours is None else np.concatenate([colours, colours[pairs[extra, 0]]])
    return v, index[corner_pair.ravel()].reshape(f.shape), colours, np.unique(pairs[extra, 0])


def split_non_manifold(v: np.ndarray, f: np.ndarray, colours: np.ndarray | None, rounds: int = 3):
    """Split non-manifold edges and bow-tie vertices (:func:`_split_fans`, repeated while an edge
    of 3+ triangles is left, at most ``rounds`` times); triangles still on such an edge after that
    are dropped. Returns (vertices, triangles, colours, kept (F,) bool of the input triangles,
    non-manifold edges at the start, vertices split, position of the first non-manifold edge or split vertex)."""
    _, _, count = unique_edges(f)
    edges_at_start = int((count > 2).sum())
    first = None
    if edges_at_start:
        e, _, _ = unique_edges(f)
        first = v[e[np.flatnonzero(count > 2)[0]]].mean(axis=0)
    split_total = 0
    for _ in range(rounds):
        v, f, colours, split = _split_fans(v, f, colours)
        split_total += len(split)
        if first is None and len(split):
            first = v[split[0]]
        _, face_edge, count = unique_edges(f)
        if not (count > 2).any():
            break
    keep = np.ones(len(f), dtype=bool)
    _, face_edge, count = unique_edges(f)
    if (count > 2).any():  # keep the first two triangles of each edge still shared by more
        bad = np.flatnonzero((count[face_edge] > 2).any(axis=1))
        keep[bad[2:]] = False
    return v, f, colours, keep, edges_at_start, split_total, first


# --------------------------------------------------------------------------- pieces and holes
def _inner_shells(v: np.ndarray, f: np.ndarray, labels: np.ndarray, area: np.ndarray, distance: float) -> np.ndarray:
    """Pieces (labels) lying, 90 % of their vertices, within ``distance`` of a larger piece's
    surface: the inner wall of a double-walled scan, a lining glued to the shell."""
    order = np.argsort(-area)
    shells = []
    kept = [order[0]]
    for piece in order[1:]:
        if area[piece] <= 0:
            continue
        outer = np.isin(labels, kept)
        projector = SurfaceProjector(v, f[outer])
        points = v[np.unique(f[labels == piece])]
        q, _, _ = projector.project(points)
        if np.mean(np.linalg.norm(q - points, axis=1) < distance) >= 0.9:
            shells.append(piece)
        else:
            kept.append(piece)
    return np.asarray(shells, dtype=np.int64)


def close_small_holes(v: np.ndarray, f: np.ndarray, corner_uv: np.ndarray | None, colours: np.ndarray | None, max_perimeter: float):
    """Fill simple boundary loops (no vertex visited twice) shorter than ``max_perimeter`` (file
    units) and than half the longest loop (so a garment's openings stay open) with a fan of
    triangles around a new vertex at the loop's centroid (UV and colour: the loop's mean; fan
    triangles of zero area, across a slit, are left out). Returns (vertices, triangles, corner
    UVs, colours, holes closed)."""
    loops = boundary_loops(f)
    if len(loops) < 2:
        return v, f, corner_uv, colours, 0
    perimeter = np.array([np.linalg.norm(v[loop] - v[np.roll(loop, -1)], axis=1).sum() for loop in loops])
    simple = [len(np.unique(loop)) == len(loop) and len(np.unique(v[loop], axis=0)) >= 3 for loop in loops]  # through no vertex twice, not a slit
    small = [loop for loop, p, ok in zip(loops, perimeter, simple) if ok and p < max_perimeter and p < 0.5 * perimeter.max()]
    if not small:
        return v, f, corner_uv, colours, 0
    vertex_uv = None
    if corner_uv is not None:
        vertex_uv = np.zeros((len(v), 2))
        vertex_uv[f.ravel()] = corner_uv.reshape(-1, 2)
    new_v, new_f, new_uv, new_c = [], [], [], []
    for loop in small:
        centre = len(v) + len(new_v)
        new_v.append(v[loop].mean(axis=0))
        nxt = np.roll(loop, -1)
        tris = np.stack([nxt, loop, np.full(len(loop), centre)], axis=1)  # the boundary edge loop→nxt reversed
        new_f.append(tris)
        if vertex_uv is not None:
            c_uv = vertex_uv[loop].mean(axis=0)
            new_uv.append(np.stack([vertex_uv[nxt], vertex_uv[loop], np.broadcast_to(c_uv, (len(loop), 2))], axis=1))
        if colours is not None:
            new_c.append(colours[loop].mean(axis=0))
    v = np.concatenate([v, np.array(new_v)])
    fill = np.concatenate(new_f)
    flat = triangle_areas(v, fill) <= 1e-12 * float(np.ptp(v, axis=0).max()) ** 2  # across a slit's two coincident sides
    f = np.concatenate([f, fill[~flat]])
    corner_uv = None if corner_uv is None else np.concatenate([corner_uv, np.concatenate(new_uv)[~flat]])
    colours = None if colours is None else np.concatenate([colours, np.array(new_c)])
    return v, f, corner_uv, colours, len(small)


# --------------------------------------------------------------------------- winding
def _consistent_winding(f: np.ndarray, corner_uv: np.ndarray | None) -> tuple[np.ndarray, np.ndarray | None, int]:
    """Flip triangles so that neighbours traverse their shared edge in opposite directions: a
    spanning forest over the interior edges (breadth-first from each piece's first triangle)
    carries a flip parity from triangle to triangle. Needs edges of at most two triangles.
    Returns (triangles, corner UVs, number flipped); a non-orientable piece keeps its conflicts."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import breadth_first_order, connected_components as components

    _, face_edge, count = unique_edges(f)
    t, k = np.nonzero(count[face_edge] == 2)
    order = np.argsort(face_edge[t, k], kind="stable")
    (t1, t2), (k1, k2) = t[order].reshape(-1, 2).T, k[order].reshape(-1, 2).T
    if not len(t1):
        return f, corner_uv, 0
    same = (f[t1, k1] == f[t2, k2]).astype(np.int8)  # both start the edge at the same vertex: one must flip
    n = len(f)
    graph = coo_matrix((np.ones(2 * len(t1)), (np.r_[t1, t2], np.r_[t2, t1])), shape=(n, n)).tocsr()
    parity_of = {}
    for a, b, s in zip(t1, t2, same):
        parity_of[(a, b)] = parity_of[(b, a)] = s
    flip = np.zeros(n, dtype=np.int8)
    _, piece = components(graph, directed=False)
    roots = np.unique(piece, return_index=True)[1]
    for root in roots:
        nodes, parent = breadth_first_order(graph, root, directed=False)
        for node in nodes[1:]:
            p = parent[node]
            flip[node] = flip[p] ^ parity_of[(p, node)]
    flipped = flip.astype(bool)
    if flipped.sum() > n / 2:  # keep the majority's orientation
        flipped = ~flipped
    if not flipped.any():
        return f, corner_uv, 0
    f = f.copy()
    f[flipped] = f[flipped][:, ::-1]
    if corner_uv is not None:
        corner_uv = corner_uv.copy()
        corner_uv[flipped] = corner_uv[flipped][:, ::-1]
    return f, corner_uv, int(flipped.sum())


def _winding_conflicts(f: np.ndarray) -> np.ndarray:
    """(F,) bool: the second of each pair of triangles that traverse an edge the same way (what
    :func:`_consistent_winding` cannot fix on a non-orientable piece)."""
    directed = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])  # row k · F + t: edge k of triangle t
    _, first = np.unique(directed, axis=0, return_index=True)
    repeated = np.ones(len(directed), dtype=bool)
    repeated[first] = False
    out = np.zeros(len(f), dtype=bool)
    out[np.flatnonzero(repeated) % len(f)] = True
    return out


# --------------------------------------------------------------------------- all of it
def repair_mesh(mesh, config: ImportConfig, metres_per_unit: float):
    """Repair a :class:`~splatwear.garment.mesh_io.SourceMesh` (file units, ``metres_per_unit``
    metres each) as the module docstring says. Returns (the repaired SourceMesh, :class:`Repairs`);
    raises :class:`InputError` when nothing usable is left."""
    path = mesh.path
    v, f, uv, colours = mesh.vertices, mesh.triangles, mesh.corner_uv, mesh.vertex_colours
    r = Repairs()
    extent = max(float(np.ptp(v, axis=0).max()), 1e-12)
    v, f, colours, r.merged_vertices = weld(v, f, colours, max(1e-7 * extent, config.weld_distance / metres_per_unit))
    if len(f) > config.working_triangles:
        r.decimated_from = len(f)
        v, f, uv, colours = cluster_decimate(v, f, uv, colours, config.working_triangles)
        r.decimated_to = len(f)

    repeated = (f[:, 0] == f[:, 1]) | (f[:, 1] == f[:, 2]) | (f[:, 2] == f[:, 0])
    zero = repeated | (triangle_areas(v, f) <= 1e-12 * extent**2)
    _, first = np.unique(np.sort(f, axis=1), axis=0, return_index=True)
    duplicate = np.ones(len(f), dtype=bool)
    duplicate[first] = False
    duplicate &= ~zero
    r.zero_area, r.duplicates = int(zero.sum()), int(duplicate.sum())
    keep = ~(zero | duplicate)
    if not keep.any():
        raise InputError(path, f"has no usable triangles: all {len(f)} are degenerate (zero area or a repeated vertex)")
    f, uv = f[keep], None if uv is None else uv[keep]
    f, uv, r.t_junctions = split_t_junctions(v, f, uv, max(1e-7 * extent, config.weld_distance / metres_per_unit))

    v, f, colours, keep, r.non_manifold_edges, split, first_split = split_non_manifold(v, f, colours)
    r.split_vertices = split
    if first_split is not None:
        r.first_split = "(" + ", ".join(f"{x:.4g}" for x in first_split) + ") in the file's units"
    r.dropped_fin_triangles = int((~keep).sum())
    f, uv = f[keep], None if uv is None else uv[keep]

    labels = connected_components(len(v), f)
    area = np.bincount(labels, weights=triangle_areas(v, f))
    small = area < config.min_piece_fraction * area.sum()
    shells = _inner_shells(v, f, labels, np.where(small, 0.0, area), config.inner_shell_distance / metres_per_unit) if (~small).sum() > 1 else []
    drop_small, drop_shell = small[labels], np.isin(labels, shells)
    r.small_pieces, r.small_piece_triangles = int(small.sum()), int(drop_small.sum())
    r.inner_shells, r.inner_shell_triangles = len(shells), int(drop_shell.sum())
    keep = ~(drop_small | drop_shell)
    f, uv, labels = f[keep], None if uv is None else uv[keep], labels[keep]
    _, face_edge, count = unique_edges(f)
    if not (count[face_edge[labels == np.argmax(area)]] == 1).any():
        raise InputError(path, "is closed (no boundary edge: no neck, hem or sleeve opening), so it cannot be put on: cut the openings in your modelling tool")

    f, uv, r.flipped = _consistent_winding(f, uv)
    unoriented = _winding_conflicts(f)  # a non-orientable piece (a Möbius strip, decimation debris)
    r.unorientable = int(unoriented.sum())
    f, uv = f[~unoriented], None if uv is None else uv[~unoriented]
    v, f, uv, colours, r.closed_holes = close_small_holes(v, f, uv, colours, config.max_hole_perimeter / metres_per_unit)
    v, f, used = compact(v, f)
    colours = None if colours is None else colours[used]
    return dataclasses.replace(mesh, vertices=v, triangles=f, corner_uv=uv, vertex_colours=colours), r
