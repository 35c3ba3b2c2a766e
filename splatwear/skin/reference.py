"""Plain torch (float64) references for the skinning kernels. Slow and dense: tests only.

Same maths as :mod:`splatwear.skin.kernels`, written independently: torch.linalg for the
inverse and the SVD, brute force over all triangles for the nearest-triangle query.
"""

from __future__ import annotations

import torch

from splatwear.core import closest_points_on_triangles
from splatwear.splat import covariances_from

__all__ = ["tet_frame", "triangle_gradients", "skin_gaussians", "closest_triangle"]


def tet_frame(vertices: torch.Tensor, triangles: torch.Tensor) -> torch.Tensor:
    """D (F, 3, 3) with columns e1, e2, (e1 × e2)/√|e1 × e2|."""
    x = vertices.double()[triangles.long()]
    e1, e2 = x[:, 1] - x[:, 0], x[:, 2] - x[:, 0]
    n = torch.linalg.cross(e1, e2)
    n = n / torch.sqrt(torch.linalg.norm(n, dim=1, keepdim=True))
    return torch.stack([e1, e2, n], dim=2)


def triangle_gradients(rest_vertices, triangles, vertices) -> tuple[torch.Tensor, torch.Tensor]:
    """F = D D_rest⁻¹ and its proper polar rotation R = U diag(1, 1, det(U Vᵀ)) Vᵀ, (F, 3, 3) float64."""
    f = tet_frame(vertices, triangles) @ torch.linalg.inv(tet_frame(rest_vertices, triangles))
    u, _, vh = torch.linalg.svd(f)
    sign = torch.sign(torch.linalg.det(u @ vh))
    u = torch.cat([u[:, :, :2], u[:, :, 2:] * sign[:, None, None]], dim=2)
    return f, u @ vh


def skin_gaussians(rest_vertices, triangles, vertices, triangle, anchor, offset, quats, log_scales):
    """Skinned means (N,3), covariances F Σ Fᵀ (N,3,3) and rotations R (N,3,3), float64."""
    f, r = triangle_gradients(rest_vertices, triangles, vertices)
    ft = f[triangle.long()]
    means = vertices.double()[anchor.long()] + (ft @ offset.double()[:, :, None])[:, :, 0]
    sigma = covariances_from(quats.double(), log_scales.double())
    return means, ft @ sigma @ ft.transpose(1, 2), r[triangle.long()]


def closest_triangle(vertices, triangles, points) -> tuple[torch.Tensor, torch.Tensor]:
    """Brute force: distance (N, F) from every point to every triangle, float64, and the argmin (N,)."""
    x = vertices.double()[triangles.long()]
    closest, _ = closest_points_on_triangles(points.double()[:, None, :], x[None, :, 0], x[None, :, 1], x[None, :, 2])
    distance = torch.linalg.norm(closest - points.double()[:, None, :], dim=-1)
    return distance, distance.argmin(dim=1)
