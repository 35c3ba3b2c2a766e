"""Image metrics of the fit: PSNR and SSIM (Wang et al. 2004, 11×11 Gaussian window, σ = 1.5);
scores of a prepared capture against the truth: camera poses after a similarity alignment
(Umeyama 1991) and mask IoU."""

from __future__ import annotations

import math

import numpy as np
import torch

__all__ = ["psnr", "ssim", "umeyama", "pose_errors", "mask_iou"]


def psnr(image: torch.Tensor, target: torch.Tensor) -> float:
    """Peak signal-to-noise ratio (dB) of images in [0, 1], any matching shapes."""
    mse = float(torch.mean((image.float() - target.float()) ** 2))
    return float("inf") if mse == 0 else -10.0 * math.log10(mse)


def _kernel_1d(size: int, sigma: float, like: torch.Tensor) -> torch.Tensor:
    x = torch.arange(size, dtype=like.dtype, device=like.device) - (size - 1) / 2
    g = torch.exp(-(x**2) / (2 * sigma**2))
    return g / g.sum()


def ssim(image: torch.Tensor, target: torch.Tensor, size: int = 11, sigma: float = 1.5) -> torch.Tensor:
    """Mean SSIM of two (H, W, C) images in [0, 1] (differentiable; 0-d tensor). Borders use
    zero padding, as 3DGS's training loss does; the Gaussian blur is separable and applied to
    x, y, x², y², xy in one grouped convolution per axis."""
    x = image.permute(2, 0, 1)
    y = target.permute(2, 0, 1)
    c = x.shape[0]
    stack = torch.cat([x, y, x * x, y * y, x * y])[None]  # (1, 5C, H, W)
    g = _kernel_1d(size, sigma, x)
    k = 5 * c
    pad = size // 2
    blurred = torch.nn.functional.conv2d(stack, g.view(1, 1, size, 1).expand(k, 1, size, 1), padding=(pad, 0), groups=k)
    blurred = torch.nn.functional.conv2d(blurred, g.view(1, 1, 1, size).expand(k, 1, 1, size), padding=(0, pad), groups=k)
    mu_x, mu_y, exx, eyy, exy = blurred[0].split(c)
    sxx = exx - mu_x**2
    syy = eyy - mu_y**2
    sxy = exy - mu_x * mu_y
    c1, c2 = 0.01**2, 0.03**2
    num = (2 * mu_x * mu_y + c1) * (2 * sxy + c2)
    den = (mu_x**2 + mu_y**2 + c1) * (sxx + syy + c2)
    return (num / den).mean()


def umeyama(source: np.ndarray, target: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """Least-squares similarity (s, R (3, 3), t (3,)) with target ≈ s R source + t, for point
    sets (N, 3), N ≥ 3 (Umeyama 1991; R a proper rotation)."""
    mu_s, mu_t = source.mean(0), target.mean(0)
    xs, xt = source - mu_s, target - mu_t
    u, d, vt = np.linalg.svd(xt.T @ xs / len(source))
    flip = np.diag([1.0, 1.0, np.sign(np.linalg.det(u @ vt)) or 1.0])
    rot = u @ flip @ vt
    scale = float(np.trace(np.diag(d) @ flip) / (xs**2).sum(1).mean())
    return scale, rot, mu_t - scale * rot @ mu_s


def pose_errors(estimated: list[np.ndarray], truth: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Per camera, the rotation error (degrees) and camera-centre error (truth units) of
    estimated world→camera 4×4 matrices against the true ones, after the similarity that best
    maps the true centres onto the estimated ones."""
    def centre(m):
        return -m[:3, :3].T @ m[:3, 3]

    est_c = np.array([centre(m) for m in estimated])
    true_c = np.array([centre(m) for m in truth])
    s, rot, t = umeyama(true_c, est_c)
    centre_err = np.linalg.norm(s * true_c @ rot.T + t - est_c, axis=1) / s
    rot_err = []
    for e, g in zip(estimated, truth):  # in the estimated frame the true rotation is R_true Rᵀ
        delta = e[:3, :3] @ (g[:3, :3] @ rot.T).T
        axis = np.array([delta[2, 1] - delta[1, 2], delta[0, 2] - delta[2, 0], delta[1, 0] - delta[0, 1]])
        rot_err.append(np.degrees(math.atan2(0.5 * np.linalg.norm(axis), 0.5 * (np.trace(delta) - 1))))  # stable near 0
    return np.array(rot_err), centre_err


def mask_iou(mask: torch.Tensor, truth: torch.Tensor, threshold: float = 0.5) -> float:
    """Intersection over union of two (H, W) soft masks thresholded at ``threshold`` (1 when
    both are empty)."""
    a, b = mask >= threshold, truth >= threshold
    union = int((a | b).sum())
    return 1.0 if union == 0 else int((a & b).sum()) / union
