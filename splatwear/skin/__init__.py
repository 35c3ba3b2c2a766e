"""splatwear.skin: per-triangle deformation gradients, polar rotations and Gaussian skinning."""

from splatwear.skin.benchmark import time_skinning
from splatwear.skin.geometry import closest_points_on_triangles
from splatwear.skin.skinning import GaussianSkinner, TriangleGradients, closest_triangles, deformation_gradients, skin_gaussians

__all__ = [
    "GaussianSkinner",
    "TriangleGradients",
    "deformation_gradients",
    "skin_gaussians",
    "closest_triangles",
    "closest_points_on_triangles",
    "time_skinning",
]
