"""splatwear.skin: per-triangle deformation gradients, polar rotations and Gaussian skinning."""

from splatwear.skin.skinning import GaussianSkinner, TriangleGradients, closest_triangles, deformation_gradients, skin_gaussians

__all__ = [
    "GaussianSkinner",
    "TriangleGradients",
    "deformation_gradients",
    "skin_gaussians",
    "closest_triangles",
]
