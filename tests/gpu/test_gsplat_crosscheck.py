"""CUDA checks of the rasterizer: ours on CUDA vs ours on CPU, and vs gsplat when it imports."""

from __future__ import annotations

import pytest
import torch

from splatwear.config import RenderConfig
from splatwear.splat.camera import intrinsics_from_fov, look_at
from splatwear.splat.gsplat_backend import gsplat_available
from splatwear.splat.rasterize import Rasterizer

W, H = 96, 80


def scene(n: int = 400, seed: int = 0) -> dict:
    gen = torch.Generator().manual_seed(seed)
    return {
        "means": torch.randn(n, 3, generator=gen) * 0.4,
        "quats": torch.randn(n, 4, generator=gen),
        "scales": 0.005 + 0.04 * torch.rand(n, 3, generator=gen),
        "opacities": torch.rand(n, generator=gen),
        "sh": 0.3 * torch.randn(n, 16, 3, generator=gen),
    }


def camera() -> dict:
    return {"viewmat": look_at((0.3, 0.2, -2.2), (0.0, 0.0, 0.0)), "K": intrinsics_from_fov(W, H, 45.0), "width": W, "height": H}


@pytest.mark.parametrize("order", ["pixel", "tile"])
def test_cuda_matches_cpu(cuda_device, order):
    s = scene()
    cpu = Rasterizer("cpu").render(**s, **camera(), background=(0.1, 0.2, 0.3))
    gpu = Rasterizer(cuda_device, RenderConfig(composite=order)).render(
        **{k: v.to(cuda_device) for k, v in s.items()}, **camera(), background=(0.1, 0.2, 0.3)
    )
    for key in ("rgb", "alpha", "depth", "final_T"):
        assert (gpu[key].cpu() - cpu[key]).abs().max() <= 1e-3, key
    assert (gpu["dominant_id"].cpu() == cpu["dominant_id"]).float().mean() >= 0.99


@pytest.mark.skipif(not gsplat_available(), reason="gsplat does not import")
def test_gsplat_agrees_with_ours(cuda_device):
    """Same maths except the footprint cut-off (gsplat 3.33σ box, ours 3σ ellipse): the
    difference is confined to footprint rims, where alpha ≤ o·e^{-4.5} ≈ 0.011·o."""
    s = {k: v.to(cuda_device) for k, v in scene().items()}
    ours = Rasterizer(cuda_device).render(**s, **camera())
    ref = Rasterizer(cuda_device, RenderConfig(backend="gsplat")).render(**s, **camera())
    diff = (ours["rgb"] - ref["rgb"]).abs()
    assert diff.mean() <= 2e-3 and diff.max() <= 5e-2
    assert (ours["alpha"] - ref["alpha"]).abs().mean() <= 2e-3
