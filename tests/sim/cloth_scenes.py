"""Synthetic cloth scenes that need no body: a square over a capsule, sleeves around capsules,
trousers on a pelvis and two legs.

Test fixtures (imported by the sim tests as ``cloth_scenes``).
Meshes are numpy (float64 vertices, int64 triangles) with outward winding.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch

__all__ = ["CapsuleSet", "LEG_JOINTS", "cloth_square", "cylinder", "leg_capsules", "sleeve_scene", "square_on_capsule_scene", "squat_joints", "trousers_mesh"]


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


# ---------------------------------------------------------------- a pelvis and two legs (waist tests)
# Joints: 0 spine05 (pelvis), 1 spine04, 2/3 left/right hip, 4/5 knees, 6/7 ankles; +X the left.
LEG_JOINTS = np.array([[0.0, 1.0, 0.0], [0.0, 1.15, 0.0], [0.085, 0.93, 0.0], [-0.085, 0.93, 0.0],
                       [0.09, 0.50, 0.0], [-0.09, 0.50, 0.0], [0.09, 0.08, 0.0], [-0.09, 0.08, 0.0]])  # fmt: skip
_LEG_CAPSULES = (  # name, joint a, joint b, radius a, radius b, part ("side" ones also mirrored)
    ("spine_lower", 0, 1, 0.11, 0.10, "torso"),
    ("buttock_l", 2, 1, 0.085, 0.09, "torso"),
    ("thigh_l", 2, 4, 0.075, 0.05, "thigh_l"),
    ("shin_l", 4, 6, 0.045, 0.035, "shin_l"),
)


def leg_capsules():
    """:class:`splatwear.body.Capsules` of a pelvis and two legs on :data:`LEG_JOINTS` (frames
    sideways from the right hip to the left one); the thighs 2 cm apart at the hips."""
    from splatwear.body.capsules import Capsules
    from splatwear.body.parts import part_index

    rows = []
    for name, a, b, ra, rb, part in _LEG_CAPSULES:
        rows.append((name, a, b, ra, rb, part))
        if name.endswith("_l"):
            mirror = {2: 3, 4: 5, 6: 7}
            rows.append((name[:-2] + "_r", mirror.get(a, a), mirror.get(b, b), ra, rb, part.replace("_l", "_r")))
    names, a, b, ra, rb, part = zip(*rows)
    ints = lambda v: torch.tensor(v, dtype=torch.int64)  # noqa: E731
    return Capsules(joint_a=ints(a), joint_b=ints(b), lateral_from=ints([3] * len(a)), lateral_to=ints([2] * len(a)),
                    offsets=torch.zeros((len(a), 2, 2)), radius_a=torch.tensor(ra), radius_b=torch.tensor(rb),
                    part=ints([part_index(p) for p in part]), names=tuple(names))  # fmt: skip


def _rings_to_triangles(rings: list[np.ndarray], vertices: np.ndarray, centres: np.ndarray) -> np.ndarray:
    """Triangles of a tube through the closed index rings (equal lengths), wound outward from ``centres`` (one per ring)."""
    tris = []
    for r in range(len(rings) - 1):
        top, low = rings[r], rings[r + 1]
        nxt = np.r_[1 : len(top), 0]
        tris += [np.stack([top, low, top[nxt]], 1), np.stack([top[nxt], low, low[nxt]], 1)]
    tris = np.concatenate(tris)
    a, b, c = (vertices[tris[:, k]] for k in range(3))
    ring_of = np.repeat(np.arange(len(rings) - 1), 2 * len(rings[0]))
    outward = np.einsum("fj,fj->f", np.cross(b - a, c - a), (a + b + c) / 3 - centres[ring_of])
    return tris[:, ::-1] if np.mean(outward < 0) > 0.5 else tris


def trousers_mesh(around: int = 32, ease: float = 0.012, hem_y: float = 0.14, spacing: float = 0.03):
    """Trousers around :func:`leg_capsules`: a pelvis tube from the waist (y = 1.02) to the crotch
    (0.86), whose bottom ring's left and right halves (front and back centre shared) start the two
    leg tubes down to ``hem_y``; the crotch is the edge between the two centres. ``ease`` m off
    the capsules. Returns (vertices (V,3) float64, triangles (F,3) int64), outward winding."""
    half = around // 2
    phi = 2 * np.pi * np.arange(around) / around  # 0 front centre, around/4 the left side
    verts, rings, centres = [], [], []
    for y, rx, rz in zip(np.linspace(1.02, 0.86, 6), np.linspace(0.15, 0.185, 6), np.linspace(0.125, 0.12, 6)):
        rings.append(np.arange(len(verts), len(verts) + around))
        verts += list(np.stack([(rx + ease) * np.sin(phi), np.full(around, y), (rz + ease) * np.cos(phi)], 1))
        centres.append([0.0, y, 0.0])
    triangles = [_rings_to_triangles(rings, np.array(verts), np.array(centres))]
    crotch = rings[-1]
    legs_y = np.linspace(0.86, hem_y, int(round((0.86 - hem_y) / spacing)) + 1)[1:]
    for side, hip, knee, ankle in ((1.0, 2, 4, 6), (-1.0, 3, 5, 7)):
        first = crotch[:half + 1] if side > 0 else crotch[np.r_[0, around - 1 : half - 1 : -1]]
        leg_rings, leg_centres = [first], [[0.0, 0.86, 0.0]]
        psi = np.pi / 2 + (np.arange(half + 1) - half / 2) * 2 * np.pi / (half + 1)
        for y in legs_y:
            upper = y > LEG_JOINTS[knee, 1]
            a, b = (LEG_JOINTS[hip], LEG_JOINTS[knee]) if upper else (LEG_JOINTS[knee], LEG_JOINTS[ankle])
            t = (a[1] - y) / (a[1] - b[1])
            r = (0.075 + (0.05 - 0.075) * t if upper else 0.045 + (0.035 - 0.045) * t) + ease + 0.005
            c = a + (b - a) * t
            leg_rings.append(np.arange(len(verts), len(verts) + half + 1))
            verts += list(c + r * np.stack([side * np.sin(psi), np.zeros_like(psi), np.cos(psi)], 1))
            leg_centres.append(c)
        leg_centres[0] = [side * 0.085, 0.86, 0.0]
        triangles.append(_rings_to_triangles(leg_rings, np.array(verts), np.array(leg_centres)))
    return np.array(verts, dtype=np.float64), np.concatenate(triangles).astype(np.int64)


def squat_joints(frames: int, depth: float = 0.3, lean: float = 0.5) -> list[torch.Tensor]:
    """A squat over ``frames`` frames (down and up, smooth): the pelvis ``depth`` m lower and back,
    the lower spine leaning ``lean`` rad forward, the ankles fixed, the knees forward by two-bone IK."""
    thigh, shin = float(np.linalg.norm(LEG_JOINTS[4] - LEG_JOINTS[2])), float(np.linalg.norm(LEG_JOINTS[6] - LEG_JOINTS[4]))
    out = []
    for k in range(frames + 1):
        w = 0.5 * (1 - np.cos(2 * np.pi * k / frames))
        j = LEG_JOINTS.copy()
        j[:4] += [0.0, -depth * w, -0.35 * depth * w]
        angle = lean * w
        up = j[1] - j[0]
        j[1] = j[0] + [up[0], up[1] * np.cos(angle) - up[2] * np.sin(angle), up[1] * np.sin(angle) + up[2] * np.cos(angle)]
        for hip, knee, ankle in ((2, 4, 6), (3, 5, 7)):
            d = j[ankle] - j[hip]
            dist = np.linalg.norm(d)
            along = (thigh**2 - shin**2 + dist**2) / (2 * dist)
            forward = np.array([0.0, 0.0, 1.0]) - d * (d[2] / dist**2)
            j[knee] = j[hip] + d * (along / dist) + forward / np.linalg.norm(forward) * np.sqrt(max(thigh**2 - along**2, 0.0))
        out.append(torch.tensor(j, dtype=torch.float32))
    return out
