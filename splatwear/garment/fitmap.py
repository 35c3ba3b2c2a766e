"""The fit map of a garment draped on a body: stretch, contact pressure, ease per region (docs/fit.md).

    fm = fit_map(garment, draped_vertices, body, config, rollbacks=result.rollbacks)
    fm.stretch (F,)   max principal strain of each triangle against the garment's rest shape
    fm.pressure (V,)  Pa, contact pressure of the cloth on the skin (0 off contact)
    fm.regions        {"chest": RegionFit, "waist", "hips", "shoulders", "sleeves"} (those the garment covers)
    fm.to_dict()      the JSON of ``splatwear garment fit``

Every quantity is in the garment's units (metres, shown as cm and %), so two sizes of one
garment on one body compare directly. :func:`render_fit_map` draws the heat map (the
garment's Gaussians coloured by their triangle's stretch, and by the pressure, over the
body's Gaussians); :func:`recommend_size` picks the size whose ease is closest to the
intended one.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from splatwear.config import Config
from splatwear.core import triangle_areas

__all__ = ["RegionFit", "FitMap", "principal_strains", "section_girth", "fit_map", "too_small", "render_fit_map", "stretch_colours", "painted_gaussians", "recommend_size", "REGIONS", "GIRTH_REGIONS"]

GIRTH_REGIONS = ("chest", "waist", "hips")
REGIONS = GIRTH_REGIONS + ("shoulders", "sleeves")
_ARM_PARTS = ("upperarm_l", "upperarm_r", "forearm_l", "forearm_r", "hand_l", "hand_r")


def principal_strains(rest_vertices: np.ndarray, vertices: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """(F,2) principal strains λ − 1 (largest first) of each triangle of ``vertices`` (V,3)
    against ``rest_vertices`` (V,3): λ² are the eigenvalues of FᵀF, F (3×2) mapping the rest
    triangle's own plane onto the deformed triangle."""
    a, b, c = (rest_vertices[triangles[:, k]] for k in range(3))
    e1 = b - a
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    n = np.cross(b - a, c - a)
    e2 = np.cross(n / np.linalg.norm(n, axis=1, keepdims=True), e1)
    dm = np.stack([np.stack([np.einsum("ij,ij->i", e1, b - a), np.einsum("ij,ij->i", e1, c - a)], 1),
                   np.stack([np.einsum("ij,ij->i", e2, b - a), np.einsum("ij,ij->i", e2, c - a)], 1)], 1)  # (F,2,2) fmt: skip
    x = vertices[triangles]
    ds = np.stack([x[:, 1] - x[:, 0], x[:, 2] - x[:, 0]], axis=2)  # (F,3,2)
    f = ds @ np.linalg.inv(dm)
    stretches = np.sqrt(np.clip(np.linalg.eigvalsh(np.transpose(f, (0, 2, 1)) @ f), 0.0, None))
    return stretches[:, ::-1] - 1.0


def section_girth(vertices: np.ndarray, triangles: np.ndarray, y: float, surface) -> float | None:
    """Girth (m) of a mesh round the body's torso at height ``y``: the convex (tape-measure)
    perimeter of the mesh's section there, counting only the section points whose nearest skin
    is the torso's or the thighs' (not an arm or a sleeve beside it; a tape bridges armholes);
    None when those points do not go round the torso axis."""
    from scipy.spatial import ConvexHull

    from splatwear.body import PART_NAMES
    from splatwear.garment.importer import _slices, _surrounds, _torso_axis

    pieces = _slices(vertices, triangles, y)
    if not pieces:
        return None
    p = np.concatenate(pieces)
    part = surface.signed_distance(np.stack([p[:, 0], np.full(len(p), y), p[:, 1]], axis=1))[3]
    p = p[np.isin(part, [PART_NAMES.index(n) for n in ("torso", "thigh_l", "thigh_r")])]
    if len(p) < 3 or not _surrounds(p, _torso_axis(surface, y)):
        return None
    return float(ConvexHull(p).area)  # a 2-D hull's "area" is its perimeter


@dataclass
class RegionFit:
    """One region of the fit map. ``stretch_mean`` / ``stretch_max``: area-weighted mean and
    max of the triangles' largest principal strain (0.04 = 4 %); ``ease_cm``: girth regions —
    the garment's section girth minus the body's at the region's level; shoulders and sleeves —
    the mean cloth-to-skin gap (shoulders) or 2π × it (sleeves: a round section's girth ease);
    ``pressure_kpa``: mean contact pressure over the region's cloth in contact; ``verdict``."""

    stretch_mean: float
    stretch_max: float
    ease_cm: float
    ease_kind: str
    pressure_kpa: float
    triangles: int
    verdict: str
    body_girth_cm: float | None = None
    garment_girth_cm: float | None = None

    def to_dict(self) -> dict:
        return {k: (round(v, 4) if isinstance(v, float) else v) for k, v in self.__dict__.items()}


@dataclass
class FitMap:
    """Per-triangle ``stretch`` (F,) and ``stretch_min`` (F,) (principal strains), per-vertex
    ``pressure`` (V,) Pa and ``gap`` (V,) m (signed distance to the skin), ``region`` (F,) the
    region name of each triangle ("" outside every region), ``regions`` (name → RegionFit),
    ``rollbacks`` of the drape."""

    stretch: np.ndarray
    stretch_min: np.ndarray
    pressure: np.ndarray
    gap: np.ndarray
    region: np.ndarray
    regions: dict[str, RegionFit]
    rollbacks: int = 0
    extra: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        area = self.extra.get("area")
        mean = float(np.average(self.stretch, weights=area)) if area is not None else float(self.stretch.mean())
        return {"regions": {k: r.to_dict() for k, r in self.regions.items()}, "rollbacks": self.rollbacks,
                "stretch_mean": round(mean, 4), "stretch_max": round(float(self.stretch.max()), 4),
                "min_skin_distance_m": round(float(self.gap.min()), 5), **{k: v for k, v in self.extra.items() if k != "area"}}  # fmt: skip


def _vertex_pressure(rest_v, v, f, normals, gap, config: Config) -> np.ndarray:
    """Contact pressure (V,) Pa: each stretched edge pulls with E · strain · w (E =
    ``drape.fabric_modulus`` N/m, w = a third of its triangles' rest area over its rest length);
    a vertex within ``contact_distance`` of the skin presses with the inward part of its edges'
    pull over its lumped area (a third of its triangles')."""
    from splatwear.garment.geometry import unique_edges

    edges, face_edge, _ = unique_edges(f)
    area = triangle_areas(rest_v, f)
    edge_area = np.bincount(face_edge.ravel(), weights=np.repeat(area, 3), minlength=len(edges))
    rest_length = np.linalg.norm(rest_v[edges[:, 0]] - rest_v[edges[:, 1]], axis=1)
    d = v[edges[:, 1]] - v[edges[:, 0]]
    length = np.maximum(np.linalg.norm(d, axis=1), 1e-12)
    pull = config.drape.fabric_modulus * np.maximum(length / rest_length - 1.0, 0.0) * edge_area / (3.0 * rest_length)
    force = np.zeros_like(v)
    np.add.at(force, edges[:, 0], (pull / length)[:, None] * d)
    np.add.at(force, edges[:, 1], -(pull / length)[:, None] * d)
    vertex_area = np.bincount(f.ravel(), weights=np.repeat(area / 3.0, 3), minlength=len(v))
    inward = np.maximum(-np.einsum("ij,ij->i", force, normals), 0.0)
    return np.where(gap < config.drape.contact_distance, inward / np.maximum(vertex_area, 1e-12), 0.0)


def _verdict(region: str, stretch: float, ease_cm: float, kind: str, config: Config) -> str:
    dc = config.drape
    if stretch > dc.tight_strain:
        return f"tight by {stretch * 100:.0f} %"
    if kind == "girth" and ease_cm < dc.snug_ease_cm:
        return f"close fit (ease {ease_cm:.1f} cm)"
    return f"loose by {ease_cm:.0f} cm" if kind != "gap" else f"{ease_cm:.1f} cm off the skin"


def fit_map(garment, draped_vertices, body, config: Config | None = None, rollbacks: int = 0, surface=None) -> FitMap:
    """The fit map of ``garment`` (its rest mesh is the reference) draped to ``draped_vertices``
    (V,3) m on ``body`` (a Body, at rest); see the module docstring and docs/fit.md."""
    from splatwear.body import PART_NAMES, landmarks
    from splatwear.garment.procedural import BodySurface

    config = config or Config()
    dc = config.drape
    surface = surface or BodySurface(body)
    rest_v = garment.vertices.detach().cpu().numpy().astype(np.float64)
    f = garment.triangles.detach().cpu().numpy()
    v = np.asarray(draped_vertices, np.float64)
    strains = principal_strains(rest_v, v, f)
    area = triangle_areas(rest_v, f)
    gap, _, normals, _ = surface.signed_distance(v)
    pressure = _vertex_pressure(rest_v, v, f, normals, gap, config)
    centroids = v[f].mean(axis=1)
    tri_gap, _, _, tri_part = surface.signed_distance(centroids)
    names = np.array(PART_NAMES)[tri_part]
    marks = landmarks(body)  # the body's bust, waist and fullest hip levels (docs/body.md)
    levels = {name: marks[name] for name in GIRTH_REGIONS}
    torso = np.isin(names, ("torso", "neck"))
    region = np.full(len(f), "", dtype=object)
    shoulder_y = surface.shoulder_y
    for name in GIRTH_REGIONS:
        near = np.abs(centroids[:, 1] - levels[name]) < dc.band
        parts = torso | np.isin(names, ("thigh_l", "thigh_r")) if name == "hips" else torso
        region[near & parts & (region == "")] = name
    region[torso & (centroids[:, 1] > shoulder_y - dc.shoulder_band) & (region == "")] = "shoulders"
    region[np.isin(names, _ARM_PARTS)] = "sleeves"
    tri_pressure = pressure[f].mean(axis=1)
    regions: dict[str, RegionFit] = {}
    for name in REGIONS:
        sel = region == name
        if sel.sum() < 3:
            continue
        stretch_mean = float(np.average(strains[sel, 0], weights=area[sel]))
        contact = sel & (tri_pressure > 0)
        pressure_kpa = float(tri_pressure[contact].mean() / 1000.0) if contact.any() else 0.0
        body_girth = garment_girth = None
        if name in GIRTH_REGIONS:
            body_section = section_girth(surface.vertices, surface.outer_triangles, levels[name], surface)
            garment_section = section_girth(v, f, levels[name], surface)
            if body_section is None or garment_section is None:
                continue  # the garment does not go round the body there
            body_girth, garment_girth = body_section * 100.0, garment_section * 100.0
            ease, kind = garment_girth - body_girth, "girth"
        else:
            mean_gap = float(np.average(np.maximum(tri_gap[sel], 0.0), weights=area[sel])) * 100.0
            ease, kind = (2.0 * np.pi * mean_gap, "girth (2π × gap)") if name == "sleeves" else (mean_gap, "gap")
        regions[name] = RegionFit(stretch_mean, float(strains[sel, 0].max()), float(ease), kind, pressure_kpa, int(sel.sum()),
                                  _verdict(name, stretch_mean, float(ease), kind, config), body_girth, garment_girth)  # fmt: skip
    extra = {"area": area, "levels_m": {k: round(y, 4) for k, y in levels.items()}}
    return FitMap(strains[:, 0], strains[:, 1], pressure, gap, region.astype(str), regions, int(rollbacks), extra)


def too_small(fm: FitMap, config: Config | None = None) -> str | None:
    """None, or which girth is too small: a girth region stretched on average by more than
    ``drape.too_small_strain`` (the worst such region is named)."""
    config = config or Config()
    worst = [(r.stretch_mean, name, r) for name, r in fm.regions.items() if name in GIRTH_REGIONS and r.stretch_mean > config.drape.too_small_strain]
    if not worst:
        return None
    stretch, name, r = max(worst)
    return (f"far too small for this body: the {name} girth is too small (stretched by {stretch * 100:.0f} % "
            f"round a {r.body_girth_cm:.0f} cm {name}, more than {config.drape.too_small_strain * 100:.0f} %)")  # fmt: skip


def _ramp(values: np.ndarray, stops: list[tuple[float, tuple[float, float, float]]]) -> np.ndarray:
    """Colours (N,3) of ``values`` by piecewise-linear interpolation between (value, rgb) stops."""
    xs = np.array([s[0] for s in stops])
    rgb = np.array([s[1] for s in stops])
    return np.stack([np.interp(values, xs, rgb[:, k]) for k in range(3)], axis=1)


STRETCH_STOPS = [(-0.05, (0.2, 0.35, 0.85)), (0.0, (0.3, 0.75, 0.35)), (0.03, (0.95, 0.9, 0.2)), (0.08, (0.95, 0.45, 0.1)), (0.15, (0.8, 0.05, 0.05))]
PRESSURE_STOPS = [(0.0, (0.85, 0.85, 0.85)), (0.5, (0.95, 0.9, 0.2)), (2.0, (0.95, 0.45, 0.1)), (5.0, (0.8, 0.05, 0.05))]  # kPa


def stretch_colours(fm: FitMap) -> np.ndarray:
    """(F,3) RGB in [0, 1] of each triangle's stretch on the map's scale (:data:`STRETCH_STOPS`)."""
    return _ramp(fm.stretch, STRETCH_STOPS)


def painted_gaussians(garment, triangle_rgb: np.ndarray):
    """A copy of ``garment``'s Gaussians (CPU, SH degree 0), each the colour ``triangle_rgb``
    (F,3, in [0, 1]) of the triangle it is bound to."""
    import torch

    from splatwear.splat import rgb_to_sh0

    g = garment.gaussians.to("cpu").with_sh_degree(0)
    g.sh = rgb_to_sh0(torch.from_numpy(np.asarray(triangle_rgb)[garment.binding.triangle.cpu().numpy()]).float())[:, None, :]
    return g


def render_fit_map(fm: FitMap, draped, body, config: Config | None = None, size: int = 320, title: str = "") -> np.ndarray:
    """uint8 (H, W, 3): ``draped`` (the Garment on ``body``) coloured by stretch (front, back)
    and by contact pressure (front, back) over the body's Gaussians, with the scales and each
    region's verdict written under the views."""
    from PIL import Image, ImageDraw

    from splatwear.garment.body_gaussians import body_gaussians
    from splatwear.garment.preview import preview_strip

    config = config or Config()
    body_set, _ = body_gaussians(body, "cpu", config.garment, body.config)
    views = []
    for colours in (stretch_colours(fm), _ramp(fm.pressure[draped.triangles.cpu().numpy()].mean(axis=1) / 1000.0, PRESSURE_STOPS)):
        views.append(preview_strip([painted_gaussians(draped, colours)], body_set, (0.0, 180.0), size))
    strip = np.concatenate(views, axis=1)
    lines = [title] if title else []
    lines.append("stretch (front, back): blue -5 %  green 0  yellow 3 %  orange 8 %  red 15 %+   |   pressure (front, back): grey 0  yellow 0.5  orange 2  red 5+ kPa")
    lines += [f"{name}: {r.verdict}  (stretch {r.stretch_mean * 100:+.1f} % mean, {r.stretch_max * 100:.0f} % max; ease {r.ease_cm:+.1f} cm; {r.pressure_kpa:.2f} kPa)" for name, r in fm.regions.items()]
    problem = too_small(fm, config)
    if problem:
        lines.append(problem)
    text_h = 14 * len(lines) + 8
    canvas = Image.new("RGB", (strip.shape[1], strip.shape[0] + text_h), (255, 255, 255))
    canvas.paste(Image.fromarray(strip), (0, 0))
    draw = ImageDraw.Draw(canvas)
    for k, line in enumerate(lines):
        draw.text((6, strip.shape[0] + 4 + 14 * k), line, fill=(200, 0, 0) if line == problem else (0, 0, 0))
    return np.asarray(canvas)


def recommend_size(fits: dict[str, FitMap], intended: FitMap) -> tuple[str, dict[str, float]]:
    """The size (a key of ``fits``, each the fit map of one size on the same body) whose girth
    ease is closest to ``intended`` (the garment's fit on the body it was made on): the score
    is the mean |ease − intended ease| in cm over the girth regions both cover, plus 100 cm per
    unit of mean stretch above the intended one (a tight size loses). Returns (size, scores)."""
    scores = {}
    for size, fm in fits.items():
        common = [n for n in GIRTH_REGIONS if n in fm.regions and n in intended.regions]
        if not common:
            continue
        ease = np.mean([abs(fm.regions[n].ease_cm - intended.regions[n].ease_cm) for n in common])
        tight = np.mean([max(fm.regions[n].stretch_mean - intended.regions[n].stretch_mean, 0.0) for n in common])
        scores[size] = float(ease + 100.0 * tight)
    if not scores:
        raise ValueError("no size covers a girth region of the intended fit")
    return min(scores, key=scores.get), scores
