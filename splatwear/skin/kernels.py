"""Warp kernels for Gaussian skinning (launched by :mod:`splatwear.skin.skinning`).

Maths (Sumner & Popović 2004, paper §3.3). For a triangle (x0, x1, x2) with e1 = x1 − x0,
e2 = x2 − x0 and n = e1 × e2, the implicit tetrahedron's fourth edge is n / √|n|, and the
frame matrix has the columns D = [e1, e2, n/√|n|]. The deformation gradient is
F = D · D_rest⁻¹; it maps every triangle edge exactly and scales the normal direction by the
square root of the area change. R = U Vᵀ from the SVD F = U Σ Vᵀ is the polar rotation; det F > 0
for every non-degenerate triangle (det D = |n|^{3/2}), where the scaled Newton iteration finds R
at a fraction of ``svd3``'s cost (see :func:`polar_rotation`; the SVD stays as the fallback, and
flips the smallest singular value's axis should det(U Vᵀ) come out negative).

Per Gaussian i on triangle t with anchor vertex a and rest offset r:
mean = x_a + F_t r, covariance = (F_t M_i)(F_t M_i)ᵀ with M_i = R(q_i) S_i its rest
square root (Σ_i = M_i M_iᵀ), and the SH view rotation R_t (d_rest = R_tᵀ d).
"""

from __future__ import annotations

import splatwear  # noqa: F401  (Warp's kernel cache goes under $SPLATWEAR_CACHE)
import warp as wp

__all__ = [
    "tet_frame",
    "polar_rotation",
    "polar_rotation_svd",
    "mark_triangles_kernel",
    "triangle_gradients_kernel",
    "skin_gaussians_kernel",
    "rest_view_dir",
    "rest_view_dirs_kernel",
    "closest_triangle_kernel",
]


@wp.func
def tet_frame(x0: wp.vec3, x1: wp.vec3, x2: wp.vec3) -> wp.mat33:
    """Columns e1, e2, n/√|n| of the implicit tetrahedron (n = 0 for a collapsed triangle)."""
    e1 = x1 - x0
    e2 = x2 - x0
    n = wp.cross(e1, e2)
    length = wp.length(n)
    if length > 0.0:
        n = n / wp.sqrt(length)
    return wp.matrix_from_cols(e1, e2, n)


_POLAR_ITERATIONS = wp.constant(12)  # scaled Newton steps before the SVD fallback (a walk's triangles: 1–4)
_POLAR_TOLERANCE = wp.constant(1.0e-5)  # max |X_{k+1} − X_k| entry at which X_{k+1} is taken (error ≈ its square)


@wp.func
def polar_rotation_svd(f: wp.mat33) -> wp.mat33:
    """R = U Vᵀ from ``svd3``, with the smallest singular value's axis flipped where det R < 0."""
    u = wp.mat33()
    sigma = wp.vec3()
    v = wp.mat33()
    wp.svd3(f, u, sigma, v)
    r = u * wp.transpose(v)
    if wp.determinant(r) < 0.0:
        # flip the axis of the smallest singular value (svd3 sorts them by magnitude)
        u = wp.matrix_from_cols(u[:, 0], u[:, 1], -u[:, 2])
        r = u * wp.transpose(v)
    return r


@wp.func
def polar_rotation(f: wp.mat33) -> wp.mat33:
    """The rotation R closest to ``f``, with det R = +1.

    For det f > 0 (every non-degenerate triangle's F) by the scaled Newton iteration
    X ← ½(γX + γ⁻¹X⁻ᵀ), γ = det(X)^(−1/3), which converges quadratically to the orthogonal polar
    factor U Vᵀ (proper, since det f > 0); X⁻ᵀ has the columns (x₁×x₂, x₂×x₀, x₀×x₁)/det X.
    Otherwise, or when it has not converged after ``_POLAR_ITERATIONS`` steps, by the SVD
    (:func:`polar_rotation_svd`)."""
    x = f
    for _ in range(_POLAR_ITERATIONS):
        x0 = x[:, 0]
        x1 = x[:, 1]
        x2 = x[:, 2]
        c0 = wp.cross(x1, x2)
        det = wp.dot(x0, c0)
        if not (det > 0.0):  # also NaN
            break
        g = wp.pow(det, -1.0 / 3.0)
        step = 0.5 * (g * x + wp.matrix_from_cols(c0, wp.cross(x2, x0), wp.cross(x0, x1)) * (1.0 / (g * det)))
        d = step - x
        change = float(0.0)
        for i in range(3):
            for j in range(3):
                change = wp.max(change, wp.abs(d[i, j]))
        x = step
        if change < _POLAR_TOLERANCE:
            return x
    return polar_rotation_svd(f)


@wp.kernel
def mark_triangles_kernel(
    ids: wp.array(dtype=wp.int64),
    gaussian_triangle: wp.array(dtype=wp.int32),
    stamp: wp.array(dtype=wp.int32),
    current: wp.int32,
):
    """stamp[triangle of Gaussian ids[m]] = current (all writers write the same value)."""
    m = wp.tid()
    stamp[gaussian_triangle[ids[m]]] = current


@wp.kernel
def triangle_gradients_kernel(
    vertices: wp.array(dtype=wp.vec3),
    triangles: wp.array2d(dtype=wp.int32),
    rest_inverse: wp.array(dtype=wp.mat33),
    stamp: wp.array(dtype=wp.int32),
    current: wp.int32,
    with_rotations: wp.int32,
    out_f: wp.array(dtype=wp.mat33),
    out_r: wp.array(dtype=wp.mat33),
):
    """F_t = D_t D_rest,t⁻¹ and (when ``with_rotations``) its polar rotation, for triangles whose
    stamp is ``current`` (every triangle when ``current`` < 0)."""
    t = wp.tid()
    if current >= 0 and stamp[t] != current:
        return
    x0 = vertices[triangles[t, 0]]
    x1 = vertices[triangles[t, 1]]
    x2 = vertices[triangles[t, 2]]
    f = tet_frame(x0, x1, x2) * rest_inverse[t]
    out_f[t] = f
    if with_rotations != 0:
        out_r[t] = polar_rotation(f)


@wp.func
def rest_view_dir(r: wp.mat33, mean: wp.vec3, camera_centre: wp.vec3) -> wp.vec3:
    """d_rest = Rᵀ (mean − camera centre): the SH lookup direction in the rest frame (not unit)."""
    return wp.transpose(r) * (mean - camera_centre)


@wp.kernel
def skin_gaussians_kernel(
    ids: wp.array(dtype=wp.int64),
    gaussian_triangle: wp.array(dtype=wp.int32),
    anchor: wp.array(dtype=wp.int32),
    offset: wp.array(dtype=wp.vec3),
    rest_sqrt_cov: wp.array(dtype=wp.mat33),
    vertices: wp.array(dtype=wp.vec3),
    tri_f: wp.array(dtype=wp.mat33),
    tri_r: wp.array(dtype=wp.mat33),
    with_rotations: wp.int32,
    with_view_dirs: wp.int32,
    camera_centre: wp.vec3,
    out_means: wp.array(dtype=wp.vec3),
    out_covars: wp.array(dtype=wp.mat33),
    out_rotations: wp.array(dtype=wp.mat33),
    out_view_dirs: wp.array(dtype=wp.vec3),
):
    """Output slot m holds Gaussian ids[m]: mean x_a + F r, covariance (F M)(F M)ᵀ, rotation R
    and, when ``with_view_dirs`` (which needs the rotations), the rest-frame view direction
    Rᵀ (mean − camera centre) as :func:`rest_view_dirs_kernel`."""
    m = wp.tid()
    i = ids[m]
    t = gaussian_triangle[i]
    f = tri_f[t]
    mean = vertices[anchor[i]] + f * offset[i]
    out_means[m] = mean
    a = f * rest_sqrt_cov[i]
    out_covars[m] = a * wp.transpose(a)
    if with_rotations != 0:
        r = tri_r[t]
        out_rotations[m] = r
        if with_view_dirs != 0:
            out_view_dirs[m] = rest_view_dir(r, mean, camera_centre)


@wp.kernel
def rest_view_dirs_kernel(
    means: wp.array(dtype=wp.vec3),
    rotations: wp.array(dtype=wp.mat33),
    camera_centre: wp.vec3,
    out_dirs: wp.array(dtype=wp.vec3),
):
    """:func:`rest_view_dir` of row m."""
    m = wp.tid()
    out_dirs[m] = rest_view_dir(rotations[m], means[m], camera_centre)


@wp.kernel
def closest_triangle_kernel(
    mesh: wp.uint64,
    points: wp.array(dtype=wp.vec3),
    max_distance: float,
    out_face: wp.array(dtype=wp.int32),
    out_closest: wp.array(dtype=wp.vec3),
):
    """Nearest triangle of a Warp BVH mesh to each point (−1 when none within ``max_distance``)."""
    i = wp.tid()
    query = wp.mesh_query_point_no_sign(mesh, points[i], max_distance)
    if query.result:
        out_face[i] = query.face
        out_closest[i] = wp.mesh_eval_position(mesh, query.face, query.u, query.v)
    else:
        out_face[i] = -1
        out_closest[i] = points[i]
