"""Gaussians seeded on a surface: flat discs at Poisson-disc samples (Bridson 2007).

For N Gaussians on a surface of area A the mean spacing is h = √(A / N). Each Gaussian sits
at a Poisson-disc sample, its rotation's columns are (t1, t2, n) with n the triangle normal
and t1 a random tangent, its standard deviations are (σ, σ, flatness · σ) with
σ = ``disc_sigma`` · h, its opacity ``disc_opacity``, its colour the texture at its centre
(SH degree 0 coefficient, higher bands zero).

Fur (the paper's fur vest): the same samples lifted off the surface by a height
η ~ U(0, fur_length) along a normal tilted by up to 25°, elongated along it
(σ_axis = max(0.4 · fur_length, 1.5 σ)), the colour darkened towards the roots.

:func:`coverage_transmittance` measures the cover: at random surface points it multiplies
(1 − α_i) over the Gaussians, α_i = o_i exp(−½ d_i² / σ_i²) with d_i the in-plane distance —
the transmittance a camera looking along the normal would see through the garment at rest.
"""

from __future__ import annotations

import math

import numpy as np
import torch

from splatwear.config import GarmentConfig
from splatwear.garment.geometry import tangent_frames
from splatwear.garment.sampling import PoissonSamples, poisson_disc_sample, uniform_surface_sample
from splatwear.core import matrix_to_quat, triangle_areas, triangle_normals
from splatwear.splat import GaussianSet, num_sh_coeffs, rgb_to_sh0

__all__ = ["surface_gaussians", "coverage_transmittance", "mean_spacing"]


def mean_spacing(area: float, count: int) -> float:
    """h = √(A / N) in metres."""
    return math.sqrt(area / max(count, 1))


def _logit(p: float) -> float:
    return math.log(p / (1.0 - p))


def surface_gaussians(
    vertices: np.ndarray,
    triangles: np.ndarray,
    count: int,
    colour,
    config: GarmentConfig,
    seed: int = 0,
    fur: bool = False,
) -> tuple[GaussianSet, PoissonSamples]:
    """``count`` Gaussians on the mesh (see the module docstring).

    ``colour(points (N, 3), normals (N, 3)) -> rgb (N, 3)`` gives the texture.
    Returns the Gaussians (float32, CPU) and the Poisson-disc samples they were seeded at."""
    vertices = np.asarray(vertices, dtype=np.float64)
    triangles = np.asarray(triangles, dtype=np.int64)
    samples = poisson_disc_sample(vertices, triangles, count=count, candidates=config.poisson_candidates, seed=seed)
    rng = np.random.default_rng(seed + 7)
    n = len(samples)
    area = float(triangle_areas(vertices, triangles).sum())
    sigma = config.disc_sigma * mean_spacing(area, n)
    # frame columns (t1, t2, n): a random spin about the normal
    nrm = samples.normals
    frame = tangent_frames(nrm, rng)
    t1, t2 = frame[:, :, 0], frame[:, :, 1]
    rgb = colour(samples.points, nrm)
    means = samples.points.copy()
    axis = nrm
    scales = np.tile([sigma, sigma, config.disc_flatness * sigma], (n, 1))
    if fur:
        # tilt the strand axis by up to 25° towards t1, lift the Gaussian along it
        tilt = np.radians(25.0) * np.sqrt(rng.random((n, 1)))
        axis = np.cos(tilt) * nrm + np.sin(tilt) * t1
        t1 = np.cross(t2, axis)
        height = config.fur_length * rng.random(n)
        means = means + height[:, None] * axis
        scales = np.tile([sigma, sigma, max(0.4 * config.fur_length, 1.5 * sigma)], (n, 1))
        rgb = rgb * (0.55 + 0.6 * (height / config.fur_length))[:, None]
    frames = np.stack([t1, t2, axis], axis=2)
    quats = matrix_to_quat(frames)
    k = num_sh_coeffs(config.sh_degree)
    sh = torch.zeros(n, k, 3)
    sh[:, 0] = rgb_to_sh0(torch.from_numpy(np.clip(rgb, 0.0, 1.0)).float())
    gaussians = GaussianSet(
        torch.from_numpy(means).float(),
        torch.from_numpy(quats).float(),
        torch.from_numpy(np.log(scales)).float(),
        torch.full((n,), _logit(config.disc_opacity)),
        sh,
    )
    return gaussians, samples


def coverage_transmittance(gaussians: GaussianSet, vertices: np.ndarray, triangles: np.ndarray, probes: int = 4000, seed: int = 0) -> np.ndarray:
    """Transmittance (probes,) through the Gaussians at random surface points, looking along
    the surface normal (see the module docstring); 0 = fully covered, 1 = see-through."""
    from scipy.spatial import cKDTree

    rng = np.random.default_rng(seed)
    points, tri = uniform_surface_sample(vertices, triangles, probes, rng)
    normals = triangle_normals(vertices, triangles)[tri]
    means = gaussians.means.double().numpy()
    sigma = gaussians.scales.double().numpy()[:, :2].max(axis=1)
    opacity = gaussians.opacities.double().numpy()
    tree = cKDTree(means)
    reach = 3.0 * float(sigma.max()) + 0.02
    log_t = np.zeros(probes)
    for i, near in enumerate(tree.query_ball_point(points, reach)):
        if not near:
            continue
        d = means[near] - points[i]
        d -= np.outer(d @ normals[i], normals[i])  # in-plane distance
        alpha = np.minimum(opacity[near] * np.exp(-0.5 * np.einsum("ij,ij->i", d, d) / sigma[near] ** 2), 0.99)
        log_t[i] = np.log1p(-alpha).sum()
    return np.exp(log_t)
