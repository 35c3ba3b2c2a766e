"""Procedural garments shaped from the body's rest surface.

A garment of a given *kind* is made in five steps (units metres, our Y-up world):

1. **Crop** the body's rest surface with scalar cut fields, each cut exactly along its zero
   level (triangles crossing a cut are split): the hem (a height), the neckline (a height that
   drops towards the front), the sleeve ends (a coordinate along the arm's bone chain:
   0 at the shoulder joint, 1 at the elbow, 2 at the wrist) and, for sleeveless kinds, an
   armhole sphere around the shoulder joint. Head, hands and feet are dropped by part label;
   the largest connected piece is kept.
2. **Remesh** the crop to near-equilateral triangles of the edge length that gives
   ``GarmentConfig.target_vertices`` (:mod:`splatwear.garment.remesh`).
3. **Offset** every vertex to the level set "distance ``looseness`` from the body": the nearest
   body point plus ``looseness`` times the body's smooth normal there.
4. **Drape**: below the chest the torso part hangs straight down instead of following the
   waist in: in each of 64 directions around the vertical torso axis, the radius is raised to
   the largest body radius between the chest and that height, plus the looseness
   (``drape`` ∈ [0, 1] blends this in).
5. **Remesh** briefly on that offset surface (same projection) so the triangles stay even,
   then **bridge** concave creases (the armpits): ``bridge_steps`` Laplacian smoothing steps
   after each of which vertices that went inside the surface of steps 3–4 are put back on it
   (crease vertices move outward and stay), and one more remesh round that only pushes
   inside vertices out.

Steps 3–4 are monotone in the looseness (and ``drape``), which is what makes the usual layer
orders nest at rest: a looser garment lies outside a tighter one wherever both exist.

Bottoms (:class:`~splatwear.garment.kinds.BottomCut`): trousers and shorts are cropped the same
way from the hips and legs (the waistband height, each leg's hem at a leg coordinate: 0 hip
joint, 1 knee, 2 ankle), offset without drape and bridged with ``crotch_bridge_steps``; a skirt
is one tube from the waistband down, projected radially onto the hang of the hips and legs from
the waistband (plus an A-line flare below the crotch), so it never goes between the legs.
"""

from __future__ import annotations

import numpy as np
import torch

from splatwear.body import PART_NAMES
from splatwear.config import GarmentConfig
from splatwear.core import triangle_areas, vertex_normals
from splatwear.errors import SplatwearError
from splatwear.garment.geometry import (
    SurfaceProjector,
    compact,
    connected_components,
    mesh_quality,
    unique_edges,
)
from splatwear.garment.remesh import boundary_vertex_mask, isotropic_remesh, target_edge_length
from splatwear.garment.asset import Garment
from splatwear.garment.binding import bind_gaussians
from splatwear.garment.drape import body_record
from splatwear.garment.kinds import KINDS, BottomCut, GarmentKind, TopCut, garment_kind
from splatwear.garment.sampling import uniform_surface_sample
from splatwear.garment.seeding import surface_gaussians
from splatwear.garment.textures import Pattern, texture

__all__ = ["KIND_SHAPES", "make_garment", "dress_mesh", "garment_mesh", "BodySurface", "cut_mesh", "looseness_for"]


# The kinds the generator makes (tops and bottoms), from the one table of kinds.
KIND_SHAPES: dict[str, GarmentKind] = {name: kind for name, kind in KINDS.items() if kind.procedural}

_DROP_PARTS = {  # parts never part of a garment of the region, dropped before the cuts
    "upper": ("head", "hand_l", "hand_r", "foot_l", "foot_r", "shin_l", "shin_r"),
    "lower": ("head", "neck", "upperarm_l", "upperarm_r", "forearm_l", "forearm_r", "hand_l", "hand_r", "foot_l", "foot_r"),
}
_LIMB_PARTS = {"upper": ("upperarm", "forearm", "hand"), "lower": ("thigh", "shin", "foot")}  # cut by sleeve ends / leg hems


def looseness_for(kind: str) -> float:
    """The kind's rest looseness (m off the skin, :data:`~splatwear.garment.kinds.KINDS`)."""
    return garment_kind(kind).looseness


class BodySurface:
    """The body's rest surface as numpy arrays, with the landmarks the cuts use."""

    def __init__(self, body):

        self.vertices = body.rest_vertices.detach().cpu().numpy().astype(np.float64)
        self.triangles = body.triangles.detach().cpu().numpy().astype(np.int64)
        self.vertex_part = body.vertex_part.detach().cpu().numpy()
        self.triangle_part = body.triangle_part.detach().cpu().numpy()
        self.part_names = PART_NAMES
        skin = getattr(body, "skin", None)
        self.skin = np.ones(len(self.vertices), dtype=bool) if skin is None else skin.detach().cpu().numpy().astype(bool)
        joints = body.rest_joints.detach().cpu().numpy().astype(np.float64)
        names = list(body.bone_names)

        def joint(name: str) -> np.ndarray:
            if name not in names:
                raise SplatwearError(f"body has no bone {name!r} (needed by the garment cuts)")
            return joints[names.index(name)]

        self.neck = joint("neck01")
        self.shoulder = {s: joint(f"upperarm01.{s}") for s in "LR"}
        self.elbow = {s: joint(f"lowerarm01.{s}") for s in "LR"}
        self.wrist = {s: joint(f"wrist.{s}") for s in "LR"}
        self.hip = {s: joint(f"upperleg01.{s}") for s in "LR"}
        self.knee = {s: joint(f"lowerleg01.{s}") for s in "LR"}
        self.ankle = {s: joint(f"foot.{s}") for s in "LR"}
        torso = self.vertex_part == PART_NAMES.index("torso")
        self.crotch_y = float(self.vertices[torso, 1].min())
        self.shoulder_y = float(0.5 * (self.shoulder["L"][1] + self.shoulder["R"][1]))
        # The surface without the eye/mouth cavities: what garments are offset from.
        outer = self.skin[self.triangles].all(axis=1)
        self.outer_triangles = self.triangles[outer]
        self.outer_triangle_part = self.triangle_part[outer]
        self.normals = vertex_normals(self.vertices, self.outer_triangles)
        self._projector: SurfaceProjector | None = None

    def height(self, fraction: float) -> float:
        """World height of a crotch→shoulder fraction."""
        return self.crotch_y + fraction * (self.shoulder_y - self.crotch_y)

    @property
    def projector(self) -> SurfaceProjector:
        if self._projector is None:
            self._projector = SurfaceProjector(self.vertices, self.outer_triangles, k=10)
        return self._projector

    def signed_distance(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Signed distance (N,) m of points (N, 3) to the rest skin (< 0 inside, sign from the
        smooth normal at the nearest point; exact for points within about a triangle size of the
        surface, the use here), with that nearest point (N, 3), the smooth unit normal there
        (N, 3) and its part label (N,)."""
        q, tri, bary = self.projector.project(points)
        n = np.einsum("ij,ijk->ik", bary, self.normals[self.outer_triangles[tri]])
        n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
        offset = points - q
        sign = np.where(np.einsum("ij,ij->i", offset, n) < 0.0, -1.0, 1.0)
        return sign * np.linalg.norm(offset, axis=1), q, n, self.outer_triangle_part[tri]

    def push_out(self, points: np.ndarray, clearance: float, below: float | None = None) -> tuple[np.ndarray, int, float]:
        """Points (N, 3) whose signed skin distance is below ``below`` (default ``clearance``; m)
        moved onto nearest point + ``clearance`` · normal. Returns (points, how many moved, the
        smallest signed skin distance after)."""
        d, q, n, _ = self.signed_distance(points)
        near = d < (clearance if below is None else below)
        out = np.array(points, dtype=np.float64)
        out[near] = q[near] + clearance * n[near]
        return out, int(near.sum()), float(self.signed_distance(out)[0].min()) if len(out) else 0.0

    def arm_coordinate(self, points: np.ndarray, side: str) -> np.ndarray:
        """0 at the shoulder joint, 1 at the elbow, 2 at the wrist, by projection onto the bone
        chain (beyond the wrist it keeps growing at the forearm's rate)."""
        return _chain_coordinate(points, self.shoulder[side], self.elbow[side], self.wrist[side])

    def leg_coordinate(self, points: np.ndarray, side: str) -> np.ndarray:
        """0 at the hip joint, 1 at the knee, 2 at the ankle (as :meth:`arm_coordinate`)."""
        return _chain_coordinate(points, self.hip[side], self.knee[side], self.ankle[side])

    def leg_point(self, coordinate: float, side: str) -> np.ndarray:
        """The point (3,) at leg ``coordinate`` on the bone chain of ``side``."""
        h, k, a = self.hip[side], self.knee[side], self.ankle[side]
        return h + coordinate * (k - h) if coordinate <= 1.0 else k + (coordinate - 1.0) * (a - k)


def _chain_coordinate(points: np.ndarray, s: np.ndarray, e: np.ndarray, w: np.ndarray) -> np.ndarray:
    """(N,) coordinate of points (N, 3) along the two-bone chain s → e → w: 0 at s, 1 at e, 2 at
    w, by projection onto the nearer bone (beyond w it keeps growing at the second bone's rate)."""
    t_upper = np.clip((points - s) @ (e - s) / np.dot(e - s, e - s), -np.inf, 1.0)
    t_fore = np.clip((points - e) @ (w - e) / np.dot(w - e, w - e), 0.0, np.inf)
    d_upper = np.linalg.norm(points - (s + t_upper[:, None] * (e - s)), axis=1)
    d_fore = np.linalg.norm(points - (e + t_fore[:, None] * (w - e)), axis=1)
    return np.where(d_upper <= d_fore, t_upper, 1.0 + t_fore)


def cut_mesh(vertices: np.ndarray, triangles: np.ndarray, field: np.ndarray, attributes: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Keep the part of the mesh where the per-vertex ``field`` ≤ 0, cutting triangles exactly
    along the linear interpolation of its zero level. Per-vertex ``attributes`` (V, k) are
    interpolated the same way. Returns (vertices, triangles, attributes) with the input's
    orientation; unused vertices are dropped."""
    field = np.asarray(field, dtype=np.float64).copy()
    scale = max(np.abs(field).max(), 1e-12)
    field[np.abs(field) < 1e-9 * scale] = -1e-9 * scale  # no vertex exactly on the cut
    inside = field <= 0
    n_in = inside[triangles].sum(axis=1)
    keep = [triangles[n_in == 3]]
    new_vertices = [vertices]
    new_attributes = [attributes] if attributes is not None else None
    edge_vertex: dict[tuple[int, int], int] = {}
    next_index = len(vertices)

    def crossing(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        nonlocal next_index
        out = np.empty(len(a), dtype=np.int64)
        fresh, fresh_attr = [], []
        for i, (x, y) in enumerate(zip(a.tolist(), b.tolist())):
            key = (x, y) if x < y else (y, x)
            idx = edge_vertex.get(key)
            if idx is None:
                idx = edge_vertex[key] = next_index
                next_index += 1
                t = field[x] / (field[x] - field[y])
                fresh.append(vertices[x] + t * (vertices[y] - vertices[x]))
                if attributes is not None:
                    fresh_attr.append(attributes[x] + t * (attributes[y] - attributes[x]))
            out[i] = idx
        if fresh:
            new_vertices.append(np.array(fresh))
            if attributes is not None:
                new_attributes.append(np.array(fresh_attr))
        return out

    for n in (1, 2):
        sel = triangles[n_in == n]
        if len(sel) == 0:
            continue
        flag = inside[sel] if n == 1 else ~inside[sel]
        rot = np.argmax(flag, axis=1)  # the lone inside (n=1) or lone outside (n=2) corner first
        idx = (rot[:, None] + np.arange(3)[None, :]) % 3
        t = np.take_along_axis(sel, idx, axis=1)
        a, b, c = t[:, 0], t[:, 1], t[:, 2]
        ab, ac = crossing(a, b), crossing(a, c)
        if n == 1:
            keep.append(np.stack([a, ab, ac], 1))
        else:  # a outside, b and c inside: quad ab, b, c, ac
            keep += [np.stack([ab, b, c], 1), np.stack([ab, c, ac], 1)]
    v = np.concatenate(new_vertices)
    f = np.concatenate(keep)
    v, f, used = compact(v, f)
    attr = np.concatenate(new_attributes)[used] if attributes is not None else None
    return v, f, attr


class _OffsetProjection:
    """Points → the garment's offset surface: nearest body point + looseness · smooth normal,
    then the torso drape (see the module docstring). Boundary points are treated alike.

    ``skirt``: the hang starts at ``top_y`` (the waistband) instead of the chest, the profile
    is the hips' and legs' below it, every point hangs (one tube round both legs, never between
    them) and the radius grows ``flare`` m per m below the crotch (A-line)."""

    def __init__(self, surface: BodySurface, looseness: float, drape: float, hem_y: float, top_y: float | None = None,
                 flare: float = 0.0, skirt: bool = False):  # fmt: skip
        self.surface = surface
        self.looseness = looseness
        self.drape = drape
        self.flare = flare
        self.skirt = skirt
        parts = ("torso", "thigh_l", "thigh_r") + (("shin_l", "shin_r") if skirt else ())
        self.torso_parts = np.array([surface.part_names.index(p) for p in parts])
        # Radial profile of the torso: max radius per (height bin, direction bin).
        sel = np.isin(surface.outer_triangle_part, self.torso_parts)
        pts, _ = uniform_surface_sample(surface.vertices, surface.outer_triangles[sel], 200_000, np.random.default_rng(0))
        self.chest_y = surface.height(0.72) if top_y is None else top_y
        self.axis = np.array([0.0, float(np.median(pts[pts[:, 1] > surface.height(0.72) - 0.1, 2]))])  # (x, z) of the vertical axis
        if skirt:  # the hips and legs below the waistband (and the band's own bins)
            pts = pts[pts[:, 1] <= self.chest_y + 0.03]
        self.hem_y = hem_y
        self.bin_h = 0.01
        self.y0 = min(hem_y, surface.crotch_y) - 0.05
        self.flare_y = surface.crotch_y
        ny = int(np.ceil((self.chest_y - self.y0) / self.bin_h)) + 1
        self.n_theta = 64
        r, theta = self._polar(pts)
        yi = np.clip(((pts[:, 1] - self.y0) / self.bin_h).astype(int), 0, ny - 1)
        ti = (theta / (2 * np.pi) * self.n_theta).astype(int) % self.n_theta
        profile = np.zeros((ny, self.n_theta))
        np.maximum.at(profile, (yi, ti), r)
        profile = np.maximum(profile, np.roll(profile, 1, axis=1))  # fill sparse bins
        profile = np.maximum(profile, np.roll(profile, -1, axis=1))
        self.profile = profile
        # Hang: running max from the chest (the skirt's waistband) downward (index ny-1 is the top).
        self.hang = np.maximum.accumulate(profile[::-1], axis=0)[::-1]

    def _polar(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        dx, dz = p[:, 0] - self.axis[0], p[:, 2] - self.axis[1]
        return np.hypot(dx, dz), np.mod(np.arctan2(dz, dx), 2 * np.pi)

    def _hang_radius(self, theta: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Radius (m) of the hanging torso at (direction, height), bilinear in the bins."""
        fy = np.clip((y - self.y0) / self.bin_h, 0, self.hang.shape[0] - 1.001)
        ft = theta / (2 * np.pi) * self.n_theta
        y_lo, t_lo = fy.astype(int), ft.astype(int)
        wy, wt = fy - y_lo, ft - t_lo
        t_hi = (t_lo + 1) % self.n_theta
        t_lo %= self.n_theta

        def bilinear(h):
            return (1 - wy) * ((1 - wt) * h[y_lo, t_lo] + wt * h[y_lo, t_hi]) + wy * ((1 - wt) * h[y_lo + 1, t_lo] + wt * h[y_lo + 1, t_hi])

        # blend the hang in over the 8 cm below the chest so the shoulders keep their shape
        ramp = np.clip((self.chest_y - y) / 0.08, 0.0, 1.0)
        own = bilinear(self.profile)
        flare = self.flare * np.maximum(self.flare_y - y, 0.0)
        return own + self.drape * ramp * np.maximum(bilinear(self.hang) - own, 0.0) + self.looseness + flare

    def _hangs(self, part: np.ndarray, points: np.ndarray) -> np.ndarray:
        """(N,) True where a point (nearest body part ``part``) is on the hanging part."""
        below = points[:, 1] < self.chest_y
        return below if self.skirt else np.isin(part, self.torso_parts) & below

    def _level_set(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(nearest body point + looseness · smooth normal, distance to the body, part label)."""
        s = self.surface
        q, tri, bary = s.projector.project(points)
        n = np.einsum("ij,ijk->ik", bary, s.normals[s.outer_triangles[tri]])
        n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
        return q + self.looseness * n, np.linalg.norm(points - q, axis=1), s.outer_triangle_part[tri]

    def inside(self, points: np.ndarray) -> np.ndarray:
        """(N,) True where a point lies inside the garment's surface: nearer the body than the
        looseness, or (hanging torso) inside the hang radius."""
        s = self.surface
        q, tri, _ = s.projector.project(points)
        inside = np.linalg.norm(points - q, axis=1) < self.looseness
        if self.drape > 0:
            torso = self._hangs(s.outer_triangle_part[tri], points)
            r, theta = self._polar(points[torso])
            inside[torso] |= r < self._hang_radius(theta, points[torso, 1]) - 1e-9
        return inside

    def outside(self, points: np.ndarray, on_boundary: np.ndarray | None = None) -> np.ndarray:
        """Points inside the garment surface go onto it; points outside stay (a cloth may bridge)."""
        out = points.copy()
        inside = self.inside(points)
        out[inside] = self(points[inside])
        return out

    def __call__(self, points: np.ndarray, on_boundary: np.ndarray | None = None) -> np.ndarray:
        """Project onto the surface {r = max(level-set radius, hang radius)} of the torso below the
        chest, and onto the level set elsewhere. On the hanging part the projection is radial,
        so a point keeps its height and direction (which keeps relaxation stable). A skirt's
        boundary points go to the height of their opening (waistband or hem)."""
        if self.skirt and on_boundary is not None and on_boundary.any():
            points = points.copy()
            y = points[on_boundary, 1]
            points[on_boundary, 1] = np.where(y > 0.5 * (self.chest_y + self.hem_y), self.chest_y, self.hem_y)
        out, _, part = self._level_set(points)
        torso = self._hangs(part, points)
        if self.drape > 0 and torso.any():
            p = points[torso]
            _, theta = self._polar(p)
            radius = self._hang_radius(theta, p[:, 1])
            direction = np.stack([np.cos(theta), np.zeros_like(theta), np.sin(theta)], axis=1)
            hung = np.stack([self.axis[0] + radius * direction[:, 0], p[:, 1], self.axis[1] + radius * direction[:, 2]], axis=1)
            _, distance, _ = self._level_set(hung)
            outside = distance >= self.looseness
            sub = out[torso]
            sub[outside] = hung[outside]
            out[torso] = sub
        return out


def _top_fields(surface: BodySurface, cut: TopCut) -> list:
    """A top's cut fields, each a function of vertex positions (V, 3) and the interpolated limb
    label (V, 2) (left, right: 1 on arm/hand vertices, 0 elsewhere) → (V,), ≤ 0 kept."""
    neck = surface.neck

    def hem(v, arm):
        return surface.height(cut.hem) - v[:, 1]

    def neckline(v, arm):
        # a height that drops towards the front and rises steeply away from the neck sideways
        # (so the cut opens the neck only, never the tops of the shoulders)
        t = np.clip((v[:, 2] - neck[2]) / 0.08, 0.0, 1.0)
        front = t * t * (3 - 2 * t)
        side = np.maximum(np.abs(v[:, 0] - neck[0]) - 0.05, 0.0)
        return v[:, 1] - (neck[1] + cut.neck_back - cut.neck_front_drop * front + 1.5 * side)

    def sleeve(side, column):
        def field(v, arm):
            # only the arm is cut by the sleeve end
            return np.where(arm[:, column] > 0.5, surface.arm_coordinate(v, side) - cut.sleeve, -1.0)

        return field

    def armhole(side, sign):
        # an upright ellipsoid around the shoulder joint, shifted out and down, leaving a strap
        centre = surface.shoulder[side] + np.array([sign * 0.02, -0.035, 0.0])
        radii = cut.armhole_radius * np.array([0.75, 1.0, 1.0])
        return lambda v, arm: 1.0 - np.linalg.norm((v - centre) / radii, axis=1)

    fields = [hem, neckline]
    for column, (side, sign) in enumerate((("L", 1.0), ("R", -1.0))):
        fields.append(sleeve(side, column) if cut.sleeve is not None else armhole(side, sign))
    return fields


def _bottom_fields(surface: BodySurface, cut: BottomCut) -> list:
    """A bottom's cut fields (as :func:`_top_fields`, the limb label on the legs): the waistband
    height and each leg's hem at leg coordinate ``cut.hem`` (only the leg is cut by it)."""

    def waist(v, leg):
        return v[:, 1] - surface.height(cut.waist)

    def hem(side, column):
        return lambda v, leg: np.where(leg[:, column] > 0.5, surface.leg_coordinate(v, side) - cut.hem, -1.0)

    return [waist, hem("L", 0), hem("R", 1)]


def _crop(surface: BodySurface, kind: GarmentKind) -> tuple[np.ndarray, np.ndarray]:
    """The body's rest surface cut by the kind's fields; the largest connected piece."""
    names = surface.part_names
    drop = np.isin(surface.outer_triangle_part, [names.index(p) for p in _DROP_PARTS[kind.region]])
    v, f, used = compact(surface.vertices, surface.outer_triangles, ~drop)
    part = surface.vertex_part[used]
    limb = np.stack(
        [np.isin(part, [names.index(f"{p}_{s}") for p in _LIMB_PARTS[kind.region]]) for s in "lr"], axis=1
    ).astype(np.float64)
    fields = _top_fields(surface, kind.cut) if kind.region == "upper" else _bottom_fields(surface, kind.cut)
    for field in fields:
        v, f, limb = cut_mesh(v, f, field(v, limb), limb)
    labels = connected_components(len(v), f)
    best = np.argmax(np.bincount(labels, weights=triangle_areas(v, f)))
    v, f, _ = compact(v, f, labels == best)
    return v, f


def _skirt_hem_y(surface: BodySurface, cut: BottomCut) -> float:
    """Height (m) of a skirt's hem: where the legs reach leg coordinate ``cut.hem``."""
    return float(np.mean([surface.leg_point(cut.hem, side)[1] for side in "LR"]))


def _tube(axis: np.ndarray, radius: float, top_y: float, bottom_y: float, edge: float) -> tuple[np.ndarray, np.ndarray]:
    """An open vertical tube (vertices (V, 3), outward triangles) round ``axis`` (x, z) of
    ``radius`` m from ``top_y`` down to ``bottom_y``, rings staggered by half a step so the
    triangles are near-equilateral for edge length ``edge``."""
    segments = max(8, int(round(2 * np.pi * radius / edge)))
    rings = max(2, int(round((top_y - bottom_y) / (edge * np.sqrt(3) / 2))) + 1)
    theta = 2 * np.pi * (np.arange(segments)[None, :] + 0.5 * (np.arange(rings)[:, None] % 2)) / segments
    y = np.linspace(top_y, bottom_y, rings)[:, None].repeat(segments, axis=1)
    v = np.stack([axis[0] + radius * np.cos(theta), y, axis[1] + radius * np.sin(theta)], axis=-1).reshape(-1, 3)
    index = np.arange(rings * segments).reshape(rings, segments)
    a, b = index[:-1], np.roll(index[:-1], -1, axis=1)
    c, d = index[1:], np.roll(index[1:], -1, axis=1)
    even = (np.arange(rings - 1) % 2 == 0)[:, None]
    # even ring i: its vertices sit half a step before ring i+1's; odd: after
    t1 = np.where(even[..., None], np.stack([a, c, b], -1), np.stack([a, c, d], -1))
    t2 = np.where(even[..., None], np.stack([b, c, d], -1), np.stack([a, d, b], -1))
    f = np.concatenate([t1.reshape(-1, 3), t2.reshape(-1, 3)])[:, ::-1]  # (a, c, b) winds inward: reversed
    return v, np.ascontiguousarray(f)


def garment_mesh(body_surface: BodySurface, kind: str, looseness: float, config: GarmentConfig, target_vertices: int | None = None,
                 drape: float | None = None) -> tuple[np.ndarray, np.ndarray, dict]:  # fmt: skip
    """The rest-pose simulation mesh of a ``kind`` (see :data:`KIND_SHAPES`); ``drape``
    overrides a top's (0: the torso follows the body, e.g. a capture's template).

    A bottom with legs is cropped like a top (waistband and leg hems); a skirt is one tube from
    the waistband down, projected onto the hips' and legs' hanging envelope (module docstring).
    Returns vertices (V, 3), triangles (F, 3) and the mesh statistics
    (:func:`~splatwear.garment.geometry.mesh_quality`)."""
    if kind not in KIND_SHAPES:
        raise SplatwearError(f"unknown garment kind {kind!r} (known: {', '.join(KIND_SHAPES)})")
    spec = KIND_SHAPES[kind]
    cut = spec.cut
    target = target_vertices or config.target_vertices
    if isinstance(cut, BottomCut) and not cut.legs:
        top_y, hem_y = body_surface.height(cut.waist), _skirt_hem_y(body_surface, cut)
        project = _OffsetProjection(body_surface, looseness, 1.0, hem_y, top_y=top_y, flare=cut.flare, skirt=True)
        radius = float(project.profile.max()) + looseness
        edge = target_edge_length(2 * np.pi * radius * (top_y - hem_y), target)
        v, f = _tube(project.axis, radius, top_y, hem_y, edge)
    else:
        v, f = _crop(body_surface, spec)
        edge = target_edge_length(float(triangle_areas(v, f).sum()), target)
        v, f = isotropic_remesh(v, f, edge, iterations=config.remesh_iterations, min_angle_deg=config.remesh_min_angle_deg)
        if isinstance(cut, TopCut):
            project = _OffsetProjection(body_surface, looseness, cut.drape if drape is None else drape, body_surface.height(cut.hem))
        else:  # trousers, shorts: the cloth follows the hips and legs
            project = _OffsetProjection(body_surface, looseness, 0.0, float(v[:, 1].min()))
    v = project(v)
    # A short remesh on the offset surface evens out what the offset squeezed (armpits) or
    # stretched (the hanging hem), at the edge length that keeps the vertex count.
    edge = target_edge_length(float(triangle_areas(v, f).sum()), target)
    v, f = isotropic_remesh(v, f, edge, iterations=config.offset_remesh_iterations, project=project, min_angle_deg=config.remesh_min_angle_deg)
    steps = config.crotch_bridge_steps if isinstance(cut, BottomCut) and cut.legs else config.bridge_steps
    if steps:
        v = _bridge_creases(v, f, project, steps)
        v, f = isotropic_remesh(v, f, edge, iterations=1, project=project.outside, min_angle_deg=config.remesh_min_angle_deg)
    return v, f, mesh_quality(v, f)


def _bridge_creases(v: np.ndarray, f: np.ndarray, project: _OffsetProjection, steps: int) -> np.ndarray:
    """Let the cloth span concave creases (the armpits) instead of following the offset surface
    into them: Laplacian smoothing steps of the interior vertices, each followed by putting the
    vertices it moved inside the garment surface back onto it. Smoothing moves crease vertices
    outward (kept) and convex ones inward (put back), so mainly the creases change."""

    edges, _, _ = unique_edges(f)
    interior = ~boundary_vertex_mask(len(v), f)
    degree = np.bincount(edges.ravel(), minlength=len(v)).astype(np.float64)
    for _ in range(steps):
        centroid = np.zeros_like(v)
        np.add.at(centroid, edges[:, 0], v[edges[:, 1]])
        np.add.at(centroid, edges[:, 1], v[edges[:, 0]])
        centroid /= np.maximum(degree, 1.0)[:, None]
        moved = v.copy()
        moved[interior] += 0.3 * (centroid[interior] - v[interior])
        v = project.outside(moved)
    return v


def make_garment(
    body,
    kind: str,
    pattern: Pattern | None = None,
    looseness: float | None = None,
    n_gaussians: int | None = None,
    name: str | None = None,
    fur: bool | None = None,
    target_vertices: int | None = None,
    seed: int = 0,
    config: GarmentConfig | None = None,
    surface: BodySurface | None = None,
) -> Garment:
    """A procedural garment of ``kind`` (:data:`KIND_SHAPES`) for ``body`` (a
    :class:`~splatwear.body.Body`; pass ``surface`` to reuse its :class:`BodySurface`).

    ``looseness`` (m) defaults to the kind's (:data:`~splatwear.garment.kinds.KINDS`); ``n_gaussians``
    to ``gaussians_per_garment_cpu``; ``fur`` (Gaussians spread off the surface) to False;
    ``target_vertices`` to ``config.target_vertices``."""
    config = config or GarmentConfig()
    if kind not in KIND_SHAPES:
        raise SplatwearError(f"unknown garment kind {kind!r} (known: {', '.join(KIND_SHAPES)})")
    looseness = looseness_for(kind) if looseness is None else float(looseness)
    if not 0.0 <= looseness <= 0.2:
        raise SplatwearError(f"looseness must be in [0, 0.2] m, got {looseness}")
    surface = surface or BodySurface(body)
    vertices, triangles, quality = garment_mesh(surface, kind, looseness, config, target_vertices)
    garment = dress_mesh(vertices, triangles, kind, pattern, n_gaussians, name, fur, seed, config)
    garment.meta.update({"looseness_m": looseness, "mesh_quality": quality, "body": body_record(body.config)})
    return garment


def dress_mesh(
    vertices: np.ndarray,
    triangles: np.ndarray,
    kind: str,
    pattern: Pattern | None = None,
    n_gaussians: int | None = None,
    name: str | None = None,
    fur: bool | None = None,
    seed: int = 0,
    config: GarmentConfig | None = None,
) -> Garment:
    """Seed textured Gaussians on a rest-pose simulation mesh (V, 3) / (F, 3) and bind them:
    the garment asset of that mesh (its ``kind`` gives the layer hint and material)."""
    config = config or GarmentConfig()
    if kind not in KIND_SHAPES:
        raise SplatwearError(f"unknown garment kind {kind!r} (known: {', '.join(KIND_SHAPES)})")
    n_gaussians = config.gaussians_per_garment_cpu if n_gaussians is None else int(n_gaussians)
    if n_gaussians < 1:
        raise SplatwearError(f"n_gaussians must be ≥ 1, got {n_gaussians}")
    spec = KIND_SHAPES[kind]
    pattern = pattern or Pattern("solid", ((0.45, 0.5, 0.55),))
    fur = bool(fur)
    gaussians, samples = surface_gaussians(
        vertices, triangles, n_gaussians, lambda p, n: texture(pattern, p, n, seed=seed), config, seed=seed, fur=fur
    )
    v = torch.from_numpy(np.asarray(vertices)).float()
    f = torch.from_numpy(np.asarray(triangles, dtype=np.int64))
    binding = bind_gaussians(v, f, gaussians)
    meta = {"pattern": pattern.to_dict(), "fur": fur, "seed": seed, "poisson_radius_m": samples.radius}
    return Garment(name or kind, kind, spec.layer_hint, v, f, gaussians, binding, spec.material(), "procedural", meta)
