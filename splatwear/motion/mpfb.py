"""anny's bundled MPFB walk cycle, played with a two-bone IK for its limbs.

The file (``anny/data/mpfb2/walkcycles/*.json``) is a Blender action: per bone, per channel
(``location``, ``rotation_euler`` XYZ, ``scale``), Bézier keyframes at Blender frames 0…40 (one
gait cycle; frame 40 repeats frame 0; played at 24 fps, Blender's default). Pose-bone values
are relative to the bone's rest frame ``B`` (Blender's head/tail/roll frame, from anny's MPFB rig
file): a rotation E becomes the world-aligned delta ``B E Bᵀ``, a location l the displacement
``B l``. The limbs are driven by IK helper bones absent from anny:

- ``{left,right}_foot_ik`` (unparented, rest frame = the foot's): the ankle goes to its head and
  the foot takes its rotation; the leg is solved by two-bone IK, knee towards the front;
- ``{left,right}_hand_ik`` (moving with the root, rest frame = the wrist's): the wrist goes to its
  head, the hand takes its rotation; elbows point backwards;
- the ``*_knee_ik`` / ``*_elbow_ik`` pole targets are not used (natural poles instead).

The action walks forward 0.785 m per cycle; that drift is removed (root and foot targets alike),
so the clip walks in place and loops. Each frame is then grounded (lowest sole on y = 0).
"""

from __future__ import annotations

import functools
import json
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from splatwear.errors import InputError
from splatwear.motion.clip import MotionClip
from splatwear.motion.posing import Poser
from splatwear.core import rotation_between
from splatwear.motion.skeleton import ANNY_TO_WORLD, Skeleton

__all__ = ["load_mpfb_walk", "walkcycle_path", "BLENDER_FPS"]

BLENDER_FPS = 24.0
_BEZIER_SAMPLES = 48


def walkcycle_path() -> Path:
    import anny

    found = sorted((Path(anny.__file__).parent / "data" / "mpfb2" / "walkcycles").glob("*.json"))
    if not found:
        raise InputError(Path(anny.__file__).parent / "data/mpfb2/walkcycles", "anny ships no MPFB walk cycle here")
    return found[0]


@functools.lru_cache(maxsize=None)
def _rig(name: str) -> dict:
    import anny

    path = Path(anny.__file__).parent / "data" / "mpfb2" / "rigs" / "standard" / f"rig.{name}.json"
    if not path.is_file():
        raise InputError(path, "MPFB rig named by the walk cycle is missing")
    return json.loads(path.read_text())


def _rest_frame(rig: dict, bone: str) -> np.ndarray:
    """Blender's rest orientation of ``bone`` (columns: its local axes) in our world axes."""
    info = rig[bone]
    head = np.asarray(info["head"]["default_position"])
    tail = np.asarray(info["tail"]["default_position"])
    y = (tail - head) / np.linalg.norm(tail - head)
    align = rotation_between(np.array([0.0, 1.0, 0.0]), y)
    roll = Rotation.from_rotvec(y * float(info.get("roll", 0.0))).as_matrix()
    return ANNY_TO_WORLD @ roll @ align


def _fcurve(keys: dict, channel: str, component: int, frames: np.ndarray, period: float) -> np.ndarray | None:
    """Evaluate one Bézier F-curve component at Blender ``frames`` (None if not animated).

    A curve whose keys stop before the cycle's end frame ``period`` is closed periodically with
    its first key (so that the loop has no jump)."""
    points = []
    for k in sorted(keys, key=float):
        entry = keys[k].get(channel)
        if entry is None:
            continue
        meta = entry["metadata"][component]
        points.append((float(k), float(entry["values"][component]), meta["handle_left"], meta["handle_right"]))
    if not points:
        return None
    if len(points) == 1:
        return np.full(len(frames), points[0][1])
    if points[-1][0] < period:
        t0, v0, left, right = points[0]
        points.append((t0 + period, v0, [left[0] + period, left[1]], [right[0] + period, right[1]]))
    xs, ys = [], []
    s = np.linspace(0.0, 1.0, _BEZIER_SAMPLES)[:, None]
    for (t0, v0, _, right), (t1, v1, left, _) in zip(points[:-1], points[1:]):
        p = np.array([[t0, v0], right, left, [t1, v1]], dtype=np.float64)
        # Clamp handles inside the segment so that x(s) is monotonic, as Blender does.
        p[1, 0] = np.clip(p[1, 0], t0, t1)
        p[2, 0] = np.clip(p[2, 0], t0, t1)
        curve = (1 - s) ** 3 * p[0] + 3 * (1 - s) ** 2 * s * p[1] + 3 * (1 - s) * s**2 * p[2] + s**3 * p[3]
        xs.append(curve[:, 0])
        ys.append(curve[:, 1])
    return np.interp(frames, np.concatenate(xs), np.concatenate(ys))


def _channel(animation: dict, bone: str, channel: str, frames: np.ndarray, default: float, period: float) -> np.ndarray:
    keys = animation.get(bone, {})
    out = np.full((len(frames), 3), default)
    for c in range(3):
        values = _fcurve(keys, channel, c, frames, period)
        if values is not None:
            out[:, c] = values
    return out


def _euler(values: np.ndarray) -> np.ndarray:
    """Blender XYZ Euler angles (T,3) → rotation matrices Rz·Ry·Rx (T,3,3)."""
    return Rotation.from_euler("xyz", values).as_matrix()  # extrinsic x, y, z = Rz Ry Rx


def load_mpfb_walk(skeleton: Skeleton, fps: float = 40.0, path=None) -> MotionClip:
    """The MPFB walk cycle as a looping in-place clip on ``skeleton`` at ``fps``."""
    path = Path(path) if path is not None else walkcycle_path()
    try:
        data = json.loads(path.read_text())
        animation = data["animation_data"]
        rig = _rig(data["metadata"]["rig"])
    except (OSError, json.JSONDecodeError, KeyError, TypeError) as exc:
        raise InputError(path, f"not an MPFB walk cycle ({exc})") from None
    last = max(float(k) for keys in animation.values() for k in keys)
    count = max(2, int(round(last / BLENDER_FPS * fps)))
    frames = np.arange(count) * (last / count)  # one cycle, the seam excluded
    pose = Poser(skeleton, count)
    frame = {bone: _rest_frame(rig, bone) for bone in rig if bone in skeleton.names}
    fk_bones = [b for b in animation if b in frame and not b.startswith("toe")]
    for bone in fk_bones:
        B = frame[bone]
        pose.rotate(bone, B @ _euler(_channel(animation, bone, "rotation_euler", frames, 0.0, last)) @ B.T)
    # The toes bone of the no-toes rig drives every toe's first joint.
    for side in ("L", "R"):
        name = f"toe1-1.{side}"
        if name in animation:
            B = frame[name]
            bend = B @ _euler(_channel(animation, name, "rotation_euler", frames, 0.0, last)) @ B.T
            for k in range(1, 6):
                pose.rotate(f"toe{k}-1.{side}", bend)
    # Root displacement, and the forward drift it shares with the (world-space) foot targets.
    root_move = _channel(animation, "root", "location", frames, 0.0, last) @ frame["root"].T
    ends = _channel(animation, "root", "location", np.array([0.0, last]), 0.0, last) @ frame["root"].T
    drift_per_frame = (ends[1] - ends[0]) / last
    drift_per_frame[1] = 0.0
    drift = frames[:, None] * drift_per_frame
    pose.translation = root_move - drift
    G, J = pose.forward()
    root_world = G[:, 0]
    rest = skeleton.rest_joints
    for side, word in (("L", "left"), ("R", "right")):
        foot = frame[f"foot.{side}"]
        loc = _channel(animation, f"{word}_foot_ik", "location", frames, 0.0, last)
        rot = _euler(_channel(animation, f"{word}_foot_ik", "rotation_euler", frames, 0.0, last))
        target = rest[skeleton.index(f"foot.{side}")] + loc @ foot.T - drift
        pose.solve_limb("leg", side, target, end_world=foot @ rot @ foot.T)
        wrist = frame[f"wrist.{side}"]
        loc = _channel(animation, f"{word}_hand_ik", "location", frames, 0.0, last)
        rot = _euler(_channel(animation, f"{word}_hand_ik", "rotation_euler", frames, 0.0, last))
        local = rest[skeleton.index(f"wrist.{side}")] + loc @ wrist.T - rest[0]
        target = J[:, 0] + np.einsum("tij,tj->ti", root_world, local)
        arm = pose.rest_direction(f"upperarm01.{side}", f"lowerarm01.{side}")
        hinge = np.cross(arm, np.array([0.0, 0.0, 1.0]))
        pose.solve_limb("arm", side, target, end_world=root_world @ wrist @ rot @ wrist.T, hinge=hinge / np.linalg.norm(hinge))
    # Walking always has a foot on the floor: lift or lower each frame so the lower sole touches it
    # (the action's stance feet drift by a few cm vertically once its IK frames are guessed).
    pose.ground(per_frame=True)
    return pose.clip("mpfb_walk", fps, loop=True)
