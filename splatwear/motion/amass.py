"""AMASS-style ``.npz`` (SMPL/SMPL-H/SMPL-X axis-angle) onto anny, without any SMPL file.

Accepted keys: ``poses`` (T, 3·J) with J ≥ 22 (the first 22 joints are SMPL's body: pelvis,
hips, spine1, knees, spine2, ankles, spine3, feet, neck, collars, head, shoulders, elbows,
wrists), or ``root_orient`` (T,3) with ``pose_body`` (T,63); ``trans`` (T,3) metres; and
``mocap_framerate`` (or ``mocap_frame_rate``) in Hz. Rotations are local, relative to the parent,
in SMPL's world-aligned joint frames (canonical body: Y-up, facing +Z, left +X — our axes);
AMASS worlds are Z-up, so world quantities are turned by Rx(−90°) into ours.

SMPL's T-pose segment directions are taken as the canonical ones (legs straight down, arms
straight out along ±X, spine and neck up, feet forward and 20° down, toes forward; SMPL's
"foot" joint drives all five of anny's toes): without the SMPL files
the real per-subject directions are unknown, so constant limb offsets of a few degrees remain.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from splatwear.errors import InputError
from splatwear.motion.clip import MAX_ROOT_TRANSLATION, MotionClip
from splatwear.motion.retarget import BoneMap, retarget
from splatwear.core import rotvec_to_matrix
from splatwear.motion.skeleton import Skeleton

__all__ = ["load_amass", "SMPL_PARENTS", "SMPL_JOINTS"]

SMPL_JOINTS = (
    "pelvis", "left_hip", "right_hip", "spine1", "left_knee", "right_knee", "spine2", "left_ankle",
    "right_ankle", "spine3", "left_foot", "right_foot", "neck", "left_collar", "right_collar", "head",
    "left_shoulder", "right_shoulder", "left_elbow", "right_elbow", "left_wrist", "right_wrist",
)  # fmt: skip
SMPL_PARENTS = (-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19)

# AMASS world (Z-up) → ours (Y-up): (x, y, z) → (x, z, −y).
_Z_UP_TO_WORLD = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])

_UP, _DOWN = (0.0, 1.0, 0.0), (0.0, -1.0, 0.0)
_FOOT = (0.0, -0.34, 0.94)
_TOES = (0.0, -0.1, 1.0)


def _side_maps(side: str, sign: float, hip: int, knee: int, ankle: int, toes: int, collar: int, shoulder: int, elbow: int, wrist: int):
    out = (sign, 0.0, 0.0)
    return [
        BoneMap(f"upperleg01.{side}", hip, _DOWN, f"lowerleg01.{side}"),
        BoneMap(f"lowerleg01.{side}", knee, _DOWN, f"foot.{side}"),
        BoneMap(f"foot.{side}", ankle, _FOOT, f"toe3-1.{side}"),
        *(BoneMap(f"toe{k}-1.{side}", toes, _TOES, f"toe{k}-2.{side}") for k in range(1, 6)),
        BoneMap(f"clavicle.{side}", collar, out, f"upperarm01.{side}"),
        BoneMap(f"upperarm01.{side}", shoulder, out, f"lowerarm01.{side}"),
        BoneMap(f"lowerarm01.{side}", elbow, out, f"wrist.{side}"),
        BoneMap(f"wrist.{side}", wrist, out, f"finger3-1.{side}"),
    ]


SMPL_TO_ANNY = [
    BoneMap("root", 0),
    BoneMap("spine05", 3, _UP, "spine03"),
    BoneMap("spine03", 6, _UP, "spine01"),
    BoneMap("spine01", 9, _UP, "neck01"),
    BoneMap("neck01", 12, _UP, "head"),
    BoneMap("head", 15),
    *_side_maps("L", 1.0, 1, 4, 7, 10, 13, 16, 18, 20),
    *_side_maps("R", -1.0, 2, 5, 8, 11, 14, 17, 19, 21),
]


def _array(data, key: str, path: Path) -> np.ndarray:
    try:
        value = np.asarray(data[key], dtype=np.float64)
    except (ValueError, TypeError) as exc:
        raise InputError(path, f"key {key!r} is not a numeric array ({exc})") from None
    if not np.all(np.isfinite(value)):
        raise InputError(path, f"key {key!r} contains NaN or infinite values")
    return value


def load_amass(path, skeleton: Skeleton) -> MotionClip:
    """Load an AMASS-style ``.npz`` as a :class:`MotionClip` on ``skeleton`` (see module docs)."""
    path = Path(path)
    if not path.is_file():
        raise InputError(path, "file does not exist")
    try:
        data = np.load(path, allow_pickle=False)
        keys = set(data.files)
    except Exception as exc:  # zip/format errors of every kind
        raise InputError(path, f"not a readable .npz archive ({exc})") from None
    if "poses" in keys:
        poses = _array(data, "poses", path)
        if poses.ndim != 2 or poses.shape[1] < 66 or poses.shape[1] % 3:
            raise InputError(path, f"'poses' must have shape (T, 3·J) with J ≥ 22 joints, got {poses.shape}")
        poses = poses[:, :66]
    elif {"root_orient", "pose_body"} <= keys:
        root, body = _array(data, "root_orient", path), _array(data, "pose_body", path)
        if root.ndim != 2 or root.shape[1] != 3:
            raise InputError(path, f"'root_orient' must have shape (T, 3), got {root.shape}")
        if body.shape != (len(root), 63):
            raise InputError(path, f"'pose_body' must have shape ({len(root)}, 63), got {body.shape}")
        poses = np.concatenate([root, body], axis=1)
    else:
        raise InputError(path, f"missing key 'poses' (or 'root_orient' + 'pose_body'); found {sorted(keys)}")
    frames = len(poses)
    if frames < 1:
        raise InputError(path, "contains no frames")
    if "trans" not in keys:
        raise InputError(path, f"missing key 'trans'; found {sorted(keys)}")
    trans = _array(data, "trans", path)
    if trans.shape != (frames, 3):
        raise InputError(path, f"'trans' must have shape ({frames}, 3), got {trans.shape}")
    if np.abs(trans).max() > MAX_ROOT_TRANSLATION:
        raise InputError(path, f"'trans' reaches {np.abs(trans).max():.3g} m (> {MAX_ROOT_TRANSLATION:g} m): wrong units?")
    rate_key = next((k for k in ("mocap_framerate", "mocap_frame_rate") if k in keys), None)
    if rate_key is None:
        raise InputError(path, f"missing key 'mocap_framerate'; found {sorted(keys)}")
    fps = float(_array(data, rate_key, path).reshape(-1)[0])
    if not 0 < fps <= 10_000:
        raise InputError(path, f"'{rate_key}' must be a positive frame rate, got {fps}")
    if np.abs(poses).max() > 100.0:
        raise InputError(path, f"axis-angle values up to {np.abs(poses).max():.3g} rad: not axis-angle radians")

    local = rotvec_to_matrix(poses.reshape(frames, 22, 3))
    world = np.empty_like(local)
    for j, p in enumerate(SMPL_PARENTS):
        world[:, j] = local[:, j] if p < 0 else world[:, p] @ local[:, j]
    world = _Z_UP_TO_WORLD @ world  # canonical body = our axes, so only the world side turns
    position = trans @ _Z_UP_TO_WORLD.T
    return retarget(skeleton, path.stem, fps, world, position, SMPL_TO_ANNY, loop=False)
