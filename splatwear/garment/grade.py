"""Size grading: graded variants of a garment (docs/fit.md, "Grading").

The garment as it is is the base size (default M). A size k steps above it (``SIZES`` order;
negative below) is the base mesh mapped by

    x' = cx + g (x − cx),  z' = cz + g (z − cz),  y' = y_c + l (y − y_c)

with (cx, y_c, cz) the body's torso axis at its chest level (so the chest line stays where it
is and the garment's section there is the base's, scaled by g): girths grow by g = 1 + k · ``grade_girth_step_cm`` / G (G the garment's chest girth, so each
step adds that many cm round the chest, and in proportion elsewhere) and lengths hang down by
l = 1 + k · ``grade_length_step_cm`` / L (L the garment's height, top to hem). The Gaussians
follow the same affine map (means; covariances A Σ Aᵀ), and are bound again.
"""

from __future__ import annotations

import numpy as np
import torch

from splatwear.config import Config
from splatwear.errors import SplatwearError

__all__ = ["SIZES", "size_steps", "grade_garment"]

SIZES = ("XXS", "XS", "S", "M", "L", "XL", "XXL", "3XL")


def size_steps(sizes: list[str], base: str = "M") -> dict[str, int]:
    """Size name → steps from ``base`` (names of :data:`SIZES`, case-insensitive)."""
    names = [s.strip().upper() for s in sizes if s.strip()]
    unknown = [s for s in names + [base.upper()] if s not in SIZES]
    if unknown:
        raise SplatwearError(f"unknown size(s) {', '.join(unknown)} (known: {', '.join(SIZES)})")
    if not names or len(set(names)) != len(names):
        raise SplatwearError(f"--sizes needs distinct sizes, got {','.join(sizes)!r}")
    return {s: SIZES.index(s) - SIZES.index(base.upper()) for s in names}


def _affine_gaussians(gaussians, matrix: np.ndarray, centre: np.ndarray):
    """GaussianSet mapped by x → centre + matrix (x − centre): means, and covariances
    matrix Σ matrixᵀ re-factored into rotation and scales."""
    from splatwear.core import matrix_to_quat, quat_to_matrix
    from splatwear.splat import GaussianSet

    g = gaussians.to("cpu")
    means = (g.means.double().numpy() - centre) @ matrix.T + centre
    rotation = quat_to_matrix(g.quats.double().numpy())
    scales = np.exp(g.log_scales.double().numpy())
    sigma = rotation @ (scales[:, :, None] ** 2 * np.transpose(rotation, (0, 2, 1)))
    sigma = matrix @ sigma @ matrix.T
    values, vectors = np.linalg.eigh(sigma)
    vectors[np.linalg.det(vectors) < 0, :, 0] *= -1.0  # a proper rotation
    quats = matrix_to_quat(vectors)
    log_scales = 0.5 * np.log(np.maximum(values, 1e-20))
    as_t = lambda a: torch.from_numpy(np.asarray(a, np.float32))  # noqa: E731
    return GaussianSet(as_t(means), as_t(quats), as_t(log_scales), g.logit_opacities.clone(), g.sh.clone())


def grade_garment(garment, sizes: list[str], body, config: Config | None = None, base: str = "M") -> dict:
    """Size name → graded :class:`~splatwear.garment.Garment` of ``garment`` (made on ``body``,
    a Body; the module docstring gives the rule)."""
    from splatwear.garment.asset import Garment
    from splatwear.garment.binding import bind_gaussians
    from splatwear.body import landmarks
    from splatwear.garment.fitmap import section_girth
    from splatwear.garment.importer import _torso_axis
    from splatwear.garment.procedural import BodySurface

    config = config or Config()
    steps = size_steps(sizes, base)
    surface = BodySurface(body)
    v = garment.vertices.detach().cpu().numpy().astype(np.float64)
    f = garment.triangles.detach().cpu().numpy()
    chest_y = landmarks(body)["chest"]
    girth = section_girth(v, f, chest_y, surface)
    if girth is None:
        raise SplatwearError(f"{garment.name}: the garment does not go round the chest: it cannot be graded by chest girth")
    length = float(v[:, 1].max() - v[:, 1].min())
    axis = _torso_axis(surface, chest_y)
    centre = np.array([axis[0], chest_y, axis[1]])
    out = {}
    for size, k in steps.items():
        g = 1.0 + k * config.drape.grade_girth_step_cm / (girth * 100.0)
        l = 1.0 + k * config.drape.grade_length_step_cm / (length * 100.0)
        if g <= 0.5 or l <= 0.5:
            raise SplatwearError(f"size {size} is {k} steps from {base}: too far to grade {garment.name} ({girth * 100:.0f} cm chest)")
        matrix = np.diag([g, l, g])
        nv = (v - centre) @ matrix.T + centre
        gaussians = _affine_gaussians(garment.gaussians, matrix, centre)
        tv = torch.from_numpy(nv.astype(np.float32))
        binding = bind_gaussians(tv, garment.triangles.cpu(), gaussians)
        meta = {**garment.meta, "size": size, "grade": {"base": base.upper(), "step": k, "girth_factor": g, "length_factor": l,
                                                        "chest_girth_cm": girth * 100.0 * g}}  # fmt: skip
        out[size] = Garment(f"{garment.name}-{size}", garment.kind, garment.layer_hint, tv, garment.triangles.cpu(), gaussians, binding,
                            dict(garment.material), garment.source, meta)  # fmt: skip
    return out
