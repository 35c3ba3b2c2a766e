"""Turntable preview pictures of garments (and the body).

:func:`preview_strip` splats the Gaussians with :func:`splatwear.splat.rasterize`
(orthographic views turning about the vertical axis through the scene's centre, 0° = the
avatar's front), each Gaussian's colour shaded with a headlight,
colour · (0.35 + 0.65 |n · view|), n its disc normal, so that shapes read in the picture.

:func:`turntable_strip` is a cheaper point preview for any coloured point set (surface samples,
debug views): every point a small opaque disc, nearest in front (a z-buffer over the disc's
pixels), with the same shading.
"""

from __future__ import annotations

import numpy as np

__all__ = ["preview_strip", "turntable_strip", "splat_view"]


def splat_view(
    points: np.ndarray,
    colors: np.ndarray,
    normals: np.ndarray | None,
    angle_deg: float,
    size: int,
    center: np.ndarray,
    half_extent: float,
    radius_px: float = 1.5,
    background=(1.0, 1.0, 1.0),
) -> np.ndarray:
    """One orthographic view (size, size, 3) float in [0, 1], looking at ``center`` from the
    direction at ``angle_deg`` about +Y (0° = from +Z, the avatar's front)."""
    a = np.radians(angle_deg)
    right = np.array([np.cos(a), 0.0, -np.sin(a)])
    forward = np.array([-np.sin(a), 0.0, -np.cos(a)])  # from the camera into the scene
    up = np.array([0.0, 1.0, 0.0])
    rel = points - center
    scale = size / (2.0 * half_extent)
    u = rel @ right * scale + size / 2
    v = -(rel @ up) * scale + size / 2
    depth = rel @ forward
    shade = np.ones(len(points)) if normals is None else 0.35 + 0.65 * np.abs(normals @ forward)
    rgb = np.clip(colors * shade[:, None], 0.0, 1.0)
    r = int(np.ceil(radius_px))
    offsets = [(dx, dy) for dx in range(-r, r + 1) for dy in range(-r, r + 1) if dx * dx + dy * dy <= radius_px * radius_px + 0.25]
    pix, dep, idx = [], [], []
    ui, vi = np.floor(u).astype(np.int64), np.floor(v).astype(np.int64)
    for dx, dy in offsets:
        x, y = ui + dx, vi + dy
        ok = (x >= 0) & (x < size) & (y >= 0) & (y < size)
        pix.append(y[ok] * size + x[ok])
        dep.append(depth[ok])
        idx.append(np.flatnonzero(ok))
    pix, dep, idx = np.concatenate(pix), np.concatenate(dep), np.concatenate(idx)
    order = np.lexsort((dep, pix))  # by pixel, nearest first
    pix, idx = pix[order], idx[order]
    first = np.ones(len(pix), dtype=bool)
    first[1:] = pix[1:] != pix[:-1]
    image = np.empty((size * size, 3))
    image[:] = background
    image[pix[first]] = rgb[idx[first]]
    return image.reshape(size, size, 3)


def turntable_strip(
    points: np.ndarray,
    colors: np.ndarray,
    normals: np.ndarray | None = None,
    angles=(0.0, 60.0, 120.0, 180.0, 240.0, 300.0),
    size: int = 320,
    radius_px: float = 1.5,
) -> np.ndarray:
    """Views at ``angles`` side by side: uint8 image (size, size · len(angles), 3)."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    center = 0.5 * (lo + hi)
    half = 0.55 * float(max(hi[1] - lo[1], np.hypot(hi[0] - lo[0], hi[2] - lo[2])))
    views = [splat_view(points, colors, normals, a, size, center, half, radius_px) for a in angles]
    return (np.concatenate(views, axis=1) * 255 + 0.5).astype(np.uint8)


def preview_strip(garments, body=None, angles=(0.0, 60.0, 120.0, 180.0, 240.0, 300.0), size: int = 320) -> np.ndarray:
    """Gaussian-splat turntable of ``garments`` (GaussianSets, inner → outer) over the
    optional ``body`` GaussianSet: uint8 (size, size · len(angles), 3) on white."""
    import torch

    from splatwear.splat import GaussianSet, rgb_to_sh0, sh0_to_rgb
    from splatwear.splat.camera import look_at
    from splatwear.splat.rasterize import rasterize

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
