"""Bring your own garment mesh: a mesh from a design tool or a scan → a simulated ``.garment``.

:func:`import_garment` runs, in our world (metres, Y up, the avatar on y = 0 facing +Z):

1. **Read and repair** (:func:`~splatwear.garment.mesh_io.read_garment_mesh`,
   :func:`~splatwear.garment.repair.repair_mesh`): welded, decimated when dense, degenerate
   triangles dropped, non-manifold edges and bow-ties split, loose pieces and inner shells dropped,
   small holes closed; UVs per triangle corner, texture or vertex colours.
2. **Units and axes**: the unit (m, cm, mm, in) that brings the largest extent closest to
   ``reference_extent`` (0.8 m); Z-up when the mesh is thinnest along Y (a garment is
   thinnest front to back), converted as anny is (x, y, z) → (x, z, −y); the thinnest
   horizontal direction is turned onto Z, the front (the neckline's lowest point) onto +Z.
3. **Openings**: the boundary loops — the neck (highest, central), the hem (lowest) and the
   arm openings (left and right of the middle); or, a lower-body garment, the waistband above
   two leg openings side by side at the bottom (trousers, shorts) or above a wider hem (a skirt).
4. **Rigid placement**: x centred between the arm openings; the back of the neckline
   ``neck_drop`` below the neck joint; z so that the torso cross-section at mid-torso is
   centred on the avatar's; then onto the shoulders: from there down while at most
   ``placement_penetration`` of the torso-region vertices are inside the skin (when more are:
   up while that lowers their number), within ``placement_range``. ``fit_scale`` adds a
   uniform scale (about the back of the neckline) that makes the tightest girth ratio
   ``fit_scale_ease``. A bottom goes to the waist instead: x centred between its leg openings,
   the waistband's mean height at ``waistband_height``, its centre over the torso's, then up
   while that lowers the hip and leg vertices inside the skin; turned half a turn when that puts
   far fewer of its vertices inside the skin (it has no neckline to find its front by).
5. **Fit**: convex girths of the garment and the avatar at torso heights from the crotch to
   below the armpits; the smallest ratio (the garment's tightest place) below ``fit_min_ratio``
   is a garment made for a smaller body: the body it was made for is estimated from its girths
   (:mod:`splatwear.garment.made_for`), the garment placed again on that body (steps 4–9 run on
   it; ``meta["body"]`` records it) and finally draped onto the avatar
   (:func:`~splatwear.garment.drape.drape_checked`), refused only where a girth region would be
   stretched beyond ``drape.too_small_strain``, or at once beyond ``max_fit_stretch``; above
   ``fit_max_ratio`` (too large) it is an error.
6. **Kind** (``auto``): hem below the crotch → dress (coat with long sleeves); cloth above the
   neck → hoodie; arm openings at the shoulder → sleeveless (singlet, or vest when loose or
   open at the front); else tee or longsleeve by the sleeve end's arm coordinate. A bottom: the
   kind of :data:`~splatwear.garment.kinds.KINDS` whose import signature matches its number of
   tubes and its hem's leg coordinate (trousers, shorts, skirt).
7. **Simulation mesh**: :func:`~splatwear.garment.remesh.isotropic_remesh` of the placed
   source to ``GarmentConfig.target_vertices``, projected onto the source surface; then the
   sliver guard (:func:`~splatwear.garment.remesh.drop_slivers`, also after the relaxation).
8. **Relaxation** with the cloth solver against the body capsules: the avatar's upper arms
   start turned to the sleeves' direction (the garment's own arm pose) and return to the rest
   pose over ``relax_blend_frames``, then ``relax_settle_frames`` at rest, the cloth kept the
   kind's looseness away from the capsules (a bottom with its waistband attached: held by the
   waist); finally vertices nearer the skin than that
   looseness are put on it (nearest skin point + looseness · normal).
9. **Gaussians**: Poisson-disc samples of the placed *source* surface, coloured from the
   texture (UV of the triangle corners, bilinear, wrapping), the vertex colours, or a default
   pattern; bound to the placed simulation mesh, carried through the relaxation by the
   project's triangle skinning (mean X_a + F r, frame rotated by the polar rotation of F), and
   bound to the relaxed mesh.
"""

from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from splatwear.body import PART_NAMES
from splatwear.config import Config, ImportConfig
from splatwear.core import axis_angle, matrix_to_quat, quat_to_matrix, rotation_between, slerp, triangle_areas, triangle_normals
from splatwear.errors import SplatwearError
from splatwear.garment.asset import Garment
from splatwear.garment.binding import bind_gaussians
from splatwear.garment.drape import body_record
from splatwear.garment.geometry import SurfaceProjector, boundary_loops, mesh_quality, unique_edges
from splatwear.garment.mesh_io import UNIT_SCALES, SourceMesh, detect_units, read_garment_mesh
from splatwear.garment.kinds import KINDS, garment_kind
from splatwear.garment.made_for import estimate_wearer, torso_region
from splatwear.garment.procedural import BodySurface
from splatwear.garment.remesh import drop_slivers, isotropic_remesh, target_edge_length
from splatwear.garment.repair import Repairs
from splatwear.garment.seeding import surface_gaussians
from splatwear.garment.textures import Pattern, texture
from splatwear.sim import ClothSolver, SimulationWarning
from splatwear.skin import GaussianSkinner
from splatwear.splat import GaussianSet

__all__ = ["UNIT_SCALES", "IMPORT_KINDS", "ImportReport", "Placement", "import_garment", "place_on_avatar", "detect_units", "detect_up", "boundary_loops", "check_import_options"]

UNIT_NAMES = {"m": "metres", "dm": "decimetres", "cm": "centimetres", "mm": "millimetres", "in": "inches"}
# Kinds an imported garment may have: every kind of the table (its layer hint, material and
# looseness), the long ones the procedural generator does not make included.
IMPORT_KINDS = tuple(KINDS)


@dataclass
class ImportReport:
    """What the import found and did; :meth:`lines` for the user. Lengths in metres."""

    units: str = ""
    units_detected: bool = False
    units_by_fit: bool = False  # detected: not the nearest by size, which did not fit
    up: str = ""
    up_detected: bool = False
    scale: float = 1.0  # file units → metres, × the --fit-scale factor
    fit_scale: float = 1.0
    kind: str = ""
    kind_reason: str = ""
    girth_ratio: dict = field(default_factory=dict)  # height (m) → garment / avatar girth
    arm_angles_deg: dict = field(default_factory=dict)
    relax: dict = field(default_factory=dict)
    quality: dict = field(default_factory=dict)
    texture: str = ""
    input_triangles: int = 0  # as read, before repair
    repairs: Repairs = field(default_factory=Repairs)
    sliver_guard_dropped: int = 0  # simulation-mesh triangles dropped for an angle under importer.min_angle_deg
    body_scale: float = 1.0  # the uniform scale given to a garment made for a smaller body beyond its estimated body (1: none)
    made_for: dict = field(default_factory=dict)  # a garment made for a smaller body: its estimated wearer (made_for.MadeFor.to_dict)
    avatar_girth_ratio: dict = field(default_factory=dict)  # … its girth ratios on the avatar (girth_ratio: on its wearer)
    drape: dict = field(default_factory=dict)  # … draped onto the avatar: the drape's summary, mean stretch per region
    notes: list[str] = field(default_factory=list)

    def lines(self) -> list[str]:
        out = [
            f"read {self.input_triangles:,} triangles; {self.repairs.line()}",
            f"units: {self.units}" + ((" (detected from the size and the fit)" if self.units_by_fit else " (detected from the size)") if self.units_detected else " (given)")
            + f"; up: {self.up}" + (" (detected from the shape)" if self.up_detected else " (given)"),
            f"kind: {self.kind} ({self.kind_reason})",
        ]
        if self.girth_ratio:
            tight = min(self.girth_ratio, key=self.girth_ratio.get)
            out.append(f"fit: girth {self.girth_ratio[tight]:.2f}× the {'estimated body' if self.made_for else 'avatar'}'s at its tightest ({tight:.2f} m), "
                       f"up to {max(self.girth_ratio.values()):.2f}×" + (f"; scaled {self.fit_scale:.3f}× (--fit-scale)" if self.fit_scale != 1.0 else ""))  # fmt: skip
        if self.made_for:
            tight = min(self.avatar_girth_ratio.values())
            out.append(f"{self.made_for['line']}: on the avatar its girth is {tight:.2f}× the avatar's at its tightest; placed and relaxed on that body "
                       "(meta.body), draped onto the avatar when worn")  # fmt: skip
        if self.body_scale != 1.0:
            out.append(f"scaled uniformly {self.body_scale:.3f}× about the back of the neckline: its tightest girth was still under "
                       "importer.fit_min_ratio × " + ("the estimated body's" if self.made_for else "the avatar's"))  # fmt: skip
        if self.drape:
            d = self.drape
            stretch = ", ".join(f"{k} {100 * v:+.1f} %" for k, v in d["stretch_mean_by_region"].items() if k in ("chest", "waist", "hips"))
            out.append(f"draped onto the avatar: {d['frames']} frames, {d['rollbacks']} rollbacks" + (f"; mean stretch {stretch}" if stretch else ""))
        if self.arm_angles_deg:
            out.append("sleeves: " + ", ".join(f"{side} {a:.0f}° from the avatar's arm" for side, a in self.arm_angles_deg.items()))
        if self.relax:
            r = self.relax
            out.append(f"relaxed {r['frames']} cloth frames: mean move {r['mean_move_m'] * 100:.1f} cm, {r['rollbacks']} rollbacks, "
                       f"{r['pushed_out']} vertices put back outside the skin, closest {r['min_skin_distance_m'] * 1000:.1f} mm")  # fmt: skip
        if self.quality:
            q = self.quality
            out.append(f"simulation mesh: {q['vertices']} vertices, {q['triangles']} triangles, min angle {q['min_angle_deg']:.1f}°")
        out.append(f"colour: {self.texture}")
        out += [f"note: {n}" for n in self.notes]
        return out

    def to_dict(self) -> dict:
        d = dict(self.__dict__)
        d["repairs"] = self.repairs.to_dict()
        d["girth_ratio"] = {f"{y:.3f}": r for y, r in self.girth_ratio.items()}
        d["avatar_girth_ratio"] = {f"{y:.3f}": r for y, r in self.avatar_girth_ratio.items()}
        return d


# --------------------------------------------------------------------------- units and axes
def detect_up(vertices: np.ndarray) -> str:
    """"z" when the mesh is thinnest along Y (a Z-up garment's front-to-back axis), else "y"."""
    extent = np.ptp(vertices, axis=0)
    return "z" if np.argmin(extent) == 1 else "y"


_Z_UP_TO_WORLD = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])  # as anny: up z → y, front −y → z


@dataclass
class _Openings:
    neck: np.ndarray | None
    hem: np.ndarray | None  # a skirt's: its hem
    arms: dict  # "L"/"R" → loop (the avatar's left is +X)
    open_front: bool
    other: int
    waist: np.ndarray | None = None  # a bottom's waistband (its topmost opening)
    legs: dict = field(default_factory=dict)  # trousers, shorts: "L"/"R" → leg opening

    @property
    def lower(self) -> bool:
        """A lower-body garment: held at its waistband."""
        return self.waist is not None

    def pivot(self, v: np.ndarray) -> np.ndarray:
        """The point (3,) a uniform scale keeps: the top of the waistband or of the neckline,
        else the garment's highest point."""
        loop = self.waist if self.lower else self.neck
        return v[loop][np.argmax(v[loop, 1])] if loop is not None else v[np.argmax(v[:, 1])]


def _openings(v: np.ndarray, loops: list[np.ndarray]) -> _Openings:
    if not loops:
        return _Openings(None, None, {}, False, 0)
    height = float(np.ptp(v[:, 1]))
    centre_x = 0.5 * (v[:, 0].min() + v[:, 0].max())
    width = float(np.ptp(v[:, 0]))
    centres = np.array([v[l].mean(axis=0) for l in loops])
    spans = np.array([np.ptp(v[l, 1]) for l in loops])
    open_front = bool((spans > 0.6 * height).any())
    central = np.abs(centres[:, 0] - centre_x) < 0.2 * width
    neck = hem = None
    taken = set()
    if open_front:
        k = int(np.argmax(spans))
        neck = hem = loops[k]
        taken.add(k)
    else:
        cand = np.flatnonzero(central)
        if len(cand):
            k = int(cand[np.argmax(centres[cand, 1])])
            neck = loops[k]
            taken.add(k)
        rest = [i for i in range(len(loops)) if i not in taken]
        if rest:
            k = int(min(rest, key=lambda i: centres[i, 1]))
            if neck is None or centres[k, 1] < centres[list(taken)[0], 1] - 0.2 * height:
                hem = loops[k]
                taken.add(k)
    arms = {}
    for side, sign in (("L", 1.0), ("R", -1.0)):
        cand = [i for i in range(len(loops)) if i not in taken and sign * (centres[i, 0] - centre_x) > 0.1 * width]
        if cand:  # the farthest out of the openings at least half the largest's size round (not a hole by the cuff)
            size = {i: float(np.linalg.norm(v[loops[i]] - v[np.roll(loops[i], -1)], axis=1).sum()) for i in cand}
            cand = [i for i in cand if size[i] >= 0.5 * max(size.values())]
            k = max(cand, key=lambda i: sign * (centres[i, 0] - centre_x))
            arms[side] = loops[k]
            taken.add(k)
    return _Openings(neck, hem, arms, open_front, len(loops) - len(taken))


def _orient(v: np.ndarray, up: str, notes: list[str]) -> np.ndarray:
    """(3, 3) rotation from the file's axes to ours: up onto +Y, the thinnest horizontal
    direction onto Z, the front (the neckline's lowest point) onto +Z."""
    rotation = _Z_UP_TO_WORLD.copy() if up == "z" else np.eye(3)
    w = v @ rotation.T
    if np.ptp(w[:, 0]) < np.ptp(w[:, 2]):  # facing ±X: a quarter turn about Y
        quarter = np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])
        rotation = quarter @ rotation
        notes.append("the garment faced sideways: turned a quarter turn about the vertical")
    return rotation


_SKIRT_NARROWING = 0.9  # a skirt's sections are at least this × its waistband's girth (a dress's waist is far narrower than its top)


def _convex_girth(points: np.ndarray) -> float:
    """Perimeter (m) of the convex hull of (n, 2) points."""
    from scipy.spatial import ConvexHull

    return float(ConvexHull(points).area)  # 2-D hull "area" is its perimeter


def _section_girths(v: np.ndarray, f: np.ndarray, top: float, bottom: float, count: int = 8) -> list[float]:
    """Convex girths (m) of the largest section piece at ``count`` heights strictly between
    ``top`` and ``bottom``."""
    out = []
    for y in np.linspace(top, bottom, count + 2)[1:-1]:
        pieces = [p for p in _slices(v, f, float(y)) if len(p) >= 3]
        if pieces:
            out.append(_convex_girth(max(pieces, key=len)))
    return out or [np.inf]


def _loop_length(v: np.ndarray, loop: np.ndarray) -> float:
    return float(np.linalg.norm(v[loop] - v[np.roll(loop, -1)], axis=1).sum())


def _bottom_openings(v: np.ndarray, f: np.ndarray, loops: list[np.ndarray]) -> _Openings | None:
    """The openings of a lower-body garment, or None when the shape is not one: two openings side
    by side (left and right of the middle) at the bottom of the garment (their centres in its lowest
    15 %), no other there (a long-sleeved top's hem lies between its cuffs) and one higher up, the
    waistband: trouser legs; or exactly two central openings, the lower one (the hem) the larger
    and well below the upper one (the waistband), and no section between them narrower than the
    waistband (a strapless dress narrows at the waist below its top opening): one tube, a skirt."""
    if len(loops) < 2:
        return None
    low, height = v[:, 1].min(), float(np.ptp(v[:, 1]))
    centre_x, width = 0.5 * (v[:, 0].min() + v[:, 0].max()), float(np.ptp(v[:, 0]))
    centres = np.array([v[loop].mean(axis=0) for loop in loops])
    side = centres[:, 0] - centre_x
    if len(loops) == 3:
        bottom = centres[:, 1] < low + 0.15 * height
        legs = bottom & (np.abs(side) > 0.05 * width)
        if legs.sum() == 2 and bottom.sum() == 2 and (side[legs] > 0).any() and (side[legs] < 0).any():
            left, right = (int(k) for k in sorted(np.flatnonzero(legs), key=lambda k: -side[k]))
            waist = loops[int(np.flatnonzero(~bottom)[0])]
            return _Openings(None, None, {}, False, 0, waist=waist, legs={"L": loops[left], "R": loops[right]})
    if len(loops) == 2 and (np.abs(side) < 0.2 * width).all():
        top, hem = sorted(loops, key=lambda loop: -v[loop, 1].mean())
        if _loop_length(v, hem) > _loop_length(v, top) and v[top, 1].mean() - v[hem, 1].mean() > 0.6 * height:
            if min(_section_girths(v, f, v[top, 1].min(), v[hem, 1].max())) >= _SKIRT_NARROWING * _convex_girth(v[top][:, [0, 2]]):
                return _Openings(None, hem, {}, False, 0, waist=top)
    return None


def _bottom_faces_back(v: np.ndarray, f: np.ndarray, openings: _Openings, surface, config: ImportConfig) -> bool:
    """True when a bottom fits the hips better turned half a turn: placed both ways, the share of
    its vertices inside the skin is under half, and 1 point below, what it is as it comes (a
    seat over the belly pokes into it; measured on the procedural trousers 0 % against 24 %,
    MakeHuman's trousers 4.5 % against 17.9 %)."""
    half = np.diag([-1.0, 1.0, -1.0])
    turned = v @ half.T
    shares = []
    for w, op in ((v, openings), (turned, _bottom_openings(turned, f, boundary_loops(f)))):
        if op is None:
            return False
        placed = w + _place(w, f, op, surface, config)
        sample = placed[np.random.default_rng(0).choice(len(placed), size=min(len(placed), 3000), replace=False)]
        shares.append(float(np.mean(surface.signed_distance(sample)[0] < 0.0)))
    return shares[1] < 0.5 * shares[0] and shares[1] < shares[0] - 0.01


def _front_turn(v: np.ndarray, neck: np.ndarray | None) -> bool:
    """True when the front is at −Z: the neckline's lowest point lies behind its centre."""
    if neck is None:
        return False
    p = v[neck]
    low = p[np.argmin(p[:, 1])]
    return bool(low[2] < p[:, 2].mean() - 0.01)


# --------------------------------------------------------------------------- slices and girths
def _slices(v: np.ndarray, f: np.ndarray, y: float) -> list[np.ndarray]:
    """Cross-sections of the mesh by the plane at height ``y``: one (n, 2) array of (x, z)
    points per connected piece of the section."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    edges, face_edge, _ = unique_edges(f)
    s = v[:, 1] - y
    s = np.where(s == 0.0, 1e-12, s)
    crossing = s[edges[:, 0]] * s[edges[:, 1]] < 0
    if not crossing.any():
        return []
    a, b = edges[crossing, 0], edges[crossing, 1]
    t = s[a] / (s[a] - s[b])
    points = (v[a] + t[:, None] * (v[b] - v[a]))[:, [0, 2]]
    index = np.full(len(edges), -1, dtype=np.int64)
    index[crossing] = np.arange(crossing.sum())
    fc = crossing[face_edge]
    two = fc.sum(axis=1) == 2
    pairs = index[face_edge[two][fc[two]].reshape(-1, 2)]
    n = len(points)
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    return [points[labels == k] for k in range(labels.max() + 1)]


def _surrounds(points: np.ndarray, centre: np.ndarray) -> bool:
    """Does a section piece go all the way round ``centre`` (x, z) (no angular gap over 90°)?"""
    if len(points) < 3:
        return False
    angle = np.sort(np.arctan2(points[:, 1] - centre[1], points[:, 0] - centre[0]))
    gaps = np.diff(np.r_[angle, angle[0] + 2 * np.pi])
    return bool(gaps.max() < np.pi / 2)


def _girth(v: np.ndarray, f: np.ndarray, y: float, centre: np.ndarray) -> tuple[float, np.ndarray] | None:
    """(convex girth m, (x, z) centre of its bounding box) of the section piece at height ``y``
    that goes round ``centre``, or None."""
    from scipy.spatial import ConvexHull

    pieces = [p for p in _slices(v, f, y) if _surrounds(p, centre)]
    if not pieces:
        return None
    p = max(pieces, key=len)
    return float(ConvexHull(p).area), 0.5 * (p.min(axis=0) + p.max(axis=0))  # 2-D hull "area" is its perimeter


# --------------------------------------------------------------------------- placement
def _torso_axis(surface, y: float) -> np.ndarray:
    """(x, z) of the avatar's torso centre at height ``y``."""

    sel = surface.vertex_part == PART_NAMES.index("torso")
    p = surface.vertices[sel]
    near = np.abs(p[:, 1] - y) < 0.03
    p = p[near] if near.sum() > 10 else p
    return 0.5 * (p[:, [0, 2]].min(axis=0) + p[:, [0, 2]].max(axis=0))


def _scale_to_ease(v, f, openings, surface, ic: ImportConfig, report: "ImportReport", path, why: str) -> tuple[np.ndarray, float]:
    """Scale the placed garment uniformly about the back of its neckline (a bottom: the top of its
    waistband) until its tightest girth
    ratio is ``fit_scale_ease``, placing it again after each scale (the tight place can move to
    another height: a few rounds). Updates ``report.scale`` and ``report.girth_ratio``; returns
    (vertices, the factor)."""
    factor = 1.0
    for _ in range(4):
        s = ic.fit_scale_ease / min(report.girth_ratio.values())
        pivot = openings.pivot(v)
        v = pivot + s * (v - pivot)
        v = v + _place(v, f, openings, surface, ic)
        factor, report.scale = factor * s, report.scale * s
        report.girth_ratio = _fit(v, f, surface)
        if not report.girth_ratio:
            raise SplatwearError(f"{path}: {why}: scaled {factor:.2f}×, the garment no longer covers the avatar's "
                                 "torso (no girth could be measured): check --units and --up" + (", or import it without --fit-scale" if why.startswith("--") else ""))  # fmt: skip
        if abs(min(report.girth_ratio.values()) - ic.fit_scale_ease) < 0.01:
            break
    return v, factor


def _place(v: np.ndarray, f: np.ndarray, openings: _Openings, surface, config: ImportConfig) -> np.ndarray:
    """The translation (3,) that puts the (oriented, metric) garment on the rest torso (a
    bottom: :func:`_place_bottom`)."""
    if openings.lower:
        return _place_bottom(v, openings, surface, config)
    t = np.zeros(3)
    if len(openings.arms) == 2:
        t[0] = -0.5 * (v[openings.arms["L"]].mean(axis=0)[0] + v[openings.arms["R"]].mean(axis=0)[0])
    elif openings.neck is not None:
        t[0] = -v[openings.neck, 0].mean()
    else:
        t[0] = -0.5 * (v[:, 0].min() + v[:, 0].max())
    top = v[openings.neck, 1].max() if openings.neck is not None else v[:, 1].max()
    t[1] = surface.neck[1] - config.neck_drop - top
    mid_y = surface.height(0.5)
    body_axis = _torso_axis(surface, mid_y)
    moved = v + t
    own_axis = moved[openings.neck][:, [0, 2]].mean(axis=0) if openings.neck is not None and not openings.open_front else body_axis
    section = _girth(moved, f, mid_y, own_axis)
    if section is not None:
        t[2] += body_axis[1] - section[1][1]
    else:
        t[2] += surface.neck[2] - (moved[openings.neck, 2].mean() if openings.neck is not None else moved[:, 2].mean())
    # Onto the shoulders: from the neckline placement, down while few torso-region vertices are
    # inside the skin (or, when many are, up until few are): the lowest such height near it.
    t[1] += _rest_height(v + t, surface, ("torso", "neck"), config, settle=True)
    return t


def _place_bottom(v: np.ndarray, openings: _Openings, surface, config: ImportConfig) -> np.ndarray:
    """The translation (3,) that puts a lower-body garment on the rest hips: x centred between
    the leg openings (a skirt: on its waistband), the waistband's mean height at
    ``waistband_height`` and its centre over the torso's there; then up while that lowers the
    number of hip and leg vertices inside the skin (a garment whose waistband would sit below
    the hips)."""
    t = np.zeros(3)
    waist = v[openings.waist]
    t[0] = -(0.5 * (v[openings.legs["L"]].mean(axis=0)[0] + v[openings.legs["R"]].mean(axis=0)[0]) if openings.legs else waist[:, 0].mean())
    y = surface.height(config.waistband_height)
    t[1] = y - waist[:, 1].mean()
    t[2] = _torso_axis(surface, y)[1] - 0.5 * (waist[:, 2].min() + waist[:, 2].max())
    t[1] += _rest_height(v + t, surface, ("torso", "thigh_l", "thigh_r", "shin_l", "shin_r"), config, settle=False)
    return t


def _rest_height(v: np.ndarray, surface, parts: tuple[str, ...], config: ImportConfig, settle: bool) -> float:
    """The vertical move (m) of the placed garment ``v`` to where it rests: at most
    ``placement_penetration`` of its vertices nearest the body ``parts`` inside the skin.
    ``settle``: first down while that holds (onto the shoulders); always: up while that lowers
    the inside fraction when it is above the threshold; within ``placement_range``."""
    rng = np.random.default_rng(0)
    sample = v[rng.choice(len(v), size=min(len(v), 3000), replace=False)]
    indices = [PART_NAMES.index(p) for p in parts]

    def inside(dy: float) -> float:
        d, _, _, part = surface.signed_distance(sample + np.array([0.0, dy, 0.0]))
        near = np.isin(part, indices)
        return float(np.mean(d[near] < 0.0)) if near.any() else 0.0

    steps = np.arange(config.placement_step, config.placement_range + 1e-9, config.placement_step)
    best, previous = 0.0, inside(0.0)
    if previous <= config.placement_penetration:
        if settle:
            for dy in -steps:
                if inside(dy) > config.placement_penetration:
                    break
                best = dy
    else:  # up while that helps (a tight garment may never get below the threshold)
        for dy in steps:
            current = inside(dy)
            if current >= previous - 1e-4:
                break
            best, previous = dy, current
            if current <= config.placement_penetration:
                break
    return best


_FIT_HEIGHTS = np.arange(0.1, 0.71, 0.05)  # crotch (0) → shoulder joints (1), below the armpits


def _fit(v: np.ndarray, f: np.ndarray, surface) -> dict:
    """Garment / avatar convex girth at the torso heights (:data:`_FIT_HEIGHTS`) the garment
    covers: {height m: ratio}. The smallest ratio is the tightest place of the garment."""
    out = {}
    lo, hi = v[:, 1].min(), v[:, 1].max()
    for fraction in _FIT_HEIGHTS:
        y = surface.height(fraction)
        if not lo + 0.01 < y < hi - 0.01:
            continue
        axis = _torso_axis(surface, y)
        body = _girth(surface.vertices, surface.outer_triangles, y, axis)
        cloth = _girth(v, f, y, axis)
        if body is not None and cloth is not None:
            out[round(float(y), 3)] = cloth[0] / body[0]
    return out


def _kind(v: np.ndarray, openings: _Openings, surface, girth: dict, config: ImportConfig) -> tuple[str, str, dict]:
    """(kind, why, {side: sleeve-end arm coordinate})."""
    if openings.lower:
        return (*_bottom_kind(v, openings, surface), {})
    sleeves = {side: float(surface.arm_coordinate(v[loop].mean(axis=0)[None], side)[0]) for side, loop in openings.arms.items()}
    longest = max(sleeves.values()) if sleeves else 0.0
    hem = v[openings.hem, 1].mean() if openings.hem is not None else v[:, 1].min()
    has_sleeves = longest >= config.sleeve_min_coordinate
    long_sleeves = longest >= config.long_sleeve_coordinate
    sleeve_text = "no arm openings" if not sleeves else ("sleeveless" if not has_sleeves else ("long" if long_sleeves else "short") + f" sleeves (end at arm coordinate {longest:.2f})")
    if hem < surface.crotch_y - config.long_hem_below_crotch:
        kind = "coat" if long_sleeves else "dress"
        return kind, f"hem {100 * (surface.crotch_y - hem):.0f} cm below the crotch, {sleeve_text}", sleeves
    if v[:, 1].max() > surface.neck[1] + config.hood_above_neck:
        return "hoodie", f"cloth {100 * (v[:, 1].max() - surface.neck[1]):.0f} cm above the neck (a hood), {sleeve_text}", sleeves
    if not has_sleeves:
        loose = bool(girth) and min(girth.values()) > 1.25
        if openings.open_front or loose:
            return "vest", sleeve_text + (", open front" if openings.open_front else ", loose"), sleeves
        return "singlet", sleeve_text + ", close-fitting", sleeves
    return ("longsleeve" if long_sleeves else "tee"), sleeve_text, sleeves


def _bottom_kind(v: np.ndarray, openings: _Openings, surface) -> tuple[str, str]:
    """(kind, why) of a lower-body garment: the kind of the table (:data:`KINDS`) whose import
    signature has its number of tubes and the leg coordinate of its hem (0 hip, 1 knee, 2
    ankle; a skirt's hem: the legs' coordinate at its height)."""
    if openings.legs:
        tubes = 2
        hem = float(np.mean([surface.leg_coordinate(v[loop].mean(axis=0)[None], side)[0] for side, loop in openings.legs.items()]))
    else:
        tubes, y = 1, float(v[openings.hem, 1].mean())
        hem = float(np.mean([surface.leg_coordinate(np.array([[*surface.hip[s][[0]], y, surface.hip[s][2]]]), s)[0] for s in "LR"]))
    shape = "two leg tubes" if tubes == 2 else "one tube round both legs"
    for kind in KINDS.values():
        if kind.signature is not None and kind.signature.tubes == tubes and kind.signature.hem[0] <= hem < kind.signature.hem[1]:
            return kind.name, f"{shape}, hem at leg coordinate {hem:.2f} (0 hip, 1 knee, 2 ankle)"
    raise SplatwearError(f"a lower-body garment ({shape}, hem at leg coordinate {hem:.2f}) that no kind describes; give --kind")


# --------------------------------------------------------------------------- relaxation
def _arm_rotations(v: np.ndarray, openings: _Openings, surface, sleeves: dict, config: ImportConfig) -> dict:
    """{side: (3, 3) delta rotation at the upper-arm bone} turning the avatar's arm onto the
    sleeve's direction (shoulder joint → sleeve opening), for sleeves only."""

    out = {}
    for side, loop in openings.arms.items():
        c = sleeves[side]
        if c < config.sleeve_min_coordinate:
            continue
        s, e, w = surface.shoulder[side], surface.elbow[side], surface.wrist[side]
        on_arm = s + c * (e - s) if c <= 1.0 else e + (c - 1.0) * (w - e)
        rotation = rotation_between(on_arm - s, v[loop].mean(axis=0) - s)
        angle = np.degrees(np.arccos(np.clip((np.trace(rotation) - 1.0) / 2.0, -1.0, 1.0)))
        if angle > config.max_arm_angle_deg:
            axis = np.array([rotation[2, 1] - rotation[1, 2], rotation[0, 2] - rotation[2, 0], rotation[1, 0] - rotation[0, 1]])
            rotation = axis_angle(axis, np.radians(config.max_arm_angle_deg))
        out[side] = (rotation, float(angle))
    return out


def _relax(v, f, material, looseness, arm_rotations, body, config: Config, device: str):
    """Cloth frames from the garment's arm pose to the rest pose, then at rest; returns
    (vertices (V, 3), rollbacks, frames)."""


    ic = config.importer
    sim = dataclasses.replace(config.sim, collision_thickness=max(config.sim.collision_thickness, looseness))
    names = list(body.bone_names)
    blend = max(1, ic.relax_blend_frames)
    rotations = body.identity_rotations(blend).numpy().astype(np.float64)
    weight = np.linspace(0.0, 1.0, blend)
    for side, (rotation, _) in arm_rotations.items():
        rotations[:, names.index(f"upperarm01.{side}")] = slerp(np.broadcast_to(rotation, (blend, 3, 3)), np.broadcast_to(np.eye(3), (blend, 3, 3)), weight)
    joints = body.pose_joints(torch.from_numpy(rotations).float()).cpu()
    rest = body.rest_joints.detach().cpu().float()
    schedule = [joints[k] for k in range(blend)] + [rest] * ic.relax_settle_frames
    try:
        solver = ClothSolver([(v, f, {**material, "damping": ic.relax_damping})], body.capsules, sim, device, rest_joints=schedule[0])
    except SplatwearError as exc:
        raise SplatwearError(f"the placed garment cannot be relaxed on the avatar: {str(exc).removeprefix('garment 0: ')}") from None
    previous = schedule[0]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SimulationWarning)  # counted in solver.rollbacks and reported
        for target in schedule[1:]:
            solver.step(previous, target)
            previous = target
    out = solver.positions.detach().cpu().numpy().astype(np.float64)
    if not np.isfinite(out).all():
        raise SplatwearError("the relaxation produced non-finite positions")
    return out, solver.rollbacks, len(schedule) - 1


# --------------------------------------------------------------------------- colour
def _bilinear(image: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """Colours (N, 3) of ``image`` (H, W, 3) at UVs (N, 2) (v up, wrapping), bilinear."""
    h, w = image.shape[:2]
    x = np.mod(uv[:, 0], 1.0) * w - 0.5
    y = (1.0 - np.mod(uv[:, 1], 1.0)) * h - 0.5
    x0, y0 = np.floor(x).astype(np.int64), np.floor(y).astype(np.int64)
    fx, fy = (x - x0)[:, None], (y - y0)[:, None]
    x1, y1 = (x0 + 1) % w, (y0 + 1) % h
    x0, y0 = x0 % w, y0 % h
    return (1 - fy) * ((1 - fx) * image[y0, x0] + fx * image[y0, x1]) + fy * ((1 - fx) * image[y1, x0] + fx * image[y1, x1])


def _colour_function(source, v_world: np.ndarray, pattern, seed: int):
    """colour(points, normals) → (N, 3) for points on the placed source surface."""

    if source.texture is not None and source.corner_uv is not None:
        projector = SurfaceProjector(v_world, source.triangles)

        def from_texture(points, normals):
            _, tri, bary = projector.project(points)
            return _bilinear(source.texture, np.einsum("ij,ijk->ik", bary, source.corner_uv[tri]))

        return from_texture, f"texture ({source.texture_source}, {source.texture.shape[1]}×{source.texture.shape[0]}, UV bilinear)"
    if source.vertex_colours is not None:
        projector = SurfaceProjector(v_world, source.triangles)

        def from_vertices(points, normals):
            _, tri, bary = projector.project(points)
            return np.einsum("ij,ijk->ik", bary, source.vertex_colours[source.triangles[tri]])

        return from_vertices, "vertex colours"
    return (lambda points, normals: texture(pattern, points, normals, seed=seed)), f"default pattern ({pattern.kind}, {pattern.colours[0]})"


def _carry_gaussians(gaussians, rest_v, rest_f, final_v):
    """Move Gaussians bound to the rest mesh with its deformation to ``final_v``: means by the
    triangle skinning, frames by the polar rotation of each triangle's deformation gradient."""

    rv = torch.from_numpy(rest_v).float()
    rf = torch.from_numpy(rest_f)
    binding = bind_gaussians(rv, rf, gaussians)
    skinner = GaussianSkinner(rv, rf, binding, gaussians, "cpu")
    means, _, rotations = skinner.deform(torch.from_numpy(final_v).float(), rotations=True)
    frames = rotations.double().numpy() @ quat_to_matrix(gaussians.quats.double().numpy())
    quats = torch.from_numpy(matrix_to_quat(frames)).float()
    return GaussianSet(means.clone(), quats, gaussians.log_scales.clone(), gaussians.logit_opacities.clone(), gaussians.sh.clone())


# --------------------------------------------------------------------------- the whole import
@dataclass
class Placement:
    """A source mesh placed on the rest avatar: ``vertices`` (V, 3) metres in our world (the
    source's triangles), ``rotation`` (3, 3) from the file's axes, the ``openings``, the kind
    the shape suggests and why, and each sleeve end's arm coordinate."""

    vertices: np.ndarray
    rotation: np.ndarray
    openings: _Openings
    kind: str
    kind_reason: str
    sleeves: dict


def place_on_avatar(source, surface, units: str = "auto", up: str = "auto", fit_scale: bool = False,
                    config: ImportConfig | None = None, report: ImportReport | None = None, region: str | None = None,
                    scale_smaller: bool = True) -> Placement:  # fmt: skip
    """Steps 2–6 of the module docstring for a :class:`~splatwear.garment.mesh_io.SourceMesh` on
    a :class:`~splatwear.garment.procedural.BodySurface`: units, axes, openings, rigid
    placement (and ``fit_scale``), the fit check (raises for a misfit) and the kind. Fills
    ``report`` (units, up, scale, girth ratios, notes).

    ``units`` auto: the units of :data:`UNIT_SCALES` by closeness of the size to
    ``reference_extent`` (:func:`detect_units`), the first in which the garment is placed and its
    girth measured without a misfit (a 38 cm crop top is centimetres, not 97 cm of inches); when
    none is, the first that places at all; when none does, the closest one's error.

    ``region`` "upper" or "lower" (a given kind's) takes the garment as a top or as a bottom
    (a bottom kind on a shape with no waistband is an error); None: as its shape says
    (:func:`_bottom_openings`). ``scale_smaller`` False: a garment made for a smaller body is left
    as placed (its tightest girth ratio under ``fit_min_ratio``), for the caller to put on the body
    it was made for (:mod:`splatwear.garment.made_for`); True: scaled uniformly to
    ``fit_scale_ease`` and reported (``report.body_scale``)."""
    ic = config or ImportConfig()
    report = report if report is not None else ImportReport()
    if units != "auto":
        return _place_in(source, surface, units, False, up, fit_scale, ic, report, region=region, scale_smaller=scale_smaller)
    extent = max(float(np.ptp(source.vertices, axis=0).max()), 1e-300)
    order = sorted(UNIT_SCALES, key=lambda u: abs(np.log(extent * UNIT_SCALES[u] / ic.reference_extent)))
    fallback, first_error = None, None
    for unit in order:
        trial = dataclasses.replace(report, notes=list(report.notes), girth_ratio={})
        try:
            placed = _place_in(source, surface, unit, True, up, fit_scale, ic, trial, region=region, scale_smaller=scale_smaller)
        except SplatwearError as exc:
            first_error = first_error or exc
            continue
        fallback = fallback or (placed, trial)
        if trial.girth_ratio:
            fallback = (placed, trial)
            break
    if fallback is None:
        raise first_error
    placed, trial = fallback
    if not trial.girth_ratio:  # in no unit does it cover the torso: a file in a unit of its own
        placed, trial = _place_by_own_girth(source, surface, placed, trial, up, fit_scale, ic, report, region, scale_smaller)
    if trial.units != order[0]:
        trial.units_by_fit = True
        trial.notes.append(f"read in {UNIT_NAMES[trial.units]}: in {UNIT_NAMES[order[0]]}, the unit nearest by size, it did not fit the avatar")
    report.__dict__.update(trial.__dict__)
    return placed


def _place_by_own_girth(source, surface, placed: Placement, trial: ImportReport, up: str, fit_scale: bool, ic: ImportConfig,
                        report: ImportReport, region: str | None, scale_smaller: bool) -> tuple[Placement, ImportReport]:  # fmt: skip
    """A mesh whose torso the avatar's crosses in none of the units (a template in units of its own,
    DiffAvatar's long-sleeve shirt 21 units across): scaled by its own girth — its section a third
    of the way up from its lowest point (round the neckline's centre) made ``fit_scale_ease`` × the
    avatar's mid-torso girth — and placed again. Returns (placement, report); the given ones when
    that section cannot be measured or the scaled garment still covers no torso height."""
    v, f = placed.vertices, source.triangles
    centre = v[placed.openings.neck][:, [0, 2]].mean(axis=0) if placed.openings.neck is not None else 0.5 * (v[:, [0, 2]].min(axis=0) + v[:, [0, 2]].max(axis=0))
    own = _girth(v, f, float(v[:, 1].min() + np.ptp(v[:, 1]) / 3.0), centre)
    mid_y = surface.height(0.5)
    body = _girth(surface.vertices, surface.outer_triangles, mid_y, _torso_axis(surface, mid_y))
    if own is None or body is None:
        return placed, trial
    factor = ic.fit_scale_ease * body[0] / own[0]
    scaled = dataclasses.replace(report, notes=list(report.notes), girth_ratio={})
    try:
        again = _place_in(source, surface, trial.units, True, up, fit_scale, ic, scaled, own_scale=factor, region=region, scale_smaller=scale_smaller)
    except SplatwearError:
        return placed, trial
    if not scaled.girth_ratio:
        return placed, trial
    scaled.notes.append(f"in no unit did it cover the avatar's torso: read in {UNIT_NAMES[trial.units]} and scaled {factor:.2f}× by its own girth "
                        f"({100 * own[0] * factor:.0f} cm a third of the way up, {ic.fit_scale_ease}× the avatar's mid-torso); give --units if that is wrong")  # fmt: skip
    return again, scaled


def _place_in(source, surface, units: str, detected: bool, up: str, fit_scale: bool, ic: ImportConfig, report: ImportReport,
              own_scale: float = 1.0, region: str | None = None, scale_smaller: bool = True) -> Placement:  # fmt: skip
    """:func:`place_on_avatar` with the file read in ``units`` (``detected`` says whether they were)
    and scaled by ``own_scale`` (:func:`_place_by_own_girth`)."""
    path = source.path
    # units and axes
    report.units_detected, report.up_detected = detected, up == "auto"
    report.units = units
    report.up = detect_up(source.vertices) if up == "auto" else up
    report.scale = UNIT_SCALES[report.units] * own_scale
    v = source.vertices * report.scale
    extent = float(np.ptp(v, axis=0).max())
    if not ic.plausible_extent[0] <= extent <= ic.plausible_extent[1]:
        raise SplatwearError(
            f"{path}: read in {UNIT_NAMES[report.units]} ({'detected' if report.units_detected else 'given'}), the garment is "
            f"{extent:.3g} m across, not a garment's size ({ic.plausible_extent[0]}–{ic.plausible_extent[1]} m); give --units"
        )
    rotation = _orient(v, report.up, report.notes)
    v = v @ rotation.T
    f = source.triangles
    loops = boundary_loops(f)
    bottom = None if region == "upper" else _bottom_openings(v, f, loops)
    if region == "lower" and bottom is None:
        raise SplatwearError(f"{path}: given a lower-body kind, but the shape is not a lower-body garment: no waistband above two leg "
                             "openings side by side at its bottom, nor one tube whose hem is wider than its waistband")  # fmt: skip
    openings = bottom or _openings(v, loops)
    if bottom is not None and _bottom_faces_back(v, f, bottom, surface, ic):
        half = np.diag([-1.0, 1.0, -1.0])
        v, rotation = v @ half.T, half @ rotation
        openings = _bottom_openings(v, f, loops)  # left and right swap
        report.notes.append("the front was at −Z (turned round, fewer of its vertices are inside the skin at the hips): turned half a turn about the vertical")
    if _front_turn(v, openings.neck):
        half = np.diag([-1.0, 1.0, -1.0])
        v, rotation = v @ half.T, half @ rotation
        openings = _openings(v, loops)  # left and right swap
        report.notes.append("the front (lowest neckline point) was at −Z: turned half a turn about the vertical")
    if openings.lower:
        report.notes.append("a lower-body garment (" + ("two leg openings side by side at its bottom" if openings.legs else
                            "one open tube, its hem wider than its waistband") + "): placed at the avatar's waist")  # fmt: skip
    elif openings.neck is None:
        report.notes.append("no neck opening found: placed by the garment's top")
    if openings.other:
        report.notes.append(f"{openings.other} opening(s) besides neck, hem and arms")

    # placement and fit
    v = v + _place(v, f, openings, surface, ic)
    report.girth_ratio = _fit(v, f, surface)
    if fit_scale:
        if not report.girth_ratio:
            raise SplatwearError(f"{path}: --fit-scale needs the garment to cover the torso (no girth could be measured)")
        v, report.fit_scale = _scale_to_ease(v, f, openings, surface, ic, report, path, "--fit-scale")
    if not report.girth_ratio:
        report.notes.append("the garment does not cover the mid-torso: its fit was not measured")
    else:
        height = min(report.girth_ratio, key=report.girth_ratio.get)
        tight = report.girth_ratio[height]
        if tight < ic.fit_min_ratio:
            if scale_smaller:
                v, report.body_scale = _scale_to_ease(v, f, openings, surface, ic, report, path, "a garment made for a smaller body")
            needed = report.body_scale if scale_smaller else ic.fit_scale_ease / tight
            if needed > ic.max_fit_stretch:  # a child's garment, or the wrong units (detect_units goes on to the next)
                raise SplatwearError(
                    f"{path}: too small for the avatar: at the {torso_region(surface, height)} its girth is {tight:.2f}× the avatar's, and it would "
                    f"have to be scaled {needed:.2f}× to go on (at most {ic.max_fit_stretch}×, importer.max_fit_stretch): "
                    "made for a child's body? check --units, or pass --fit-scale to scale it anyway"
                )  # fmt: skip
        if min(report.girth_ratio.values()) > ic.fit_max_ratio:
            raise SplatwearError(
                f"{path}: too large for the avatar: even at its tightest its girth is {min(report.girth_ratio.values()):.2f}× the avatar's "
                f"(at most {ic.fit_max_ratio}); pass --fit-scale to scale it uniformly, or check --units"
            )  # fmt: skip
    kind, reason, sleeves = _kind(v, openings, surface, report.girth_ratio, ic)
    return Placement(v, rotation, openings, kind, reason, sleeves)


def import_garment(
    path: str | Path,
    body,
    kind: str = "auto",
    texture: str | Path | None = None,
    units: str = "auto",
    up: str = "auto",
    object_name: str | None = None,
    fit_scale: bool = False,
    n_gaussians: int | None = None,
    target_vertices: int | None = None,
    name: str | None = None,
    colour: tuple[float, float, float] | None = None,
    seed: int = 0,
    config: Config | None = None,
    device: str = "cpu",
    surface=None,
    show_progress: bool | None = None,
    source: tuple[SourceMesh, Repairs] | None = None,
):
    """Import the garment mesh at ``path`` for ``body`` (a :class:`~splatwear.body.Body`);
    see the module docstring. Returns (:class:`~splatwear.garment.Garment`, :class:`ImportReport`).

    ``units`` auto | m | cm | mm | in, ``up`` auto | y | z, ``kind`` auto or one of
    :data:`IMPORT_KINDS`; ``n_gaussians`` defaults to ``garment.gaussians_per_garment_cpu``,
    ``target_vertices`` to ``garment.target_vertices``; ``colour`` is the default pattern's
    colour for meshes without texture or vertex colours; ``show_progress``: a bar over the
    remeshing of a fine source (:func:`splatwear.progress.progress`; None: on a terminal);
    ``source``: the mesh at ``path`` as :func:`read_garment_mesh` returned it, when already read
    (the CLI reads and repairs it before building the avatar, so that a refusal is quick)."""

    config = config or Config()
    ic, gc = config.importer, config.garment
    target, n_gaussians = check_import_options(kind, units, up, target_vertices, n_gaussians, config)
    path = Path(path)
    source, repairs = source or read_garment_mesh(path, object_name, texture, ic, units)
    report = ImportReport(input_triangles=source.input_triangles, repairs=repairs, notes=list(source.notes))
    surface = surface or BodySurface(body)
    avatar = body

    region = None if kind == "auto" else garment_kind(kind).region
    placed = place_on_avatar(source, surface, units, up, fit_scale, ic, report, region=region, scale_smaller=False)
    if report.girth_ratio and min(report.girth_ratio.values()) < ic.fit_min_ratio:  # made for a smaller body: onto its own
        placed, body, surface = _place_on_wearer(source, placed, surface, body, config, report, region, show_progress)
    v, f, openings, rotation, sleeves = placed.vertices, source.triangles, placed.openings, placed.rotation, placed.sleeves
    auto_kind, reason = placed.kind, placed.kind_reason
    report.kind, report.kind_reason = (auto_kind, reason) if kind == "auto" else (kind, f"given; the shape says {auto_kind}: {reason}")
    spec = garment_kind(report.kind)
    layer_hint, material, looseness = spec.layer_hint, spec.material(), spec.looseness

    sim_v, sim_f = _simulation_mesh(v, f, target, surface, config, report, show_progress)

    # relaxation
    arms = _arm_rotations(v, openings, surface, sleeves, ic)
    report.arm_angles_deg = {side: angle for side, (_, angle) in arms.items()}
    relaxed, rollbacks, frames = _relax(sim_v, sim_f, {**material, "held_by": spec.held_by}, looseness, arms, body, config, device)
    relaxed, pushed, closest = surface.push_out(relaxed, looseness)  # vertices nearer the skin than the looseness
    report.relax = {
        "frames": frames, "rollbacks": int(rollbacks), "pushed_out": pushed, "min_skin_distance_m": closest,
        "mean_move_m": float(np.linalg.norm(relaxed - sim_v, axis=1).mean()),
    }  # fmt: skip

    # Gaussians on the placed source surface, carried to the relaxed simulation mesh
    pattern = Pattern("solid", (tuple(colour) if colour is not None else tuple(ic.default_color),), noise=0.08)
    if source.texture is None and source.vertex_colours is None:
        report.notes.append("no texture or vertex colours: a plain material (" + ("--color" if colour is not None else "importer.default_color") + ") is used")
    colour, report.texture = _colour_function(source, v, pattern, seed)
    gaussians, samples = surface_gaussians(v, f, n_gaussians, colour, gc, seed=seed)
    gaussians = _carry_gaussians(gaussians, sim_v, sim_f, relaxed)
    relaxed, sim_f = _guard_angles(relaxed, sim_f, ic.min_angle_deg, "the relaxation", report)
    if _outward_fraction(relaxed, sim_f, surface) < 0.5:  # the relaxation turned most of it over (the solver needs it outward)
        sim_f = sim_f[:, ::-1].copy()
        report.notes.append("the relaxed mesh was wound inward: flipped so its normals face away from the body")
    report.quality = mesh_quality(relaxed, sim_f)
    vertices = torch.from_numpy(relaxed).float()
    triangles = torch.from_numpy(np.ascontiguousarray(sim_f))
    binding = bind_gaussians(vertices, triangles, gaussians)
    far = binding.distances(vertices, triangles, gaussians.means) > gc.max_binding_distance
    if bool(far.any()):  # on source cloth the simulation mesh does not follow (a flap, a guarded-out triangle)
        gaussians, binding = gaussians[~far], binding[~far]
        report.notes.append(f"dropped {int(far.sum())} Gaussians farther than {gc.max_binding_distance} m from the simulation mesh "
                            "(on source cloth it does not follow)")  # fmt: skip
    transform = np.eye(4)  # file coordinates → placed world coordinates (before the relaxation)
    transform[:3, :3] = report.scale * rotation
    transform[:3, 3] = (v - source.vertices @ transform[:3, :3].T).mean(axis=0)
    meta = {
        "imported_from": path.name, "objects": source.objects, "import": report.to_dict(), "mesh_quality": report.quality,
        "file_to_world": transform.round(9).tolist(),
        "looseness_m": looseness, "poisson_radius_m": samples.radius, "seed": seed, "body": body_record(body.config),
    }  # fmt: skip
    garment = Garment(name or path.stem, report.kind, layer_hint, vertices, triangles, gaussians, binding, material, "imported", meta)
    if body is not avatar:  # onto the avatar by the body-morph drape: refused only where it would tear
        from splatwear.garment.drape import drape_checked

        try:
            _, result, fm = drape_checked(garment, avatar, config, device)
        except SplatwearError as exc:
            raise SplatwearError(f"{path}: {str(exc).removeprefix(garment.name + ': ')}") from None
        report.drape = {**result.summary(), "stretch_mean_by_region": {name: round(r.stretch_mean, 4) for name, r in fm.regions.items()}}
    return garment, report


def _place_on_wearer(source, placed: Placement, surface, avatar, config: Config, report: ImportReport, region: str | None,
                     show_progress: bool | None) -> tuple[Placement, object, BodySurface]:  # fmt: skip
    """A garment made for a smaller body (placed on the avatar, ``report`` filled): the body it was
    made for (:func:`~splatwear.garment.made_for.estimate_wearer`), the garment placed on it again
    (same units, axes and own scale; scaled uniformly only by what the estimate falls short, e.g.
    below what anny reaches) — ``(placement, wearer Body, its surface)``; the kind stays the one the
    avatar's placement found."""
    from splatwear.body import Body
    from splatwear.progress import progress_bar

    with progress_bar(None, "fitting the body the garment was made for (evaluations)", enabled=show_progress) as bar:
        made_for = estimate_wearer(report.girth_ratio, surface, avatar, config, progress=bar.update)
    wearer = Body(made_for.config)
    own_surface = BodySurface(wearer)
    again = ImportReport()
    own_scale = report.scale / UNIT_SCALES[report.units]
    region = region or ("lower" if placed.openings.lower else "upper")
    on_wearer = _place_in(source, own_surface, report.units, report.units_detected, report.up, False, config.importer, again, own_scale=own_scale, region=region)
    report.made_for, report.avatar_girth_ratio = made_for.to_dict() | {"line": made_for.line()}, report.girth_ratio
    report.girth_ratio, report.scale, report.body_scale = again.girth_ratio, again.scale, again.body_scale
    return dataclasses.replace(on_wearer, kind=placed.kind, kind_reason=placed.kind_reason), wearer, own_surface


def check_import_options(kind: str, units: str, up: str, target_vertices, n_gaussians, config: Config) -> tuple[int, int]:
    """Check :func:`import_garment`'s options; returns (target simulation vertices, Gaussians)."""
    ic, gc = config.importer, config.garment
    if units not in ("auto", *UNIT_SCALES):
        raise SplatwearError(f"--units must be auto, {', '.join(UNIT_SCALES)}; got {units!r}")
    if up not in ("auto", "y", "z"):
        raise SplatwearError(f"--up must be auto, y or z; got {up!r}")
    if kind != "auto" and kind not in IMPORT_KINDS:
        raise SplatwearError(f"unknown garment kind {kind!r} (known: auto, {', '.join(IMPORT_KINDS)})")
    target = int(target_vertices or gc.target_vertices)
    if not ic.min_sim_vertices <= target <= ic.max_sim_vertices:
        raise SplatwearError(f"simulation-mesh vertices must be in {ic.min_sim_vertices}–{ic.max_sim_vertices}, got {target}")
    n_gaussians = gc.gaussians_per_garment_cpu if n_gaussians is None else int(n_gaussians)
    if n_gaussians < 1:
        raise SplatwearError(f"the number of Gaussians must be ≥ 1, got {n_gaussians}")
    return target, n_gaussians


def _simulation_mesh(v: np.ndarray, f: np.ndarray, target: int, surface, config: Config, report: "ImportReport",
                     show_progress: bool | None) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """The placed mesh remeshed to about ``target`` vertices (one corrected try), wound outward."""
    ic, gc = config.importer, config.garment
    edge = target_edge_length(float(triangle_areas(v, f).sum()), target)
    sim_v, sim_f = isotropic_remesh(v, f, edge, iterations=gc.remesh_iterations, show_progress=show_progress)
    if not ic.min_sim_vertices <= len(sim_v) <= ic.max_sim_vertices:  # one corrected try, aiming inside the range
        aim = float(np.clip(target, 1.05 * ic.min_sim_vertices, 0.95 * ic.max_sim_vertices))
        sim_v, sim_f = isotropic_remesh(v, f, edge * np.sqrt(len(sim_v) / aim), iterations=gc.remesh_iterations, show_progress=show_progress)
        if not ic.min_sim_vertices <= len(sim_v) <= ic.max_sim_vertices:
            report.notes.append(f"the simulation mesh has {len(sim_v)} vertices, outside {ic.min_sim_vertices}–{ic.max_sim_vertices}")
    sim_v, sim_f = _guard_angles(sim_v, sim_f, ic.min_angle_deg, "the remesher", report)
    outward = _outward_fraction(sim_v, sim_f, surface)
    if outward < 0.5:
        sim_f = sim_f[:, ::-1].copy()
        report.notes.append("the mesh was wound inward: flipped so its normals face away from the body")
    return sim_v, sim_f


def _outward_fraction(v: np.ndarray, f: np.ndarray, surface) -> float:
    """Fraction of the area whose normals point away from the nearest skin point."""
    centroids = v[f].mean(axis=1)
    _, q, _, _ = surface.signed_distance(centroids)
    n = triangle_normals(v, f)
    area = triangle_areas(v, f)
    return float(area[np.einsum("ij,ij->i", n, centroids - q) > 0].sum() / max(area.sum(), 1e-30))


def _guard_angles(v: np.ndarray, f: np.ndarray, min_angle_deg: float, after: str, report: "ImportReport") -> tuple[np.ndarray, np.ndarray]:
    """Drop the simulation mesh's triangles with an angle under ``min_angle_deg``
    (:func:`~splatwear.garment.remesh.drop_slivers`), noted, so the asset always passes its checks."""
    try:
        v, f, dropped = drop_slivers(v, f, min_angle_deg)
    except ValueError:
        raise SplatwearError(f"nothing usable is left of the garment after {after}: every triangle has an angle under {min_angle_deg}°") from None
    if dropped:
        report.notes.append(f"dropped {dropped} triangles under {min_angle_deg}° left by {after} (the sliver guard)")
        report.sliver_guard_dropped += dropped
    return v, f
