"""Rotations, one module for every stage: axis-angle, quaternions, slerp (numpy, float64) and
the quaternion → matrix map of Gaussians (torch, differentiable).

All rotations are 3×3 matrices acting on column vectors; quaternions are (w, x, y, z).
numpy conversions go through :mod:`scipy.spatial.transform` (whose quaternions are x, y, z, w);
the Warp twin of :func:`quat_to_matrix` is :func:`splatwear.core.kernels.quat_to_matrix`.
"""

from __future__ import annotations

import numpy as np
import torch
from scipy.spatial.transform import Rotation

from splatwear.core.geometry import cross3

__all__ = [
    "axis_angle",
    "rotvec_to_matrix",
    "matrix_to_quat",
    "quat_to_matrix",
    "slerp",
    "rotation_between",
    "angle_between_rotations",
    "rot_x",
    "rot_y",
    "rot_z",
]


def rotvec_to_matrix(rotvec) -> np.ndarray:
    """Axis-angle vectors (…,3) in radians → rotation matrices (…,3,3)."""
    rotvec = np.asarray(rotvec, dtype=np.float64)
    flat = Rotation.from_rotvec(rotvec.reshape(-1, 3)).as_matrix()
    return flat.reshape(rotvec.shape[:-1] + (3, 3))


def axis_angle(axis, angle) -> np.ndarray:
    """Rotation(s) by ``angle`` (…) radians about the fixed unit ``axis`` (3,) → (…,3,3)."""
    x, y, z = np.asarray(axis, dtype=np.float64) / np.sqrt(np.dot(axis, axis))
    angle = np.asarray(angle, dtype=np.float64)
    # Rodrigues: R = I + sin θ [n]× + (1 − cos θ) [n]×², [n]×² = n nᵀ − I.
    cross = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    square = np.outer((x, y, z), (x, y, z)) - np.eye(3)
    s, c = np.sin(angle)[..., None, None], np.cos(angle)[..., None, None]
    return np.eye(3) + s * cross + (1.0 - c) * square


def rot_x(angle) -> np.ndarray:
    return axis_angle((1.0, 0.0, 0.0), angle)


def rot_y(angle) -> np.ndarray:
    return axis_angle((0.0, 1.0, 0.0), angle)


def rot_z(angle) -> np.ndarray:
    return axis_angle((0.0, 0.0, 1.0), angle)


def matrix_to_quat(matrices) -> np.ndarray:
    """Rotation matrices (…,3,3) → unit quaternions (…,4) as (w, x, y, z), w ≥ 0."""
    matrices = np.asarray(matrices, dtype=np.float64)
    xyzw = Rotation.from_matrix(matrices.reshape(-1, 3, 3)).as_quat()
    wxyz = np.concatenate([xyzw[:, 3:], xyzw[:, :3]], axis=1)
    wxyz *= np.where(wxyz[:, :1] < 0, -1.0, 1.0)
    return wxyz.reshape(matrices.shape[:-2] + (4,))


def quat_to_matrix(quats):
    """Quaternions (…,4) as (w, x, y, z), any norm > 0 → rotation matrices (…,3,3).

    A torch tensor gives a tensor of its dtype (normalised, then the closed form; autograd
    flows through it); anything else a float64 numpy array.
    """
    if isinstance(quats, torch.Tensor):
        q = torch.nn.functional.normalize(quats, dim=-1)
        w, x, y, z = q.unbind(-1)
        rows = (
            1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
            2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
            2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y),
        )  # fmt: skip
        return torch.stack(rows, dim=-1).reshape(*q.shape[:-1], 3, 3)
    quats = np.asarray(quats, dtype=np.float64)
    flat = quats.reshape(-1, 4)
    xyzw = np.concatenate([flat[:, 1:], flat[:, :1]], axis=1)
    return Rotation.from_quat(xyzw).as_matrix().reshape(quats.shape[:-1] + (3, 3))


def slerp(a, b, weight) -> np.ndarray:
    """Spherical interpolation between rotation matrices ``a`` and ``b`` (…,3,3).

    ``weight`` (broadcastable to the leading shape) is 0 at ``a`` and 1 at ``b``; the
    shorter arc is taken (quaternion sign flipped when q_a·q_b < 0).
    """
    qa, qb = matrix_to_quat(a), matrix_to_quat(b)
    w = np.asarray(weight, dtype=np.float64)[..., None]
    dot = np.sum(qa * qb, axis=-1, keepdims=True)
    qb = np.where(dot < 0.0, -qb, qb)
    dot = np.abs(dot).clip(max=1.0)
    theta = np.arccos(dot)
    sin = np.sin(theta)
    small = sin < 1e-6
    safe = np.where(small, 1.0, sin)
    wa = np.where(small, 1.0 - w, np.sin((1.0 - w) * theta) / safe)
    wb = np.where(small, w, np.sin(w * theta) / safe)
    return quat_to_matrix(wa * qa + wb * qb)


def rotation_between(a, b) -> np.ndarray:
    """The smallest rotation (3,3) taking direction ``a`` (3,) onto direction ``b`` (3,)."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    a, b = a / np.sqrt(np.dot(a, a)), b / np.sqrt(np.dot(b, b))
    axis = cross3(a, b)
    sin = float(np.sqrt(np.dot(axis, axis)))
    cos = float(np.dot(a, b))
    if sin < 1e-9:
        if cos > 0:
            return np.eye(3)
        # Opposite directions: half a turn about any axis perpendicular to a.
        perp = cross3(a, np.eye(3)[np.argmin(np.abs(a))])
        return axis_angle(perp, np.pi)
    return axis_angle(axis, np.arctan2(sin, cos))


def angle_between_rotations(a, b) -> np.ndarray:
    """Geodesic angle (radians, …) between rotation matrices ``a`` and ``b`` (…,3,3)."""
    rel = np.einsum("...ji,...jk->...ik", np.asarray(a), np.asarray(b))
    cos = (np.trace(rel, axis1=-2, axis2=-1) - 1.0) / 2.0
    return np.arccos(np.clip(cos, -1.0, 1.0))
