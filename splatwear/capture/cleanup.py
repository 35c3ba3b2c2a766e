"""Automatic cleanup of a captured garment's Gaussians (the paper's manual Blender step) and the
sim-ready checks of its mesh.

Cleanup drops, in this order of reporting (a Gaussian may have several reasons):

- **backdrop**: base colour (SH band 0) within ``cleanup_background_tolerance`` of the backdrop
  the fit used (black) in every channel — splats that learnt the background at the mask edge;
- **floaters**: mean farther than ``cleanup_max_distance`` from the mesh;
- **transparent**: opacity below ``cleanup_min_opacity``.

Sim-ready pass (:func:`make_sim_ready`, run on the fitted template): vertices inside the body
pushed out, folds that make the surface cross itself relaxed locally.

Sim-ready checks (:func:`mesh_checks`): vertex/triangle counts, minimum angle, self-intersections
(every mesh edge tested against the triangles near it that share no vertex with it, by a
segment–triangle intersection test) and the signed distance of the vertices to the rest skin.
"""

from __future__ import annotations

import itertools

import numpy as np
import torch
from scipy.sparse import csr_matrix
from scipy.spatial import cKDTree

from splatwear.config import CaptureBuildConfig
from splatwear.garment.geometry import SurfaceProjector, boundary_edges, triangle_angles, unique_edges
from splatwear.splat import GaussianSet, sh0_to_rgb

__all__ = ["backdrop_coloured", "clean_gaussians", "intersecting_pairs", "self_intersections", "make_sim_ready", "mesh_checks"]

SLIVER_PASSES = 3  # sim-ready pass: sliver passes after relaxations, at most


def backdrop_coloured(gaussians: GaussianSet, tolerance: float, background=(0.0, 0.0, 0.0)) -> torch.Tensor:
    """(N,) bool: the Gaussians whose band-0 colour is within ``tolerance`` of the ``background``
    in every channel — paint for the masked-out backdrop (and for the mannequin, black in the
    masked images), not garment."""
    rgb = sh0_to_rgb(gaussians.sh[:, 0].detach().cpu()).clamp(0, 1)
    return ((rgb - torch.as_tensor(background, dtype=rgb.dtype)).abs() <= tolerance).all(1)


def clean_gaussians(gaussians: GaussianSet, vertices: np.ndarray, triangles: np.ndarray, config: CaptureBuildConfig,
                    background=(0.0, 0.0, 0.0)) -> tuple[GaussianSet, dict]:  # fmt: skip
    """The Gaussians kept (see the module docstring) and the counts dropped per reason."""
    g = gaussians.to("cpu")
    backdrop = backdrop_coloured(g, config.cleanup_background_tolerance, background)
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


def intersecting_pairs(vertices: np.ndarray, triangles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The (edge, triangle) pairs that cross, the triangle sharing no vertex with the edge: (P, 2)
    edge vertex indices and (P,) triangle indices. Candidates are the triangles whose centroid
    lies within the edge's half length plus the largest triangle radius of the edge's midpoint."""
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
    return edges[e[hits]], t[hits]


def self_intersections(vertices: np.ndarray, triangles: np.ndarray) -> int:
    """Number of crossing (edge, triangle) pairs (:func:`intersecting_pairs`)."""
    return int(len(intersecting_pairs(vertices, triangles)[1]))


def _relaxation_neighbours(triangles: np.ndarray, count: int) -> csr_matrix:
    """(V, V) adjacency a relaxation step averages over: the mesh edges, but for a vertex on an
    opening only its two neighbours along the opening (so the opening keeps its line)."""
    edges = unique_edges(triangles)[0]
    border = boundary_edges(triangles)
    on_border = np.zeros(count, bool)
    on_border[border.ravel()] = True
    i, j = np.r_[edges[:, 0], edges[:, 1]], np.r_[edges[:, 1], edges[:, 0]]
    inner = ~on_border[i]  # a border vertex takes no interior neighbour
    i, j = np.r_[i[inner], border[:, 0], border[:, 1]], np.r_[j[inner], border[:, 1], border[:, 0]]
    return csr_matrix((np.ones(len(i)), (i, j)), shape=(count, count))


def make_sim_ready(vertices: np.ndarray, triangles: np.ndarray, surface, config: CaptureBuildConfig,
                   min_angle_deg: float = 15.0) -> tuple[np.ndarray, np.ndarray, dict]:  # fmt: skip
    """The mesh (vertices (V, 3) m, triangles) with no vertex inside the body and no
    self-intersection, by rounds of: vertices inside the rest skin (``surface``, a
    ``BodySurface``) onto nearest point + ``outside_clearance`` · normal; then, where an edge
    crosses a triangle, the vertices of both and their neighbours within ``1 + round // 4`` rings
    take ``simready_smooth_steps`` Laplacian steps (each half-way to the mean of their neighbours;
    on an opening, of the two along it) — a fold relaxes flat, the rest of the mesh does not
    move. A relaxed fold leaves thin triangles: when no crossing is left but an angle under
    ``min_angle_deg`` is, the remesher's sliver pass runs (collapses, flips: the triangle count
    may change; at most ``SLIVER_PASSES`` times) and the rounds go on. Stops at the first round
    that finds neither a vertex inside nor a crossing (nor a sliver after a relaxation); the
    report says what was found before and what is left (0 and 0 unless ``simready_rounds`` ran
    out). Two flat sheets that cross are not separated by relaxation: they stay reported."""
    from splatwear.garment.remesh import improve_slivers, surface_projection

    v0 = np.asarray(vertices, np.float64)
    v, f = v0.copy(), np.asarray(triangles, np.int64)
    before, rounds, pushed, relaxed, relaxations, sliver_passes = None, 0, 0, 0, 0, 0
    neighbours = _relaxation_neighbours(f, len(v))
    for rounds in range(config.simready_rounds + 1):
        v, inside, _ = surface.push_out(v, config.outside_clearance, below=0.0)
        pushed += inside
        pair_edges, pair_triangles = intersecting_pairs(v, f)
        before = before or {"self_intersections": int(len(pair_triangles)), "vertices_inside_body": inside}
        if rounds == config.simready_rounds:
            break
        if len(pair_triangles) == 0:
            if not relaxed or triangle_angles(v, f).min() >= min_angle_deg or sliver_passes == SLIVER_PASSES:
                break
            v, f = improve_slivers(v, f, surface_projection(v, f), min_angle_deg)
            neighbours, sliver_passes, relaxed = _relaxation_neighbours(f, len(v)), sliver_passes + 1, 0
            continue
        region = np.zeros(len(v), bool)
        region[np.r_[pair_edges.ravel(), f[pair_triangles].ravel()]] = True
        for _ in range(1 + rounds // 4):
            region |= neighbours @ region > 0
        degree = np.maximum(np.asarray(neighbours.sum(1)).ravel(), 1.0)[region, None]
        for _ in range(config.simready_smooth_steps):
            v[region] += 0.5 * ((neighbours @ v)[region] / degree - v[region])
        relaxed, relaxations = relaxed + 1, relaxations + 1
    return v, f, {"before": before, "rounds": rounds, "pushed_out": pushed, "relaxations": relaxations, "sliver_passes": sliver_passes,
                  "self_intersections": int(len(pair_triangles)), "vertices_inside_body": int((surface.signed_distance(v)[0] < 0).sum()),
                  "vertices": int(len(v)), "min_angle_deg": float(triangle_angles(v, f).min())}  # fmt: skip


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
