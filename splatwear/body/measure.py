"""Tape-measure body measurements of a rest-pose body (docs/body.md, "Measurements").

All girths are the perimeter of the convex hull of a horizontal cross-section of the body
surface (what a tape pulled snug round the body reads: it bridges the hollows between the
breasts or the buttocks). Levels are heights y (metres, our Y-up world, feet on y = 0) of the
rest A-pose:

- ``waist``: anny's own waist landmark (the mean height of the 46 base-mesh vertices that
  ``anny.Anthropometry`` walks round for its waist circumference); torso surface only.
- ``chest``: the bust / nipple level — the height of the foremost torso vertex (largest z)
  in the upper half between the waist level and the shoulder joints (the belly stays below); torso surface only (arms left out).
- ``hips``: the fullest level between the crotch and the waist — the largest girth of the
  torso + thighs section (both legs inside one tape), refined by a parabola through the three
  best of a 5 mm grid; arms and hands (which hang at hip level in the A-pose) left out.
- ``crotch``: the lowest body vertex within 1.5 cm of the body's midplane x = 0, above a third
  of the height; ``inseam`` is its height above the floor.
- ``shoulder``: per side the topmost torso/upper-arm vertex within 4 cm (in x-z) of the
  shoulder joint; ``arm`` is shoulder point → elbow joint → wrist joint (mean of both sides).
- ``height``: top of the head above the floor (the soles are on y = 0); ``weight_kg`` is anny's
  mass (closed-mesh volume × 980 kg/m³).
"""

from __future__ import annotations

import numpy as np

from splatwear.body.parts import PART_NAMES

__all__ = ["measure_body", "landmarks", "girth", "section_points", "hull_perimeter", "BodyGeometry", "MEASUREMENT_NAMES"]

MEASUREMENT_NAMES = ("height_cm", "chest_cm", "waist_cm", "hips_cm", "inseam_cm", "arm_cm", "weight_kg")
DENSITY = 980.0  # kg/m³, anny.Anthropometry's
HIP_STEP = 0.005  # m, grid of the hip-level search
MIDPLANE = 0.015  # m, half-width of the band searched for the crotch
SHOULDER_RADIUS = 0.04  # m, x-z distance from the shoulder joint of the shoulder-point search

_TORSO = (PART_NAMES.index("torso"),)
_HIPS = (PART_NAMES.index("torso"), PART_NAMES.index("thigh_l"), PART_NAMES.index("thigh_r"))
_SHOULDER = (PART_NAMES.index("torso"), PART_NAMES.index("upperarm_l"), PART_NAMES.index("upperarm_r"))


def hull_perimeter(points: np.ndarray) -> float:
    """Perimeter (same units) of the convex hull of 2-D points (N,2); 0 for fewer than 3 or collinear."""
    from scipy.spatial import ConvexHull, QhullError

    pts = np.asarray(points, dtype=np.float64)
    if len(pts) < 3:
        return 0.0
    try:
        return float(ConvexHull(pts).area)  # in 2-D qhull's "area" is the perimeter
    except QhullError:  # collinear or coincident points: a flat section
        return 0.0


def section_points(vertices: np.ndarray, edges: np.ndarray, level: float) -> np.ndarray:
    """Where mesh edges (E,2) cross the plane y = ``level``: (K,2) points (x, z)."""
    y0, y1 = vertices[edges[:, 0], 1], vertices[edges[:, 1], 1]
    cross = (y0 - level) * (y1 - level) < 0
    a, b = vertices[edges[cross, 0]], vertices[edges[cross, 1]]
    t = ((level - a[:, 1]) / (b[:, 1] - a[:, 1]))[:, None]
    p = a + t * (b - a)
    return p[:, [0, 2]]


def girth(vertices: np.ndarray, edges: np.ndarray, level: float) -> float:
    """Tape girth (m): convex-hull perimeter of the section of the edges' surface at y = ``level``."""
    return hull_perimeter(section_points(vertices, edges, level))


class BodyGeometry:
    """What the measurements need that does not change with the phenotype: part edge sets,
    waist vertices and joint indices (built once from a :class:`~splatwear.body.Body`).

    Args: triangles (F,3), triangle_part (F,), vertex_part (V,), bone_names, waist_vertices (46,).
    """

    def __init__(self, triangles, triangle_part, vertex_part, bone_names, waist_vertices):
        triangles = np.asarray(triangles)
        triangle_part = np.asarray(triangle_part)
        self.vertex_part = np.asarray(vertex_part)
        self.triangles = triangles
        self.torso_edges = _edges(triangles[np.isin(triangle_part, _TORSO)])
        self.hip_edges = _edges(triangles[np.isin(triangle_part, _HIPS)])
        self.shoulder_vertices = np.isin(self.vertex_part, _SHOULDER)
        self.waist_vertices = np.asarray(waist_vertices)
        index = {name: i for i, name in enumerate(bone_names)}
        self.shoulders = [index["upperarm01.L"], index["upperarm01.R"]]
        self.elbows = [index["lowerarm01.L"], index["lowerarm01.R"]]
        self.wrists = [index["wrist.L"], index["wrist.R"]]

    @classmethod
    def of(cls, body) -> "BodyGeometry":
        """The geometry of ``body`` (every Body shares anny's topology, so one is cached)."""
        global _GEOMETRY
        if _GEOMETRY is None:
            import anny

            from splatwear.body.anny_model import load_anny_model

            waist = anny.Anthropometry(load_anny_model()).waist_vertex_indices
            _GEOMETRY = cls(
                body.triangles.cpu().numpy(),
                body.triangle_part.cpu().numpy(),
                body.vertex_part.cpu().numpy(),
                body.bone_names,
                waist,
            )
        return _GEOMETRY

    def landmarks(self, vertices: np.ndarray, joints: np.ndarray) -> dict[str, float]:
        """Landmark heights (m, y-up): height, chest, waist, hips, crotch, shoulder."""
        v = np.asarray(vertices, dtype=np.float64)
        j = np.asarray(joints, dtype=np.float64)
        height = float(v[:, 1].max())
        waist = float(v[self.waist_vertices, 1].mean())
        shoulder_joint = float(j[self.shoulders, 1].mean())
        torso = v[np.unique(self.torso_edges)]
        band = torso[(torso[:, 1] > 0.5 * (waist + shoulder_joint)) & (torso[:, 1] < shoulder_joint)]
        chest = float(band[np.argmax(band[:, 2]), 1])
        mid = v[(np.abs(v[:, 0]) < MIDPLANE) & (v[:, 1] > height / 3.0)]
        crotch = float(mid[:, 1].min())
        hips = self._fullest(v, crotch, waist)
        shoulder = float(np.mean([p[1] for p in self._shoulder_points(v, j)]))
        return dict(height=height, chest=chest, waist=waist, hips=hips, crotch=crotch, shoulder=shoulder)

    def measure(self, vertices: np.ndarray, joints: np.ndarray) -> dict[str, float]:
        """The measurements (cm, weight in kg) named by :data:`MEASUREMENT_NAMES`."""
        v = np.asarray(vertices, dtype=np.float64)
        j = np.asarray(joints, dtype=np.float64)
        marks = self.landmarks(v, j)
        arm = []
        for side, point in enumerate(self._shoulder_points(v, j)):
            elbow, wrist = j[self.elbows[side]], j[self.wrists[side]]
            arm.append(np.linalg.norm(elbow - point) + np.linalg.norm(wrist - elbow))
        return dict(
            height_cm=100.0 * marks["height"],
            chest_cm=100.0 * girth(v, self.torso_edges, marks["chest"]),
            waist_cm=100.0 * girth(v, self.torso_edges, marks["waist"]),
            hips_cm=100.0 * girth(v, self.hip_edges, marks["hips"]),
            inseam_cm=100.0 * marks["crotch"],
            arm_cm=100.0 * float(np.mean(arm)),
            weight_kg=DENSITY * _volume(v, self.triangles),
        )

    def _fullest(self, v: np.ndarray, low: float, high: float) -> float:
        levels = np.arange(low + HIP_STEP, high, HIP_STEP)
        y = v[self.hip_edges, 1]
        edges = self.hip_edges[(y.max(axis=1) > low) & (y.min(axis=1) < high)]
        values = np.array([girth(v, edges, level) for level in levels])
        k = int(np.argmax(values))
        if 0 < k < len(levels) - 1:  # vertex of the parabola through the three best
            a, b, c = values[k - 1 : k + 2]
            denom = a - 2.0 * b + c
            if denom < 0:
                return float(levels[k] + 0.5 * HIP_STEP * (a - c) / denom)
        return float(levels[k])

    def _shoulder_points(self, v: np.ndarray, j: np.ndarray) -> list[np.ndarray]:
        points = []
        for joint in j[self.shoulders]:
            near = self.shoulder_vertices & (np.hypot(v[:, 0] - joint[0], v[:, 2] - joint[2]) < SHOULDER_RADIUS)
            candidates = v[near]
            points.append(candidates[np.argmax(candidates[:, 1])])
        return points


_GEOMETRY: BodyGeometry | None = None


def _edges(triangles: np.ndarray) -> np.ndarray:
    edges = np.concatenate([triangles[:, [0, 1]], triangles[:, [1, 2]], triangles[:, [2, 0]]])
    return np.unique(np.sort(edges, axis=1), axis=0)


def _volume(vertices: np.ndarray, triangles: np.ndarray) -> float:
    """Enclosed volume (m³) of a closed triangle mesh (divergence theorem)."""
    a, b, c = (vertices[triangles[:, k]] for k in range(3))
    return float(abs(np.einsum("ij,ij->i", np.cross(a, b), c).sum()) / 6.0)


def measure_body(body) -> dict[str, float]:
    """Tape measurements of ``body``'s rest pose: height, chest, waist, hips, inseam, arm (cm) and
    weight (kg); definitions in this module's docstring and docs/body.md."""
    return BodyGeometry.of(body).measure(body.rest_vertices.cpu().numpy(), body.rest_joints.cpu().numpy())


def landmarks(body) -> dict[str, float]:
    """Landmark heights (m, our y-up world, rest pose) of ``body``: ``height`` (top of head),
    ``chest`` (bust level), ``waist``, ``hips`` (fullest level), ``crotch``, ``shoulder``
    (shoulder points). A horizontal plane y = level cuts each girth."""
    return BodyGeometry.of(body).landmarks(body.rest_vertices.cpu().numpy(), body.rest_joints.cpu().numpy())
