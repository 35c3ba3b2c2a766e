"""The host-side cloth model: an outfit's topology, masses, constraints and their colouring.

:meth:`ClothModel.build` checks the garments and capsules and computes, once and in numpy,
everything the device-side :class:`splatwear.sim.ClothSolver` uploads: particles in a
locality order, per-particle mass, damping and friction, the stretch and bending distance
constraints sorted by colour, and the inner-garment triangles of the layer springs.
Garment g owns particles ``garment_slices[g]`` of the internal order; internal particle
``garment_slices[g].start + k`` is vertex ``order[k]`` of garment g (``to_internal`` maps the
garments' own vertex order to it).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from splatwear.config import SimConfig
from splatwear.errors import SplatwearError
from splatwear.sim.colouring import colour_pairs
from splatwear.sim.prepare import (
    ClothMaterial,
    as_numpy,
    check_distinct,
    locality_order,
    mesh_constraints,
    resolve_material,
    validate_mesh,
    vertex_masses,
)

__all__ = ["ClothModel", "HOLDS", "check_config", "garment_hold", "garment_parts", "waistband"]

HOLDS = ("shoulders", "waist")  # how the body holds a garment (splatwear.garment.kinds: a top by its shoulders, a bottom by its waistband)


def check_config(config: SimConfig) -> None:
    """The solver's settings must be usable (raises :class:`SplatwearError`)."""
    if config.substeps < 1 or config.iterations < 1 or config.dt <= 0.0:
        raise SplatwearError(f"sim: need substeps ≥ 1, iterations ≥ 1 and dt > 0 (got {config.substeps}, {config.iterations}, {config.dt})")
    if config.capsule_block_size < 1:
        raise SplatwearError(f"sim.capsule_block_size must be ≥ 1, got {config.capsule_block_size}")
    if config.color_launches not in ("auto", "per_color", "fused"):
        raise SplatwearError(f"sim.color_launches must be auto, per_color or fused, got {config.color_launches!r}")
    if config.cpu_threads not in (1, 2):
        raise SplatwearError(f"sim.cpu_threads must be 1 or 2, got {config.cpu_threads}")
    if not 0.5 <= config.split_balance <= 1.0:
        raise SplatwearError(f"sim.split_balance must be in [0.5, 1], got {config.split_balance}")
    if min(config.waist_compliance, config.waist_slip, config.waist_gap) < 0.0:
        raise SplatwearError(f"sim.waist_compliance, waist_slip and waist_gap must be ≥ 0, got {config.waist_compliance}, {config.waist_slip}, {config.waist_gap}")
    if not set(config.capsule_travel_holds) <= set(HOLDS):
        raise SplatwearError(f"sim.capsule_travel_holds must name holds among {', '.join(HOLDS)}, got {config.capsule_travel_holds}")


def garment_hold(garment: Any, name: str) -> str:
    """How the body holds ``garment``: its ``held_by`` ("shoulders", the default: it hangs on the
    capsules; "waist": its waistband is attached), or ``material["held_by"]`` of a tuple."""
    value = getattr(garment, "held_by", None)
    if value is None and isinstance(garment, (tuple, list)) and len(garment) == 3 and isinstance(garment[2], Mapping):
        value = garment[2].get("held_by")
    value = "shoulders" if value is None else value
    if value not in HOLDS:
        raise SplatwearError(f"{name}: held_by must be one of {', '.join(HOLDS)}, got {value!r}")
    return value


def waistband(vertices: np.ndarray, triangles: np.ndarray, name: str) -> np.ndarray:
    """The waistband of a garment held by the waist: its topmost open boundary loop at rest (the
    highest mean Y), as vertex indices (n,)."""
    from splatwear.garment.geometry import boundary_loops  # splatwear.garment imports the solver

    loops = boundary_loops(triangles)
    if not loops:
        raise SplatwearError(f"{name}: a garment held by the waist needs an open waistband, but its mesh has no boundary")
    return max(loops, key=lambda loop: float(vertices[loop, 1].mean()))


def garment_parts(garment: Any, index: int) -> tuple[Any, Any, Any, str]:
    """(vertices, triangles, material, name) of a ``(vertices, triangles, material)`` tuple or a
    :class:`~splatwear.garment.Garment`-like object."""
    if isinstance(garment, (tuple, list)):
        if len(garment) != 3:
            raise SplatwearError(f"garment {index}: expected (vertices, triangles, material), got {len(garment)} items")
        vertices, triangles, material = garment
        return vertices, triangles, material, f"garment {index}"
    if hasattr(garment, "vertices") and hasattr(garment, "triangles"):
        name = str(getattr(garment, "name", f"garment {index}"))
        return garment.vertices, garment.triangles, getattr(garment, "material", None), name
    raise SplatwearError(f"garment {index}: expected (vertices, triangles, material) or a Garment, got {type(garment).__name__}")


def capsule_radii(capsules: Any) -> tuple[np.ndarray, np.ndarray]:
    """(radius_a, radius_b) (C,) float64 metres of a capsule set, checked."""
    if not hasattr(capsules, "endpoints"):
        raise SplatwearError(f"capsules must provide radius_a, radius_b and endpoints(joints), got {type(capsules).__name__}")
    radii = (as_numpy(capsules.radius_a, np.float64), as_numpy(capsules.radius_b, np.float64))
    if len(radii[0]) == 0 or len(radii[1]) != len(radii[0]):
        raise SplatwearError("capsules: radius_a and radius_b must be non-empty and of equal length")
    if not all(np.isfinite(r).all() and (r >= 0).all() for r in radii):
        raise SplatwearError("capsules: radii must be finite and ≥ 0")
    return radii


@dataclass
class ClothModel:
    """An outfit (inner → outer) as one particle system, host side (numpy; see the module docstring).

    ``rest_meshes``: each garment's checked (vertices (V,3) float64, triangles (F,3) int64) in
    its own vertex order; ``meshes``: the same in the internal order. Particles (P,): ``rest``
    (P,3) float32, ``mass`` kg, ``damp`` per-substep velocity factor, ``mu_static`` /
    ``mu_kinetic``. Constraints (M,), sorted by colour: ``pairs`` (M,2), ``rest_length`` m,
    ``alpha_tilde`` = compliance / h²; colour c is ``colour_ranges[c]`` = (start, stop).
    ``stretch_pairs`` / ``stretch_rest``: each garment's stretch edges, for the strain diagnostic.
    ``holds``: per garment "shoulders" or "waist" (:func:`garment_hold`); ``waist_particles``
    (W,) int64: the waistband particles of the garments held by the waist (:func:`waistband`),
    ascending (so each garment's are one run). ``travel_dt`` (P,) s: dt for the particles of
    garments held in one of the ways ``config.capsule_travel_holds`` names, else 0 (their capsule
    candidates' margin grows by |v| travel_dt, :func:`~splatwear.sim.kernels.find_capsule_candidates`).
    """

    names: list[str]
    materials: list[ClothMaterial]
    rest_meshes: list[tuple[np.ndarray, np.ndarray]]
    meshes: list[tuple[np.ndarray, np.ndarray]]
    capsule_radii: tuple[np.ndarray, np.ndarray]
    substep: float
    to_internal: np.ndarray
    garment_slices: list[slice]
    rest: np.ndarray
    mass: np.ndarray
    damp: np.ndarray
    mu_static: np.ndarray
    mu_kinetic: np.ndarray
    pairs: np.ndarray
    rest_length: np.ndarray
    alpha_tilde: np.ndarray
    colour_ranges: list[tuple[int, int]]
    stretch_pairs: list[np.ndarray]
    stretch_rest: list[np.ndarray]
    holds: list[str]
    waist_particles: np.ndarray
    travel_dt: np.ndarray

    @property
    def num_particles(self) -> int:
        return len(self.rest)

    @property
    def num_constraints(self) -> int:
        return len(self.pairs)

    @classmethod
    def build(cls, garments, capsules, config: SimConfig) -> "ClothModel":
        """Check the garments (mesh, materials, no repeats) and capsules, then lay out the particles and constraints."""
        check_config(config)
        if not garments:
            raise SplatwearError("ClothSolver needs at least one garment")
        parts = [garment_parts(g, k) for k, g in enumerate(garments)]
        names = [p[3] for p in parts]
        rest_meshes = [(as_numpy(v, np.float64), as_numpy(f, np.int64)) for v, f, _, _ in parts]
        for (verts, tris), name in zip(rest_meshes, names):
            validate_mesh(verts, tris, name, config.min_triangle_area)
        check_distinct(rest_meshes, names)
        materials = [resolve_material(p[2], config, n) for p, n in zip(parts, names)]
        holds = [garment_hold(g, n) for g, n in zip(garments, names)]
        radii = capsule_radii(capsules)
        meshes, to_internal, slices = _locality_layout(rest_meshes)
        offsets = [s.start for s in slices]
        h = config.dt / config.substeps
        per_particle = lambda values: np.concatenate([np.full(len(v), val) for (v, _), val in zip(meshes, values)])  # noqa: E731

        pairs, rest_len, alpha, stretch_pairs, stretch_rest = [], [], [], [], []
        for g, ((verts, tris), mat) in enumerate(zip(meshes, materials)):
            edges, bend = mesh_constraints(verts, tris)
            for kind, comp in ((edges, mat.stretch_compliance), (bend, mat.bend_compliance)):
                pairs.append(kind + offsets[g])
                rest_len.append(np.linalg.norm(verts[kind[:, 0]] - verts[kind[:, 1]], axis=1))
                alpha.append(np.full(len(kind), comp / (h * h)))
            stretch_pairs.append(pairs[-2])
            stretch_rest.append(rest_len[-2])
        pairs_all = np.concatenate(pairs)
        colours = colour_pairs(pairs_all, slices[-1].stop)
        order = np.argsort(colours, kind="stable")
        colours = colours[order]
        bounds = np.searchsorted(colours, np.arange(colours.max() + 2))
        waist = [to_internal[s.start + waistband(*rest_meshes[g], names[g])] for g, s in enumerate(slices) if holds[g] == "waist"]
        return cls(
            names=names,
            materials=materials,
            rest_meshes=rest_meshes,
            meshes=meshes,
            capsule_radii=radii,
            substep=h,
            to_internal=to_internal,
            garment_slices=slices,
            rest=np.concatenate([v for v, _ in meshes]).astype(np.float32),
            mass=np.concatenate([vertex_masses(v, f, m.mass_per_area) for (v, f), m in zip(meshes, materials)]),
            damp=per_particle([(1.0 - m.damping) ** (1.0 / config.substeps) for m in materials]),
            mu_static=per_particle([m.friction for m in materials]),
            mu_kinetic=per_particle([m.kinetic_friction for m in materials]),
            pairs=pairs_all[order],
            rest_length=np.concatenate(rest_len)[order],
            alpha_tilde=np.concatenate(alpha)[order],
            colour_ranges=[(int(bounds[c]), int(bounds[c + 1])) for c in range(len(bounds) - 1)],
            stretch_pairs=stretch_pairs,
            stretch_rest=stretch_rest,
            holds=holds,
            waist_particles=np.sort(np.concatenate(waist)) if waist else np.zeros(0, dtype=np.int64),
            travel_dt=per_particle([config.dt if hold in config.capsule_travel_holds else 0.0 for hold in holds]),
        )

    def layer_topology(self, radius: float, waist_free: float = -1.0) -> dict[str, np.ndarray] | None:
        """The layer springs' index arrays (None for one garment): every particle of garment
        g ≥ 1 (``particles``, internal indices) against one inner garment (``slot``) — the
        garment just inside it *there*: g − 1 where one of g − 1's rest vertices lies within
        ``radius`` (m) of the particle's rest position, else the nearest inner garment that has
        one (a tee over jeans over a singlet: its hips against the jeans, its chest against the
        singlet, which the jeans do not reach), else g − 1 (whose query then finds no triangle).
        A nested outfit of tops alone keeps g − 1 everywhere the garment below reaches.
        ``inner_triangles`` the garments 0…G−2's triangles in particle indices, garment g's
        starting at ``triangle_offset[g]``. ``spared`` (per spring, bool): the particles of a garment
        held by the waist within ``waist_free`` (m) of its waistband at rest (0: the band's own;
        < 0: none), which get no layer spring."""
        if len(self.meshes) < 2:
            return None
        from scipy.spatial import cKDTree

        trees = [cKDTree(v) for v, _ in self.meshes[:-1]]
        slots = []
        for g in range(1, len(self.meshes)):
            rest = self.meshes[g][0]
            near = np.stack([trees[i].query(rest, distance_upper_bound=radius)[0] for i in range(g)], axis=1)  # (n, g), inf: none near
            slot = np.full(len(rest), g - 1)
            other = np.argmin(near, axis=1)
            elsewhere = ~np.isfinite(near[:, g - 1]) & np.isfinite(near.min(axis=1))
            slot[elsewhere] = other[elsewhere]
            slots.append(slot)
        first = self.garment_slices[1].start
        spared = np.zeros(self.num_particles - first, dtype=bool)
        if waist_free >= 0.0:
            for g in range(1, len(self.meshes)):
                part = self.garment_slices[g]
                band = self.waist_particles[(self.waist_particles >= part.start) & (self.waist_particles < part.stop)]
                if self.holds[g] == "waist" and len(band):
                    near = cKDTree(self.rest[band].astype(np.float64)).query(self.rest[part].astype(np.float64))[0] <= waist_free
                    spared[part.start - first : part.stop - first] = near
        inner = [self.meshes[g][1] + self.garment_slices[g].start for g in range(len(self.meshes) - 1)]
        counts = [len(t) for t in inner]
        return {
            "particles": np.arange(first, self.num_particles),
            "spared": spared,
            "slot": np.concatenate(slots),
            "inner_triangles": np.concatenate(inner),
            "triangle_offset": np.cumsum([0] + counts[:-1]),
        }


def _locality_layout(meshes):
    """Reorder each garment's vertices by :func:`locality_order`: (reordered meshes, to_internal
    (P,) internal index of each garment vertex in the garments' order, garment slices)."""
    offsets = np.cumsum([0] + [len(v) for v, _ in meshes])
    reordered, to_internal = [], []
    for g, (verts, tris) in enumerate(meshes):
        order = locality_order(len(verts), tris)
        inverse = np.empty_like(order)
        inverse[order] = np.arange(len(order))
        reordered.append((verts[order], inverse[tris]))
        to_internal.append(inverse + offsets[g])
    slices = [slice(int(offsets[g]), int(offsets[g + 1])) for g in range(len(meshes))]
    return reordered, np.concatenate(to_internal), slices
