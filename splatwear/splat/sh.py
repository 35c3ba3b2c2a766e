"""Real spherical harmonics as used by 3DGS, degrees 0–3.

colour(d) = max(0, Σ_k c_k · Y_k(d) + 0.5) with ``d`` the unit direction from the camera
centre to the Gaussian (in the Gaussian's rest frame when the garment is deformed), the basis
ordered as in 3DGS (k = 0; 1..3 = −y, z, −x scaled; 4..8; 9..15) and ``c`` of shape
(N, (deg+1)², 3).
"""

from __future__ import annotations

import torch

__all__ = ["SH_C0", "SH_C1", "SH_C2", "SH_C3", "sh_basis", "eval_sh", "num_sh_coeffs", "sh_degree_of", "rgb_to_sh0", "sh0_to_rgb"]

SH_C0 = 0.28209479177387814
SH_C1 = 0.4886025119029199
SH_C2 = (1.0925484305920792, -1.0925484305920792, 0.31539156525252005, -1.0925484305920792, 0.5462742152960396)
SH_C3 = (
    -0.5900435899266435,
    2.890611442640554,
    -0.4570457994644658,
    0.3731763325901154,
    -0.4570457994644658,
    1.445305721320277,
    -0.5900435899266435,
)


def num_sh_coeffs(degree: int) -> int:
    """(degree + 1)² coefficients per colour channel."""
    return (degree + 1) ** 2


def sh_degree_of(num_coeffs: int) -> int:
    """Inverse of :func:`num_sh_coeffs`; raises ``ValueError`` for a non-square count."""
    degree = round(num_coeffs**0.5) - 1
    if degree < 0 or degree > 3 or num_sh_coeffs(degree) != num_coeffs:
        raise ValueError(f"{num_coeffs} SH coefficients is not (deg+1)² for a degree 0..3")
    return degree


def sh_basis(dirs: torch.Tensor, degree: int) -> torch.Tensor:
    """Basis values (N, (degree+1)²) for unit directions ``dirs`` (N, 3)."""
    x, y, z = dirs[:, 0], dirs[:, 1], dirs[:, 2]
    out = [torch.full_like(x, SH_C0)]
    if degree >= 1:
        out += [-SH_C1 * y, SH_C1 * z, -SH_C1 * x]
    if degree >= 2:
        xx, yy, zz, xy, yz, xz = x * x, y * y, z * z, x * y, y * z, x * z
        out += [
            SH_C2[0] * xy,
            SH_C2[1] * yz,
            SH_C2[2] * (2.0 * zz - xx - yy),
            SH_C2[3] * xz,
            SH_C2[4] * (xx - yy),
        ]
    if degree >= 3:
        out += [
            SH_C3[0] * y * (3.0 * xx - yy),
            SH_C3[1] * xy * z,
            SH_C3[2] * y * (4.0 * zz - xx - yy),
            SH_C3[3] * z * (2.0 * zz - 3.0 * xx - 3.0 * yy),
            SH_C3[4] * x * (4.0 * zz - xx - yy),
            SH_C3[5] * z * (xx - yy),
            SH_C3[6] * x * (xx - 3.0 * yy),
        ]
    return torch.stack(out, dim=-1)


def eval_sh(sh: torch.Tensor, dirs: torch.Tensor, degree: int | None = None) -> torch.Tensor:
    """RGB (N, 3) ≥ 0 from coefficients ``sh`` (N, K, 3) along ``dirs`` (N, 3), using the
    first ``(degree+1)²`` coefficients (default: all of them). ``dirs`` need not be unit."""
    if degree is None:
        degree = sh_degree_of(sh.shape[1])
    k = num_sh_coeffs(degree)
    if k > sh.shape[1]:
        raise ValueError(f"degree {degree} needs {k} SH coefficients, got {sh.shape[1]}")
    d = torch.nn.functional.normalize(dirs, dim=-1)
    basis = sh_basis(d, degree).to(sh.dtype)
    return torch.clamp_min(torch.einsum("nk,nkc->nc", basis, sh[:, :k, :]) + 0.5, 0.0)


def rgb_to_sh0(rgb: torch.Tensor) -> torch.Tensor:
    """DC coefficient giving colour ``rgb`` (any shape, last dim 3)."""
    return (rgb - 0.5) / SH_C0


def sh0_to_rgb(sh0: torch.Tensor) -> torch.Tensor:
    return sh0 * SH_C0 + 0.5
