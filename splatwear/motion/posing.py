"""A small pose builder shared by the procedural clips and the MPFB walk cycle.

It accumulates per-bone ``local-ref`` deltas (our world axes) and root translations for T
frames, and solves legs/arms with the skeleton's two-bone IK so that feet land where asked.
"""

from __future__ import annotations

import numpy as np

from splatwear.motion.clip import MotionClip
from splatwear.motion.skeleton import Skeleton

__all__ = ["Poser", "LIMBS"]

# side → (upper, twist, lower, twist, end) bone names of each limb chain.
LIMBS = {
    "leg": lambda s: (f"upperleg01.{s}", f"upperleg02.{s}", f"lowerleg01.{s}", f"lowerleg02.{s}", f"foot.{s}"),
    "arm": lambda s: (f"upperarm01.{s}", f"upperarm02.{s}", f"lowerarm01.{s}", f"lowerarm02.{s}", f"wrist.{s}"),
}


class Poser:
    """Deltas (T,B,3,3) and root translation (T,3) under construction for ``skeleton``."""

    def __init__(self, skeleton: Skeleton, frames: int):
        self.skeleton = skeleton
        self.deltas = np.broadcast_to(np.eye(3), (frames, skeleton.num_bones, 3, 3)).copy()
        self.translation = np.zeros((frames, 3))

    def rotate(self, bone: str, rotation) -> None:
        """Left-compose ``rotation`` (T,3,3) or (3,3), world-aligned rest axes, onto ``bone``'s delta."""
        i = self.skeleton.index(bone)
        self.deltas[:, i] = np.asarray(rotation) @ self.deltas[:, i]

    def forward(self) -> tuple[np.ndarray, np.ndarray]:
        return self.skeleton.forward(self.deltas, self.translation)

    def rest_direction(self, start: str, end: str) -> np.ndarray:
        """Unit rest direction from bone ``start``'s head to bone ``end``'s head."""
        j = self.skeleton.rest_joints
        d = j[self.skeleton.index(end)] - j[self.skeleton.index(start)]
        return d / np.linalg.norm(d)

    def solve_limb(self, limb: str, side: str, target, end_world=None, hinge=(1.0, 0.0, 0.0), pole=None) -> None:
        """Place the head of the limb's end bone (ankle/wrist) at ``target`` (T,3) by two-bone IK.

        ``end_world`` (T,3,3): the end bone's world rotation (None keeps it rigid with the lower bone);
        ``hinge``: the rest-frame flexion axis of the knee/elbow; ``pole`` (T,3): where the
        knee/elbow should point (default: the avatar's forward for legs, backward for arms).
        """
        upper, twist_u, lower, twist_l, end = LIMBS[limb](side)
        sk = self.skeleton
        G, J = self.forward()
        if pole is None:
            forward = G[:, 0] @ np.array([0.0, 0.0, 1.0])
            pole = forward if limb == "leg" else -forward
        sk.two_bone_ik(G, J, upper, lower, end, target, hinge, pole)
        if end_world is not None:
            G[:, sk.index(end)] = end_world
        else:
            G[:, sk.index(end)] = G[:, sk.index(lower)] @ self.deltas[:, sk.index(end)]
        for name in (upper, twist_u, lower, twist_l, end):
            c = sk.index(name)
            p = sk.parents[c]
            self.deltas[:, c] = np.swapaxes(G[:, p], -1, -2) @ G[:, c]

    def ground(self, per_frame: bool = False, window: int | None = None, loop: bool = False, contact=None) -> None:
        """Shift the root vertically so the lowest sole point touches y = 0.

        Default: one offset for the whole clip. ``per_frame``: every frame (motions that never
        leave the floor). ``window`` (frames): the floor follows the lowest sole within a sliding
        window (a min filter, then a box filter of the same width for continuity), which keeps
        jumps shorter than the window and absorbs slow drifts of the source's floor contact
        (mocap skeletons have no sole thickness: feet hover or dip by centimetres). ``contact``
        (T,) bool: the lowest sole touches the floor in those frames, the correction is linearly
        interpolated between them (held before the first and after the last).
        """
        from scipy.ndimage import minimum_filter1d, uniform_filter1d

        G, J = self.forward()
        lowest = self.skeleton.soles(G, J)[..., 1].min(axis=1)
        if per_frame:
            floor = lowest
        elif contact is not None:
            frames = np.flatnonzero(contact)
            floor = np.interp(np.arange(len(lowest)), frames, lowest[frames])
        elif window is not None and window > 1 and len(lowest) > 1:
            mode = "wrap" if loop else "nearest"
            floor = uniform_filter1d(minimum_filter1d(lowest, window, mode=mode), window, mode=mode)
        else:
            floor = lowest.min()
        self.translation[:, 1] -= floor

    def clip(self, name: str, fps: float, loop: bool) -> MotionClip:
        return MotionClip(name, fps, self.deltas, self.translation, loop)
