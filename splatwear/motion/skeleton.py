"""The anny skeleton as the motion sources see it: bone names, parents, rest joints, FK and IK.

Everything is numpy float64 in our world (Y-up, the avatar faces +Z, its left is +X).
Rotations follow anny's ``local-ref`` convention: a bone's world rotation away from rest is
``G_c = G_p · D_c`` (``D_c`` the per-bone delta, world-aligned axes at rest), and its head moves
as ``j_c = j_p + G_p (r_c − r_p)`` with ``r`` the rest joints; the root's head is ``r_0 + t``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from splatwear.errors import SplatwearError
from splatwear.core import axis_angle, cross3, rotation_between

__all__ = ["Skeleton", "ANNY_TO_WORLD", "skeleton_for"]

# anny is Z-up facing −Y with its left at +X; ours is Y-up facing +Z: (x, y, z)_anny → (x, z, −y).
ANNY_TO_WORLD = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])

_SOLE_BAND = 0.02  # m: rest vertices this close to the floor are the soles used for grounding


@dataclass
class Skeleton:
    """Bone hierarchy at rest: ``names`` (B), ``parents`` (B,) with −1 for the root,
    ``rest_joints`` (B,3) bone heads in metres, and sole points (S,3) carried rigidly by
    ``sole_bones`` (S,) (the foot, or the middle toe in front of the ball of the foot).

    The floor is y = 0 (the rest soles touch it).
    """

    names: list[str]
    parents: np.ndarray
    rest_joints: np.ndarray
    sole_points: np.ndarray
    sole_bones: np.ndarray

    def __post_init__(self) -> None:
        self.parents = np.asarray(self.parents, dtype=np.int64)
        self.rest_joints = np.asarray(self.rest_joints, dtype=np.float64)
        self._index = {n: i for i, n in enumerate(self.names)}
        # FK runs level by level (bones at the same depth below the root at once).
        depth = np.zeros(len(self.parents), dtype=np.int64)
        for c in range(1, len(self.parents)):
            if not 0 <= self.parents[c] < c:
                raise SplatwearError(f"skeleton: bone {c} ({self.names[c]}) must come after its parent, got parent {self.parents[c]}")
            depth[c] = depth[self.parents[c]] + 1
        self._levels = [np.flatnonzero(depth == d) for d in range(1, int(depth.max(initial=0)) + 1)]
        self._offsets = self.rest_joints - self.rest_joints[np.maximum(self.parents, 0)]  # r_c − r_p (row 0 unused)

    @classmethod
    def from_rest(cls, names, parents, rest_joints, rest_vertices) -> "Skeleton":
        """Build from rest joints (B,3) and rest vertices (V,3) in our world (any floor height:
        everything is shifted so that the lowest vertex lies on y = 0)."""
        joints = np.asarray(rest_joints, dtype=np.float64).copy()
        verts = np.asarray(rest_vertices, dtype=np.float64)
        floor = float(verts[:, 1].min())
        joints[:, 1] -= floor
        soles = verts[verts[:, 1] < floor + _SOLE_BAND].copy()
        soles[:, 1] -= floor
        names = list(names)
        # Sole points in front of the ball of the foot (the toes' first joints) ride on the middle
        # toe, the rest on the foot.
        bones = np.empty(len(soles), dtype=np.int64)
        for side, sign in (("L", 1.0), ("R", -1.0)):
            mine = soles[:, 0] * sign > 0.0
            ball = min(joints[names.index(f"toe{k}-1.{side}"), 2] for k in range(1, 6))
            bones[mine] = np.where(soles[mine, 2] > ball, names.index(f"toe3-1.{side}"), names.index(f"foot.{side}"))
        # Keep a thinned set: enough to bound the sole, cheap to transform every frame.
        step = max(1, len(soles) // 200)
        return cls(names, np.asarray(parents), joints, soles[::step], bones[::step])

    # -- lookups ----------------------------------------------------------------------------
    @property
    def num_bones(self) -> int:
        return len(self.names)

    def index(self, name: str) -> int:
        try:
            return self._index[name]
        except KeyError:
            raise SplatwearError(f"the body has no bone {name!r}") from None

    def leg_length(self) -> float:
        """Rest height of the root joint above the floor (m)."""
        return float(self.rest_joints[0, 1])

    # -- kinematics ---------------------------------------------------------------------------
    def forward(self, deltas, root_translation) -> tuple[np.ndarray, np.ndarray]:
        """FK: deltas (T,B,3,3), root translation (T,3) → world rotations G (T,B,3,3), joints (T,B,3)."""
        deltas = np.asarray(deltas, dtype=np.float64)
        trans = np.asarray(root_translation, dtype=np.float64)
        G = np.empty_like(deltas)
        J = np.empty(deltas.shape[:2] + (3,))
        G[:, 0] = deltas[:, 0]
        J[:, 0] = self.rest_joints[0] + trans
        for level in self._levels:  # parents lie on the level above: already final
            p = self.parents[level]
            Gp = G[:, p]
            G[:, level] = Gp @ deltas[:, level]
            J[:, level] = J[:, p] + (Gp @ self._offsets[level][..., None])[..., 0]
        return G, J

    def local_from_global(self, world) -> np.ndarray:
        """Per-bone deltas D (T,B,3,3) from world rotations G (T,B,3,3): D_c = G_pᵀ G_c."""
        world = np.asarray(world, dtype=np.float64)
        local = np.empty_like(world)
        local[:, 0] = world[:, 0]
        local[:, 1:] = np.swapaxes(world[:, self.parents[1:]], -1, -2) @ world[:, 1:]
        return local

    def soles(self, world, joints) -> np.ndarray:
        """Sole points (T,S,3) carried rigidly by their foot/toe bones."""
        G = world[:, self.sole_bones]
        offsets = self.sole_points - self.rest_joints[self.sole_bones]
        return joints[:, self.sole_bones] + np.einsum("tsij,sj->tsi", G, offsets)

    def two_bone_ik(self, world, joints, upper: str, lower: str, end: str, target, hinge, pole) -> None:
        """Solve a limb so that bone ``end``'s head reaches ``target`` (T,3) metres.

        ``upper`` and ``lower`` are the rotated bones (e.g. upperleg01.L, lowerleg01.L); the twist
        bones between them and ``end`` get identity deltas. ``hinge`` (3,) is the rest-frame axis
        the middle joint flexes about (the bend is chosen positive about it); ``pole`` (T,3) or
        (3,) is where the middle joint should point: the limb is turned about the base→target
        line until its hinge lies along pole × line. Out-of-reach targets are clamped to 99.9 %
        of full extension. ``world``/``joints`` (T,B,3,3)/(T,B,3) are an FK state whose bones
        above ``upper`` are final; the world rotations of the limb's bones (``upper`` down to,
        not including, ``end``) are written into ``world`` — children keep stale values until
        the caller converts back to deltas and reruns FK.
        """
        iu, il, ie = self.index(upper), self.index(lower), self.index(end)
        parent = self.parents[iu]
        Gp = world[:, parent]
        base = joints[:, parent] + np.einsum("tij,j->ti", Gp, self.rest_joints[iu] - self.rest_joints[parent])
        a = np.einsum("tij,j->ti", Gp, self.rest_joints[il] - self.rest_joints[iu])
        b = np.einsum("tij,j->ti", Gp, self.rest_joints[ie] - self.rest_joints[il])
        h = np.einsum("tij,j->ti", Gp, np.asarray(hinge, dtype=np.float64))
        h /= np.sqrt(np.sum(h * h, axis=-1, keepdims=True))
        la, lb = np.sqrt(np.sum(a * a, axis=-1)), np.sqrt(np.sum(b * b, axis=-1))
        to_target = np.asarray(target, dtype=np.float64) - base
        distance = np.sqrt(np.sum(to_target * to_target, axis=-1))
        d = np.clip(distance, np.abs(la - lb) + 1e-4, 0.999 * (la + lb))
        # Middle-joint angle: |a + K b| = d, K a rotation about h by beta (law of cosines on a·Kb).
        want = (d**2 - la**2 - lb**2) / 2.0
        b_par = np.sum(b * h, axis=-1, keepdims=True) * h
        b_perp = b - b_par
        A = np.sum(a * b_perp, axis=-1)
        Bc = np.sum(a * cross3(h, b_perp), axis=-1)
        Cc = want - np.sum(a * b_par, axis=-1)
        r = np.sqrt(A**2 + Bc**2)
        phase = np.arctan2(Bc, A)
        spread = np.arccos(np.clip(Cc / np.maximum(r, 1e-12), -1.0, 1.0))
        # Of the two solutions keep the one bending the joint forwards about the hinge: the
        # signed bend (rest bend φ0 plus β, wrapped to (−π, π]) is the larger one.
        rest_bend = np.arctan2(np.sum(cross3(a, b) * h, axis=-1), np.sum(a * b, axis=-1))
        candidates = np.stack([phase + spread, phase - spread])
        bend = np.angle(np.exp(1j * (rest_bend + candidates)))
        beta = np.where(bend[0] >= bend[1], candidates[0], candidates[1])
        K = np.stack([axis_angle(h[t], beta[t]) for t in range(len(beta))])
        reach = a + np.einsum("tij,tj->ti", K, b)
        # Swing the chain onto the target, then twist it about that line so that the bend plane
        # (normal: the hinge) contains the pole: hinge → pole × line. Well defined even when straight.
        S = np.stack([rotation_between(reach[t], to_target[t]) for t in range(len(beta))])
        axis = to_target / distance[..., None]
        hinge_now = np.einsum("tij,tj->ti", S, h)
        pole = np.broadcast_to(np.asarray(pole, dtype=np.float64), hinge_now.shape)
        want = cross3(pole, axis)
        h_perp = hinge_now - np.sum(hinge_now * axis, -1, keepdims=True) * axis
        w_perp = want - np.sum(want * axis, -1, keepdims=True) * axis
        twist = np.arctan2(np.sum(cross3(h_perp, w_perp) * axis, -1), np.sum(h_perp * w_perp, -1))
        Tw = np.stack([axis_angle(axis[t], twist[t]) for t in range(len(beta))])
        Q = Tw @ S
        world[:, iu] = Q @ Gp
        world[:, il] = Q @ K @ Gp
        # Bones between upper and lower (and lower and end) follow with identity deltas.
        for c in range(iu + 1, ie):
            if c != il and self._between(c, iu, ie):
                world[:, c] = world[:, self.parents[c]]

    def _between(self, bone: int, top: int, bottom: int) -> bool:
        """Whether ``bone`` lies on the parent chain from ``bottom`` up to ``top``."""
        c = self.parents[bottom]
        while c > top:
            if c == bone:
                return True
            c = self.parents[c]
        return False


def skeleton_for(body=None) -> Skeleton:
    """The :class:`Skeleton` of a :class:`splatwear.body.Body` (or of anny's default model when
    ``body`` is None: its rest heads converted to our world)."""
    if body is not None:
        return Skeleton.from_rest(
            body.bone_names, body.bone_parents, _numpy(body.rest_joints), _numpy(body.rest_vertices)
        )
    return _anny_skeleton()


def _numpy(x) -> np.ndarray:
    return x.detach().cpu().double().numpy() if hasattr(x, "detach") else np.asarray(x, dtype=np.float64)


_ANNY_CACHE: list[Skeleton] = []


def _anny_skeleton() -> Skeleton:
    if not _ANNY_CACHE:
        import torch

        from splatwear.body import load_anny_model

        model = load_anny_model()
        with torch.no_grad():
            eye = torch.eye(4, dtype=model.template_vertices.dtype)[None, None].repeat(1, len(model.bone_labels), 1, 1)
            out = model(pose_parameters=eye)
        heads = out["rest_bone_heads"][0].double().numpy() @ ANNY_TO_WORLD.T
        verts = out["rest_vertices"][0].double().numpy() @ ANNY_TO_WORLD.T
        _ANNY_CACHE.append(Skeleton.from_rest(list(model.bone_labels), list(model.bone_parents), heads, verts))
    return _ANNY_CACHE[0]
