"""Poisson-disc sampling of a triangle surface (Bridson 2007, adapted to surfaces).

Bridson's algorithm keeps an *active list*; each active sample proposes ``k`` candidates in the
annulus [r, 2r] around it and a candidate is accepted when no sample lies closer than ``r``;
a sample whose ``k`` candidates all fail is retired. On a surface the annulus lies in the
tangent plane of the active sample and candidates are snapped to the nearest surface point.

This implementation processes the whole active list at once (a "wave"): every active sample
proposes its ``k`` candidates, candidates closer than ``r`` to an accepted sample are dropped,
and conflicts among the survivors are resolved by a Luby-style independent set (a candidate
wins when it has the smallest random priority among its conflicting neighbours). Accepted
samples are kept in a two-level KD-tree (a large tree rebuilt rarely and a small recent one),
so each wave costs O(candidates · log N). Distances are Euclidean in 3D, as is usual for surface
Poisson-disc sets: every pair of samples is at least ``r`` apart.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial import cKDTree

from splatwear.errors import SplatwearError
from splatwear.core import triangle_areas, triangle_normals
from splatwear.garment.geometry import SurfaceProjector, tangent_frames

__all__ = ["PoissonSamples", "poisson_disc_radius", "poisson_disc_sample", "uniform_surface_sample"]

# Packing density of the sets this sampler makes: N · (√3/2) r² ≈ PACKING · area (hexagonal
# packing would be 1). Measured on a sphere with k = 20: 0.52–0.53; used only to pick r for a
# requested count.
_PACKING = 0.53


class PoissonSamples:
    """Samples on a mesh: ``points`` (N, 3), ``triangles`` (N,) the triangle each lies on,
    ``normals`` (N, 3) that triangle's unit normal, and ``radius`` the minimum distance."""

    def __init__(self, points: np.ndarray, triangles: np.ndarray, normals: np.ndarray, radius: float):
        self.points = points
        self.triangles = triangles
        self.normals = normals
        self.radius = radius

    def __len__(self) -> int:
        return len(self.points)

    def subset(self, index: np.ndarray) -> "PoissonSamples":
        return PoissonSamples(self.points[index], self.triangles[index], self.normals[index], self.radius)


def uniform_surface_sample(vertices: np.ndarray, triangles: np.ndarray, n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """``n`` area-uniform random points (n, 3) on the mesh and their triangle indices (n,)."""
    areas = triangle_areas(vertices, triangles)
    tri = rng.choice(len(triangles), size=n, p=areas / areas.sum())
    u, v = rng.random(n), rng.random(n)
    flip = u + v > 1
    u[flip], v[flip] = 1 - u[flip], 1 - v[flip]
    a, b, c = (vertices[triangles[tri, i]] for i in range(3))
    return a + u[:, None] * (b - a) + v[:, None] * (c - a), tri


def poisson_disc_radius(area: float, count: int) -> float:
    """The radius r at which a maximal Poisson-disc set on ``area`` m² holds about ``count`` samples."""
    return math.sqrt(_PACKING * area / (count * math.sqrt(3.0) / 2.0))


class _GrowingTree:
    """Nearest-neighbour queries over a growing point set: a big KD-tree plus a small one of
    recent points, merged when the small one reaches a quarter of the big one."""

    def __init__(self, points: np.ndarray):
        self.big = points
        self.big_tree = cKDTree(points)
        self.small = np.empty((0, 3))
        self.small_tree = None

    def add(self, points: np.ndarray) -> None:
        self.small = np.concatenate([self.small, points])
        if len(self.small) * 4 > len(self.big):
            self.big = np.concatenate([self.big, self.small])
            self.big_tree = cKDTree(self.big)
            self.small = np.empty((0, 3))
            self.small_tree = None
        else:
            self.small_tree = cKDTree(self.small)

    def has_neighbour_within(self, points: np.ndarray, r: float) -> np.ndarray:
        d, _ = self.big_tree.query(points, k=1, distance_upper_bound=r)
        near = d < r
        if self.small_tree is not None:
            d, _ = self.small_tree.query(points, k=1, distance_upper_bound=r)
            near |= d < r
        return near


def _independent(points: np.ndarray, r: float, rng: np.random.Generator) -> np.ndarray:
    """Indices of a maximal subset of ``points`` whose pairwise distances are all ≥ r (Luby)."""
    pairs = cKDTree(points).query_pairs(r, output_type="ndarray")
    n = len(points)
    if len(pairs) == 0:
        return np.arange(n)
    priority = rng.permutation(n)
    state = np.zeros(n, dtype=np.int8)  # 0 undecided, 1 accepted, -1 rejected
    i, j = pairs[:, 0], pairs[:, 1]
    while True:
        live = (state[i] == 0) & (state[j] == 0)
        undecided = state == 0
        if not undecided.any():
            break
        # A candidate loses this round when a live neighbour has a smaller priority.
        beaten = np.zeros(n, dtype=bool)
        li, lj = i[live], j[live]
        ij = priority[li] < priority[lj]
        beaten[lj[ij]] = True
        beaten[li[~ij]] = True
        winners = undecided & ~beaten
        state[winners] = 1
        # Neighbours of winners are rejected.
        wi = state[i] == 1
        wj = state[j] == 1
        state[j[wi & (state[j] == 0)]] = -1
        state[i[wj & (state[i] == 0)]] = -1
    return np.flatnonzero(state == 1)


def poisson_disc_sample(
    vertices: np.ndarray,
    triangles: np.ndarray,
    radius: float | None = None,
    count: int | None = None,
    candidates: int = 20,
    seed: int = 0,
    exact_count: bool = True,
) -> PoissonSamples:
    """A maximal Poisson-disc set on the mesh with minimum distance ``radius`` (m).

    Give either ``radius`` or ``count``; with ``count`` the radius is chosen from the mesh
    area so that the maximal set holds somewhat more than ``count`` samples, and random
    samples are then dropped to exactly ``count`` when ``exact_count`` (removing samples keeps
    the minimum distance). ``candidates`` is Bridson's k.
    """
    vertices = np.asarray(vertices, dtype=np.float64)
    triangles = np.asarray(triangles, dtype=np.int64)
    if (radius is None) == (count is None):
        raise SplatwearError("poisson_disc_sample: give exactly one of radius and count")
    area = float(triangle_areas(vertices, triangles).sum())
    if count is not None:
        if count < 1:
            raise SplatwearError(f"poisson_disc_sample: count must be ≥ 1, got {count}")
        radius = 0.93 * poisson_disc_radius(area, count)
    rng = np.random.default_rng(seed)
    projector = SurfaceProjector(vertices, triangles, k=6)
    normals = triangle_normals(vertices, triangles)

    # Seeds: a few random surface points, mutually ≥ r apart (several fronts grow in parallel).
    n_seeds = max(1, min(64, int(area / (400 * radius * radius)) + 1))
    seed_points, seed_tris = uniform_surface_sample(vertices, triangles, n_seeds, rng)
    keep = _independent(seed_points, radius, rng)
    points = [seed_points[keep]]
    tris = [seed_tris[keep]]
    tree = _GrowingTree(points[0])
    active_p, active_t = points[0], tris[0]
    while len(active_p):
        # k candidates per active sample in the annulus [r, 2r] of its tangent plane.
        frames = tangent_frames(normals[active_t])
        m = len(active_p)
        rho = radius * np.sqrt(1.0 + 3.0 * rng.random((m, candidates)))  # area-uniform in the annulus
        phi = rng.uniform(0.0, 2.0 * np.pi, (m, candidates))
        offset = rho[..., None] * (np.cos(phi)[..., None] * frames[:, None, :, 0] + np.sin(phi)[..., None] * frames[:, None, :, 1])
        cand = (active_p[:, None, :] + offset).reshape(-1, 3)
        owner = np.repeat(np.arange(m), candidates)
        cand, cand_t, _ = projector.project(cand)
        ok = ~tree.has_neighbour_within(cand, radius)
        cand, cand_t, owner = cand[ok], cand_t[ok], owner[ok]
        if len(cand):
            win = _independent(cand, radius, rng)
            cand, cand_t, owner = cand[win], cand_t[win], owner[win]
            tree.add(cand)
            points.append(cand)
            tris.append(cand_t)
        # Bridson: a sample stays active while it still produces accepted candidates.
        productive = np.zeros(m, dtype=bool)
        productive[owner] = True
        active_p = np.concatenate([active_p[productive], cand])
        active_t = np.concatenate([active_t[productive], cand_t])
    pts = np.concatenate(points)
    tri = np.concatenate(tris)
    samples = PoissonSamples(pts, tri, normals[tri], float(radius))
    if count is not None and exact_count and len(samples) > count:
        samples = samples.subset(np.sort(rng.choice(len(samples), size=count, replace=False)))
    return samples
