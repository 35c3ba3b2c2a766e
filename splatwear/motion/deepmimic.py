"""DeepMimic humanoid clips (the JSON ``.txt`` motions bundled with pybullet) onto anny.

Format: ``{"Loop": "wrap" | "none", "Frames": [[dt, root xyz, root quat, chest quat, neck quat,
r_hip quat, r_knee angle, r_ankle quat, r_shoulder quat, r_elbow angle, l_hip quat, l_knee angle,
l_ankle quat, l_shoulder quat, l_elbow angle], ...]}`` — 44 numbers a frame, quaternions
(w, x, y, z), angles in radians, ``dt`` the seconds to the next frame. The humanoid's world is
Y-up, it faces +X with its right side at +Z; knees and elbows are hinges about +Z; in the rest
pose the arms hang straight down and all joint frames are world-aligned. Rotations are local
(parent-relative); world rotations are their products down the chain.

Reading these files needs nothing but ``json``; pybullet (an optional extra) only *ships* them.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from splatwear.errors import InputError
from splatwear.motion.clip import MAX_ROOT_TRANSLATION, MotionClip
from splatwear.motion.retarget import BoneMap, retarget
from splatwear.core import axis_angle, quat_to_matrix
from splatwear.motion.skeleton import Skeleton

__all__ = ["load_deepmimic", "DEEPMIMIC_JOINTS", "FRAME_SIZE"]

# (name, parent, kind) in frame order after dt and the root position; kind = quat or hinge.
DEEPMIMIC_JOINTS = (
    ("root", -1, "quat"),
    ("chest", 0, "quat"),
    ("neck", 1, "quat"),
    ("right_hip", 0, "quat"),
    ("right_knee", 3, "hinge"),
    ("right_ankle", 4, "quat"),
    ("right_shoulder", 1, "quat"),
    ("right_elbow", 6, "hinge"),
    ("left_hip", 0, "quat"),
    ("left_knee", 8, "hinge"),
    ("left_ankle", 9, "quat"),
    ("left_shoulder", 1, "quat"),
    ("left_elbow", 11, "hinge"),
)
FRAME_SIZE = 1 + 3 + sum(4 if kind == "quat" else 1 for _, _, kind in DEEPMIMIC_JOINTS)  # 44

# DeepMimic world → ours: forward +X → +Z, right +Z → −X, up stays.
_TO_WORLD = np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])
_DOWN, _UP = (0.0, -1.0, 0.0), (0.0, 1.0, 0.0)
_FOOT = (0.0, -0.3, 0.95)  # ankle → toes, forward and a little down (the humanoid's foot box)

DEEPMIMIC_TO_ANNY = [
    BoneMap("root", 0),
    BoneMap("spine03", 1, _UP, "neck01"),
    BoneMap("neck01", 2, _UP, "head"),
] + [
    m
    for side, hip in (("R", 3), ("L", 8))
    for m in (
        BoneMap(f"upperleg01.{side}", hip, _DOWN, f"lowerleg01.{side}"),
        BoneMap(f"lowerleg01.{side}", hip + 1, _DOWN, f"foot.{side}"),
        BoneMap(f"foot.{side}", hip + 2, _FOOT, f"toe3-1.{side}"),
        BoneMap(f"upperarm01.{side}", hip + 3, _DOWN, f"lowerarm01.{side}"),
        BoneMap(f"lowerarm01.{side}", hip + 4, _DOWN, f"wrist.{side}"),
    )
]


def load_deepmimic(path, skeleton: Skeleton) -> MotionClip:
    """Load a DeepMimic humanoid clip as a :class:`MotionClip` on ``skeleton`` (see module docs).

    ``"Loop": "wrap"`` clips loop: their last frame (a copy of the first pose) is dropped and the
    root's horizontal drift per cycle removed, so they play in place.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(path, "file does not exist")
    try:
        data = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise InputError(path, f"not valid JSON ({exc})") from None
    if not isinstance(data, dict) or "Frames" not in data:
        raise InputError(path, "missing key 'Frames' (a DeepMimic motion is {\"Loop\": ..., \"Frames\": [...]})")
    loop_mode = data.get("Loop", "none")
    if loop_mode not in ("wrap", "none"):
        raise InputError(path, f"'Loop' must be 'wrap' or 'none', got {loop_mode!r}")
    try:
        frames = np.asarray(data["Frames"], dtype=np.float64)
    except (ValueError, TypeError):
        raise InputError(path, f"'Frames' must be a list of frames of {FRAME_SIZE} numbers each") from None
    if frames.ndim != 2 or frames.shape[1] != FRAME_SIZE or len(frames) < 2:
        raise InputError(path, f"'Frames' must have shape (T ≥ 2, {FRAME_SIZE}), got {frames.shape}")
    if not np.all(np.isfinite(frames)):
        raise InputError(path, "'Frames' contains NaN or infinite values")
    dt = frames[:-1, 0]  # the last frame's duration is unused (often 0)
    if not np.all(dt > 0):
        raise InputError(path, "frame durations (the first number of each frame) must be positive")
    if np.ptp(dt) > 1e-3 * dt.mean():
        raise InputError(path, f"frame durations vary ({dt.min():.4g}–{dt.max():.4g} s); only uniform clips are supported")
    if np.abs(frames[:, 1:4]).max() > MAX_ROOT_TRANSLATION:
        raise InputError(path, f"root position reaches {np.abs(frames[:, 1:4]).max():.3g} m (> {MAX_ROOT_TRANSLATION:g} m)")
    loop = loop_mode == "wrap"
    if loop:
        frames = frames[:-1]
    count = len(frames)
    local = np.empty((count, len(DEEPMIMIC_JOINTS), 3, 3))
    col = 4
    for j, (name, _, kind) in enumerate(DEEPMIMIC_JOINTS):
        if kind == "quat":
            q = frames[:, col : col + 4]
            norm = np.linalg.norm(q, axis=1)
            if np.any(norm < 1e-6):
                raise InputError(path, f"joint {name!r}: zero quaternion in frame {int(np.argmin(norm))}")
            local[:, j] = quat_to_matrix(q)
            col += 4
        else:
            local[:, j] = axis_angle((0.0, 0.0, 1.0), frames[:, col])
            col += 1
    world = np.empty_like(local)
    for j, (_, parent, _) in enumerate(DEEPMIMIC_JOINTS):
        world[:, j] = local[:, j] if parent < 0 else world[:, parent] @ local[:, j]
    world = _TO_WORLD @ world @ _TO_WORLD.T
    position = frames[:, 1:4] @ _TO_WORLD.T
    return retarget(skeleton, path.stem, 1.0 / float(dt.mean()), world, position, DEEPMIMIC_TO_ANNY, loop=loop)
