"""Dense pure-torch 3DGS rasterizer: the slow reference of :mod:`splatwear.splat.rasterize`.

Same inputs, outputs and semantics as :func:`splatwear.splat.rasterize.rasterize`, but every
pixel tests every Gaussian (memory O(H·W·N)) and the front-to-back loop runs in Python over
the depth-sorted Gaussians: small scenes only (tests). No tiles are involved, so agreement
with the tiled kernels also checks the binning.

Everything here is differentiable with torch autograd and keeps the inputs' dtype (float64
for ``gradcheck``): :func:`composite_pixels` is the reference of the compositing backward
kernels, and :func:`project_gaussians` is also the projection's backward pass of
:func:`splatwear.splat.rasterize.rasterize` (autograd through it, see ``docs/rasterizer.md``).
"""

from __future__ import annotations

from typing import Sequence

import torch

from splatwear.config import RenderConfig
from splatwear.splat.camera import resolve_camera
from splatwear.core import quat_to_matrix
from splatwear.splat.rasterize import _background, prepare_inputs
from splatwear.splat.sh import eval_sh

__all__ = ["project_gaussians", "composite_pixels", "rasterize"]


def project_gaussians(inputs: dict, cam, config: RenderConfig) -> dict:
    """Per-Gaussian projection (torch, the dtype of ``inputs["means"]``): pixel centre ``xy`` (N, 2), ``conic`` (N, 3) =
    (a, b, c) of Σ₂⁻¹ = [[a, b], [b, c]], camera ``depth`` (N,), ``colour`` (N, 3), and ``valid``
    (N,) = in front of the near plane, opacity ≥ alpha_min and a positive-definite Σ₂."""
    means = inputs["means"]
    dev, dtype = means.device, means.dtype
    rot = torch.tensor(cam.rotation, dtype=dtype, device=dev)
    trans = torch.tensor(cam.translation, dtype=dtype, device=dev)
    p = means @ rot.T + trans
    x, y, z = p.unbind(-1)
    if inputs["covars"] is not None:
        sigma = inputs["covars"]
    else:
        m = quat_to_matrix(inputs["quats"]) * inputs["scales"].unsqueeze(-2)
        sigma = m @ m.transpose(-1, -2)
    sigma_cam = rot @ sigma @ rot.T
    zeros = torch.zeros_like(z)
    safe_z = torch.where(z > 0, z, torch.ones_like(z))
    if cam.orthographic:
        u, v = cam.fx * x + cam.cx, cam.fy * y + cam.cy
        j0 = torch.stack([zeros + cam.fx, zeros, zeros], -1)
        j1 = torch.stack([zeros, zeros + cam.fy, zeros], -1)
    else:
        u, v = cam.fx * x / safe_z + cam.cx, cam.fy * y / safe_z + cam.cy
        w, h = cam.width, cam.height
        tan_x, tan_y = 0.5 * w / cam.fx, 0.5 * h / cam.fy
        tx = safe_z * torch.clamp(x / safe_z, -(cam.cx / cam.fx + 0.3 * tan_x), (w - cam.cx) / cam.fx + 0.3 * tan_x)
        ty = safe_z * torch.clamp(y / safe_z, -(cam.cy / cam.fy + 0.3 * tan_y), (h - cam.cy) / cam.fy + 0.3 * tan_y)
        j0 = torch.stack([cam.fx / safe_z, zeros, -cam.fx * tx / safe_z**2], -1)
        j1 = torch.stack([zeros, cam.fy / safe_z, -cam.fy * ty / safe_z**2], -1)
    a = torch.einsum("ni,nij,nj->n", j0, sigma_cam, j0) + config.eps2d
    b = torch.einsum("ni,nij,nj->n", j0, sigma_cam, j1)
    c = torch.einsum("ni,nij,nj->n", j1, sigma_cam, j1) + config.eps2d
    det = a * c - b * b
    valid = (z >= config.near_plane) & (inputs["opacities"] >= config.alpha_min) & (det > 0)
    safe_det = torch.where(det > 0, det, torch.ones_like(det))
    if inputs["view_dirs"] is not None:
        dirs = inputs["view_dirs"]
    elif cam.orthographic:
        dirs = torch.tensor(cam.forward, dtype=dtype, device=dev).expand_as(means)
    else:
        dirs = means - torch.tensor(cam.centre, dtype=dtype, device=dev)
    colour = eval_sh(inputs["sh"], dirs, inputs["sh_degree"])
    return {
        "xy": torch.stack([u, v], -1),
        "conic": torch.stack([c / safe_det, -b / safe_det, a / safe_det], -1),
        "depth": z,
        "colour": colour,
        "valid": valid,
    }


def rasterize(
    means: torch.Tensor,
    quats: torch.Tensor | None,
    scales: torch.Tensor | None,
    opacities: torch.Tensor,
    sh: torch.Tensor,
    viewmat: torch.Tensor,
    K: torch.Tensor | None,
    width: int,
    height: int,
    sh_degree: int | None = None,
    background: Sequence[float] | torch.Tensor = (0.0, 0.0, 0.0),
    camera: str = "perspective",
    ortho_extent: Sequence[float] | None = None,
    view_dirs: torch.Tensor | None = None,
    covars: torch.Tensor | None = None,
    config: RenderConfig | None = None,
) -> dict[str, torch.Tensor]:
    """Dense reference of :func:`~splatwear.splat.rasterize.rasterize` (same arguments, outputs),
    differentiable in the dtype of ``means``."""
    config = config or RenderConfig()
    inputs = prepare_inputs(means, quats, scales, opacities, sh, sh_degree, view_dirs, covars, keep_graph=True)
    cam = resolve_camera(viewmat, K, width, height, camera, ortho_extent)
    if not isinstance(background, torch.Tensor):
        background = torch.tensor(_background(background), dtype=means.dtype, device=means.device)
    if means.shape[0] == 0:
        proj = {"xy": means[:, :2], "conic": means, "depth": means[:, 0], "colour": means, "valid": means[:, 0] > 0}
    else:
        proj = project_gaussians(inputs, cam, config)
    return composite_pixels(proj, inputs["opacities"], background, int(width), int(height), config)


def composite_pixels(
    proj: dict, opacities: torch.Tensor, background: torch.Tensor, width: int, height: int, config: RenderConfig
) -> dict[str, torch.Tensor]:
    """Front-to-back compositing of projected Gaussians (``proj`` as :func:`project_gaussians`
    returns, opacities (N,), background (3,)) into the outputs of
    :func:`~splatwear.splat.rasterize.rasterize`; differentiable in xy, conic, colour, depth,
    opacities and background."""
    dev, dtype = opacities.device, proj["xy"].dtype
    h, w = int(height), int(width)
    t = torch.ones(h * w, device=dev, dtype=dtype)
    rgb = torch.zeros(h * w, 3, device=dev, dtype=dtype)
    dsum = torch.zeros(h * w, device=dev, dtype=dtype)
    best_w = torch.zeros(h * w, device=dev, dtype=dtype)
    best = torch.full((h * w,), -1, dtype=torch.int64, device=dev)
    last = torch.full((h * w,), -1, dtype=torch.int64, device=dev)
    done = torch.zeros(h * w, dtype=torch.bool, device=dev)
    rows, cols = torch.meshgrid(torch.arange(h, device=dev), torch.arange(w, device=dev), indexing="ij")
    centres = torch.stack([cols.reshape(-1) + 0.5, rows.reshape(-1) + 0.5], -1).to(dtype)
    order = torch.argsort(proj["depth"].detach(), stable=True)
    order = order[proj["valid"][order]]
    power_max = 0.5 * config.extent_sigma**2
    for g in order.tolist():
        d = proj["xy"][g] - centres
        q = proj["conic"][g]
        power = 0.5 * (q[0] * d[:, 0] ** 2 + q[2] * d[:, 1] ** 2) + q[1] * d[:, 0] * d[:, 1]
        alpha = torch.clamp(opacities[g] * torch.exp(-power), max=config.alpha_max)
        hit = (power <= power_max) & (alpha >= config.alpha_min) & ~done
        next_t = t * (1.0 - alpha)
        stop = hit & (next_t <= config.transmittance_min)
        done |= stop
        hit &= ~stop
        weight = torch.where(hit, alpha * t, torch.zeros_like(t))
        rgb = rgb + weight[:, None] * proj["colour"][g]
        dsum = dsum + weight * proj["depth"][g]
        better = hit & (weight > best_w)
        best_w = torch.where(better, weight, best_w)
        best[better] = g
        last[hit] = g
        t = torch.where(hit, next_t, t)
    alpha_out = 1.0 - t
    depth = torch.where(t < 1.0, dsum / torch.clamp(alpha_out, min=1e-12), torch.zeros_like(dsum))
    return {
        "rgb": (rgb + t[:, None] * background.to(dtype)).reshape(h, w, 3),
        "alpha": alpha_out.reshape(h, w),
        "depth": depth.reshape(h, w),
        "dominant_id": best.reshape(h, w),
        "final_T": t.reshape(h, w),
        "last_id": last.reshape(h, w),
    }
