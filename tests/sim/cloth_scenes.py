"""Synthetic cloth scenes that need no body: a square over a capsule, sleeves around capsules.

Test fixtures (imported by the sim tests as ``cloth_scenes``).
Meshes are numpy (float64 vertices, int64 triangles) with outward winding.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch

__all__ = ["CapsuleSet", "cloth_square", "cylinder", "sleeve_scene", "square_on_capsule_scene"]


@dataclass
class CapsuleSet:
    """Capsules between joints, with the fields of :class:`splatwear.body.Capsules`.

    joint_a, joint_b (C,) int64 joint indices; radius_a, radius_b (C,) float32 metres.
    """

    joint_a: torch.Tensor
    joint_b: torch.Tensor
    radius_a: torch.Tensor
    radius_b: torch.Tensor
    names: list[str] = field(default_factory=list)

    def endpoints(self, joints: torch.Tensor) -> torch.Tensor:
        """(…,C,2,3) capsule end points for joints (…,B,3)."""
        return torch.stack([joints[..., self.joint_a, :], joints[..., self.joint_b, :]], dim=-2)

    @staticmethod
    def of(pairs: list[tuple[int, int]], radii: list[tuple[float, float]]) -> "CapsuleSet":
        a, b = zip(*pairs)
        ra, rb = zip(*radii)
        return CapsuleSet(
            torch.tensor(a, dtype=torch.int64),
            torch.tensor(b, dtype=torch.int64),
            torch.tensor(ra, dtype=torch.float32),
            torch.tensor(rb, dtype=torch.float32),
            [f"capsule{k}" for k in range(len(a))],
        )


def cloth_square(n: int, size: float, centre=(0.0, 0.0, 0.0)) -> tuple[np.ndarray, np.ndarray]:
    """Horizontal (XZ-plane) square of n×n vertices, side ``size`` m, normals +Y; (n²,3), (2(n−1)²,3)."""
    u = np.linspace(-size / 2, size / 2, n)
    gx, gz = np.meshgrid(u, u, indexing="ij")
    vertices = np.stack([gx.ravel(), np.zeros(n * n), gz.ravel()], axis=1) + np.asarray(centre, dtype=np.float64)
    idx = np.arange(n * n).reshape(n, n)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    # (x,z) grid: a=(i,j) b=(i+1,j) c=(i+1,j+1) d=(i,j+1); (d−a)×(b−a) points +Y
    triangles = np.concatenate([np.stack([a, d, b], 1), np.stack([b, d, c], 1)])
    return vertices, triangles.astype(np.int64)


def cylinder(radius: float, height: float, around: int, rows: int, centre=(0.0, 0.0, 0.0), twist: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Open tube along Y (bottom at centre.y − height/2), ``around`` × ``rows`` vertices, outward normals.

    ``twist`` rotates the ring pattern (radians) so two nested tubes do not share vertex angles.
    """
    ang = np.linspace(0.0, 2 * np.pi, around, endpoint=False) + twist
    ys = np.linspace(-height / 2, height / 2, rows)
    ring = np.stack([radius * np.cos(ang), np.zeros(around), radius * np.sin(ang)], axis=1)
    vertices = np.concatenate([ring + [0.0, y, 0.0] for y in ys]) + np.asarray(centre, dtype=np.float64)
    idx = np.arange(around * rows).reshape(rows, around)
    a = idx[:-1, :].ravel()
    b = idx[:-1, np.r_[1:around, 0]].ravel()
    c = idx[1:, np.r_[1:around, 0]].ravel()
    d = idx[1:, :].ravel()
    # a=(row r, k), b=(r, k+1), c=(r+1, k+1), d=(r+1, k): (d−a)×(b−a) points outward
    triangles = np.concatenate([np.stack([a, d, b], 1), np.stack([b, d, c], 1)])
    return vertices, triangles.astype(np.int64)


def square_on_capsule_scene(n: int = 16, size: float = 0.36, drop: float = 0.05):
    """A cloth square ``drop`` m above a horizontal capsule (radius 0.08 m along X at y = 1).

    Returns (garments, capsules, joints (2,3) float32 tensor).
    """
    joints = torch.tensor([[-0.4, 1.0, 0.0], [0.4, 1.0, 0.0]], dtype=torch.float32)
    capsules = CapsuleSet.of([(0, 1)], [(0.08, 0.08)])
    vertices, triangles = cloth_square(n, size, centre=(0.0, 1.0 + 0.08 + drop, 0.0))
    return [(vertices, triangles, {"friction": 0.4})], capsules, joints


def sleeve_scene(layers: int = 2, around: int = 32, rows: int = 16, gap: float = 0.004, length: float = 0.5, arm_radii=(0.05, 0.05)):
    """Nested open tubes (sleeves) around a horizontal arm capsule (radius 0.05 m along X at y = 1).

    The arm capsule tapers from arm_radii[0] at x = −0.4 to arm_radii[1] at x = 0.4 (radii
    above 0.055 start the tubes inside it). Layer ℓ (0-based)
    has radius 0.06 + ℓ·gap, ``around`` + 4ℓ vertices per ring and ``rows``
    rings over ``length`` m: under gravity the tubes drape onto the capsule, and without layer
    springs the outer ones sag through the inner ones. Returns (garments inner → outer,
    capsules, joints (2,3) float32 tensor).
    """
    joints = torch.tensor([[-0.4, 1.0, 0.0], [0.4, 1.0, 0.0]], dtype=torch.float32)
    capsules = CapsuleSet.of([(0, 1)], [tuple(arm_radii)])
    garments = []
    for k in range(layers):
        v, f = cylinder(0.06 + k * gap, length, around + 4 * k, rows, twist=0.37 * k)
        v = np.stack([v[:, 1], -v[:, 0] + 1.0, v[:, 2]], axis=1)  # tube axis Y → X (a rotation: winding kept)
        garments.append((v, f, {}))
    return garments, capsules, joints
