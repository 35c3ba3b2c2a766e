"""Optional gsplat backend (CUDA only, when ``gsplat`` imports): ``RenderConfig.backend = "gsplat"``.

Used as a speed reference and for the CUDA cross-check in ``tests/gpu/``. gsplat's "classic"
mode has the same EWA projection, 0.3-pixel low-pass, alpha clamp/skip and transmittance stop as
ours; it differs in the footprint cut-off (it lists a Gaussian in the tiles of a 3.33σ box,
ours cuts at the 3σ ellipse), so images agree to ~1e-2 at footprint rims, not bit for bit.

gsplat does not report the dominant or last Gaussian per pixel: the returned dict has ``rgb``,
``alpha``, ``depth`` (gsplat's expected depth, the same definition as ours) and ``final_T``
only. SH: with ``view_dirs`` the colours are evaluated here (torch) and passed as degree-0
colours; otherwise gsplat evaluates the SH from the camera centre, as ours.
"""

from __future__ import annotations

import torch

from splatwear.config import RenderConfig
from splatwear.errors import SplatwearError
from splatwear.splat.camera import CameraModel
from splatwear.splat.sh import eval_sh

__all__ = ["gsplat_available", "render_gsplat"]


def gsplat_available() -> bool:
    """True when gsplat imports and CUDA is present (gsplat has no CPU path)."""
    if not torch.cuda.is_available():
        return False
    try:
        import gsplat  # noqa: F401
    except Exception:  # noqa: BLE001 - any import failure (no nvcc, ABI) means unavailable
        return False
    return True


def render_gsplat(inputs: dict, cam: CameraModel, background: tuple[float, float, float], config: RenderConfig) -> dict:
    """One frame through ``gsplat.rasterization``; ``inputs`` from
    :func:`splatwear.splat.rasterize.prepare_inputs`, ``cam`` from
    :func:`splatwear.splat.camera.resolve_camera`."""
    means = inputs["means"]
    if means.device.type != "cuda":
        raise SplatwearError("render.backend 'gsplat' needs CUDA tensors (gsplat has no CPU path)")
    if not gsplat_available():
        raise SplatwearError("render.backend 'gsplat' requested but gsplat does not import (pip install gsplat; needs nvcc)")
    from gsplat import rasterization

    dev = means.device
    view = torch.eye(4, dtype=torch.float32, device=dev)
    view[:3, :3] = torch.tensor(cam.rotation, dtype=torch.float32, device=dev)
    view[:3, 3] = torch.tensor(cam.translation, dtype=torch.float32, device=dev)
    K = torch.tensor([[cam.fx, 0.0, cam.cx], [0.0, cam.fy, cam.cy], [0.0, 0.0, 1.0]], dtype=torch.float32, device=dev)
    if inputs["view_dirs"] is not None or cam.orthographic:
        dirs = inputs["view_dirs"]
        if dirs is None:
            dirs = torch.tensor(cam.forward, dtype=torch.float32, device=dev).expand_as(means)
        colors, sh_degree = eval_sh(inputs["sh"], dirs, inputs["sh_degree"]), None
    else:
        colors, sh_degree = inputs["sh"], inputs["sh_degree"]
    use_cov = inputs["covars"] is not None
    render, alphas, _ = rasterization(
        means,
        None if use_cov else inputs["quats"],
        None if use_cov else inputs["scales"],
        inputs["opacities"],
        colors,
        view[None],
        K[None],
        cam.width,
        cam.height,
        near_plane=config.near_plane,
        eps2d=config.eps2d,
        sh_degree=sh_degree,
        packed=False,
        tile_size=config.tile_size,
        backgrounds=torch.tensor([background], dtype=torch.float32, device=dev),
        render_mode="RGB+ED",
        rasterize_mode="classic",
        camera_model="ortho" if cam.orthographic else "pinhole",
        covars=inputs["covars"] if use_cov else None,
    )
    alpha = alphas[0, ..., 0]
    return {"rgb": render[0, ..., :3], "alpha": alpha, "depth": render[0, ..., 3], "final_T": 1.0 - alpha}
