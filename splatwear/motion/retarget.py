"""Joint-by-joint rotation transfer from a source skeleton onto anny (AMASS, BVH, DeepMimic).

Both sides use world-aligned joint frames, so each source joint's *world* rotation away from
its rest pose, ``H_src`` (converted into our axes), can drive the matching anny bone. The two
rest poses differ (source T-pose or arms-down, anny A-pose), so each mapped anny bone gets a
constant calibration ``Q_b``: the smallest rotation taking anny's rest segment direction (its
head to the head of the next mapped bone down the chain) onto the source's rest segment
direction. Then ``H_b = H_src · Q_b``; unmapped bones follow their parent (identity delta),
and the deltas are ``D_c = H_pᵀ H_c``. Twist about a segment is taken from the source as is.

The clip is then put into a canonical place: turned about the vertical so that frame 0 faces
+Z, moved so that frame 0's root is above the origin, and lifted so that the lowest sole point
within a sliding 1 s window touches the floor (see :meth:`Poser.ground`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from splatwear.motion.clip import MotionClip
from splatwear.motion.posing import Poser
from splatwear.core import rot_y, rotation_between
from splatwear.motion.skeleton import Skeleton

__all__ = ["BoneMap", "retarget", "GROUND_WINDOW_SECONDS"]

GROUND_WINDOW_SECONDS = 1.0  # the floor follows the lowest sole point within this sliding window


@dataclass(frozen=True)
class BoneMap:
    """anny ``bone`` ← source joint ``source`` (index); ``source_dir`` (3,) the source rest segment
    direction in our world (None: no calibration), ``end`` the anny bone ending the segment;
    or ``offset`` (3,3), the rest-frame calibration ``Q_b`` itself (:func:`rest_frame_offset`)."""

    bone: str
    source: int
    source_dir: tuple[float, float, float] | None = None
    end: str | None = None
    offset: np.ndarray | None = None


def _frame(primary, secondary) -> np.ndarray:
    """Orthonormal frame (3,3), columns: ``primary``, ``secondary`` made perpendicular to it, their
    cross product. A secondary (nearly) along the primary is replaced by the first of forward,
    up, left that is not."""
    p = np.asarray(primary, dtype=np.float64)
    p = p / np.linalg.norm(p)
    for s in (np.asarray(secondary, dtype=np.float64), np.eye(3)[2], np.eye(3)[1], np.eye(3)[0]):
        s = s - (s @ p) * p
        if np.linalg.norm(s) > 0.2:
            s = s / np.linalg.norm(s)
            return np.stack([p, s, np.cross(p, s)], axis=1)
    raise AssertionError("unreachable: forward, up and left cannot all be parallel to one direction")


def rest_frame_offset(source, target) -> np.ndarray:
    """``Q_b`` (3,3) taking the avatar's rest frame onto the source's: ``source`` and ``target``
    are (primary, secondary) direction pairs (3,) of the source's and the avatar's rest pose in
    our world; Q maps the avatar's primary onto the source's (swing) and its secondary into the
    plane of the source's (twist)."""
    return _frame(*source) @ _frame(*target).T


def retarget(
    skeleton: Skeleton,
    name: str,
    fps: float,
    source_world,
    root_position,
    bone_maps: list[BoneMap],
    loop: bool = False,
    contact=None,
    single_offset: bool = False,
) -> MotionClip:
    """Build a clip from source world rotations ``source_world`` (T,J,3,3) in our axes and the
    source root trajectory ``root_position`` (T,3), metres in our world (already scaled).

    Grounding: ``contact`` (T,) bool, the frames where the source's feet touch its floor: there
    the root is moved vertically so the lowest sole touches y = 0, between them the correction is
    interpolated; ``single_offset``: one offset for the clip (lowest sole of the clip on the
    floor); neither: the sliding-window floor (:meth:`Poser.ground`)."""
    source_world = np.asarray(source_world, dtype=np.float64)
    frames = len(source_world)
    world = np.broadcast_to(np.eye(3), (frames, skeleton.num_bones, 3, 3)).copy()
    mapped = {skeleton.index(m.bone): m for m in bone_maps}
    rest = skeleton.rest_joints
    for c in range(skeleton.num_bones):
        m = mapped.get(c)
        if m is None:
            if c > 0:
                world[:, c] = world[:, skeleton.parents[c]]
            continue
        calibration = np.eye(3) if m.offset is None else np.asarray(m.offset, dtype=np.float64)
        if m.offset is None and m.source_dir is not None and m.end is not None:
            anny_dir = rest[skeleton.index(m.end)] - rest[c]
            calibration = rotation_between(anny_dir, np.asarray(m.source_dir))
        world[:, c] = source_world[:, m.source] @ calibration
    # Canonical heading: frame 0's root forward (projected on the floor) becomes +Z.
    forward = world[0, 0] @ np.array([0.0, 0.0, 1.0])
    yaw = np.arctan2(forward[0], forward[2]) if np.hypot(forward[0], forward[2]) > 1e-6 else 0.0
    turn = rot_y(-yaw)
    world = turn @ world
    position = np.asarray(root_position, dtype=np.float64) @ turn.T
    translation = position - position[0]
    if loop and frames > 2:
        # Remove the horizontal drift per cycle so that the loop closes (the clip plays in place).
        seam = translation[-1] + (translation[-1] - translation[-2]) - translation[0]
        ramp = np.arange(frames)[:, None] / frames
        translation[:, [0, 2]] -= ramp * seam[[0, 2]]
    pose = Poser(skeleton, frames)
    pose.deltas = skeleton.local_from_global(world)
    pose.translation = translation
    if single_offset:
        pose.ground()
    elif contact is not None and np.any(contact):
        pose.ground(contact=np.asarray(contact, dtype=bool))
    else:
        pose.ground(window=max(1, int(round(GROUND_WINDOW_SECONDS * fps))), loop=loop)
    return pose.clip(name, fps, loop)
