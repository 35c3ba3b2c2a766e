"""Automatic cleanup of a captured garment's Gaussians (the paper's manual Blender step) and the
sim-ready checks of its mesh.

Cleanup drops, in this order of reporting (a Gaussian may have several reasons):

- **backdrop**: base colour (SH band 0) within ``cleanup_background_tolerance`` of the backdrop
  the fit used (black) in every channel — splats that learnt the background at the mask edge;
- **floaters**: mean farther than ``cleanup_max_distance`` from the mesh;
- **transparent**: opacity below ``cleanup_min_opacity``.

Sim-ready checks (:func:`mesh_checks`): vertex/triangle counts, minimum angle, self-intersections
(every mesh edge tested against the triangles near it that share no vertex with it, by a
segment–triangle intersection test) and the signed distance of the vertices to the rest skin.
"""

from __future__ import annotations

import itertools

import numpy as np
import torch
from scipy.spatial import cKDTree

from splatwear.config import CaptureBuildConfig
from splatwear.garment.geometry import SurfaceProjector, triangle_angles, unique_edges
from splatwear.splat import GaussianSet, sh0_to_rgb

__all__ = ["clean_gaussians", "self_intersections", "mesh_checks"]


def clean_gaussians(gaussians: GaussianSet, vertices: np.ndarray, triangles: np.ndarray, config: CaptureBuildConfig,
                    background=(0.0, 0.0, 0.0)) -> tuple[GaussianSet, dict]:  # fmt: skip
    """The Gaussians kept (see the module docstring) and the counts dropped per reason."""
    g = gaussians.to("cpu")
    rgb = sh0_to_rgb(g.sh[:, 0]).clamp(0, 1)
    backdrop = ((rgb - torch.as_tensor(background, dtype=rgb.dtype)).abs() <= config.cleanup_background_tolerance).all(1)
    q, _, _ = SurfaceProjector(vertices, triangles, k=12).project(g.means.double().numpy())
    far = torch.from_numpy(np.linalg.norm(q - g.means.double().numpy(), axis=1) > config.cleanup_max_distance)
    transparent = g.opacities < config.cleanup_min_opacity
    keep = ~(backdrop | far | transparent)
    counts = {"input": len(g), "backdrop": int(backdrop.sum()), "floaters": int(far.sum()), "transparent": int(transparent.sum()),
              "kept": int(keep.sum())}  # fmt: skip
    return g[keep], counts


def _segment_hits_triangle(p0, p1, a, b, c) -> np.ndarray:
    """(N,) bool: segment p0→p1 crosses triangle (a, b, c) (Möller–Trumbore, strict interior)."""
    d = p1 - p0
    e1, e2 = b - a, c - a
    h = np.cross(d, e2)
    det = np.einsum("ij,ij->i", e1, h)
    ok = np.abs(det) > 1e-18
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    s = p0 - a
    u = inv * np.einsum("ij,ij->i", s, h)
    qv = np.cross(s, e1)
    v = inv * np.einsum("ij,ij->i", d, qv)
    t = inv * np.einsum("ij,ij->i", e2, qv)
    eps = 1e-9
    return ok & (u > eps) & (v > eps) & (u + v < 1 - eps) & (t > eps) & (t < 1 - eps)


def self_intersections(vertices: np.ndarray, triangles: np.ndarray) -> int:
    """Number of (edge, triangle) pairs that cross, the triangle sharing no vertex with the
    edge; candidates are the triangles whose centroid lies within the edge's half length plus
    the largest triangle radius of the edge's midpoint."""
    v = np.asarray(vertices, np.float64)
    f = np.asarray(triangles, np.int64)
    edges = unique_edges(f)[0]
    centroid = v[f].mean(1)
    radius = float(np.linalg.norm(v[f] - centroid[:, None], axis=2).max())
    mid = 0.5 * (v[edges[:, 0]] + v[edges[:, 1]])
    half = 0.5 * np.linalg.norm(v[edges[:, 0]] - v[edges[:, 1]], axis=1)
    tree = cKDTree(centroid)
    near = tree.query_ball_point(mid, half + radius)  # per edge: a list of candidate triangles
    counts = np.fromiter(map(len, near), np.int64, len(near))
    e = np.repeat(np.arange(len(near), dtype=np.int64), counts)
    t = np.fromiter(itertools.chain.from_iterable(near), np.int64, int(counts.sum()))
    shares = (f[t] == edges[e, 0:1]).any(1) | (f[t] == edges[e, 1:2]).any(1)
    e, t = e[~shares], t[~shares]
    hits = _segment_hits_triangle(v[edges[e, 0]], v[edges[e, 1]], v[f[t, 0]], v[f[t, 1]], v[f[t, 2]])
    return int(hits.sum())


def mesh_checks(vertices: np.ndarray, triangles: np.ndarray, surface=None) -> dict:
    """Counts, min angle (degrees), self-intersections and, with ``surface`` (a
    ``BodySurface``), the smallest signed distance to the rest skin (m) and the number of
    vertices inside it."""
    v = np.asarray(vertices, np.float64)
    f = np.asarray(triangles, np.int64)
    out = {"vertices": int(len(v)), "triangles": int(len(f)), "min_angle_deg": float(triangle_angles(v, f).min()),
           "self_intersections": self_intersections(v, f)}  # fmt: skip
    if surface is not None:
        sd = surface.signed_distance(v)[0]
        out["min_skin_distance_m"] = float(sd.min())
        out["vertices_inside_body"] = int((sd < 0).sum())
    return out
