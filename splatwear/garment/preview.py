"""Turntable preview pictures of garments (and the body).

:func:`preview_strip` splats the Gaussians with :func:`splatwear.splat.rasterize`
(orthographic views turning about the vertical axis through the scene's centre, 0° = the
avatar's front), each Gaussian's colour shaded with a headlight,
colour · (0.35 + 0.65 |n · view|), n its disc normal, so that shapes read in the picture.
"""

from __future__ import annotations

import numpy as np
import torch

from splatwear.splat import GaussianSet, look_at, rasterize, rgb_to_sh0, sh0_to_rgb

__all__ = ["preview_strip"]


def preview_strip(garments, body=None, angles=(0.0, 60.0, 120.0, 180.0, 240.0, 300.0), size: int = 320) -> np.ndarray:
    """Gaussian-splat turntable of ``garments`` (GaussianSets, inner → outer) over the
    optional ``body`` GaussianSet: uint8 (size, size · len(angles), 3) on white."""

    sets = ([body] if body is not None else []) + list(garments)
    g = GaussianSet.cat([s.to("cpu").with_sh_degree(0) for s in sets])
    normals = g.rotations()[:, :, 2]
    colours = sh0_to_rgb(g.sh[:, 0]).clamp(0.0, 1.0)
    lo, hi = g.means.min(dim=0).values, g.means.max(dim=0).values
    centre = 0.5 * (lo + hi)
    half = 0.55 * float(max(hi[1] - lo[1], torch.hypot(hi[0] - lo[0], hi[2] - lo[2])))
    views = []
    for angle in angles:
        a = np.radians(angle)
        direction = torch.tensor([np.sin(a), 0.0, np.cos(a)], dtype=torch.float32)  # centre → camera
        eye = centre + 3.0 * direction
        shade = 0.35 + 0.65 * (normals @ direction).abs()
        sh = rgb_to_sh0(colours * shade[:, None])[:, None, :]
        out = rasterize(
            g.means, g.quats, g.scales, g.opacities, sh, look_at(eye, centre), None, size, size,
            background=(1.0, 1.0, 1.0), camera="orthographic", ortho_extent=(half, half),
        )  # fmt: skip
        views.append(out["rgb"].clamp(0.0, 1.0).numpy())
    return (np.concatenate(views, axis=1) * 255 + 0.5).astype(np.uint8)
