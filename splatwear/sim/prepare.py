"""Host-side set-up of the cloth solver: materials, mesh checks, constraint topology, fit checks.

Everything here runs once, before the simulation starts, in numpy (float64 for the checks).
Problems a user can fix raise :class:`splatwear.errors.SplatwearError` naming the garment.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from splatwear.config import SimConfig
from splatwear.core import triangle_areas, triangle_normals
from splatwear.errors import SplatwearError

__all__ = [
    "ClothMaterial",
    "resolve_material",
    "as_numpy",
    "validate_mesh",
    "mesh_constraints",
    "locality_order",
    "spatial_order",
    "vertex_masses",
    "nearest_capsule",
    "capsule_distances",
    "check_fit",
    "check_distinct",
]


@dataclass(frozen=True)
class ClothMaterial:
    """Per-garment cloth parameters (SI units).

    stretch_compliance, bend_compliance: XPBD compliance α of the edge and bending distance
    constraints (m/N); mass_per_area (kg/m²); damping: fraction of velocity removed per frame;
    friction / kinetic_friction: static and kinetic coefficients against capsules and the
    inner layer.
    """

    stretch_compliance: float
    bend_compliance: float
    mass_per_area: float
    damping: float
    friction: float
    kinetic_friction: float


_MATERIAL_KEYS = {
    "stretch_compliance": "stretch_compliance",
    "bend_compliance": "bend_compliance",
    "mass_per_area": "mass_per_area",
    "damping": "damping",
    "friction": "friction",
    "static_friction": "friction",
    "kinetic_friction": "kinetic_friction",
}


def resolve_material(material: Any, config: SimConfig, name: str) -> ClothMaterial:
    """A :class:`ClothMaterial` from a mapping, a dataclass/object with those attributes, or None.

    Missing fields take the :class:`SimConfig` defaults; other keys (colour, fabric name, …) are
    ignored. Negative values, damping outside [0, 1) or a non-positive mass are errors.
    """
    values = {
        "stretch_compliance": config.stretch_compliance,
        "bend_compliance": config.bend_compliance,
        "mass_per_area": config.mass_per_area,
        "damping": config.damping,
        "friction": config.friction,
        "kinetic_friction": config.kinetic_friction,
    }
    if material is not None:
        if isinstance(material, Mapping):
            items = material.items()
        elif dataclasses.is_dataclass(material):
            items = dataclasses.asdict(material).items()
        else:
            items = ((k, getattr(material, k)) for k in _MATERIAL_KEYS if hasattr(material, k))
        for key, value in items:
            if key in _MATERIAL_KEYS:
                try:
                    values[_MATERIAL_KEYS[key]] = float(value)
                except (TypeError, ValueError):
                    raise SplatwearError(f"{name}: material.{key} must be a number, got {value!r}") from None
    for key, value in values.items():
        if not np.isfinite(value) or value < 0.0:
            raise SplatwearError(f"{name}: material.{key} must be a finite number ≥ 0, got {value}")
    if values["mass_per_area"] <= 0.0:
        raise SplatwearError(f"{name}: material.mass_per_area must be > 0 kg/m², got {values['mass_per_area']}")
    if values["damping"] >= 1.0:
        raise SplatwearError(f"{name}: material.damping is a fraction of velocity per frame in [0, 1), got {values['damping']}")
    return ClothMaterial(**values)


def as_numpy(value: Any, dtype) -> np.ndarray:
    """A numpy copy of a torch tensor, Warp array or array-like."""
    if hasattr(value, "detach"):
        value = value.detach().cpu().numpy()
    elif hasattr(value, "numpy") and not isinstance(value, np.ndarray):
        value = value.numpy()
    return np.array(value, dtype=dtype)


def validate_mesh(vertices: np.ndarray, triangles: np.ndarray, name: str, min_area: float) -> None:
    """Shapes, finite values, index range, zero-area and non-manifold checks (raises SplatwearError)."""
    if vertices.ndim != 2 or vertices.shape[1] != 3 or len(vertices) < 3:
        raise SplatwearError(f"{name}: vertices must be (V,3) with V ≥ 3, got shape {tuple(vertices.shape)}")
    if triangles.ndim != 2 or triangles.shape[1] != 3 or len(triangles) < 1:
        raise SplatwearError(f"{name}: triangles must be (F,3) with F ≥ 1, got shape {tuple(triangles.shape)}")
    if not np.isfinite(vertices).all():
        raise SplatwearError(f"{name}: vertices contain NaN or infinite values")
    if triangles.min() < 0 or triangles.max() >= len(vertices):
        raise SplatwearError(f"{name}: triangle indices must lie in [0, {len(vertices) - 1}], found {triangles.min()}..{triangles.max()}")
    area = triangle_areas(vertices, triangles)
    bad = np.flatnonzero(area <= min_area)
    if len(bad):
        raise SplatwearError(
            f"{name}: {len(bad)} zero-area triangle(s) (area ≤ {min_area:g} m²), first: triangle {bad[0]} = {triangles[bad[0]].tolist()}"
        )
    edges = np.sort(triangles[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    unique, counts = np.unique(edges, axis=0, return_counts=True)
    over = np.flatnonzero(counts > 2)
    if len(over):
        e = unique[over[0]]
        raise SplatwearError(
            f"{name}: {len(over)} non-manifold edge(s) shared by more than two triangles, first: vertices {e[0]}–{e[1]} ({counts[over[0]]} triangles)"
        )
    used = np.zeros(len(vertices), dtype=bool)
    used[triangles.ravel()] = True
    if not used.all():
        raise SplatwearError(f"{name}: {int((~used).sum())} vertices belong to no triangle (they would fall freely)")


def mesh_constraints(vertices: np.ndarray, triangles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Stretch edges (E,2) and bending pairs (Q,2) of a manifold triangle mesh, local indices.

    A bending pair joins the two vertices opposite an interior edge (the edge's two triangles
    (a, b, c) and (b, a, d) give the pair (c, d)): a distance constraint that resists folding
    across the edge. Both lists are sorted, so the result does not depend on triangle order.
    """
    tri = triangles.astype(np.int64)
    half = np.stack([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]], axis=1).reshape(-1, 2)
    opposite = tri[:, [2, 0, 1]].reshape(-1)
    key = np.sort(half, axis=1)
    order = np.lexsort((key[:, 1], key[:, 0]))
    key, opposite = key[order], opposite[order]
    first = np.ones(len(key), dtype=bool)
    first[1:] = np.any(key[1:] != key[:-1], axis=1)
    edges = key[first]
    shared = np.flatnonzero(~first)  # second occurrence of an interior edge
    bend = np.sort(np.stack([opposite[shared - 1], opposite[shared]], axis=1), axis=1)
    bend = bend[bend[:, 0] != bend[:, 1]]
    bend = np.unique(bend, axis=0)
    edge_set = {tuple(e) for e in edges.tolist()}
    bend = np.array([p for p in bend.tolist() if tuple(p) not in edge_set], dtype=np.int64).reshape(-1, 2)
    return edges, bend


def locality_order(num_vertices: int, triangles: np.ndarray) -> np.ndarray:
    """A vertex order (V,) with mesh neighbours close together (reverse Cuthill–McKee on the edge graph).

    ``order[k]`` is the original index of the k-th vertex. Remeshed garments come in an
    effectively random order; constraint projection in this order touches memory far less
    randomly (measured ~25 % faster for the distance constraints on the CPU).
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import reverse_cuthill_mckee

    e = triangles[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    graph = coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(num_vertices, num_vertices)).tocsr()
    return np.asarray(reverse_cuthill_mckee(graph + graph.T, symmetric_mode=True), dtype=np.int64)


def spatial_order(points: np.ndarray, bits: int = 10) -> np.ndarray:
    """A point order (N,) along a Morton (Z-order) curve over the points' bounding box, so that
    runs of consecutive points are spatially compact (unlike :func:`locality_order`, whose runs
    are rings around a garment). ``order[k]`` is the index of the k-th point; ties keep index order."""
    p = np.asarray(points, dtype=np.float64)
    lo, extent = p.min(axis=0), np.ptp(p, axis=0).max()
    cells = np.floor((p - lo) / max(extent, 1e-12) * ((1 << bits) - 1)).astype(np.int64)
    code = np.zeros(len(p), dtype=np.int64)
    for bit in range(bits):
        for axis in range(3):
            code |= ((cells[:, axis] >> bit) & 1) << (3 * bit + axis)
    return np.argsort(code, kind="stable")


def vertex_masses(vertices: np.ndarray, triangles: np.ndarray, mass_per_area: float) -> np.ndarray:
    """Lumped masses (V,) kg: each triangle gives a third of its mass (area · mass_per_area) to each vertex."""
    area = triangle_areas(vertices, triangles)
    mass = np.zeros(len(vertices))
    np.add.at(mass, triangles.ravel(), np.repeat(area * mass_per_area / 3.0, 3))
    return mass


def nearest_capsule(points: np.ndarray, a: np.ndarray, b: np.ndarray, ra: np.ndarray, rb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Signed distance (N,) of points (N,3) to the nearest of C tapered capsules (m, < 0 inside)
    and that capsule's axis point q (N,3) closest to each point.

    a, b (C,3) endpoints; ra, rb (C,) radii; per capsule |p − q(t)| − r(t) with t the clamped
    projection of p on the axis (the same model as the kernels).
    """
    ab = b - a
    den = np.maximum(np.einsum("cj,cj->c", ab, ab), 1e-12)
    t = np.clip(np.einsum("ncj,cj->nc", points[:, None, :] - a[None], ab) / den, 0.0, 1.0)
    q = a[None] + t[..., None] * ab[None]
    d = np.linalg.norm(points[:, None, :] - q, axis=2) - (ra[None] + (rb - ra)[None] * t)
    best = d.argmin(axis=1)
    rows = np.arange(len(points))
    return d[rows, best], q[rows, best]


def capsule_distances(points: np.ndarray, a: np.ndarray, b: np.ndarray, ra: np.ndarray, rb: np.ndarray) -> np.ndarray:
    """Signed distance (N,) of points (N,3) to the nearest capsule (see :func:`nearest_capsule`)."""
    return nearest_capsule(points, a, b, ra, rb)[0]


def check_fit(vertices: np.ndarray, triangles: np.ndarray, capsule_ends: tuple, name: str, config: SimConfig) -> None:
    """The rest garment must hug the body and face outward.

    Raises when more than ``fit_inside_fraction`` of the vertices lie inside a capsule, more
    than ``fit_far_fraction`` lie farther than ``fit_max_distance`` from every capsule surface,
    or most of its area faces the body (triangle normals n with n·(centroid − q) < 0, q the
    nearest capsule axis point): layer springs and the layer metric need outward winding.
    """
    d = capsule_distances(vertices, *capsule_ends)
    inside = float(np.mean(d < 0.0))
    far = float(np.mean(d > config.fit_max_distance))
    if inside > config.fit_inside_fraction:
        raise SplatwearError(
            f"{name}: {inside:.0%} of the garment's rest vertices lie inside the body's collision capsules "
            f"(at most {config.fit_inside_fraction:.0%} allowed): the garment is too small or misplaced"
        )
    if far > config.fit_far_fraction:
        raise SplatwearError(
            f"{name}: {far:.0%} of the garment's rest vertices are more than {config.fit_max_distance * 100:.0f} cm "
            f"from the skin (at most {config.fit_far_fraction:.0%} allowed): the garment does not fit this body "
            f"(median distance {np.median(d) * 100:.1f} cm)"
        )
    normals = triangle_normals(vertices, triangles, normalize=False)  # length = 2 · area
    a, b, c = (vertices[triangles[:, k]] for k in range(3))
    centroids = (a + b + c) / 3.0
    _, axis_points = nearest_capsule(centroids, *capsule_ends)
    facing = np.einsum("fj,fj->f", normals, centroids - axis_points)
    area = np.linalg.norm(normals, axis=1)
    inward = float(area[facing < 0].sum() / area.sum())
    if inward > 0.5:
        raise SplatwearError(
            f"{name}: {inward:.0%} of the garment's area faces the body: triangles must be wound with normals pointing outward"
        )


def check_distinct(meshes: list[tuple[np.ndarray, np.ndarray]], names: list[str]) -> None:
    """A layer order must not repeat a garment (same name, or same vertices and triangles)."""
    seen: dict[str, int] = {}
    for k, name in enumerate(names):
        if name in seen:
            raise SplatwearError(f"garment {name!r} appears twice in the layer order (positions {seen[name]} and {k})")
        seen[name] = k
    for k in range(len(meshes)):
        for m in range(k):
            (vk, fk), (vm, fm) = meshes[k], meshes[m]
            if vk.shape == vm.shape and fk.shape == fm.shape and np.array_equal(fk, fm) and np.allclose(vk, vm, atol=1e-6):
                raise SplatwearError(f"garments {names[m]!r} and {names[k]!r} are the same mesh: a layer order must not repeat a garment")


def pack_distance_constraints(pairs, rest, alpha_tilde, inv_mass, device):
    """(M,) Warp array of :class:`~splatwear.sim.kernels.DistanceConstraint` for ``pairs``
    (M,2) particle indices, rest lengths (M,) m, α̃ (M,) and particle inverse masses (P,)."""
    import warp as wp

    from splatwear.sim.kernels import DistanceConstraint

    pairs = np.asarray(pairs, dtype=np.int64)
    inv_mass = np.asarray(inv_mass, dtype=np.float64)
    wi, wj = inv_mass[pairs[:, 0]], inv_mass[pairs[:, 1]]
    wsum = wi + wj + np.asarray(alpha_tilde, dtype=np.float64)
    live = wsum > 0.0
    packed = wp.zeros(len(pairs), dtype=DistanceConstraint, device="cpu").numpy()
    packed["i"], packed["j"] = pairs[:, 0], pairs[:, 1]
    packed["rest"], packed["alpha_tilde"] = rest, alpha_tilde
    packed["inv_wsum"] = np.where(live, 1.0 / np.where(live, wsum, 1.0), 0.0)
    packed["wi"], packed["wj"] = np.where(live, wi, 0.0), np.where(live, wj, 0.0)
    return wp.array(packed, dtype=DistanceConstraint, device=device)
