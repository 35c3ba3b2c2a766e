"""From a capture's frame (wherever SfM put it) into the avatar's world (metres, Y up, the
avatar on y = 0 facing +Z): a similarity x_world = s R x + t.

1. **Up** from the cameras: a handheld orbit of an upright object keeps the cameras roughly on
   horizontal circles, so the direction of least spread of the camera centres is vertical; its
   sign is the one the cameras' own up vectors (−y of OpenCV cameras) agree with.
2. **Scale, rotation about up, translation**: the capture's points (SfM points of garment and
   mannequin, else the opaque fit-#1 Gaussians) are aligned to the avatar's mannequin surface
   (its rest head, torso, neck and upper arms: :data:`ALIGN_PARTS`) by trimmed ICP. Points inside the garment masks in
   at least half the views that see them are the garment's (which lies a looseness outside
   the mannequin) and are left out when at least 50 others remain; when fewer remain (a long
   sleeve hides the mannequin) every point is used and the garment's are aligned the kind's
   looseness off the mannequin surface instead (trimmed to ``world_garment_trim``: where the
   garment hangs free it lies farther out). Around the scale that matches the points'
   height span to the mannequin's (``world_scale_steps`` scales from 1/``world_scale_range``
   to ``world_scale_range`` times it, then ``world_scale_refinements`` rounds of as many finer
   ones around the best) and from
   ``world_yaw_starts`` yaws, with the centres matched, each step solves the least-squares
   rotation and translation over the ``world_trim`` fraction of points nearest the surface, at
   that fixed scale: a rotation tilting up by at most ``world_max_tilt_deg`` (a handheld ring of
   cameras may lean, so up from the cameras is off by as much), else the rotation about up alone. The start with the smallest trimmed RMS residual
   *relative to its scale* wins: in metres of the avatar's world a cloud shrunk into the body
   always sits closer to some surface (an ICP that fits the scale too collapses that way:
   a video capture once came out at half size, inside the body), relative to its own size it
   does not. The report keeps the best residual of a yaw at least 30° away, to show how clear
   the choice was.

Or from the user: ``--height`` (the mannequin's height span in metres: the scale, with the
automatic yaw and translation) or a full 4×4 ``--transform``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch

from splatwear.config import MANNEQUIN_HEIGHT_M, CaptureBuildConfig
from splatwear.core import Camera
from splatwear.errors import SplatwearError
from splatwear.garment.geometry import SurfaceProjector

__all__ = ["Similarity", "up_from_cameras", "rotation_onto_y", "align_to_avatar", "mannequin_surface", "MANNEQUIN_PARTS", "ALIGN_PARTS",
           "rotation_from_vector"]

MANNEQUIN_PARTS = ("torso", "neck", "upperarm_l", "upperarm_r")
# what a capture's points are aligned to: a shop's mannequin may have a head (a phenotype clip's
# mannequin points were mostly on it: aligned to a headless surface, the cameras came out at
# 0.68 × their distance and the yaw 176° off); the distance is one-sided, so a headless form
# just has no points there
ALIGN_PARTS = ("head",) + MANNEQUIN_PARTS


@dataclass
class Similarity:
    """x' = scale · rotation @ x + translation (rotation (3, 3) orthonormal, translation (3,) m)."""

    scale: float
    rotation: np.ndarray
    translation: np.ndarray

    @classmethod
    def identity(cls) -> "Similarity":
        return cls(1.0, np.eye(3), np.zeros(3))

    @classmethod
    def from_matrix(cls, matrix) -> "Similarity":
        """From a 4×4 matrix [s R | t; 0 0 0 1]; refuses shears and reflections."""
        m = np.asarray(matrix, dtype=np.float64)
        if m.shape != (4, 4) or not np.allclose(m[3], [0, 0, 0, 1]) or not np.isfinite(m).all():
            raise SplatwearError("--transform must be a 4×4 similarity matrix [sR | t; 0 0 0 1]")
        a = m[:3, :3]
        scale = float(np.cbrt(np.linalg.det(a)))
        if scale <= 0:
            raise SplatwearError("--transform has a reflection or zero scale (det ≤ 0)")
        rot = a / scale
        if not np.allclose(rot @ rot.T, np.eye(3), atol=1e-4):
            raise SplatwearError("--transform is not a similarity (its 3×3 part is not a scaled rotation)")
        return cls(scale, rot, m[:3, 3].copy())

    def matrix(self) -> np.ndarray:
        m = np.eye(4)
        m[:3, :3] = self.scale * self.rotation
        m[:3, 3] = self.translation
        return m

    def then(self, other: "Similarity") -> "Similarity":
        """``other`` applied after ``self``."""
        return Similarity(other.scale * self.scale, other.rotation @ self.rotation,
                          other.scale * other.rotation @ self.translation + other.translation)  # fmt: skip

    def inverse(self) -> "Similarity":
        rt = self.rotation.T
        return Similarity(1.0 / self.scale, rt, -rt @ self.translation / self.scale)

    def points(self, x):
        """Apply to points (N, 3) (numpy or torch; the type and dtype are kept)."""
        if isinstance(x, torch.Tensor):
            a = torch.from_numpy(self.scale * self.rotation).to(x)
            return x @ a.T + torch.from_numpy(self.translation).to(x)
        return np.asarray(x) @ (self.scale * self.rotation).T + self.translation

    def camera(self, camera: Camera) -> Camera:
        """The same camera in the new frame: world→camera becomes diag(s, s, s, 1)·V·T⁻¹, whose
        camera coordinates are s times the old ones (pixels unchanged), so R stays orthonormal."""
        view = camera.viewmat.double().cpu().numpy()
        new = np.diag([self.scale, self.scale, self.scale, 1.0]) @ view @ np.linalg.inv(self.matrix())
        return Camera(torch.from_numpy(new), camera.K, camera.width, camera.height, camera.model,
                      camera.distortion).to(camera.device)  # fmt: skip

    def to_dict(self) -> dict:
        return {"scale": self.scale, "rotation": self.rotation.tolist(), "translation": self.translation.tolist()}

    @classmethod
    def from_dict(cls, d: dict) -> "Similarity":
        return cls(float(d["scale"]), np.asarray(d["rotation"], dtype=np.float64), np.asarray(d["translation"], dtype=np.float64))


def up_from_cameras(cameras: list[Camera]) -> np.ndarray:
    """Unit up vector (3,) of the capture frame: the least-spread direction of the camera centres
    when they spread clearly less along it than across, else the mean camera up; signed by the
    cameras' up vectors (−y of OpenCV cameras)."""
    if len(cameras) < 3:
        raise SplatwearError("at least 3 cameras are needed to find the up direction")
    centres = np.stack([c.centre.double().cpu().numpy() for c in cameras])
    ups = np.stack([-c.viewmat[1, :3].double().cpu().numpy() for c in cameras])
    mean_up = ups.mean(0)
    values, vectors = np.linalg.eigh(np.cov((centres - centres.mean(0)).T))
    up = vectors[:, 0] if values[0] < 0.5 * values[1] else mean_up / max(np.linalg.norm(mean_up), 1e-12)
    return up if up @ mean_up >= 0 else -up


def rotation_from_vector(w: np.ndarray) -> np.ndarray:
    """Rotation (3, 3) of the rotation vector w (3,): about w / |w| by |w| rad (Rodrigues)."""
    angle = float(np.linalg.norm(w))
    if angle < 1e-12:
        return np.eye(3)
    k = np.asarray(w, dtype=np.float64) / angle
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(angle) * kx + (1 - math.cos(angle)) * kx @ kx


def rotation_onto_y(up: np.ndarray) -> np.ndarray:
    """Rotation (3, 3) taking the unit vector ``up`` onto +Y (the shortest arc)."""
    u = np.asarray(up, dtype=np.float64) / np.linalg.norm(up)
    y = np.array([0.0, 1.0, 0.0])
    axis = np.cross(u, y)
    s, c = np.linalg.norm(axis), float(u @ y)
    if s < 1e-12:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    return rotation_from_vector(axis / s * math.atan2(s, c))


def _yaw(theta: float) -> np.ndarray:
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _yaw_similarity(p: np.ndarray, q: np.ndarray, fixed_scale: float | None) -> tuple[float, float, np.ndarray]:
    """Least-squares (scale, yaw, translation) with s R_y(yaw) p + t ≈ q (closed form)."""
    pc, qc = p - p.mean(0), q - q.mean(0)
    a = float((qc[:, 0] * pc[:, 0] + qc[:, 2] * pc[:, 2]).sum())
    b = float((qc[:, 0] * pc[:, 2] - qc[:, 2] * pc[:, 0]).sum())
    theta = math.atan2(b, a)
    rp = pc @ _yaw(theta).T
    scale = fixed_scale if fixed_scale is not None else float((qc * rp).sum() / max((pc * pc).sum(), 1e-30))
    t = q.mean(0) - scale * p.mean(0) @ _yaw(theta).T
    return scale, theta, t


def _tilted_rotation(p: np.ndarray, q: np.ndarray, scale: float, max_tilt: float) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares rotation (3, 3) and translation (3,) with scale · R p + t ≈ q at a fixed
    scale (Kabsch), when R tilts up by at most ``max_tilt`` rad; otherwise the rotation about up
    alone (:func:`_yaw_similarity`)."""
    pc, qc = p - p.mean(0), q - q.mean(0)
    u, _, vt = np.linalg.svd(qc.T @ pc)
    rotation = u @ np.diag([1.0, 1.0, np.sign(np.linalg.det(u @ vt))]) @ vt
    if rotation[1, 1] < math.cos(max_tilt):
        rotation = _yaw(_yaw_similarity(p, q, scale)[1])
    return rotation, q.mean(0) - scale * rotation @ p.mean(0)


def _yaw_of(rotation: np.ndarray) -> float:
    """The rotation's turn about up (rad, 0 to 2π): where it takes +Z, seen from above."""
    return math.atan2(rotation[0, 2], rotation[2, 2]) % (2 * math.pi)


def _targets(projector: SurfaceProjector, x: np.ndarray, gap: np.ndarray) -> np.ndarray:
    """Where the points x (N, 3) belong: their nearest mannequin point, moved ``gap`` (N,) m
    out along its outward normal (the garment's clearance; 0 for mannequin points)."""
    q, tri, _ = projector.project(x)
    return q + gap[:, None] * projector.normals[tri]


def mannequin_surface(surface, parts: tuple[str, ...] = MANNEQUIN_PARTS) -> tuple[np.ndarray, np.ndarray]:
    """The avatar's rest mannequin (``parts``: torso, neck, upper arms) from a
    :class:`~splatwear.garment.procedural.BodySurface`: vertices (V, 3), triangles (F, 3)."""
    from splatwear.body.parts import part_index

    keep = np.isin(surface.outer_triangle_part, [part_index(p) for p in parts])
    return surface.vertices, surface.outer_triangles[keep]


def check_height(height: float | None) -> None:
    """Refuse a ``--height`` outside :data:`MANNEQUIN_HEIGHT_M` (None: no height given)."""
    low, high = MANNEQUIN_HEIGHT_M
    if height is not None and not low <= height <= high:
        raise SplatwearError(f"--height must be the mannequin's height in metres ({low:g}–{high:g}), got {height}")


def align_to_avatar(points: np.ndarray, cameras: list[Camera], surface, config: CaptureBuildConfig,
                    height: float | None = None, on_garment: np.ndarray | None = None,
                    garment_gap: float = 0.0) -> tuple[Similarity, dict]:  # fmt: skip
    """The similarity from the capture frame into the avatar's world (see the module
    docstring) and a report: up vector, starting scale, the chosen yaw, the trimmed RMS
    residual (m) of the best and second-best distinct yaw, and the scale.

    ``points`` (N, 3) in the capture frame; ``height`` (m): the mannequin's height span, which
    fixes the scale instead of fitting it; ``on_garment`` (N,) bool marks points on the garment
    (inside the masks), which the ICP leaves out when at least 50 others remain; otherwise
    garment points (all points when ``on_garment`` is None) are aligned ``garment_gap`` m off
    the mannequin (the kind's looseness)."""
    points = np.asarray(points, dtype=np.float64)
    gap = np.full(len(points), float(garment_gap)) if on_garment is None else np.where(on_garment, float(garment_gap), 0.0)
    if on_garment is not None and int((~on_garment).sum()) >= max(50, config.world_min_mannequin_fraction * len(points)):
        points, gap = points[~on_garment], gap[~on_garment]
    if len(points) < 50:
        raise SplatwearError(f"only {len(points)} points to align the capture with the avatar (need ≥ 50)")
    up = up_from_cameras(cameras)
    level = rotation_onto_y(up)
    p = points @ level.T
    mv, mf = mannequin_surface(surface, ALIGN_PARTS)
    used = np.unique(mannequin_surface(surface)[1])  # the start scale and centre: the headless mannequin's
    lo, hi = np.percentile(p[:, 1], [1, 99])
    m_lo, m_hi = np.percentile(mv[used, 1], [1, 99])
    span = (m_hi - m_lo) if height is None else float(height)
    check_height(height)
    scale0 = span / max(hi - lo, 1e-9)
    projector = SurfaceProjector(mv, mf, k=10)
    target_centre = np.array([np.median(mv[used, 0]), 0.5 * (m_lo + m_hi), np.median(mv[used, 2])])
    source_centre = np.array([np.median(p[:, 0]), 0.5 * (lo + hi), np.median(p[:, 2])])
    mannequin_only = not bool(gap.any())
    keep = max(10, int((config.world_trim if mannequin_only else config.world_garment_trim) * len(p)))

    max_tilt = math.radians(config.world_max_tilt_deg)

    def icp(theta: float, scale: float) -> tuple[float, float, float, np.ndarray, np.ndarray]:
        """Trimmed ICP at a fixed scale from yaw ``theta``: (residual relative to the scale, yaw,
        scale, t, rotation: about up, tilted by up to ``world_max_tilt_deg``)."""
        rotation = _yaw(theta)
        t = target_centre - scale * rotation @ source_centre
        for _ in range(config.world_iterations):
            x = scale * p @ rotation.T + t
            q = _targets(projector, x, gap)
            near = np.argsort(np.linalg.norm(x - q, axis=1))[:keep]
            rotation, t = _tilted_rotation(p[near], q[near], scale, max_tilt)
        x = scale * p @ rotation.T + t
        d = np.linalg.norm(x - _targets(projector, x, gap), axis=1)
        return float(np.sqrt(np.mean(np.sort(d)[:keep] ** 2))) / scale, _yaw_of(rotation), scale, t, rotation

    coarse = [scale0] if height is not None else scale0 * np.geomspace(1 / config.world_scale_range, config.world_scale_range,
                                                                      config.world_scale_steps)  # fmt: skip
    results = sorted((icp(2 * math.pi * k / config.world_yaw_starts, s) for k in range(config.world_yaw_starts) for s in coarse),
                     key=lambda r: r[0])  # fmt: skip
    step = config.world_scale_range ** (2 / max(1, config.world_scale_steps - 1))
    for _ in range(config.world_scale_refinements if height is None else 0):  # finer scale steps around the best, from its yaw
        fine = results[0][2] * np.geomspace(1 / step, step, config.world_scale_steps)
        results = sorted(results + [icp(results[0][1], s) for s in fine], key=lambda r: r[0])
        step = step ** (2 / max(1, config.world_scale_steps - 1))
    best = results[0]
    other = [r for r in results[1:] if abs((r[1] - best[1] + math.pi) % (2 * math.pi) - math.pi) > math.radians(30)]
    level_sim = Similarity(1.0, level, np.zeros(3))
    sim = level_sim.then(Similarity(best[2], best[4], best[3]))
    tilt = math.degrees(math.acos(min(1.0, best[4][1, 1])))
    report = {"up_in_capture": up.tolist(), "start_scale": scale0, "scale": best[2], "yaw_deg": math.degrees(best[1]), "tilt_deg": tilt,
              "trimmed_rms_m": best[0] * best[2], "second_yaw_rms_m": other[0][0] * best[2] if other else None,
              "points": int(len(points)), "height_given": height}  # fmt: skip
    return sim, report
