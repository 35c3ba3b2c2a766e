"""Warp kernels of the layer stage; numpy twins of the same names (less ``_kernel``) in
:mod:`splatwear.layers.reference`, compared in ``tests/layers/test_layers_kernels.py`` (Algorithm 1 and growth through
:class:`~splatwear.layers.LayerResolver` in ``test_resolver.py`` and ``test_extensions.py``).

**k-layer triangle rasterizer** (launched by :mod:`splatwear.layers.kbuffer`).

Coverage is defined exactly, in integers, so that the rasterizer and its brute-force reference
(:func:`splatwear.layers.reference.rasterize`) agree bit for bit:

1. a vertex is projected in float64 and snapped to a fixed-point screen position
   X = round(256 · u) (8 sub-pixel bits, as hardware rasterizers);
2. a triangle is oriented so that its doubled area A = E₀₁(v₂) > 0, where
   E_ab(P) = (P.x − a.x)(b.y − a.y) − (P.y − a.y)(b.x − a.x) (int64);
3. pixel (x, y) has its centre at P = (256x + 128, 256y + 128); it is covered when the three
   edge functions w₀ = E₁₂(P), w₁ = E₂₀(P), w₂ = E₀₁(P) are ≥ 0, where an edge a→b with
   w = 0 counts only if it *owns* the boundary: (b.y − a.y) > 0, or = 0 and (b.x − a.x) < 0.
   This is "P + (ε, ε²) is inside": on a watertight mesh every pixel centre is covered exactly
   once per sheet, whatever lies on edges or vertices;
4. depth (camera z, metres) at P: orthographic z = Σ wᵢ zᵢ / A, perspective
   1/z = Σ (wᵢ / zᵢ) / A (perspective-correct), in float64;
5. the fragment key is (q << 32) | triangle with q = round(z · 2²⁰) (depth quantum 2⁻²⁰ m ≈
   1 µm, depths below 4096 m), so keys order fragments by depth, then by triangle id.

Both faces are rasterized (no back-face culling): the layers are what a ray meets.
Triangles with a vertex at z ≤ near, or farther than 2¹⁹ px off screen, are skipped.

**Algorithm 1** (launched by :mod:`splatwear.layers.resolver`).

Maps are the rasterizer's keys (V, k, R, R) uint64 = (q << 32) | triangle, q in 2⁻²⁰ m; the
top slot 0 is processed in place. ``bad_iter[t]`` is the first iteration at which triangle t
joined the set ``bad`` (k = never): "t ∈ bad after the intra pass of iteration i" is
``bad_iter[t] ≤ i``. That lets one launch do the inter pass of iteration i and the intra pass
of iteration i + 1 together: marks written during the launch carry i + 1 and cannot change the
answer of ``≤ i`` (so the result is the same for any thread order). Pixels that can matter
are compacted into one list per view by the first launch; the later ones walk those lists
(grid-stride), so their cost follows the garment-overlap area, not the image size. A view kept
from an earlier frame (``LayerConfig.rig_refresh``) keeps its list and the raw top keys there.

**Level-set baselines** (launched by :mod:`splatwear.layers.levelset`).

φ(x) is the signed distance of x to the body mesh (a Warp BVH mesh, refitted every frame):
|x − p| to the closest point p, negative inside (``wp.mesh_query_point_sign_normal``).
Projecting x onto the level set φ = o moves it along the outward direction at p:
x' = p + o · n, n = sign · (x − p)/|x − p| (the face normal at p when x lies on the surface).
"""

from __future__ import annotations

import warp as wp

from splatwear.core.kernels import triangle_normal

wp.set_module_options({"enable_backward": False})


SUBPIXEL = 256  # fixed-point steps per pixel
HALF_SUBPIXEL = 128  # a pixel centre's offset in fixed point
DEPTH_SCALE = float(1 << 20)  # depth key units per metre
MAX_DEPTH = 4096.0  # m: q must fit 32 bits
SCREEN_LIMIT = float(1 << 19)  # px: farther vertices drop their triangle (int64 products stay exact)
EMPTY_KEY = 0xFFFFFFFFFFFFFFFF  # an empty slot (all bits set; −1 as int64), for host code
ID_MASK = 0xFFFFFFFF  # the triangle id in a key's low 32 bits, for host code
# The same two as unsigned 64-bit Warp constants for kernels (a plain Python int in a kernel
# becomes an int32 constant: 2⁶⁴−1 and 2³²−1 would both be −1 there).
TILE_WIDTH = 16  # px: the rasterizer flags the (view, row, run of this many pixels) it covered
EMPTY_KEY_U64 = wp.constant(wp.uint64(EMPTY_KEY))
ID_MASK_U64 = wp.constant(wp.uint64(ID_MASK))

__all__ = [
    "project_vertices_kernel",
    "rasterize_kernel",
    "SUBPIXEL",
    "DEPTH_SCALE",
    "EMPTY_KEY",
    "ID_MASK",
    "EMPTY_KEY_U64",
    "ID_MASK_U64",
    "MAX_DEPTH",
    "TILE_WIDTH",
    "clear_tiles_kernel",
    "mark_cells_kernel",
    "rig_triangles_kernel",
    "SCREEN_LIMIT",
    "algorithm1_first_kernel",
    "algorithm1_step_kernel",
    "mark_visible_kernel",
    "grow_kernel",
    "in_front_kernel",
    "flood_kernel",
    "history_kernel",
    "levelset_project_kernel",
    "face_normals_kernel",
]



@wp.kernel
def project_vertices_kernel(
    vertices: wp.array(dtype=wp.vec3),
    viewmats: wp.array(dtype=wp.mat44),
    proj: wp.array(dtype=wp.vec4),
    ortho: wp.array(dtype=wp.int32),
    near: float,
    view_ids: wp.array(dtype=wp.int32),
    vertex_ids: wp.array(dtype=wp.int32),
    sx: wp.array2d(dtype=wp.int64),
    sy: wp.array2d(dtype=wp.int64),
    sz: wp.array2d(dtype=wp.float64),
):
    """Per (listed view, listed vertex): fixed-point screen position (sx, sy) and camera depth sz
    (float64) in view ``view_ids[j]``; sz = −1 marks a vertex behind the near plane or too far off
    screen. The vertices are ``vertex_ids[n]`` (an empty list: vertex n); the others are left as
    they were."""
    j, n = wp.tid()
    v = view_ids[j]
    i = n
    if vertex_ids.shape[0] > 0:
        i = vertex_ids[n]
    p = vertices[i]
    m = viewmats[v]
    px = wp.float64(p[0])
    py = wp.float64(p[1])
    pz = wp.float64(p[2])
    xc = wp.float64(m[0, 0]) * px + wp.float64(m[0, 1]) * py + wp.float64(m[0, 2]) * pz + wp.float64(m[0, 3])
    yc = wp.float64(m[1, 0]) * px + wp.float64(m[1, 1]) * py + wp.float64(m[1, 2]) * pz + wp.float64(m[1, 3])
    zc = wp.float64(m[2, 0]) * px + wp.float64(m[2, 1]) * py + wp.float64(m[2, 2]) * pz + wp.float64(m[2, 3])
    f = proj[v]
    sx[v, i] = wp.int64(0)
    sy[v, i] = wp.int64(0)
    sz[v, i] = wp.float64(-1.0)
    if zc <= wp.float64(near) or zc >= wp.float64(MAX_DEPTH):
        return
    u = xc
    w = yc
    if ortho[v] == 0:
        u = xc / zc
        w = yc / zc
    u = wp.float64(f[0]) * u + wp.float64(f[2])
    w = wp.float64(f[1]) * w + wp.float64(f[3])
    if wp.abs(u) > wp.float64(SCREEN_LIMIT) or wp.abs(w) > wp.float64(SCREEN_LIMIT):
        return
    sx[v, i] = wp.int64(wp.floor(u * wp.float64(SUBPIXEL) + wp.float64(0.5)))
    sy[v, i] = wp.int64(wp.floor(w * wp.float64(SUBPIXEL) + wp.float64(0.5)))
    sz[v, i] = zc


@wp.func
def _owner_bias(ax: wp.int64, ay: wp.int64, bx: wp.int64, by: wp.int64) -> wp.int64:
    """0 when edge a→b owns pixel centres lying exactly on it, else 1 (w must then be ≥ 1)."""
    dy = by - ay
    if dy > wp.int64(0) or (dy == wp.int64(0) and bx - ax < wp.int64(0)):
        return wp.int64(0)
    return wp.int64(1)


@wp.kernel
def rasterize_kernel(
    triangles: wp.array2d(dtype=wp.int32),
    sx: wp.array2d(dtype=wp.int64),
    sy: wp.array2d(dtype=wp.int64),
    sz: wp.array2d(dtype=wp.float64),
    ortho: wp.array(dtype=wp.int32),
    view_ids: wp.array(dtype=wp.int32),
    peel_layer: int,
    keys: wp.array(dtype=wp.uint64),
    k: int,
    height: int,
    width: int,
    active: wp.array(dtype=wp.uint8),
    split: int,
    touched: wp.array3d(dtype=wp.uint8),
    triangle_ids: wp.array(dtype=wp.int32),
):
    """Per (view, triangle): every covered pixel's fragment key goes into ``keys[view, :, y, x]``,
    and ``touched[view, y, x // TILE_WIDTH]`` is set to 1 (every writer stores the same value), so a
    pixel outside the touched tiles is empty.

    ``peel_layer < 0``: single-pass k-buffer. The key walks down the k slots with 64-bit
    ``atomic_min``; at each slot the larger of (old, key) moves on, so slot j ends with the
    j-th smallest key of the pixel under any interleaving of threads (each slot is a min-filter
    stage of a pipeline). ``peel_layer = L ≥ 0``: depth-peeling pass L, the smallest key above
    slot L−1's is kept in slot L (slots < L must hold their final values).
    The launch's first index j is the view ``view_ids[j]`` (to draw a subset of the views).
    ``keys`` is the (V, k, height, width) map flattened (slot j of a pixel is a plane apart).
    With a non-empty ``active`` (a bit field per triangle), views with index < ``split`` draw only
    the triangles with bit 1 set, the others only those with bit 2 set. The launch's second index
    n is triangle ``triangle_ids[n]`` (an empty list: triangle n), so the others are not drawn.
    """
    j, n = wp.tid()
    v = view_ids[j]
    t = n
    if triangle_ids.shape[0] > 0:
        t = triangle_ids[n]
    if active.shape[0] > 0:
        bit = wp.uint8(1)
        if v >= split:
            bit = wp.uint8(2)
        if (active[t] & bit) == wp.uint8(0):
            return
    i0 = triangles[t, 0]
    i1 = triangles[t, 1]
    i2 = triangles[t, 2]
    z0 = sz[v, i0]
    z1 = sz[v, i1]
    z2 = sz[v, i2]
    if z0 <= wp.float64(0.0) or z1 <= wp.float64(0.0) or z2 <= wp.float64(0.0):
        return
    x0 = sx[v, i0]
    y0 = sy[v, i0]
    x1 = sx[v, i1]
    y1 = sy[v, i1]
    x2 = sx[v, i2]
    y2 = sy[v, i2]
    area = (x2 - x0) * (y1 - y0) - (y2 - y0) * (x1 - x0)
    if area == wp.int64(0):
        return
    if area < wp.int64(0):  # orient so that area > 0: swap vertices 1 and 2
        xt = x1
        yt = y1
        zt = z1
        x1 = x2
        y1 = y2
        z1 = z2
        x2 = xt
        y2 = yt
        z2 = zt
        area = -area
    half = wp.int64(HALF_SUBPIXEL)
    step = wp.int64(SUBPIXEL)
    lo_x = wp.min(x0, wp.min(x1, x2)) - half
    hi_x = wp.max(x0, wp.max(x1, x2)) - half
    lo_y = wp.min(y0, wp.min(y1, y2)) - half
    hi_y = wp.max(y0, wp.max(y1, y2)) - half
    if hi_x < wp.int64(0) or hi_y < wp.int64(0):
        return
    px0 = wp.int64(0)
    if lo_x > wp.int64(0):
        px0 = (lo_x + step - wp.int64(1)) // step
    py0 = wp.int64(0)
    if lo_y > wp.int64(0):
        py0 = (lo_y + step - wp.int64(1)) // step
    px1 = wp.min(hi_x // step, wp.int64(width - 1))
    py1 = wp.min(hi_y // step, wp.int64(height - 1))
    if px0 > px1 or py0 > py1:
        return
    b0 = _owner_bias(x1, y1, x2, y2)
    b1 = _owner_bias(x2, y2, x0, y0)
    b2 = _owner_bias(x0, y0, x1, y1)
    # Edge-function increments for one pixel step in x.
    dx0 = step * (y2 - y1)
    dx1 = step * (y0 - y2)
    dx2 = step * (y1 - y0)
    is_ortho = ortho[v] != 0
    if not is_ortho:  # perspective: interpolate 1/z
        z0 = wp.float64(1.0) / z0
        z1 = wp.float64(1.0) / z1
        z2 = wp.float64(1.0) / z2
    inv_area = wp.float64(1.0) / wp.float64(area)
    tid64 = wp.uint64(t)
    plane = height * width
    for py in range(wp.int32(py0), wp.int32(py1) + 1):
        row = (v * k * height + py) * width
        cy = wp.int64(py) * step + half
        cx = px0 * step + half
        w0 = (cx - x1) * (y2 - y1) - (cy - y1) * (x2 - x1)
        w1 = (cx - x2) * (y0 - y2) - (cy - y2) * (x0 - x2)
        w2 = (cx - x0) * (y1 - y0) - (cy - y0) * (x1 - x0)
        first = wp.int32(-1)
        last = wp.int32(-1)
        for px in range(wp.int32(px0), wp.int32(px1) + 1):
            if w0 >= b0 and w1 >= b1 and w2 >= b2:
                if first < 0:
                    first = px
                last = px
                fw0 = wp.float64(w0)
                fw1 = wp.float64(w1)
                fw2 = wp.float64(w2)
                z = (fw0 * z0 + fw1 * z1 + fw2 * z2) * inv_area
                if not is_ortho:
                    z = wp.float64(1.0) / z
                q = wp.uint64(wp.floor(z * wp.float64(DEPTH_SCALE) + wp.float64(0.5)))
                key = (q << wp.uint64(32)) | tid64
                if peel_layer < 0:
                    at = row + px
                    if key < keys[at + (k - 1) * plane]:
                        for j in range(k):
                            old = wp.atomic_min(keys, at, key)
                            if old > key:
                                key = old
                            if key == EMPTY_KEY_U64:
                                break
                            at += plane
                elif peel_layer == 0:
                    wp.atomic_min(keys, row + px, key)
                elif key > keys[row + px + (peel_layer - 1) * plane]:
                    wp.atomic_min(keys, row + px + peel_layer * plane, key)
            w0 += dx0
            w1 += dx1
            w2 += dx2
        if first >= 0:  # covered pixels of a row are one run: flag its tiles
            for tile in range(first / TILE_WIDTH, last / TILE_WIDTH + 1):
                touched[v, py, tile] = wp.uint8(1)


@wp.kernel
def clear_tiles_kernel(keys: wp.array4d(dtype=wp.uint64), touched: wp.array3d(dtype=wp.uint8), view_ids: wp.array(dtype=wp.int32)):
    """Per (listed view v = ``view_ids[j]``, row y): every slot of the pixels of each touched tile
    of the row back to empty, and the tile's flag cleared (the rest of the row is empty already)."""
    j, y = wp.tid()
    v = view_ids[j]
    width = keys.shape[3]
    for tile in range(touched.shape[2]):
        if touched[v, y, tile] != wp.uint8(0):
            touched[v, y, tile] = wp.uint8(0)
            for slot in range(keys.shape[1]):
                for x in range(tile * TILE_WIDTH, wp.min(tile * TILE_WIDTH + TILE_WIDTH, width)):
                    keys[v, slot, y, x] = EMPTY_KEY_U64




@wp.func
def _grid_cell(p: wp.vec3, lo: wp.vec3, cell: float, size: int, axis: int) -> int:
    """Cell index along ``axis`` of point p in a grid of ``size`` cells of ``cell`` m from ``lo``
    (clamped to [0, size − 1]: farther points share the border cells)."""
    c = int(wp.floor((p[axis] - lo[axis]) / cell))
    return wp.clamp(c, 0, size - 1)


@wp.kernel
def mark_cells_kernel(vertices: wp.array(dtype=wp.vec3), vertex_ids: wp.array(dtype=wp.int32), lo: wp.array(dtype=wp.vec3), cell: float,
                      grid: wp.array3d(dtype=wp.uint8)):  # fmt: skip
    """Per listed vertex (``vertex_ids``, the garments'): its grid cell (:func:`_grid_cell`, origin
    ``lo[0]``) and the 26 around it (inside the grid) are marked 1 (every writer stores the same 1)."""
    p = vertices[vertex_ids[wp.tid()]]
    size = grid.shape[0]
    o = lo[0]
    cx = _grid_cell(p, o, cell, size, 0)
    cy = _grid_cell(p, o, cell, size, 1)
    cz = _grid_cell(p, o, cell, size, 2)
    for x in range(wp.max(cx - 1, 0), wp.min(cx + 2, size)):
        for y in range(wp.max(cy - 1, 0), wp.min(cy + 2, size)):
            for z in range(wp.max(cz - 1, 0), wp.min(cz + 2, size)):
                grid[x, y, z] = wp.uint8(1)


@wp.kernel
def rig_triangles_kernel(vertices: wp.array(dtype=wp.vec3), triangles: wp.array2d(dtype=wp.int32), triangle_layer: wp.array(dtype=wp.int32),
                         lo: wp.array(dtype=wp.vec3), cell: float, grid: wp.array3d(dtype=wp.uint8), triangle_ids: wp.array(dtype=wp.int32),
                         active: wp.array(dtype=wp.uint8)):  # fmt: skip
    """Per triangle ``triangle_ids[n]`` (an empty list: triangle n): ``active`` = 2 (the user view
    draws it) + 1 when the virtual views draw it too: a garment triangle (layer > 0), or a body
    triangle with a vertex in a marked cell of ``grid``."""
    t = wp.tid()
    if triangle_ids.shape[0] > 0:
        t = triangle_ids[t]
    bits = wp.uint8(2)
    if triangle_layer[t] > 0:
        bits = wp.uint8(3)
    else:
        size = grid.shape[0]
        o = lo[0]
        for j in range(3):
            p = vertices[triangles[t, j]]
            if grid[_grid_cell(p, o, cell, size, 0), _grid_cell(p, o, cell, size, 1), _grid_cell(p, o, cell, size, 2)] != wp.uint8(0):
                bits = wp.uint8(3)
    active[t] = bits


@wp.kernel
def face_normals_kernel(vertices: wp.array(dtype=wp.vec3), triangles: wp.array2d(dtype=wp.int32), triangle_ids: wp.array(dtype=wp.int32), normals: wp.array(dtype=wp.vec3)):
    """Unit normal of (b − a) × (c − a) per triangle ``triangle_ids[n]`` (an empty list: triangle
    n; zero when degenerate); the other rows are left as they were."""
    t = wp.tid()
    if triangle_ids.shape[0] > 0:
        t = triangle_ids[t]
    normals[t] = triangle_normal(vertices[triangles[t, 0]], vertices[triangles[t, 1]], vertices[triangles[t, 2]])


@wp.func
def _faces_camera(n_world: wp.vec3, m: wp.mat44, f: wp.vec4, is_ortho: wp.int32, x: int, y: int, cos_max: float) -> bool:
    """n · (unit direction from the pixel's surface point to the camera) > cos_max."""
    n = wp.vec3(
        m[0, 0] * n_world[0] + m[0, 1] * n_world[1] + m[0, 2] * n_world[2],
        m[1, 0] * n_world[0] + m[1, 1] * n_world[1] + m[1, 2] * n_world[2],
        m[2, 0] * n_world[0] + m[2, 1] * n_world[1] + m[2, 2] * n_world[2],
    )
    ray = wp.vec3(0.0, 0.0, 1.0)
    if is_ortho == 0:
        ray = wp.normalize(wp.vec3((float(x) + 0.5 - f[2]) / f[0], (float(y) + 0.5 - f[3]) / f[1], 1.0))
    return -wp.dot(n, ray) > cos_max


@wp.func
def _inter(keys: wp.array4d(dtype=wp.uint64), triangle_layer: wp.array(dtype=wp.int32), bad_iter: wp.array(dtype=wp.int32), v: int, y: int, x: int, i: int):
    """Inter pass of iteration i at one pixel: id₀ ∈ bad (bad_iter ≤ i) ∧ layer[idᵢ] > layer[id₀]
    → slot 0 ← slot i."""
    top = keys[v, 0, y, x]
    ki = keys[v, i, y, x]
    if ki != EMPTY_KEY_U64:
        t0 = wp.int32(top & ID_MASK_U64)
        ti = wp.int32(ki & ID_MASK_U64)
        if bad_iter[t0] <= i and triangle_layer[ti] > triangle_layer[t0]:
            keys[v, 0, y, x] = ki


@wp.func
def _intra(
    keys: wp.array4d(dtype=wp.uint64),
    viewmats: wp.array(dtype=wp.mat44),
    proj: wp.array(dtype=wp.vec4),
    ortho: wp.array(dtype=wp.int32),
    triangle_layer: wp.array(dtype=wp.int32),
    normals: wp.array(dtype=wp.vec3),
    eps_q: wp.int64,
    cos_max: float,
    bad_iter: wp.array(dtype=wp.int32),
    v: int,
    y: int,
    x: int,
    i: int,
):
    """Intra pass of iteration i at one pixel: layer[id₀] < layer[idᵢ] ∧ dᵢ − d₀ < ε_d ∧ nᵢ
    faces the camera → id₀ joins bad (bad_iter ← min(bad_iter, i))."""
    top = keys[v, 0, y, x]
    ki = keys[v, i, y, x]
    if ki != EMPTY_KEY_U64:
        t0 = wp.int32(top & ID_MASK_U64)
        ti = wp.int32(ki & ID_MASK_U64)
        if triangle_layer[t0] < triangle_layer[ti]:
            gap = wp.int64(ki >> wp.uint64(32)) - wp.int64(top >> wp.uint64(32))
            if gap < eps_q:
                if _faces_camera(normals[ti], viewmats[v], proj[v], ortho[v], x, y, cos_max):
                    wp.atomic_min(bad_iter, t0, i)


@wp.kernel
def algorithm1_first_kernel(
    keys: wp.array4d(dtype=wp.uint64),
    viewmats: wp.array(dtype=wp.mat44),
    proj: wp.array(dtype=wp.vec4),
    ortho: wp.array(dtype=wp.int32),
    triangle_layer: wp.array(dtype=wp.int32),
    normals: wp.array(dtype=wp.vec3),
    eps_q: wp.int64,
    cos_max: float,
    bad_iter: wp.array(dtype=wp.int32),
    count: wp.array(dtype=wp.int32),
    pixels: wp.array2d(dtype=wp.int32),
    raw_top: wp.array2d(dtype=wp.uint64),
    view_ids: wp.array(dtype=wp.int32),
    run: int,
    touched: wp.array3d(dtype=wp.uint8),
):
    """Per (listed view v = ``view_ids[j]``, y, run of ``run`` pixels from x = ``run`` · c): keep a
    pixel (append y · R + x to ``pixels[v]``, its raw top key to ``raw_top[v]`` when that has
    room, ``count[v]`` += 1) when some slot i ≥ 1 holds a triangle of a higher layer than slot
    0's (only such pixels can ever penetrate or be replaced: the top's layer only grows), and run
    the intra pass of iteration 1 there. The CPU launches one thread per row (the per-thread cost
    dominated, most pixels are empty), CUDA one per pixel (``run`` = 1). Only the rasterizer's
    touched tiles are read (the other pixels are empty)."""
    j, y, c = wp.tid()
    v = view_ids[j]
    k = keys.shape[1]
    res = keys.shape[2]
    begin = c * run
    end = wp.min(begin + run, res)
    for tile in range(begin / TILE_WIDTH, (end - 1) / TILE_WIDTH + 1):
        if touched[v, y, tile] == wp.uint8(0):
            continue
        for x in range(wp.max(begin, tile * TILE_WIDTH), wp.min(end, tile * TILE_WIDTH + TILE_WIDTH)):
            top = keys[v, 0, y, x]
            if top == EMPTY_KEY_U64:
                continue
            l0 = triangle_layer[wp.int32(top & ID_MASK_U64)]
            keep = bool(False)
            for i in range(1, k):
                ki = keys[v, i, y, x]
                if ki == EMPTY_KEY_U64:
                    break
                if triangle_layer[wp.int32(ki & ID_MASK_U64)] > l0:
                    keep = True
                    break
            if keep:
                slot = wp.atomic_add(count, v, 1)
                pixels[v, slot] = y * res + x
                if raw_top.shape[1] > 1:
                    raw_top[v, slot] = top
                _intra(keys, viewmats, proj, ortho, triangle_layer, normals, eps_q, cos_max, bad_iter, v, y, x, 1)


@wp.kernel
def algorithm1_step_kernel(
    keys: wp.array4d(dtype=wp.uint64),
    viewmats: wp.array(dtype=wp.mat44),
    proj: wp.array(dtype=wp.vec4),
    ortho: wp.array(dtype=wp.int32),
    triangle_layer: wp.array(dtype=wp.int32),
    normals: wp.array(dtype=wp.vec3),
    eps_q: wp.int64,
    cos_max: float,
    bad_iter: wp.array(dtype=wp.int32),
    count: wp.array(dtype=wp.int32),
    pixels: wp.array2d(dtype=wp.int32),
    raw_top: wp.array2d(dtype=wp.uint64),
    view_ids: wp.array(dtype=wp.int32),
    inter_layer: int,
    intra_layer: int,
    stride: int,
):
    """Grid-stride over the kept pixels of the views ``view_ids``: the inter pass of iteration
    ``inter_layer`` (0: instead put the stored raw top key back into slot 0 — a view kept from
    an earlier frame, whose top Algorithm 1 replaced there), then the intra pass of iteration
    ``intra_layer`` (0 = none). Any launch size covers every pixel."""
    tid = wp.tid()
    res = keys.shape[2]
    for j in range(view_ids.shape[0]):
        v = view_ids[j]
        for n in range(tid, count[v], stride):
            p = pixels[v, n]
            x = p % res
            y = p / res
            if inter_layer == 0:
                keys[v, 0, y, x] = raw_top[v, n]
            else:
                _inter(keys, triangle_layer, bad_iter, v, y, x, inter_layer)
            if intra_layer > 0:
                _intra(keys, viewmats, proj, ortho, triangle_layer, normals, eps_q, cos_max, bad_iter, v, y, x, intra_layer)


@wp.kernel
def mark_visible_kernel(
    keys: wp.array4d(dtype=wp.uint64),
    view: int,
    bad_iter: wp.array(dtype=wp.int32),
    never: int,
    fall_through: int,
    visible: wp.array(dtype=wp.uint8),
    run: int,
    touched: wp.array3d(dtype=wp.uint8),
):
    """Per (y, run of ``run`` pixels from x = ``run`` · c) of one view, the pixels of the touched
    tiles: the (processed) top triangle is visible (every writer stores the same 1). With
    ``fall_through`` ≠ 0, a top triangle in ``bad`` (``bad_iter < never``) is skipped and the
    first triangle behind it that is not in ``bad`` is visible instead."""
    y, c = wp.tid()
    begin = c * run
    end = wp.min(begin + run, keys.shape[3])
    for tile in range(begin / TILE_WIDTH, (end - 1) / TILE_WIDTH + 1):
        if touched[view, y, tile] == wp.uint8(0):
            continue
        for x in range(wp.max(begin, tile * TILE_WIDTH), wp.min(end, tile * TILE_WIDTH + TILE_WIDTH)):
            top = keys[view, 0, y, x]
            if top == EMPTY_KEY_U64:
                continue
            t0 = wp.int32(top & ID_MASK_U64)
            if fall_through == 0 or bad_iter[t0] >= never:
                visible[t0] = wp.uint8(1)
                continue
            for j in range(1, keys.shape[1]):
                kj = keys[view, j, y, x]
                if kj == EMPTY_KEY_U64:
                    break
                tj = wp.int32(kj & ID_MASK_U64)
                if kj > top and bad_iter[tj] >= never:
                    visible[tj] = wp.uint8(1)
                    break


@wp.kernel
def grow_kernel(
    visible_in: wp.array(dtype=wp.uint8),
    neighbours: wp.array2d(dtype=wp.int32),
    triangle_layer: wp.array(dtype=wp.int32),
    bad_iter: wp.array(dtype=wp.int32),
    never: int,
    visible_out: wp.array(dtype=wp.uint8),
    triangle_ids: wp.array(dtype=wp.int32),
):
    """One ring of growth per triangle ``triangle_ids[n]`` (an empty list: triangle n; the others
    are left as they were): visible when it was, or when it is not in ``bad`` and an edge
    neighbour (``neighbours[t]``, −1 = none) of the same layer was."""
    t = wp.tid()
    if triangle_ids.shape[0] > 0:
        t = triangle_ids[t]
    seen = visible_in[t]
    if seen == wp.uint8(0) and bad_iter[t] >= never:
        for j in range(3):
            n = neighbours[t, j]
            if n >= 0:
                if visible_in[n] != wp.uint8(0) and triangle_layer[n] == triangle_layer[t]:
                    seen = wp.uint8(1)
    visible_out[t] = seen


@wp.kernel
def in_front_kernel(
    keys: wp.array4d(dtype=wp.uint64),
    view: int,
    viewmats: wp.array(dtype=wp.mat44),
    proj: wp.array(dtype=wp.vec4),
    ortho: wp.array(dtype=wp.int32),
    triangle_layer: wp.array(dtype=wp.int32),
    normals: wp.array(dtype=wp.vec3),
    reach_q: wp.int64,
    cos_max: float,
    front: wp.array(dtype=wp.uint8),
    run: int,
    touched: wp.array3d(dtype=wp.uint8),
):
    """Per (y, run of ``run`` pixels from x = ``run`` · c) of one view, the pixels of the touched
    tiles: the triangle of a slot j (slot 0 the processed top, the others raw) lies in front of an
    outer layer when a later slot holds a higher layer, deeper by less than ``reach_q`` depth
    units, that faces the camera (front ← 1; every writer stores the same 1)."""
    y, c = wp.tid()
    begin = c * run
    end = wp.min(begin + run, keys.shape[3])
    k = keys.shape[1]
    for tile in range(begin / TILE_WIDTH, (end - 1) / TILE_WIDTH + 1):
        if touched[view, y, tile] == wp.uint8(0):
            continue
        for x in range(wp.max(begin, tile * TILE_WIDTH), wp.min(end, tile * TILE_WIDTH + TILE_WIDTH)):
            for j in range(k - 1):
                kj = keys[view, j, y, x]
                if kj == EMPTY_KEY_U64:
                    break
                tj = wp.int32(kj & ID_MASK_U64)
                for m in range(j + 1, k):
                    km = keys[view, m, y, x]
                    if km == EMPTY_KEY_U64:
                        break
                    tm = wp.int32(km & ID_MASK_U64)
                    if km > kj and triangle_layer[tm] > triangle_layer[tj]:
                        gap = wp.int64(km >> wp.uint64(32)) - wp.int64(kj >> wp.uint64(32))
                        if gap < reach_q:
                            if _faces_camera(normals[tm], viewmats[view], proj[view], ortho[view], x, y, cos_max):
                                front[tj] = wp.uint8(1)
                                break


@wp.kernel
def flood_kernel(
    bad_in: wp.array(dtype=wp.int32),
    neighbours: wp.array2d(dtype=wp.int32),
    triangle_layer: wp.array(dtype=wp.int32),
    front: wp.array(dtype=wp.uint8),
    never: int,
    bad_out: wp.array(dtype=wp.int32),
    triangle_ids: wp.array(dtype=wp.int32),
):
    """One ring of the flood per triangle ``triangle_ids[n]`` (an empty list: triangle n): a
    triangle not in ``bad`` (``bad_in ≥ never``) that lies in front of an outer layer
    (``front``) and shares an edge with a bad triangle of its layer joins ``bad`` (0, as a held
    mark); the others keep their entry."""
    t = wp.tid()
    if triangle_ids.shape[0] > 0:
        t = triangle_ids[t]
    out = bad_in[t]
    if out >= never and front[t] != wp.uint8(0):
        for j in range(3):
            n = neighbours[t, j]
            if n >= 0:
                if bad_in[n] < never and triangle_layer[n] == triangle_layer[t]:
                    out = 0
    bad_out[t] = out


@wp.kernel
def history_kernel(
    now: wp.array(dtype=wp.uint8),
    always: wp.array(dtype=wp.uint8),
    slot: int,
    bad_iter: wp.array(dtype=wp.int32),
    never: int,
    drop_bad: int,
    history: wp.array2d(dtype=wp.uint8),
    visible: wp.array(dtype=wp.uint8),
    triangle_ids: wp.array(dtype=wp.int32),
):
    """Per triangle ``triangle_ids[n]`` (an empty list: triangle n; the others are left as they
    were): store this frame's visibility in ring slot ``slot`` of the last m frames, then visible
    = seen now, or in any of the m slots (with ``drop_bad`` ≠ 0 only when not in ``bad`` this
    frame, ``bad_iter < never``), or always visible."""
    t = wp.tid()
    if triangle_ids.shape[0] > 0:
        t = triangle_ids[t]
    history[slot, t] = now[t]
    seen = wp.uint8(0)
    for j in range(history.shape[0]):
        seen = seen | history[j, t]
    if drop_bad != 0 and bad_iter[t] < never:
        seen = wp.uint8(0)
    visible[t] = seen | now[t] | always[t]




@wp.kernel
def levelset_project_kernel(
    mesh: wp.uint64,
    points: wp.array(dtype=wp.vec3),
    level: wp.array(dtype=wp.float32),
    exact: wp.int32,
    max_distance: float,
    out: wp.array(dtype=wp.vec3),
):
    """Per point: with ``exact`` ≠ 0 move it onto its level set φ = ``level``; otherwise only
    when it lies inside it (φ < level). Points with no body triangle within ``max_distance``
    (m) stay where they are."""
    tid = wp.tid()
    x = points[tid]
    out[tid] = x
    q = wp.mesh_query_point_sign_normal(mesh, x, max_distance)
    if not q.result:
        return
    p = wp.mesh_eval_position(mesh, q.face, q.u, q.v)
    d = x - p
    dist = wp.length(d)
    target = level[tid]
    if exact == 0 and q.sign * dist >= target:
        return
    n = wp.mesh_eval_face_normal(mesh, q.face)
    if dist > 1.0e-9:
        n = (q.sign / dist) * d
    out[tid] = p + target * n
