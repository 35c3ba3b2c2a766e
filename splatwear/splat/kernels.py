"""Warp kernels of the tile-based 3DGS rasterizer (one source for CPU and CUDA).

Launched in this order by :class:`splatwear.splat.rasterize.Rasterizer` (maths in
``docs/rasterizer.md``):

1. :func:`project_gaussians` — per Gaussian: camera transform, near-plane cull, EWA projection
   of the 3D covariance to a 2D one (+ low-pass), its inverse ("conic"), the pixel rectangle
   of its footprint and the tiles it touches, SH colour, all in one :class:`Splat` record;
   writes the depth sort keys.
2. ``wp.utils.radix_sort_pairs`` on the float depths (global front-to-back order), then
   :func:`invert_order` — each Gaussian's depth rank.
3. ``wp.utils.array_scan`` of the tiles touched — each Gaussian's slot range in the
   intersection list.
4. :func:`emit_intersections` — one (tile id << rank bits | depth rank, Gaussian id) pair per
   touched tile.
5. ``wp.utils.radix_sort_pairs`` on those keys (only their used low bits): runs per tile, in
   depth order.
6. :func:`tile_ranges` — [start, end) of every tile's run.
7. Compositing, front to back over each tile's run, in one of two loop orders with identical
   results: :func:`composite_pixels` (a thread per pixel walks its tile's whole run: the GPU
   order) or :func:`composite_tiles` (a thread per tile visits, for each Gaussian of its run,
   only the live pixels inside that Gaussian's footprint ellipse: the CPU order, where one
   thread runs everything and testing all 256 pixels against every entry would dominate).

Backward pass (:class:`splatwear.splat.rasterize.Rasterizer.backward`): the per-pixel
compositing sums are differentiated back to front, in the same two loop orders —
:func:`composite_pixels_backward` (a thread per pixel, atomic adds) and
:func:`composite_tiles_backward` (a thread per tile, Gaussian-major over the same footprint
spans, each CPU thread adding into its own gradient row) — giving per-Gaussian gradients of
the pixel centre, conic, opacity and colour; then Warp's automatic adjoint of :func:`project_drawn` (the projection of the drawn
Gaussians, the same functions as :func:`project_gaussians`) carries them back to the inputs.

Slow counterparts used by the tests: :func:`splatwear.splat.reference.project_gaussians`
(stage 1), a Python tile-list construction (stages 2–6, ``tests/splat/test_rasterize.py``)
and :func:`splatwear.splat.reference.rasterize` (the whole image); autograd through
:func:`splatwear.splat.reference.composite_pixels` for the backward kernels.
"""

from __future__ import annotations

import warp as wp

from splatwear.core.kernels import quat_to_matrix
from splatwear.splat.sh import SH_C0, SH_C1, SH_C2, SH_C3

__all__ = [
    "Splat",
    "project_gaussians",
    "invert_order",
    "emit_intersections",
    "tile_ranges",
    "composite_pixels",
    "composite_tiles",
    "PixelState",
    "BackState",
    "composite_pixels_backward",
    "composite_tiles_backward",
    "project_drawn",
]

wp.set_module_options({"enable_backward": False})  # forward only; a backward pass gets its own module

_C0 = wp.constant(SH_C0)
_C1 = wp.constant(SH_C1)
_C2_0 = wp.constant(SH_C2[0])
_C2_1 = wp.constant(SH_C2[1])
_C2_2 = wp.constant(SH_C2[2])
_C2_3 = wp.constant(SH_C2[3])
_C2_4 = wp.constant(SH_C2[4])
_C3_0 = wp.constant(SH_C3[0])
_C3_1 = wp.constant(SH_C3[1])
_C3_2 = wp.constant(SH_C3[2])
_C3_3 = wp.constant(SH_C3[3])
_C3_4 = wp.constant(SH_C3[4])
_C3_5 = wp.constant(SH_C3[5])
_C3_6 = wp.constant(SH_C3[6])

_FAR_KEY = wp.constant(3.0e38)  # depth sort key of culled Gaussians (after every visible one)


@wp.struct
class Splat:
    """A projected Gaussian, everything compositing reads in one 64-byte record."""

    xy: wp.vec2  # pixel position of the centre
    conic: wp.vec3  # (a, b, c) of Σ₂⁻¹ = [[a, b], [b, c]], px⁻²
    opacity: float
    colour: wp.vec3  # SH colour along the view direction
    depth: float  # camera z, m
    extent2: float  # k² of the footprint ellipse dᵀΣ₂⁻¹d ≤ k² (see footprint_sigmas)
    rect: wp.vec4i  # inclusive pixel rectangle (px0, py0, px1, py1) of the ellipse's box
    pad: float


@wp.func
def sh_colour(sh: wp.array2d(dtype=wp.vec3), i: int, degree: int, d: wp.vec3) -> wp.vec3:
    """max(0, Σ_k c_k Y_k(d) + 0.5) for the unit direction ``d`` (3DGS basis order, as sh.py)."""
    c = _C0 * sh[i, 0]
    if degree >= 1:
        x = d[0]
        y = d[1]
        z = d[2]
        c = c - _C1 * y * sh[i, 1] + _C1 * z * sh[i, 2] - _C1 * x * sh[i, 3]
        if degree >= 2:
            xx = x * x
            yy = y * y
            zz = z * z
            c = (
                c
                + _C2_0 * (x * y) * sh[i, 4]
                + _C2_1 * (y * z) * sh[i, 5]
                + _C2_2 * (2.0 * zz - xx - yy) * sh[i, 6]
                + _C2_3 * (x * z) * sh[i, 7]
                + _C2_4 * (xx - yy) * sh[i, 8]
            )
            if degree >= 3:
                c = (
                    c
                    + _C3_0 * y * (3.0 * xx - yy) * sh[i, 9]
                    + _C3_1 * (x * y) * z * sh[i, 10]
                    + _C3_2 * y * (4.0 * zz - xx - yy) * sh[i, 11]
                    + _C3_3 * z * (2.0 * zz - 3.0 * xx - 3.0 * yy) * sh[i, 12]
                    + _C3_4 * x * (4.0 * zz - xx - yy) * sh[i, 13]
                    + _C3_5 * z * (xx - yy) * sh[i, 14]
                    + _C3_6 * x * (xx - 3.0 * yy) * sh[i, 15]
                )
    return wp.vec3(wp.max(c[0] + 0.5, 0.0), wp.max(c[1] + 0.5, 0.0), wp.max(c[2] + 0.5, 0.0))


@wp.func
def covariance_from_quat_scale(q: wp.vec4, s: wp.vec3) -> wp.mat33:
    """Σ = R S Sᵀ Rᵀ with R from the (w, x, y, z) quaternion ``q`` (normalised here), S = diag(s)."""
    m = quat_to_matrix(q) * wp.diag(s)
    return m * wp.transpose(m)


@wp.func
def footprint_sigmas(op: float, extent_sigma: float, alpha_min: float) -> float:
    """Mahalanobis radius k beyond which a Gaussian of opacity ``op`` cannot contribute:
    min(extent_sigma, √(2 ln(op / alpha_min))), padded by 0.01 % so that rectangles and row
    spans built from it are conservative (the per-pixel test decides)."""
    return wp.min(extent_sigma, wp.sqrt(wp.max(2.0 * wp.log(op / alpha_min), 0.0))) * 1.0001 + 1.0e-4


@wp.func
def ewa_projection(
    p: wp.vec3,
    sigma_cam: wp.mat33,
    orthographic: int,
    fx: float,
    fy: float,
    cx: float,
    cy: float,
    width: int,
    height: int,
    eps2d: float,
):
    """Pixel centre (u, v) and 2D covariance (a, b, c) = J Σ_cam Jᵀ + eps2d·I of a Gaussian at
    camera point ``p`` (z > 0) with camera covariance ``sigma_cam``."""
    # Rows of the 2×3 Jacobian of the camera → pixel map at p.
    z = p[2]
    u = float(0.0)
    v = float(0.0)
    j0 = wp.vec3()
    j1 = wp.vec3()
    if orthographic != 0:
        u = fx * p[0] + cx
        v = fy * p[1] + cy
        j0 = wp.vec3(fx, 0.0, 0.0)
        j1 = wp.vec3(0.0, fy, 0.0)
    else:
        u = fx * p[0] / z + cx
        v = fy * p[1] / z + cy
        # Clamp the point used by the Jacobian to 1.3× the field of view (3DGS/gsplat).
        tan_x = 0.5 * float(width) / fx
        tan_y = 0.5 * float(height) / fy
        lim_xp = (float(width) - cx) / fx + 0.3 * tan_x
        lim_xn = cx / fx + 0.3 * tan_x
        lim_yp = (float(height) - cy) / fy + 0.3 * tan_y
        lim_yn = cy / fy + 0.3 * tan_y
        tx = z * wp.min(lim_xp, wp.max(-lim_xn, p[0] / z))
        ty = z * wp.min(lim_yp, wp.max(-lim_yn, p[1] / z))
        j0 = wp.vec3(fx / z, 0.0, -fx * tx / (z * z))
        j1 = wp.vec3(0.0, fy / z, -fy * ty / (z * z))
    a = wp.dot(j0, sigma_cam * j0) + eps2d
    b = wp.dot(j0, sigma_cam * j1)
    c = wp.dot(j1, sigma_cam * j1) + eps2d
    return wp.vec2(u, v), wp.vec3(a, b, c)


@wp.kernel
def project_gaussians(
    means: wp.array(dtype=wp.vec3),
    quats: wp.array(dtype=wp.vec4),
    scales: wp.array(dtype=wp.vec3),
    covars: wp.array(dtype=wp.mat33),
    use_covars: int,
    opacities: wp.array(dtype=float),
    sh: wp.array2d(dtype=wp.vec3),
    sh_degree: int,
    view_dirs: wp.array(dtype=wp.vec3),
    use_view_dirs: int,
    rot: wp.mat33,
    trans: wp.vec3,
    cam_pos: wp.vec3,
    forward: wp.vec3,
    orthographic: int,
    fx: float,
    fy: float,
    cx: float,
    cy: float,
    width: int,
    height: int,
    tile_size: int,
    near: float,
    eps2d: float,
    extent_sigma: float,
    alpha_min: float,
    # outputs
    splats: wp.array(dtype=Splat),
    tiles_touched: wp.array(dtype=wp.int32),
    sort_keys: wp.array(dtype=float),
    sort_ids: wp.array(dtype=wp.int32),
):
    """Per Gaussian i. ``rot``/``trans`` = world→camera. ``tiles_touched`` = tiles overlapping
    the footprint rectangle, 0 for a culled Gaussian (behind ``near``, singular 2D covariance,
    opacity below ``alpha_min`` or footprint off-image; its ``splats`` record is then unset)."""
    i = wp.tid()
    sort_ids[i] = i
    sort_keys[i] = _FAR_KEY
    tiles_touched[i] = 0
    op = opacities[i]
    p = rot * means[i] + trans
    z = p[2]
    if not (z >= near and op >= alpha_min):  # written so that NaNs are culled too
        return
    sigma = wp.mat33()
    if use_covars != 0:
        sigma = covars[i]
    else:
        sigma = covariance_from_quat_scale(quats[i], scales[i])
    sigma_cam = rot * sigma * wp.transpose(rot)
    uv, cov = ewa_projection(p, sigma_cam, orthographic, fx, fy, cx, cy, width, height, eps2d)
    u = uv[0]
    v = uv[1]
    a = cov[0]
    b = cov[1]
    c = cov[2]
    det = a * c - b * b
    if not (det > 0.0):
        return
    # Extent: 3σ, or less where even the centre's alpha o·e^{-k²/2} falls below alpha_min.
    k = footprint_sigmas(op, extent_sigma, alpha_min)
    rx = k * wp.sqrt(a)
    ry = k * wp.sqrt(c)
    if not (u + rx >= 0.0 and u - rx <= float(width) and v + ry >= 0.0 and v - ry <= float(height)):
        return  # off-image (tested in floats: far-off centres would overflow int)
    # Pixels whose centre (px + 0.5) lies in [u − rx, u + rx], clamped to the image.
    px0 = wp.max(int(wp.ceil(u - rx - 0.5)), 0)
    px1 = wp.min(int(wp.floor(u + rx - 0.5)), width - 1)
    py0 = wp.max(int(wp.ceil(v - ry - 0.5)), 0)
    py1 = wp.min(int(wp.floor(v + ry - 0.5)), height - 1)
    if px0 > px1 or py0 > py1:
        return
    tiles_touched[i] = wp.int32((px1 / tile_size - px0 / tile_size + 1) * (py1 / tile_size - py0 / tile_size + 1))
    inv = 1.0 / det
    sp = Splat()
    sp.xy = wp.vec2(u, v)
    sp.conic = wp.vec3(c * inv, -b * inv, a * inv)
    sp.opacity = op
    sp.depth = z
    sp.extent2 = k * k
    sp.rect = wp.vec4i(px0, py0, px1, py1)
    sort_keys[i] = z
    d = forward
    if use_view_dirs != 0:
        d = wp.normalize(view_dirs[i])
    elif orthographic == 0:
        d = wp.normalize(means[i] - cam_pos)
    sp.colour = sh_colour(sh, i, sh_degree, d)
    splats[i] = sp


@wp.kernel
def invert_order(order: wp.array(dtype=wp.int32), rank: wp.array(dtype=wp.int32)):
    """rank[order[j]] = j: each Gaussian's position in the front-to-back order."""
    j = wp.tid()
    rank[order[j]] = wp.int32(j)


@wp.kernel
def emit_intersections(
    splats: wp.array(dtype=Splat),
    ends: wp.array(dtype=wp.int32),
    rank: wp.array(dtype=wp.int32),
    tile_size: int,
    tiles_x: int,
    rank_bits: int,
    keys: wp.array(dtype=wp.int64),
    values: wp.array(dtype=wp.int32),
):
    """Gaussian g writes, into slots [ends[g−1], ends[g]) (inclusive scan of tiles touched),
    one pair (tile id << rank_bits | depth rank, g) per tile overlapping its pixel rectangle.
    Reading the records in index order (not depth order) keeps this pass a memory stream."""
    g = wp.tid()
    slot = int(0)
    if g > 0:
        slot = ends[g - 1]
    if slot == ends[g]:
        return  # culled: its record is unset
    r = splats[g].rect
    depth_rank = wp.int64(rank[g])
    for ty in range(r[1] / tile_size, r[3] / tile_size + 1):
        for tx in range(r[0] / tile_size, r[2] / tile_size + 1):
            keys[slot] = (wp.int64(ty * tiles_x + tx) << wp.int64(rank_bits)) | depth_rank
            values[slot] = wp.int32(g)
            slot += 1


@wp.kernel
def tile_ranges(
    keys: wp.array(dtype=wp.int64),
    count: int,
    rank_bits: int,
    tile_start: wp.array(dtype=wp.int32),
    tile_end: wp.array(dtype=wp.int32),
):
    """[tile_start[t], tile_end[t]) = tile t's run in the sorted intersection list, t = key >>
    rank_bits (both zeroed beforehand, so empty tiles stay empty)."""
    k = wp.tid()
    t = int(keys[k] >> wp.int64(rank_bits))
    if k == 0 or int(keys[k - 1] >> wp.int64(rank_bits)) != t:
        tile_start[t] = wp.int32(k)
    if k == count - 1 or int(keys[k + 1] >> wp.int64(rank_bits)) != t:
        tile_end[t] = wp.int32(k + 1)


@wp.func
def splat_alpha(m: wp.vec2, q: wp.vec3, op: float, px: float, py: float, power_max: float, alpha_max: float) -> float:
    """α = min(alpha_max, op·exp(−½ dᵀΣ₂⁻¹d)) at pixel centre (px, py), d = m − p, with the
    conic q = (a, b, c) of Σ₂⁻¹; 0 beyond the extent (½ dᵀΣ₂⁻¹d > power_max)."""
    dx = m[0] - px
    dy = m[1] - py
    power = 0.5 * (q[0] * dx * dx + q[2] * dy * dy) + q[1] * dx * dy
    if power > power_max:
        return 0.0
    return wp.min(alpha_max, op * wp.exp(-power))


@wp.kernel
def composite_pixels(
    tile_start: wp.array(dtype=wp.int32),
    tile_end: wp.array(dtype=wp.int32),
    values: wp.array(dtype=wp.int32),
    splats: wp.array(dtype=Splat),
    tile_size: int,
    tiles_x: int,
    background: wp.vec3,
    extent_sigma: float,
    alpha_min: float,
    alpha_max: float,
    t_min: float,
    # outputs (H, W)
    out_rgb: wp.array2d(dtype=wp.vec3),
    out_alpha: wp.array2d(dtype=float),
    out_depth: wp.array2d(dtype=float),
    out_dominant: wp.array2d(dtype=wp.int64),
    out_final_t: wp.array2d(dtype=float),
    out_last_id: wp.array2d(dtype=wp.int64),
    out_last_slot: wp.array2d(dtype=wp.int32),
):
    """Pixel (row, col): front to back over its tile's run, α = min(α_max, o·exp(−½ dᵀΣ⁻¹d))
    for d = centre − mean with dᵀΣ⁻¹d ≤ extent_sigma²; skip α < α_min; stop before the Gaussian
    that would bring T to ≤ t_min. ``out_last_slot`` = list position of the last one composited
    (−1: none), for a backward pass."""
    row, col = wp.tid()
    tile = (row / tile_size) * tiles_x + col / tile_size
    px = float(col) + 0.5
    py = float(row) + 0.5
    power_max = 0.5 * extent_sigma * extent_sigma
    t = float(1.0)
    rgb = wp.vec3(0.0, 0.0, 0.0)
    dsum = float(0.0)
    best_w = float(0.0)
    best = wp.int64(-1)
    last = wp.int64(-1)
    last_slot = wp.int32(-1)
    for k in range(tile_start[tile], tile_end[tile]):
        g = values[k]
        sp = splats[g]
        alpha = splat_alpha(sp.xy, sp.conic, sp.opacity, px, py, power_max, alpha_max)
        if alpha < alpha_min:
            continue
        next_t = t * (1.0 - alpha)
        if next_t <= t_min:
            break
        w = alpha * t
        rgb += w * sp.colour
        dsum += w * sp.depth
        if w > best_w:
            best_w = w
            best = wp.int64(g)
        last = wp.int64(g)
        last_slot = wp.int32(k)
        t = next_t
    out_rgb[row, col] = rgb + t * background
    out_alpha[row, col] = 1.0 - t
    if t < 1.0:
        out_depth[row, col] = dsum / (1.0 - t)
    else:
        out_depth[row, col] = 0.0
    out_dominant[row, col] = best
    out_final_t[row, col] = t
    out_last_id[row, col] = last
    out_last_slot[row, col] = last_slot


@wp.struct
class PixelState:
    """Running sums of one pixel during :func:`composite_tiles` (one 32-byte record)."""

    rgb: wp.vec3  # Σ w_i c_i
    dsum: float  # Σ w_i z_i
    t: float  # transmittance T
    best_w: float  # largest w_i so far
    best_slot: wp.int32  # its list position
    last_slot: wp.int32  # list position of the last composited Gaussian


@wp.kernel
def composite_tiles(
    tile_start: wp.array(dtype=wp.int32),
    tile_end: wp.array(dtype=wp.int32),
    values: wp.array(dtype=wp.int32),
    splats: wp.array(dtype=Splat),
    width: int,
    height: int,
    tile_size: int,
    tiles_x: int,
    num_tiles: int,
    tile_first: int,
    tile_stride: int,
    background: wp.vec3,
    extent_sigma: float,
    alpha_min: float,
    alpha_max: float,
    t_min: float,
    # scratch: per pixel (H, W), and a live-pixel bit mask per tile row (H, tiles_x)
    state: wp.array2d(dtype=PixelState),
    live: wp.array2d(dtype=wp.int32),
    # outputs (H, W), as composite_pixels
    out_rgb: wp.array2d(dtype=wp.vec3),
    out_alpha: wp.array2d(dtype=float),
    out_depth: wp.array2d(dtype=float),
    out_dominant: wp.array2d(dtype=wp.int64),
    out_final_t: wp.array2d(dtype=float),
    out_last_id: wp.array2d(dtype=wp.int64),
    out_last_slot: wp.array2d(dtype=wp.int32),
):
    """Tile ``tile_first + tid·tile_stride`` (so several CPU threads can share the tiles): the
    same per-pixel sums as :func:`composite_pixels` (each pixel still sees its tile's Gaussians
    in run order), but Gaussian-major: an entry visits, row by row, only the pixels of its
    footprint ellipse (dᵀΣ⁻¹d ≤ k², ``Splat.extent2``) inside the tile that are not yet done
    (bit set in ``live``; tile_size ≤ 31), and the tile stops once all its pixels are done.
    Running sums live in ``state``; outputs (ids looked up from list slots) are written at the end."""
    tile = tile_first + wp.tid() * tile_stride
    if tile >= num_tiles:
        return
    tx = tile % tiles_x
    x0 = tx * tile_size
    y0 = (tile / tiles_x) * tile_size
    x1 = wp.min(x0 + tile_size, width)
    y1 = wp.min(y0 + tile_size, height)
    if tile_start[tile] == tile_end[tile]:  # no Gaussian: the background, without the running sums
        for row in range(y0, y1):
            for col in range(x0, x1):
                out_rgb[row, col] = background
                out_alpha[row, col] = 0.0
                out_final_t[row, col] = 1.0
                out_depth[row, col] = 0.0
                out_last_slot[row, col] = wp.int32(-1)
                out_dominant[row, col] = wp.int64(-1)
                out_last_id[row, col] = wp.int64(-1)
        return
    power_max = 0.5 * extent_sigma * extent_sigma
    fresh = PixelState()
    fresh.rgb = wp.vec3(0.0, 0.0, 0.0)
    fresh.dsum = 0.0
    fresh.t = 1.0
    fresh.best_w = 0.0
    fresh.best_slot = wp.int32(-1)
    fresh.last_slot = wp.int32(-1)
    for row in range(y0, y1):
        live[row, tx] = (1 << (x1 - x0)) - 1
        for col in range(x0, x1):
            state[row, col] = fresh
    remaining = (x1 - x0) * (y1 - y0)
    for k in range(tile_start[tile], tile_end[tile]):
        if remaining == 0:
            break
        g = values[k]
        sp = splats[g]
        r = sp.rect
        m = sp.xy
        q = sp.conic
        op = sp.opacity
        c = sp.colour
        z = sp.depth
        kk = sp.extent2
        for row in range(wp.max(r[1], y0), wp.min(r[3] + 1, y1)):
            py = float(row) + 0.5
            # Columns whose centre lies in the ellipse q0 dx² + 2 q1 dx dy + q2 dy² ≤ k², d = m − p.
            dy = m[1] - py
            disc = q[1] * q[1] * dy * dy - q[0] * (q[2] * dy * dy - kk)
            if disc < 0.0:
                continue
            half = wp.sqrt(disc) / q[0]
            mid = m[0] + q[1] * dy / q[0]
            c0 = wp.max(wp.max(int(wp.ceil(mid - half - 0.5 - 1.0e-3)), r[0]), x0)
            c1 = wp.min(wp.min(int(wp.floor(mid + half - 0.5 + 1.0e-3)), r[2]), x1 - 1)
            if c0 > c1:
                continue
            mask = live[row, tx]
            if (mask >> (c0 - x0)) & ((1 << (c1 - c0 + 1)) - 1) == 0:
                continue
            for col in range(c0, c1 + 1):
                bit = 1 << (col - x0)
                if (mask & bit) == 0:
                    continue
                alpha = splat_alpha(m, q, op, float(col) + 0.5, py, power_max, alpha_max)
                if alpha < alpha_min:
                    continue
                ps = state[row, col]
                next_t = ps.t * (1.0 - alpha)
                if next_t <= t_min:
                    mask = mask ^ bit
                    remaining -= 1
                    continue
                w = alpha * ps.t
                ps.rgb = ps.rgb + w * c
                ps.dsum = ps.dsum + w * z
                if w > ps.best_w:
                    ps.best_w = w
                    ps.best_slot = wp.int32(k)
                ps.last_slot = wp.int32(k)
                ps.t = next_t
                state[row, col] = ps
            live[row, tx] = mask
    for row in range(y0, y1):
        for col in range(x0, x1):
            ps = state[row, col]
            out_rgb[row, col] = ps.rgb + ps.t * background
            out_alpha[row, col] = 1.0 - ps.t
            out_final_t[row, col] = ps.t
            out_depth[row, col] = 0.0
            if ps.t < 1.0:
                out_depth[row, col] = ps.dsum / (1.0 - ps.t)
            out_last_slot[row, col] = ps.last_slot
            out_dominant[row, col] = wp.int64(-1)
            if ps.best_slot >= 0:
                out_dominant[row, col] = wp.int64(values[ps.best_slot])
            out_last_id[row, col] = wp.int64(-1)
            if ps.last_slot >= 0:
                out_last_id[row, col] = wp.int64(values[ps.last_slot])


# ---------------------------------------------------------------------- backward pass


@wp.struct
class EntryGrad:
    """Gradient of the loss w.r.t. one Gaussian's projected quantities from one pixel;
    ``alpha`` = 0 when the Gaussian was not composited there."""

    alpha: float
    xy: wp.vec2
    conic: wp.vec3
    opacity: float
    colour: wp.vec3


@wp.struct
class BackState:
    """One pixel during :func:`composite_tiles_backward`: T after the current Gaussian and
    S = Σ_{later j} c_j α_j T_j + T_final·background (what lies behind it)."""

    t: float
    s: wp.vec3


@wp.func
def entry_backward(
    m: wp.vec2,
    q: wp.vec3,
    op: float,
    colour: wp.vec3,
    px: float,
    py: float,
    power_max: float,
    alpha_min: float,
    alpha_max: float,
    t_after: float,
    s_after: wp.vec3,
    g_rgb: wp.vec3,
    g_alpha: float,
    t_final: float,
) -> EntryGrad:
    """Gradient of one composited Gaussian at pixel centre (px, py) given the transmittance
    after it (``t_after``) and what lies behind (``s_after``): with T_i = t_after / (1 − α),
    ∂rgb/∂c = α T_i, ∂rgb/∂α = c T_i − S/(1 − α), ∂alpha_out/∂α = T_final/(1 − α); then
    α = o·exp(−power) (no gradient to o or power where the α_max clamp is active) and
    power = ½(a dx² + c dy²) + b dx dy, d = m − p. The same tests as :func:`splat_alpha`
    decide whether it was composited."""
    out = EntryGrad()
    out.alpha = 0.0
    dx = m[0] - px
    dy = m[1] - py
    power = 0.5 * (q[0] * dx * dx + q[2] * dy * dy) + q[1] * dx * dy
    if power > power_max:
        return out
    gauss = wp.exp(-power)
    raw = op * gauss
    alpha = wp.min(alpha_max, raw)
    if alpha < alpha_min:
        return out
    one_minus = 1.0 - alpha
    t_i = t_after / one_minus
    out.alpha = alpha
    out.colour = (alpha * t_i) * g_rgb
    g_a = wp.dot(g_rgb, t_i * colour - s_after / one_minus) + g_alpha * t_final / one_minus
    if raw <= alpha_max:
        out.opacity = g_a * gauss
        g_power = -g_a * alpha
        out.xy = g_power * wp.vec2(q[0] * dx + q[1] * dy, q[1] * dx + q[2] * dy)
        out.conic = g_power * wp.vec3(0.5 * dx * dx, dx * dy, 0.5 * dy * dy)
    return out


@wp.kernel
def composite_pixels_backward(
    tile_start: wp.array(dtype=wp.int32),
    values: wp.array(dtype=wp.int32),
    splats: wp.array(dtype=Splat),
    last_slot: wp.array2d(dtype=wp.int32),
    final_t: wp.array2d(dtype=float),
    grad_rgb: wp.array2d(dtype=wp.vec3),
    grad_alpha: wp.array2d(dtype=float),
    tile_size: int,
    tiles_x: int,
    background: wp.vec3,
    extent_sigma: float,
    alpha_min: float,
    alpha_max: float,
    # outputs (1, N), accumulated with atomic adds
    grad_xy: wp.array2d(dtype=wp.vec2),
    grad_conic: wp.array2d(dtype=wp.vec3),
    grad_opacity: wp.array2d(dtype=float),
    grad_colour: wp.array2d(dtype=wp.vec3),
):
    """Pixel (row, col): back to front from its last composited list slot to its tile's
    start, :func:`entry_backward` for each entry; ``grad_alpha`` is the loss gradient w.r.t.
    the alpha output (that of final_T subtracted)."""
    row, col = wp.tid()
    first = tile_start[(row / tile_size) * tiles_x + col / tile_size]
    last = last_slot[row, col]
    if last < 0:
        return
    px = float(col) + 0.5
    py = float(row) + 0.5
    power_max = 0.5 * extent_sigma * extent_sigma
    t_final = final_t[row, col]
    g_rgb = grad_rgb[row, col]
    g_alpha = grad_alpha[row, col]
    t = t_final
    s = t_final * background
    for j in range(last - first + 1):
        g = values[last - j]
        sp = splats[g]
        e = entry_backward(sp.xy, sp.conic, sp.opacity, sp.colour, px, py, power_max, alpha_min, alpha_max,
                           t, s, g_rgb, g_alpha, t_final)  # fmt: skip
        if e.alpha == 0.0:
            continue
        wp.atomic_add(grad_xy, 0, g, e.xy)
        wp.atomic_add(grad_conic, 0, g, e.conic)
        wp.atomic_add(grad_opacity, 0, g, e.opacity)
        wp.atomic_add(grad_colour, 0, g, e.colour)
        t = t / (1.0 - e.alpha)
        s = s + (e.alpha * t) * sp.colour


@wp.kernel
def composite_tiles_backward(
    tile_start: wp.array(dtype=wp.int32),
    tile_end: wp.array(dtype=wp.int32),
    values: wp.array(dtype=wp.int32),
    splats: wp.array(dtype=Splat),
    last_slot: wp.array2d(dtype=wp.int32),
    final_t: wp.array2d(dtype=float),
    grad_rgb: wp.array2d(dtype=wp.vec3),
    grad_alpha: wp.array2d(dtype=float),
    width: int,
    height: int,
    tile_size: int,
    tiles_x: int,
    num_tiles: int,
    tile_first: int,
    tile_stride: int,
    background: wp.vec3,
    extent_sigma: float,
    alpha_min: float,
    alpha_max: float,
    state: wp.array2d(dtype=BackState),
    # outputs (tile_stride, N): this launch adds into row tile_first only
    grad_xy: wp.array2d(dtype=wp.vec2),
    grad_conic: wp.array2d(dtype=wp.vec3),
    grad_opacity: wp.array2d(dtype=float),
    grad_colour: wp.array2d(dtype=wp.vec3),
):
    """Tile ``tile_first + tid·tile_stride``: the gradients of :func:`composite_pixels_backward`,
    Gaussian-major as :func:`composite_tiles` — entries from the tile's largest last slot back
    to its start, each visiting the pixels of its footprint span (the forward's span test)
    whose last slot is at or after it; per-pixel T and S live in ``state``; an entry's
    gradient is summed over its pixels and added once to row ``tile_first``."""
    tile = tile_first + wp.tid() * tile_stride
    if tile >= num_tiles:
        return
    tx = tile % tiles_x
    x0 = tx * tile_size
    y0 = (tile / tiles_x) * tile_size
    x1 = wp.min(x0 + tile_size, width)
    y1 = wp.min(y0 + tile_size, height)
    power_max = 0.5 * extent_sigma * extent_sigma
    top = int(-1)
    for row in range(y0, y1):
        for col in range(x0, x1):
            bs = BackState()
            bs.t = final_t[row, col]
            bs.s = bs.t * background
            state[row, col] = bs
            top = wp.max(top, int(last_slot[row, col]))
    start = tile_start[tile]
    for j in range(top - start + 1):
        k = top - j
        g = values[k]
        sp = splats[g]
        r = sp.rect
        m = sp.xy
        q = sp.conic
        kk = sp.extent2
        acc_xy = wp.vec2(0.0, 0.0)
        acc_conic = wp.vec3(0.0, 0.0, 0.0)
        acc_op = float(0.0)
        acc_colour = wp.vec3(0.0, 0.0, 0.0)
        hits = int(0)
        for row in range(wp.max(r[1], y0), wp.min(r[3] + 1, y1)):
            py = float(row) + 0.5
            dy = m[1] - py
            disc = q[1] * q[1] * dy * dy - q[0] * (q[2] * dy * dy - kk)
            if disc < 0.0:
                continue
            half = wp.sqrt(disc) / q[0]
            mid = m[0] + q[1] * dy / q[0]
            c0 = wp.max(wp.max(int(wp.ceil(mid - half - 0.5 - 1.0e-3)), r[0]), x0)
            c1 = wp.min(wp.min(int(wp.floor(mid + half - 0.5 + 1.0e-3)), r[2]), x1 - 1)
            for col in range(c0, c1 + 1):
                if int(last_slot[row, col]) < k:
                    continue
                bs = state[row, col]
                e = entry_backward(m, q, sp.opacity, sp.colour, float(col) + 0.5, py, power_max, alpha_min, alpha_max,
                                   bs.t, bs.s, grad_rgb[row, col], grad_alpha[row, col], final_t[row, col])  # fmt: skip
                if e.alpha == 0.0:
                    continue
                acc_xy += e.xy
                acc_conic += e.conic
                acc_op += e.opacity
                acc_colour += e.colour
                hits += 1
                bs.t = bs.t / (1.0 - e.alpha)
                bs.s = bs.s + (e.alpha * bs.t) * sp.colour
                state[row, col] = bs
        if hits > 0:
            grad_xy[tile_first, g] = grad_xy[tile_first, g] + acc_xy
            grad_conic[tile_first, g] = grad_conic[tile_first, g] + acc_conic
            grad_opacity[tile_first, g] = grad_opacity[tile_first, g] + acc_op
            grad_colour[tile_first, g] = grad_colour[tile_first, g] + acc_colour


@wp.kernel(enable_backward=True)
def project_drawn(
    ids: wp.array(dtype=wp.int32),
    means: wp.array(dtype=wp.vec3),
    quats: wp.array(dtype=wp.vec4),
    scales: wp.array(dtype=wp.vec3),
    covars: wp.array(dtype=wp.mat33),
    use_covars: int,
    sh: wp.array2d(dtype=wp.vec3),
    sh_degree: int,
    view_dirs: wp.array(dtype=wp.vec3),
    use_view_dirs: int,
    rot: wp.mat33,
    trans: wp.vec3,
    cam_pos: wp.vec3,
    forward: wp.vec3,
    orthographic: int,
    fx: float,
    fy: float,
    cx: float,
    cy: float,
    width: int,
    height: int,
    eps2d: float,
    # outputs (N,), written for i = ids[j] only
    out_xy: wp.array(dtype=wp.vec2),
    out_conic: wp.array(dtype=wp.vec3),
    out_colour: wp.array(dtype=wp.vec3),
):
    """Pixel centre, conic and colour of drawn Gaussian ``ids[j]``, as :func:`project_gaussians`
    computes them, as a differentiable function of the inputs: launched with ``adjoint=True``
    it is the projection's backward pass (Warp generates the adjoint)."""
    j = wp.tid()
    i = ids[j]
    p = rot * means[i] + trans
    sigma = wp.mat33()
    if use_covars != 0:
        sigma = covars[i]
    else:
        sigma = covariance_from_quat_scale(quats[i], scales[i])
    sigma_cam = rot * sigma * wp.transpose(rot)
    uv, cov = ewa_projection(p, sigma_cam, orthographic, fx, fy, cx, cy, width, height, eps2d)
    inv = 1.0 / (cov[0] * cov[2] - cov[1] * cov[1])
    out_xy[i] = uv
    out_conic[i] = wp.vec3(cov[2] * inv, -cov[1] * inv, cov[0] * inv)
    d = forward
    if use_view_dirs != 0:
        d = wp.normalize(view_dirs[i])
    elif orthographic == 0:
        d = wp.normalize(means[i] - cam_pos)
    out_colour[i] = sh_colour(sh, i, sh_degree, d)
