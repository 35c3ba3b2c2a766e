"""Warp functions shared by the stages' kernels: the twins of :mod:`splatwear.core.geometry` and
:mod:`splatwear.core.rotations` (tests in ``tests/core/test_core_kernels.py``).

Import this module only from kernel modules (it imports Warp); a kernel calls e.g.
``triangle_normal(a, b, c)`` like any ``@wp.func``.
"""

from __future__ import annotations

import warp as wp

__all__ = ["triangle_normal", "quat_to_matrix"]


@wp.func
def triangle_normal(a: wp.vec3, b: wp.vec3, c: wp.vec3) -> wp.vec3:
    """Unit normal of (b − a) × (c − a); zero when degenerate (:func:`splatwear.core.geometry.triangle_normals`)."""
    n = wp.cross(b - a, c - a)
    length = wp.length(n)
    if length > 0.0:
        n = n / length
    return n


@wp.func
def quat_to_matrix(q: wp.vec4) -> wp.mat33:
    """Rotation of the (w, x, y, z) quaternion ``q``, normalised first (:func:`splatwear.core.rotations.quat_to_matrix`)."""
    qn = wp.normalize(q)
    w = qn[0]
    x = qn[1]
    y = qn[2]
    z = qn[3]
    return wp.mat33(
        1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y),
        2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x),
        2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y),
    )  # fmt: skip
