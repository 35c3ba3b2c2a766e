"""The mannequin's own body from a capture: anny's phenotype fitted to the mannequin's points.

After :func:`~splatwear.capture.world.align_to_avatar` the capture's mannequin points (those
outside the garment masks) lie in the avatar's world, roughly on the avatar's mannequin. A shop's
mannequin is another body: :func:`estimate_mannequin` fits anny's phenotype z (gender, age,
muscle, weight, height, proportions; age inside ``BodyFitConfig.age_range``) and refines the
alignment's rotation (yaw and, with ``world_body_tilt``, tilt), translation and scale (see
below) by minimising the trimmed point-to-surface distance to that phenotype's rest mannequin
(head, torso, neck, upper arms: ``ALIGN_PARTS``; the distance is one-sided, points → surface, so a headless or armless form
simply has no points on the parts it lacks), with a weak pull of each value towards 0.5.

The maths (Gauss-Newton ICP): each round projects the points x_i onto the current surface
(closest point q_i on triangle T_i with barycentrics b_i, unit normal n_i) and keeps the
``world_body_trim`` fraction nearest. The residual r_i = n_i · (x_i − q_i(z)) with q_i(z) =
Σ_k b_ik V_{T_ik}(z) is linear in a small rotation ω about the points' centre c and translation δ,
x_i ← x_i + ω × (x_i − c) + δ, and its derivative in z is a forward difference of anny's rest
vertices (one batched forward pass). The step solves the damped normal equations of
[r_i / (σ √n); √w (z − 0.5)] (σ = 1 cm, w = ``world_body_prior``), clipped to the phenotype box.

What the data fixes: the points give the body's shape *relative to its size*. Scale and anny's
height are nearly degenerate (a taller body farther away looks the same), so the similarity's
scale is the alignment's own (matched to the avatar's mannequin, or ``--height``) and anny's
height is fitted at that scale: without ``--height`` the estimated height is about the
avatar's, whatever the mannequin's true height (docs/capture.md, "The mannequin's body").
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from splatwear.capture.world import ALIGN_PARTS, Similarity, mannequin_surface, rotation_from_vector
from splatwear.config import BodyConfig, BodyFitConfig, CaptureBuildConfig

__all__ = ["MannequinEstimate", "estimate_mannequin", "PHENOTYPE"]

PHENOTYPE = ("gender", "age", "muscle", "weight", "height", "proportions")
_SIGMA_M = 0.01  # residual unit of the normal equations (m)


@dataclasses.dataclass
class MannequinEstimate:
    """The fitted mannequin: ``body`` (the BodyConfig with the fitted phenotype), ``refine``
    (the world-frame similarity applied after the alignment's), the trimmed RMS point-to-surface
    distance (m) on the starting body as aligned ``rms_before``, on it with the similarity refined
    ``rms_start`` and on the fitted body ``rms_after``, the fitted body's height (m) and
    ``accepted`` (the fitted body beat the refined start by ``world_body_margin``; ``refine`` is
    the fitted body's similarity when accepted, else the start's)."""

    body: BodyConfig
    refine: Similarity
    rms_before: float
    rms_start: float
    rms_after: float
    height_m: float
    accepted: bool
    rounds: int

    def report(self) -> dict:
        """JSON values for the world stage's report."""
        return {"phenotype": {n: round(float(getattr(self.body, n)), 4) for n in PHENOTYPE}, "trimmed_rms_before_m": self.rms_before,
                "trimmed_rms_start_refined_m": self.rms_start, "trimmed_rms_after_m": self.rms_after, "height_m": round(self.height_m, 4), "accepted": self.accepted,
                "rounds": self.rounds, "refine": self.refine.to_dict()}  # fmt: skip


class _RestMannequin:
    """anny's rest mannequin surface (our world, feet on y = 0) for a batch of phenotypes."""

    def __init__(self):
        import torch

        from splatwear.body import Body
        from splatwear.body.fit import _shaper
        from splatwear.garment.procedural import BodySurface

        self.shaper = _shaper()
        self.torch = torch
        surface = BodySurface(Body())  # anny's bodies share one topology
        self.triangles = mannequin_surface(surface, ALIGN_PARTS)[1]

    def vertices(self, z: np.ndarray) -> np.ndarray:
        """z (B, 6) phenotypes in PHENOTYPE order → rest vertices (B, V, 3), m."""
        torch, model = self.torch, self.shaper.model
        z = np.atleast_2d(z)
        phenotype = {n: torch.tensor(z[:, i], dtype=model.dtype) for i, n in enumerate(PHENOTYPE)}
        with torch.no_grad():
            out = model(pose_parameters=torch.eye(4, dtype=model.dtype).expand(len(z), len(model.bone_labels), 4, 4),
                        phenotype_kwargs=phenotype)  # fmt: skip
        v = out["vertices"].double().numpy() @ self.shaper.C.T
        v[:, :, 1] -= v[:, :, 1].min(axis=1, keepdims=True)
        return v


_REST: _RestMannequin | None = None


def _rest() -> _RestMannequin:
    global _REST
    if _REST is None:
        _REST = _RestMannequin()
    return _REST


def _trimmed(d: np.ndarray, trim: float) -> np.ndarray:
    """Indices of the ``trim`` fraction of |d| smallest."""
    return np.argsort(np.abs(d))[: max(10, int(trim * len(d)))]


def _fit(points: np.ndarray, z: np.ndarray, low: np.ndarray, high: np.ndarray, free_shape: bool, free_scale: bool,
         config: CaptureBuildConfig, step: float) -> tuple[float, float, np.ndarray, Similarity, int]:  # fmt: skip
    """Gauss-Newton ICP (module docstring) from phenotype ``z`` (6,): (trimmed RMS at the start,
    the best trimmed RMS, its phenotype, its refining similarity, rounds run). ``free_shape``
    False keeps the phenotype and refines the similarity only."""
    from splatwear.garment.geometry import SurfaceProjector, triangle_normals

    rest = _rest()
    prior = math.sqrt(config.world_body_prior)
    centre = points.mean(0)
    rotation, shift, log_scale = np.eye(3), np.zeros(3), 0.0
    axes = np.eye(3)  # small rotations about x, y (up: the yaw) and z
    free = np.array([free_shape] * 6 + [config.world_body_tilt, True, config.world_body_tilt] + [True] * 3 + [free_scale])

    def placed() -> np.ndarray:
        return math.exp(log_scale) * (points - centre) @ rotation.T + centre + shift

    def distances(v: np.ndarray, x: np.ndarray):
        projector = SurfaceProjector(v, rest.triangles, k=10)
        q, tri, bary = projector.project(x)
        n = triangle_normals(v, rest.triangles)[tri]
        return np.einsum("ij,ij->i", n, x - q), tri, bary, n

    def rms(v: np.ndarray, x: np.ndarray) -> float:
        d = distances(v, x)[0]
        return float(np.sqrt(np.mean(d[_trimmed(d, config.world_body_trim)] ** 2)))

    rms_start = rms(rest.vertices(z[None])[0], points)
    best = (rms_start, z.copy(), rotation, shift.copy(), log_scale)
    rounds = 0
    for rounds in range(1, config.world_body_rounds + 1):
        steps = np.where(z + step <= high, step, -step)
        batch = rest.vertices(np.vstack([z, z + np.diag(steps)]) if free_shape else z[None])
        x = placed()
        d, tri, bary, n = distances(batch[0], x)
        keep = _trimmed(d, config.world_body_trim)
        d, tri, bary, n, x = d[keep], tri[keep], bary[keep], n[keep], x[keep]
        j_shape = np.zeros((len(d), 6))
        if free_shape:
            q = np.einsum("kc,bkcd->bkd", bary, batch[:, rest.triangles[tri]])  # (1 + 6, K, 3)
            j_shape = -np.einsum("kd,bkd->kb", n, (q[1:] - q[:1])) / steps  # ∂r/∂z (K, 6)
        j_rotation = np.stack([np.einsum("kd,kd->k", n, np.cross(a, x - centre - shift)) for a in axes], axis=1)
        j_scale = np.einsum("kd,kd->k", n, x - centre - shift)[:, None]
        j = np.hstack([j_shape, j_rotation, n, j_scale])[:, free]  # (K, free of 6 + 3 + 3 + 1)
        w = 1.0 / (_SIGMA_M * math.sqrt(len(d)))
        a = (w * j).T @ (w * j)
        g = (w * j).T @ (w * d)
        if free_shape:
            a[:6, :6] += prior**2 * np.eye(6)
            g[:6] += prior**2 * (z - 0.5)
        a += config.world_body_damping * np.diag(np.diag(a)) + 1e-9 * np.eye(len(a))
        delta = np.zeros(13)
        delta[free] = -np.linalg.solve(a, g)
        z = np.clip(z + delta[:6], low, high)
        rotation = rotation_from_vector(delta[6:9]) @ rotation
        shift, log_scale = shift + delta[9:12], log_scale + float(delta[12])
        now = rms(rest.vertices(z[None])[0], placed())
        if now < best[0]:
            best = (now, z.copy(), rotation, shift.copy(), log_scale)
        if np.abs(delta[:6]).max() < 1e-3 and np.abs(delta[6:]).max() < 1e-4:
            break
    rms_best, z, rotation, shift, log_scale = best
    scale = math.exp(log_scale)
    return rms_start, rms_best, z, Similarity(scale, rotation, centre + shift - scale * rotation @ centre), rounds


def estimate_mannequin(points: np.ndarray, start: BodyConfig | None = None, config: CaptureBuildConfig | None = None,
                       fit: BodyFitConfig | None = None, free_scale: bool = True) -> MannequinEstimate:  # fmt: skip
    """Fit anny's phenotype and a yaw + translation (+ scale) to mannequin ``points`` (N, 3) in
    the avatar's world (see the module docstring). ``start``: the body the points were aligned
    to (its phenotype is the start); its other fields are kept in the result. ``free_scale``:
    refine the scale too (about the points' centre; False when ``--height`` fixed it), its
    degeneracy with anny's height left to the prior on the height.

    The similarity alone is first refined on ``start`` (``rms_start``); the fitted phenotype is
    accepted when its residual is ``world_body_margin`` below that one, else ``start`` is kept
    with the similarity-only refinement."""
    config = config or CaptureBuildConfig()
    fit = fit or BodyFitConfig()
    start = start or BodyConfig()
    points = np.asarray(points, dtype=np.float64)
    low = np.array([fit.age_range[0] if n == "age" else 0.0 for n in PHENOTYPE])
    high = np.array([fit.age_range[1] if n == "age" else 1.0 for n in PHENOTYPE])
    z0 = np.clip([float(getattr(start, n)) for n in PHENOTYPE], low, high)
    rms_before, rms_start, _, refine_start, _ = _fit(points, z0, low, high, False, free_scale, config, fit.step)
    _, rms_after, z, refine, rounds = _fit(points, z0, low, high, True, free_scale, config, fit.step)
    accepted = rms_after < (1.0 - config.world_body_margin) * rms_start
    body = dataclasses.replace(start, measurements="", **{n: float(v) for n, v in zip(PHENOTYPE, z)})
    height = float(_rest().vertices(z[None])[0][:, 1].max())
    return MannequinEstimate(body, refine if accepted else refine_start, rms_before, rms_start, rms_after, height, accepted, rounds)
