"""Slow, plain numpy references of the layer-resolution kernels (for tests on small inputs);
each has the name of the kernel in :mod:`splatwear.layers.kernels` it checks, less ``_kernel``.

- :func:`rasterize`: brute force per view and triangle, every pixel tested, all
  fragments of a pixel collected and sorted; the first k keys kept. Same exact coverage and
  depth definition as :mod:`splatwear.layers.kernels`.
- :func:`touched_tiles` / :func:`clear_tiles`: the rasterizer's per-(view, row, tile) coverage
  flags, and clearing the keys of the touched tiles of some views.
- :func:`mark_cells` / :func:`rig_triangles`: the proximity grid of ``LayerConfig.rig_proximity``
  (garment vertices' cells and their 26 neighbours) and the triangles the virtual views draw.
- :func:`algorithm1`: Algorithm 1 as docs/design.md reads it, with an explicit Python
  set ``bad`` and one step per line of the paper's pseudo-code.
- :func:`grow`: rings of same-layer, non-bad edge neighbours of visible triangles.
- :func:`in_front` / :func:`flood`: the triangles lying in front of a higher layer in one view,
  and ``bad`` spread over rings of such same-layer edge neighbours.
- :func:`levelset_project`: the level-set projection with brute-force closest points and
  the sign from the generalized winding number (exact for a closed mesh).
"""

from __future__ import annotations

import numpy as np

from splatwear.core import closest_points_on_triangles, triangle_normals

__all__ = ["project_vertices", "rasterize", "touched_tiles", "clear_tiles", "mark_cells", "rig_triangles", "algorithm1", "mark_visible", "winding_number", "levelset_project", "grow", "in_front", "flood"]

_SUB = 256
_DEPTH_SCALE = float(1 << 20)
_MAX_DEPTH = 4096.0
_LIMIT = float(1 << 19)
_TILE = 16  # kernels.TILE_WIDTH


def project_vertices(vertices, viewmat, proj, ortho: bool, near: float):
    """One view: fixed-point screen positions (N,) int64 ×2 and depths (N,) float64 (−1 invalid)."""
    v = np.asarray(vertices, dtype=np.float32).astype(np.float64)
    m = np.asarray(viewmat, dtype=np.float32).astype(np.float64)
    f = np.asarray(proj, dtype=np.float32).astype(np.float64)
    cam = v @ m[:3, :3].T + m[:3, 3]
    xc, yc, zc = cam[:, 0], cam[:, 1], cam[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = xc if ortho else xc / zc
        w = yc if ortho else yc / zc
    u = f[0] * u + f[2]
    w = f[1] * w + f[3]
    valid = (zc > near) & (zc < _MAX_DEPTH) & (np.abs(u) <= _LIMIT) & (np.abs(w) <= _LIMIT)
    sx = np.where(valid, np.floor(np.where(valid, u, 0.0) * _SUB + 0.5), 0).astype(np.int64)
    sy = np.where(valid, np.floor(np.where(valid, w, 0.0) * _SUB + 0.5), 0).astype(np.int64)
    sz = np.where(valid, zc, -1.0)
    return sx, sy, sz


def _owns(ax, ay, bx, by) -> int:
    dy, dx = by - ay, bx - ax
    return 0 if (dy > 0 or (dy == 0 and dx < 0)) else 1


def rasterize(vertices, triangles, viewmats, proj, ortho, resolution: int, layers: int, near: float = 0.01, active=None, split: int = 0) -> np.ndarray:
    """Keys (V, k, R, R) int64 (uint64 bit patterns, −1 empty): for every view and pixel all
    triangles are tested, the covered ones' keys sorted ascending, the first ``layers`` kept.
    With ``active`` (F,) uint8 bits, views with index < ``split`` test only the triangles with bit 1
    set, the others only those with bit 2."""
    tris = np.asarray(triangles, dtype=np.int64)
    n_views = len(viewmats)
    out = np.full((n_views, layers, resolution, resolution), -1, dtype=np.int64)
    centres = np.arange(resolution, dtype=np.int64) * _SUB + _SUB // 2
    py, px = np.meshgrid(centres, centres, indexing="ij")
    for view in range(n_views):
        sx, sy, sz = project_vertices(vertices, viewmats[view], proj[view], bool(ortho[view]), near)
        fragments: list[list[list[int]]] = [[[] for _ in range(resolution)] for _ in range(resolution)]
        for t, (a, b, c) in enumerate(tris):
            if active is not None and not int(active[t]) & (1 if view < split else 2):
                continue
            if sz[a] <= 0 or sz[b] <= 0 or sz[c] <= 0:
                continue
            p = [(sx[a], sy[a], sz[a]), (sx[b], sy[b], sz[b]), (sx[c], sy[c], sz[c])]
            area = (p[2][0] - p[0][0]) * (p[1][1] - p[0][1]) - (p[2][1] - p[0][1]) * (p[1][0] - p[0][0])
            if area == 0:
                continue
            if area < 0:
                p[1], p[2] = p[2], p[1]
                area = -area
            (x0, y0, z0), (x1, y1, z1), (x2, y2, z2) = p
            w0 = (px - x1) * (y2 - y1) - (py - y1) * (x2 - x1)
            w1 = (px - x2) * (y0 - y2) - (py - y2) * (x0 - x2)
            w2 = (px - x0) * (y1 - y0) - (py - y0) * (x1 - x0)
            inside = (w0 >= _owns(x1, y1, x2, y2)) & (w1 >= _owns(x2, y2, x0, y0)) & (w2 >= _owns(x0, y0, x1, y1))
            for yy, xx in zip(*np.nonzero(inside)):
                f0, f1, f2 = float(w0[yy, xx]), float(w1[yy, xx]), float(w2[yy, xx])
                if ortho[view]:
                    z = (f0 * z0 + f1 * z1 + f2 * z2) * (1.0 / float(area))
                else:
                    z = 1.0 / ((f0 * (1.0 / z0) + f1 * (1.0 / z1) + f2 * (1.0 / z2)) * (1.0 / float(area)))
                q = int(np.floor(z * _DEPTH_SCALE + 0.5))
                fragments[yy][xx].append((q << 32) | t)
        for yy in range(resolution):
            for xx in range(resolution):
                keys = sorted(fragments[yy][xx])[:layers]
                out[view, : len(keys), yy, xx] = keys
    return out


def touched_tiles(keys) -> np.ndarray:
    """(V, R, ⌈R / 16⌉) uint8 from keys (V, k, R, R): 1 where a tile of 16 pixels of a row holds
    a fragment (what ``rasterize_kernel`` flags in ``touched``)."""
    occupied = np.asarray(keys)[:, 0] != -1  # slot 0 is filled wherever a fragment landed
    v, r, w = occupied.shape
    tiles = -(-w // _TILE)
    padded = np.zeros((v, r, tiles * _TILE), dtype=bool)
    padded[:, :, :w] = occupied
    return padded.reshape(v, r, tiles, _TILE).any(axis=-1).astype(np.uint8)


def clear_tiles(keys, touched, view_ids) -> tuple[np.ndarray, np.ndarray]:
    """(keys, touched) after ``clear_tiles_kernel``: in each listed view every slot of the pixels
    of the touched tiles set to −1 (empty), and their flags to 0; the inputs are not modified."""
    keys, touched = np.array(keys, copy=True), np.array(touched, copy=True)
    for v in view_ids:
        for y, tile in zip(*np.nonzero(touched[v])):
            keys[v, :, y, tile * _TILE : (tile + 1) * _TILE] = -1
            touched[v, y, tile] = 0
    return keys, touched


def _cells(points, lo, cell: float, size: int) -> np.ndarray:
    """(N, 3) int64 grid cells of float32 points from ``lo`` in steps of ``cell`` m, clamped to the grid."""
    p = np.asarray(points, dtype=np.float32)
    return np.clip(np.floor((p - np.asarray(lo, dtype=np.float32)) / np.float32(cell)), 0, size - 1).astype(np.int64)


def mark_cells(vertices, vertex_ids, lo, cell: float, size: int) -> np.ndarray:
    """(size,)³ uint8: 1 in the cells of the listed vertices and the cells around them (27 each)."""
    grid = np.zeros((size, size, size), dtype=np.uint8)
    for c in _cells(np.asarray(vertices)[np.asarray(vertex_ids)], lo, cell, size):
        lo_c, hi_c = np.maximum(c - 1, 0), np.minimum(c + 2, size)
        grid[lo_c[0] : hi_c[0], lo_c[1] : hi_c[1], lo_c[2] : hi_c[2]] = 1
    return grid


def rig_triangles(vertices, triangles, triangle_layer, lo, cell: float, grid) -> np.ndarray:
    """(F,) uint8: 3 (both the virtual views and the user view draw it) for a garment triangle or a
    body triangle with a vertex in a marked cell of ``grid``, else 2 (the user view only)."""
    cells = _cells(vertices, lo, cell, len(grid))
    marked = np.asarray(grid)[cells[:, 0], cells[:, 1], cells[:, 2]] != 0
    near = marked[np.asarray(triangles, dtype=np.int64)].any(axis=1) | (np.asarray(triangle_layer) > 0)
    return np.where(near, 3, 2).astype(np.uint8)


def _to_camera_dirs(viewmat, proj, ortho: bool, resolution: int) -> np.ndarray:
    """(R, R, 3) unit world directions from each pixel's surface point towards the camera."""
    m = np.asarray(viewmat, dtype=np.float64)
    f = np.asarray(proj, dtype=np.float64)
    if ortho:
        ray = np.broadcast_to(np.array([0.0, 0.0, 1.0]), (resolution, resolution, 3))
    else:
        c = np.arange(resolution) + 0.5
        yy, xx = np.meshgrid(c, c, indexing="ij")
        ray = np.stack([(xx - f[2]) / f[0], (yy - f[3]) / f[1], np.ones_like(xx)], axis=-1)
    ray = ray / np.linalg.norm(ray, axis=-1, keepdims=True)
    return -(ray @ m[:3, :3])  # camera → world is Rᵀ: row-vector form ray·R


def algorithm1(keys, vertices, triangles, triangle_layer, viewmats, proj, ortho, depth_tolerance: float, normal_cos: float):
    """Algorithm 1 (docs/design.md's reading) on the rasterizer's keys (V, k, R, R); returns (processed top ids (V, R, R)
    int64, bad set as a Python set of triangle ids).

    for i = 1 … k−1:
        intra: in every view, pixel penetrating ⇔ layer[id₀] < layer[idᵢ] ∧ dᵢ − d₀ < ε_d
               ∧ nᵢ · to_camera > cos θ;  bad ← bad ∪ id₀[penetrating]
        inter: in every view, where id₀ ∈ bad ∧ layer[idᵢ] > layer[id₀]: (id, d)₀ ← (id, d)ᵢ
    """
    keys = np.moveaxis(np.asarray(keys, dtype=np.int64), 1, -1)  # (V, R, R, k)
    n_views, res, _, k = keys.shape
    empty = keys == -1
    ids = np.where(empty, -1, keys & 0xFFFFFFFF)
    q = np.where(empty, -1, keys >> 32)  # integer depth units (2⁻²⁰ m)
    eps_q = int(np.floor(depth_tolerance * _DEPTH_SCALE + 0.5))
    layer = np.asarray(triangle_layer, dtype=np.int64)
    normals = triangle_normals(np.asarray(vertices, dtype=np.float32).astype(np.float64), np.asarray(triangles, dtype=np.int64))
    facing = np.stack([
        np.sum(normals[np.maximum(ids[v], 0)] * _to_camera_dirs(viewmats[v], proj[v], bool(ortho[v]), res)[:, :, None, :], axis=-1)
        for v in range(n_views)
    ])
    id0, q0 = ids[..., 0].copy(), q[..., 0].copy()
    bad: set[int] = set()
    for i in range(1, k):
        idi, qi = ids[..., i], q[..., i]
        both = (id0 >= 0) & (idi >= 0)
        l0 = layer[np.maximum(id0, 0)]
        li = layer[np.maximum(idi, 0)]
        id_mask = both & (l0 < li)
        d_mask = (qi - q0) < eps_q
        n_mask = facing[..., i] > normal_cos
        bad |= set(int(t) for t in id0[id_mask & d_mask & n_mask])
        in_bad = np.isin(id0, np.fromiter(bad, dtype=np.int64, count=len(bad)))
        replace = both & in_bad & (li > l0)
        id0 = np.where(replace, idi, id0)
        q0 = np.where(replace, qi, q0)
    return id0, bad


def mark_visible(top_ids, num_triangles: int, keys=None, bad=None) -> np.ndarray:
    """(F,) bool: triangles appearing in a top-id map (R, R) (−1 = empty ignored). With the raw
    keys (k, R, R) of that view and the set ``bad`` (fall-through): where the top triangle is in
    ``bad``, the first triangle behind it (raw layers, in depth order) that is not in ``bad``."""
    out = np.zeros(num_triangles, dtype=bool)
    top = np.asarray(top_ids)
    for (y, x), t in np.ndenumerate(top):
        if t < 0:
            continue
        if bad is None or int(t) not in bad:
            out[t] = True
            continue
        raw = np.asarray(keys)[:, y, x]
        depth_top = None
        for key in raw:
            if key == -1:
                break
            tri = int(key & 0xFFFFFFFF)
            if tri == t and depth_top is None:
                depth_top = key
                continue
            if depth_top is not None and key > depth_top and tri not in bad:
                out[tri] = True
                break
    return out


def winding_number(vertices, triangles, points) -> np.ndarray:
    """(N,) generalized winding number of a triangle mesh at each point (1 inside a closed,
    outward-oriented mesh, 0 outside): Σ solid angles / 4π (Van Oosterom and Strackee)."""
    v = np.asarray(vertices, dtype=np.float64)[np.asarray(triangles, dtype=np.int64)]  # (F, 3, 3)
    r = v[None] - np.asarray(points, dtype=np.float64)[:, None, None, :]  # (N, F, 3, 3)
    a, b, c = r[:, :, 0], r[:, :, 1], r[:, :, 2]
    la, lb, lc = (np.linalg.norm(x, axis=-1) for x in (a, b, c))
    det = np.einsum("nfi,nfi->nf", a, np.cross(b, c))
    dots = la * lb * lc + np.einsum("nfi,nfi->nf", a, b) * lc + np.einsum("nfi,nfi->nf", b, c) * la + np.einsum("nfi,nfi->nf", c, a) * lb
    return 2.0 * np.arctan2(det, dots).sum(axis=1) / (4.0 * np.pi)


def levelset_project(body_vertices, body_triangles, points, level, exact: bool) -> np.ndarray:
    """(N, 3) float64: each point moved onto the level set φ = ``level[n]`` of the signed
    distance to a closed body mesh (all points with ``exact``, else only those with φ < level):
    x' = p + level · sign · (x − p)/|x − p|, p the closest point (brute force over triangles)."""
    x = np.asarray(points, dtype=np.float64)
    tri = np.asarray(body_vertices, dtype=np.float64)[np.asarray(body_triangles, dtype=np.int64)]
    closest, _ = closest_points_on_triangles(x[:, None, :], tri[None, :, 0], tri[None, :, 1], tri[None, :, 2])
    dist = np.linalg.norm(closest - x[:, None, :], axis=-1)
    nearest = dist.argmin(axis=1)
    p = closest[np.arange(len(x)), nearest]
    d = dist[np.arange(len(x)), nearest]
    sign = np.where(winding_number(body_vertices, body_triangles, x) > 0.5, -1.0, 1.0)
    target = np.asarray(level, dtype=np.float64)
    moved = p + (target * sign / np.maximum(d, 1e-300))[:, None] * (x - p)
    move = np.ones(len(x), dtype=bool) if exact else sign * d < target
    return np.where(move[:, None], moved, x)


def grow(visible, triangles, triangle_layer, bad, rings: int) -> np.ndarray:
    """(F,) bool: ``rings`` times, a triangle not in ``bad`` (a set) becomes visible when a
    triangle of the same layer sharing an edge with it was visible (edges from a dict of all
    triangles' vertex pairs)."""
    neighbours = _edge_neighbours(triangles)
    layer = np.asarray(triangle_layer)
    out = np.asarray(visible, dtype=bool).copy()
    for _ in range(rings):
        grown = out.copy()
        for t, others in enumerate(neighbours):
            if out[t] or t in bad:
                continue
            grown[t] = any(out[n] and layer[n] == layer[t] for n in others)
        out = grown
    return out


def _edge_neighbours(triangles) -> list[list[int]]:
    """Per triangle, every other triangle sharing one of its edges (a dict of vertex pairs)."""
    tris = np.asarray(triangles, dtype=np.int64).tolist()
    by_edge: dict = {}
    for t, (a, b, c) in enumerate(tris):
        for edge in ((a, b), (b, c), (c, a)):
            by_edge.setdefault(frozenset(edge), []).append(t)
    return [[n for e in ((a, b), (b, c), (c, a)) for n in by_edge[frozenset(e)] if n != t] for t, (a, b, c) in enumerate(tris)]


def in_front(keys, vertices, triangles, triangle_layer, viewmat, proj, ortho: bool, reach: float, normal_cos: float) -> np.ndarray:
    """(F,) bool: triangles that, in one view's keys (k, R, R) (slot 0 as given: the processed
    top), lie in front of a triangle of a higher layer in a later slot that is less than
    ``reach`` m deeper and faces the camera (every pair of slots, pixel by pixel)."""
    keys = np.asarray(keys, dtype=np.int64)
    k, res, _ = keys.shape
    layer = np.asarray(triangle_layer, dtype=np.int64)
    normals = triangle_normals(np.asarray(vertices, dtype=np.float32).astype(np.float64), np.asarray(triangles, dtype=np.int64))
    to_camera = _to_camera_dirs(viewmat, proj, ortho, res)
    reach_q = int(np.floor(reach * _DEPTH_SCALE + 0.5))
    out = np.zeros(len(layer), dtype=bool)
    for y in range(res):
        for x in range(res):
            column = [int(key) for key in keys[:, y, x]]
            for j, kj in enumerate(column):
                if kj == -1:
                    break
                tj = kj & 0xFFFFFFFF
                for km in column[j + 1 :]:
                    if km == -1:
                        break
                    tm = km & 0xFFFFFFFF
                    if km > kj and layer[tm] > layer[tj] and (km >> 32) - (kj >> 32) < reach_q and normals[tm] @ to_camera[y, x] > normal_cos:
                        out[tj] = True
                        break
    return out


def flood(bad_iter, triangles, triangle_layer, front, never: int, rings: int) -> np.ndarray:
    """(F,) int: ``rings`` times, a triangle not in ``bad`` (entry ≥ ``never``) with ``front``
    set joins it (entry 0) when a bad triangle of its layer shares an edge with it."""
    neighbours = _edge_neighbours(triangles)
    layer = np.asarray(triangle_layer)
    out = np.asarray(bad_iter).copy()
    for _ in range(rings):
        ring = out.copy()
        for t, others in enumerate(neighbours):
            if out[t] >= never and front[t] and any(out[n] < never and layer[n] == layer[t] for n in others):
                ring[t] = 0
        out = ring
    return out
