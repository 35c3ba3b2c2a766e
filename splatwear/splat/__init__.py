"""splatwear.splat: Gaussian sets, 3DGS PLY I/O and spherical harmonics."""

from splatwear.splat.gaussians import GaussianSet, covariances_from
from splatwear.splat.ply import PlyOpacityWarning, PlyQuaternionWarning, read_ply, write_ply
from splatwear.splat.camera import intrinsics_from_fov, look_at
from splatwear.splat.rasterize import Rasterizer, ScreenStats, rasterize
from splatwear.splat.sh import eval_sh, num_sh_coeffs, rgb_to_sh0, sh0_to_rgb, sh_basis, sh_degree_of

__all__ = [
    "GaussianSet",
    "covariances_from",
    "read_ply",
    "write_ply",
    "PlyOpacityWarning",
    "PlyQuaternionWarning",
    "eval_sh",
    "sh_basis",
    "num_sh_coeffs",
    "sh_degree_of",
    "rgb_to_sh0",
    "sh0_to_rgb",
    "rasterize",
    "Rasterizer",
    "ScreenStats",
    "look_at",
    "intrinsics_from_fov",
]
