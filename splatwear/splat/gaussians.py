"""A set of 3D Gaussians in the 3DGS parameterisation, as torch tensors on one device.

Per Gaussian i (float32, metres, our Y-up world):

- ``means``           (N, 3)  centre μ_i;
- ``quats``           (N, 4)  rotation q_i = (w, x, y, z), not necessarily unit (as 3DGS stores it);
- ``log_scales``      (N, 3)  log of the standard deviations s_i along the rotated axes;
- ``logit_opacities`` (N,)    logit of the opacity o_i ∈ (0, 1);
- ``sh``              (N, K, 3) SH colour coefficients, K = (deg+1)², deg ∈ {0, 1, 2, 3}.

Covariance Σ_i = R(q_i) S_i S_iᵀ R(q_i)ᵀ with S_i = diag(exp(log_scales_i)).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
import torch

from splatwear.core import quat_to_matrix
from splatwear.errors import SplatwearError
from splatwear.splat.sh import num_sh_coeffs, sh_degree_of

__all__ = ["GaussianSet", "covariances_from"]

_FIELDS = ("means", "quats", "log_scales", "logit_opacities", "sh")


def _as_tensor(name: str, value, device) -> torch.Tensor:
    if isinstance(value, np.ndarray):
        if not (value.flags.writeable and value.flags.c_contiguous):
            value = np.array(value)  # own, writable memory (e.g. a view of a file's bytes)
        value = torch.from_numpy(value)
    if not isinstance(value, torch.Tensor):
        raise SplatwearError(f"GaussianSet.{name} must be a torch tensor or numpy array, got {type(value).__name__}")
    if not value.is_floating_point():
        raise SplatwearError(f"GaussianSet.{name} must be floating point, got {value.dtype}")
    if device is not None:
        value = value.to(device)
    return value.to(torch.float32)


class GaussianSet:
    """N Gaussians (see the module docstring for fields and units). Shapes are validated on
    construction (:class:`SplatwearError` on a mismatch); numpy inputs are converted to float32
    tensors. All tensors live on ``device`` (default: the device of ``means``)."""

    __slots__ = _FIELDS

    def __init__(self, means, quats, log_scales, logit_opacities, sh, device: str | torch.device | None = None):
        means = _as_tensor("means", means, device)
        device = means.device
        quats = _as_tensor("quats", quats, device)
        log_scales = _as_tensor("log_scales", log_scales, device)
        logit_opacities = _as_tensor("logit_opacities", logit_opacities, device)
        sh = _as_tensor("sh", sh, device)
        if means.ndim != 2 or means.shape[1] != 3:
            raise SplatwearError(f"GaussianSet.means must be (N, 3), got {tuple(means.shape)}")
        n = means.shape[0]
        expected = {"quats": (n, 4), "log_scales": (n, 3), "logit_opacities": (n,)}
        for name, value in (("quats", quats), ("log_scales", log_scales), ("logit_opacities", logit_opacities)):
            if tuple(value.shape) != expected[name]:
                raise SplatwearError(f"GaussianSet.{name} must be {expected[name]} for N={n}, got {tuple(value.shape)}")
        if sh.ndim != 3 or sh.shape[0] != n or sh.shape[2] != 3:
            raise SplatwearError(f"GaussianSet.sh must be (N, (deg+1)², 3) for N={n}, got {tuple(sh.shape)}")
        try:
            sh_degree_of(sh.shape[1])
        except ValueError as exc:
            raise SplatwearError(f"GaussianSet.sh: {exc}") from None
        self.means = means
        self.quats = quats
        self.log_scales = log_scales
        self.logit_opacities = logit_opacities
        self.sh = sh

    # ------------------------------------------------------------------ properties
    @property
    def device(self) -> torch.device:
        return self.means.device

    @property
    def sh_degree(self) -> int:
        return sh_degree_of(self.sh.shape[1])

    @property
    def scales(self) -> torch.Tensor:
        """Standard deviations (N, 3) in metres: exp(log_scales)."""
        return torch.exp(self.log_scales)

    @property
    def opacities(self) -> torch.Tensor:
        """Opacities (N,) in (0, 1): sigmoid(logit_opacities)."""
        return torch.sigmoid(self.logit_opacities)

    def rotations(self) -> torch.Tensor:
        """Rotation matrices (N, 3, 3) of the normalised quaternions."""
        return quat_to_matrix(self.quats)

    def covariances(self) -> torch.Tensor:
        """World covariances Σ = R S Sᵀ Rᵀ, (N, 3, 3) in m²."""
        return covariances_from(self.quats, self.log_scales)

    # ------------------------------------------------------------------ container
    def __len__(self) -> int:
        return self.means.shape[0]

    def __repr__(self) -> str:
        return f"GaussianSet(N={len(self)}, sh_degree={self.sh_degree}, device={self.device})"

    def __getitem__(self, index) -> "GaussianSet":
        """A new set of the selected Gaussians: an int, a slice, an index list/tensor or a
        boolean mask (N,). An int keeps the leading dimension (a set of one)."""
        if isinstance(index, (int, np.integer)):
            n = len(self)
            i = int(index)
            if not -n <= i < n:
                raise IndexError(f"Gaussian index {i} out of range for {n} Gaussians")
            i %= n
            index = slice(i, i + 1)
        elif not isinstance(index, slice):
            index = torch.as_tensor(index, device=self.device)
            if index.dtype == torch.bool:
                if index.shape != (len(self),):
                    raise SplatwearError(f"boolean mask must have shape ({len(self)},), got {tuple(index.shape)}")
            elif index.dtype not in (torch.int64, torch.int32):
                raise SplatwearError(f"cannot index a GaussianSet with a {index.dtype} tensor")
            else:
                index = index.long()
        return GaussianSet(*(getattr(self, f)[index] for f in _FIELDS))

    def to(self, device: str | torch.device) -> "GaussianSet":
        return GaussianSet(*(getattr(self, f) for f in _FIELDS), device=device)

    def clone(self) -> "GaussianSet":
        return GaussianSet(*(getattr(self, f).clone() for f in _FIELDS))

    def with_sh_degree(self, degree: int) -> "GaussianSet":
        """The same Gaussians with SH truncated or zero-padded to ``degree`` (0–3); zero
        higher-order coefficients leave the colour unchanged."""
        if degree not in (0, 1, 2, 3):
            raise SplatwearError(f"SH degree must be 0..3, got {degree}")
        k = num_sh_coeffs(degree)
        sh = self.sh[:, :k]
        if sh.shape[1] < k:
            pad = torch.zeros(len(self), k - sh.shape[1], 3, dtype=sh.dtype, device=sh.device)
            sh = torch.cat([sh, pad], dim=1)
        return GaussianSet(self.means, self.quats, self.log_scales, self.logit_opacities, sh)

    @staticmethod
    def cat(sets: Sequence["GaussianSet"]) -> "GaussianSet":
        """Concatenate in order; SH is zero-padded to the highest degree present. All sets
        must be on the same device."""
        sets = list(sets)
        if not sets:
            raise SplatwearError("GaussianSet.cat needs at least one set")
        devices = {s.device for s in sets}
        if len(devices) > 1:
            raise SplatwearError(f"GaussianSet.cat: sets are on different devices {sorted(map(str, devices))}")
        degree = max(s.sh_degree for s in sets)
        sets = [s.with_sh_degree(degree) if s.sh_degree != degree else s for s in sets]
        return GaussianSet(*(torch.cat([getattr(s, f) for s in sets], dim=0) for f in _FIELDS))

    def equal(self, other: "GaussianSet") -> bool:
        """Bit-exact equality of every field (NaN-free sets)."""
        return all(
            getattr(self, f).shape == getattr(other, f).shape and torch.equal(getattr(self, f), getattr(other, f).to(self.device))
            for f in _FIELDS
        )


def covariances_from(quats: torch.Tensor, log_scales: torch.Tensor) -> torch.Tensor:
    """Σ = R S Sᵀ Rᵀ (…, 3, 3) from quaternions (…, 4) wxyz and log standard deviations (…, 3)."""
    m = quat_to_matrix(quats) * torch.exp(log_scales).unsqueeze(-2)  # R S: column j scaled by s_j
    return m @ m.transpose(-1, -2)
