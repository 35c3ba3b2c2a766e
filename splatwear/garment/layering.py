"""Rest-pose layering check: does an inner garment lie inside an outer one where it is covered?

For every vertex p of the inner garment, b is its nearest point on the body and the ray
b + t·d, d = (p − b)/|p − b|, leaves the body through p. The outer garment *covers* p when
the ray hits it within ``reach`` of the body; p is nested when that first hit lies beyond p
(t_hit > |p − b|) and penetrates otherwise, by |p − b| − t_hit metres. Rays through
openings (a sleeve under a sleeveless vest, a hem below a shorter outer garment) hit
nothing and do not count.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from splatwear.garment.geometry import SurfaceProjector

__all__ = ["nesting_report", "first_ray_hits", "ray_hits_within", "covered_by", "covered_always_visible", "nest_outfit", "held_by_waist", "dress_outfit", "WornOutfit", "garment_shells", "waist_notes"]


def first_ray_hits(origins: np.ndarray, directions: np.ndarray, vertices: np.ndarray, triangles: np.ndarray, chunk: int = 128) -> np.ndarray:
    """Distance t ≥ 0 (N,) along each unit ray to the nearest triangle it crosses (either side),
    ``inf`` for a miss (Möller–Trumbore, vectorised over rays × triangles)."""
    a = vertices[triangles[:, 0]]
    e1 = vertices[triangles[:, 1]] - a
    e2 = vertices[triangles[:, 2]] - a
    out = np.full(len(origins), np.inf)
    for s in range(0, len(origins), chunk):
        o = origins[s : s + chunk, None, :]
        d = directions[s : s + chunk, None, :]
        pvec = np.cross(d, e2[None])
        det = np.einsum("rfk,fk->rf", pvec, e1)
        ok = np.abs(det) > 1e-14
        inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
        tvec = o - a[None]
        u = np.einsum("rfk,rfk->rf", tvec, pvec) * inv
        qvec = np.cross(tvec, e1[None])
        v = np.einsum("rfk,rfk->rf", d, qvec) * inv
        t = np.einsum("fk,rfk->rf", e2, qvec) * inv
        hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t >= 0)
        out[s : s + chunk] = np.where(hit, t, np.inf).min(axis=1)
    return out


def nesting_report(
    inner_vertices: np.ndarray,
    outer_vertices: np.ndarray,
    outer_triangles: np.ndarray,
    body_vertices: np.ndarray,
    body_triangles: np.ndarray,
    reach: float = 0.15,
) -> dict:
    """``{"covered", "penetrating", "max_penetration_m", "min_gap_m"}``: how many inner vertices
    the outer garment covers, how many of those it does not enclose, the deepest of those (m)
    and the smallest gap between a covered vertex and the outer garment (m; negative when one
    penetrates)."""
    inner = np.asarray(inner_vertices, dtype=np.float64)
    b, _, _ = SurfaceProjector(np.asarray(body_vertices, dtype=np.float64), np.asarray(body_triangles, dtype=np.int64), k=10).project(inner)
    offset = inner - b
    depth = np.linalg.norm(offset, axis=1)
    d = offset / np.maximum(depth, 1e-12)[:, None]
    t = first_ray_hits(b, d, np.asarray(outer_vertices, dtype=np.float64), np.asarray(outer_triangles, dtype=np.int64))
    covered = t <= reach
    gap = t[covered] - depth[covered]
    return {
        "covered": int(covered.sum()),
        "penetrating": int((gap <= 0).sum()),
        "max_penetration_m": float(max(0.0, -gap.min())) if len(gap) else 0.0,
        "min_gap_m": float(gap.min()) if len(gap) else float("inf"),
    }


def _near(points: np.ndarray, vertices: np.ndarray, triangles: np.ndarray, reach: float) -> np.ndarray:
    """(N,) bool: points within ``reach`` plus the mesh's longest edge of one of its vertices —
    every point whose ray can meet the mesh within ``reach`` (a cheap pre-filter for the rays)."""
    from scipy.spatial import cKDTree

    corners = vertices[triangles]
    edge = float(np.linalg.norm(corners - np.roll(corners, 1, axis=1), axis=2).max()) if len(triangles) else 0.0
    distance, _ = cKDTree(vertices).query(points, k=1, distance_upper_bound=reach + edge)
    return np.isfinite(distance)


def ray_hits_within(origins: np.ndarray, directions: np.ndarray, vertices: np.ndarray, triangles: np.ndarray, reach: float) -> np.ndarray:
    """Distance (N,) along each unit ray to the first triangle of the mesh it crosses, ``inf``
    where it meets none within ``reach`` m (:func:`first_ray_hits` on the rays that can)."""
    out = np.full(len(origins), np.inf)
    near = _near(origins, vertices, triangles, reach)
    if near.any():
        t = first_ray_hits(origins[near], directions[near], vertices, triangles)
        out[near] = np.where(t <= reach, t, np.inf)
    return out


def covered_by(points: np.ndarray, vertices: np.ndarray, triangles: np.ndarray, body, within: float) -> np.ndarray:
    """(N,) bool: ``points`` (N, 3) that the mesh covers — the ray from each point's nearest skin
    point through it meets the mesh beyond it, less than ``within`` m further out."""
    from splatwear.garment.procedural import BodySurface

    anchors, directions, depths = _skin_rays(BodySurface(body), [np.asarray(points, dtype=np.float64)])
    t = ray_hits_within(anchors[0], directions[0], np.asarray(vertices, np.float64), np.asarray(triangles, np.int64), float(depths[0].max(initial=0.0)) + within)
    return np.isfinite(t) & (t > depths[0]) & (t - depths[0] < within)


def covered_always_visible(body, meshes, reach: float) -> np.ndarray:
    """The body's always-visible triangles (F,) bool less those a garment covers: a triangle
    stops being always visible when one of its vertices, cast along the skin's smooth normal,
    meets one of ``meshes`` (``(vertices (V,3), triangles (F,3))`` rest meshes of the outfit)
    within ``reach`` m. Trousers over the thighs and shins: the layer rig must see the legs there."""
    from splatwear.garment.procedural import BodySurface

    always = body.always_visible.detach().cpu().numpy().astype(bool)
    if not always.any() or not meshes:
        return always
    surface = BodySurface(body)
    triangles = surface.triangles
    candidates = np.unique(triangles[always])
    covered = np.zeros(len(surface.vertices), dtype=bool)
    origins, normals = surface.vertices[candidates], surface.normals[candidates]
    for vertices, tris in meshes:
        t = ray_hits_within(origins, normals, np.asarray(vertices, np.float64), np.asarray(tris, np.int64), reach)
        covered[candidates] |= np.isfinite(t)
    return always & ~covered[triangles].any(axis=1)


def _skin_rays(surface, vertex_sets):
    """Per (V, 3) vertex array: its nearest skin points (V, 3), the unit directions from them
    through the vertices (V, 3) and the distances (V,) m."""
    anchors, directions, depths = [], [], []
    for v in vertex_sets:
        b, _, _ = surface.projector.project(v)
        offset = v - b
        depth = np.linalg.norm(offset, axis=1)
        anchors.append(b)
        directions.append(offset / np.maximum(depth, 1e-12)[:, None])
        depths.append(depth)
    return anchors, directions, depths


def garment_shells(meshes, body, reach: float) -> list[np.ndarray]:
    """Per garment of an outfit (rest meshes inner → outer) the level-set shell of each vertex
    (V,) int, 1 = next to the skin: 1 + the shell of the inner garment its ray from the skin
    crosses before it (the nearest vertex of that garment to the crossing), the largest over
    the inner garments; 1 where none lies under it. A top worn over jeans is on shell 3 at the
    hips (singlet, jeans under it) and 2 at the chest (the singlet only)."""
    from scipy.spatial import cKDTree

    from splatwear.garment.procedural import BodySurface

    verts = [np.asarray(v, dtype=np.float64) for v, _ in meshes]
    tris = [np.asarray(f, dtype=np.int64) for _, f in meshes]
    anchors, directions, depths = _skin_rays(BodySurface(body), verts)
    shells = []
    for g in range(len(verts)):
        shell = np.ones(len(verts[g]), dtype=np.int64)
        for i in range(g):
            t = ray_hits_within(anchors[g], directions[g], verts[i], tris[i], reach)
            under = t < depths[g]
            if under.any():
                _, nearest = cKDTree(verts[i]).query(anchors[g][under] + directions[g][under] * t[under, None])
                shell[under] = np.maximum(shell[under], shells[i][nearest] + 1)
        shells.append(shell)
    return shells


def nest_outfit(meshes, body, gap: float, reach: float, clearance: float, taper: float = 0.0) -> list[np.ndarray | None]:
    """Rest meshes of an outfit (``(vertices, triangles)`` inner → outer) made to nest in that
    order: for every pair inner i < outer j, outermost j first, each vertex of i that j covers
    (its ray from the nearest skin point through it meets j within ``reach``, as
    :func:`nesting_report`) and that lies less than ``gap`` inside j is moved along that ray to
    ``gap`` inside j (no nearer the skin than ``clearance``). The vertices of i near a moved one
    (but not covered) follow: all the way within one median edge of i (so no triangle of i
    crosses j's rim outside it), then less, smoothstep-weighted, to none ``taper`` m further, so
    the cloth runs into the waistband instead of stepping in edge-on there. The
    order says which garment is tucked: singlet, tee, jeans pushes the tee's hem inside the
    jeans' waist; singlet, jeans, tee puts the jeans' waistband inside the tee. Returns per
    garment its new vertices (V, 3) float64, or None where none moved."""
    from scipy.spatial import cKDTree

    from splatwear.garment.procedural import BodySurface

    verts = [np.asarray(v, dtype=np.float64).copy() for v, _ in meshes]
    tris = [np.asarray(f, dtype=np.int64) for _, f in meshes]
    anchors, directions, depths = _skin_rays(BodySurface(body), verts)
    moved = [False] * len(verts)
    for j in range(len(verts) - 1, 0, -1):
        for i in range(j - 1, -1, -1):
            t = ray_hits_within(anchors[i], directions[i], verts[j], tris[j], reach)
            target = np.maximum(t - gap, clearance)
            push = np.isfinite(t) & (depths[i] > target)
            if not push.any():
                continue
            new_depth = depths[i].copy()
            new_depth[push] = target[push]
            if taper > 0.0:  # the uncovered neighbours run into the moved ones
                corners = verts[i][tris[i]]
                hold = float(np.median(np.linalg.norm(corners - np.roll(corners, 1, axis=1), axis=2)))
                free = np.nonzero(~np.isfinite(t))[0]
                distance, nearest = cKDTree(verts[i][push]).query(verts[i][free], distance_upper_bound=hold + taper)
                near = np.isfinite(distance)
                x = np.clip((distance[near] - hold) / taper, 0.0, 1.0)
                weight = 1.0 - x * x * (3.0 - 2.0 * x)  # 1 at a moved vertex, 0 at the taper's end
                rows = free[near]
                new_depth[rows] = np.minimum(depths[i][rows], depths[i][rows] + weight * (target[push][nearest[near]] - depths[i][rows]))
            change = new_depth < depths[i]
            depths[i][change] = new_depth[change]
            verts[i][change] = anchors[i][change] + directions[i][change] * depths[i][change, None]
            moved[i] = True
    return [v if m else None for v, m in zip(verts, moved)]


def held_by_waist(garment) -> bool:
    """Whether ``garment`` is held up at the waist (a bottom: trousers, shorts, skirt)."""
    return getattr(garment, "held_by", "shoulders") == "waist"


@dataclass
class WornOutfit:
    """An outfit as worn together (:func:`dress_outfit`): ``garments`` inner → outer (copies
    where ``moved``), the body's ``always_visible`` (F,) bool torch mask, and ``shells`` per
    garment (V,) int level-set shell of each vertex (:func:`garment_shells`), or None (the
    garment's place in the list)."""

    garments: list
    always_visible: object
    moved: list[bool]
    shells: list[np.ndarray] | None = None


def dress_outfit(garments, body, config) -> WornOutfit:
    """An outfit (:class:`~splatwear.garment.Garment` objects inner → outer) as worn together.
    With a waist-held garment in it, the rest meshes are nested in the list order
    (:func:`nest_outfit`; a moved garment is a copy with its rest shape changed and its
    Gaussians carried along), the body's always-visible triangles lose those the bottoms cover
    (:func:`covered_always_visible`) and the level-set baselines get per-vertex shells
    (:func:`garment_shells`: a top's chest is not pushed a shell out for jeans that are not
    under it); an outfit of tops is returned as it is (``body.always_visible``, no shells)."""
    import torch

    from splatwear.garment.drape import carry_to

    garments = list(garments)
    if not any(held_by_waist(g) for g in garments):
        return WornOutfit(garments, body.always_visible, [False] * len(garments))
    cfg = config.layers
    meshes = [(g.vertices.detach().cpu().numpy(), g.triangles.detach().cpu().numpy()) for g in garments]
    nested = nest_outfit(meshes, body, cfg.nest_gap, cfg.nest_reach, cfg.nest_clearance, cfg.nest_taper)
    out = [g if v is None else carry_to(g, v, {"nested_in_outfit": [x.name for x in garments]}) for g, v in zip(garments, nested)]
    worn = [(g.vertices.numpy(), g.triangles.numpy()) for g in out]
    always = covered_always_visible(body, [m for m, g in zip(worn, out) if held_by_waist(g)], cfg.cover_reach)
    shells = garment_shells(worn, body, cfg.nest_reach)
    return WornOutfit(out, torch.from_numpy(always).to(body.always_visible.device), [v is not None for v in nested], shells)


def waist_notes(garments) -> list[str]:
    """Per garment of an outfit (inner → outer) how it sits at the waist, for readouts: a bottom
    is "held at the waist"; a top listed before a bottom is "tucked into" it (the first such
    bottom), a top after one is "over" it (the last such bottom); "" for a top in an outfit
    without a bottom."""
    garments = list(garments)
    bottoms = [i for i, g in enumerate(garments) if held_by_waist(g)]
    notes = []
    for i, g in enumerate(garments):
        if i in bottoms:
            notes.append("held at the waist")
            continue
        outer = [j for j in bottoms if j > i]
        inner = [j for j in bottoms if j < i]
        notes.append(f"tucked into {garments[outer[0]].name}" if outer else f"over {garments[inner[-1]].name}" if inner else "")
    return notes
