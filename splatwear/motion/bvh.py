"""BVH motion capture (CMU skeleton names) retargeted onto anny.

A BVH file is a joint hierarchy (``ROOT``/``JOINT`` with ``OFFSET`` from the parent and
``CHANNELS``; ``End Site`` leaves) followed by ``MOTION``: ``Frames: N``, ``Frame Time: dt`` and N
lines of channel values (positions in the file's units, rotations in degrees). A joint's local
rotation is the product of its rotation channels in the order listed (``Zrotation Yrotation
Xrotation`` → Rz·Ry·Rx); its world rotation is the parent's times its own; at rest every
rotation is identity and the joint frames are world-aligned.

The source's axes come from its rest pose: up is +Y (the BVH convention), the avatar's left
points from RightUpLeg to LeftUpLeg, forward = left × up. Positions are scaled by anny's
hip height over the source's (rest hips above the lowest joint or End Site), so any unit works.
A leading reference-pose frame (a > 60° one-step jump, common in CMU conversions) is dropped.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from splatwear.errors import InputError
from splatwear.motion.clip import MotionClip
from splatwear.motion.retarget import BoneMap, retarget
from splatwear.motion.rotations import angle_between_rotations, axis_angle
from splatwear.motion.skeleton import Skeleton

__all__ = ["BvhJoint", "BvhMotion", "parse_bvh", "load_bvh", "CMU_TO_ANNY"]

# anny bone ← (CMU joint, CMU joint whose rest head ends the segment, anny bone ending it)
CMU_TO_ANNY = [
    ("root", "Hips", None, None),
    ("spine05", "LowerBack", "Spine", "spine03"),
    ("spine03", "Spine", "Spine1", "spine01"),
    ("spine01", "Spine1", None, None),
    ("neck01", "Neck", "Neck1", "neck03"),
    ("neck03", "Neck1", "Head", "head"),
    ("head", "Head", None, None),
] + [  # toes follow the foot: CMU ToeBase rotations are too jittery (> 30° per 1/40 s)
    row
    for side, cmu, short in (("L", "Left", "L"), ("R", "Right", "R"))
    for row in (
        (f"upperleg01.{side}", f"{cmu}UpLeg", f"{cmu}Leg", f"lowerleg01.{side}"),
        (f"lowerleg01.{side}", f"{cmu}Leg", f"{cmu}Foot", f"foot.{side}"),
        (f"foot.{side}", f"{cmu}Foot", f"{cmu}ToeBase", f"toe3-1.{side}"),
        (f"clavicle.{side}", f"{cmu}Shoulder", f"{cmu}Arm", f"upperarm01.{side}"),
        (f"upperarm01.{side}", f"{cmu}Arm", f"{cmu}ForeArm", f"lowerarm01.{side}"),
        (f"lowerarm01.{side}", f"{cmu}ForeArm", f"{cmu}Hand", f"wrist.{side}"),
        (f"wrist.{side}", f"{cmu}Hand", f"{short}Fingers", f"finger3-1.{side}"),
    )
]
REQUIRED_JOINTS = ("Hips", "LeftUpLeg", "LeftLeg", "LeftFoot", "RightUpLeg", "RightLeg", "RightFoot",
                   "LeftArm", "LeftForeArm", "RightArm", "RightForeArm")  # fmt: skip

_CHANNELS = {f"{a}{k}" for a in "xyz" for k in ("position", "rotation")}
_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}


@dataclass
class BvhJoint:
    name: str
    parent: int
    offset: np.ndarray
    channels: list[str] = field(default_factory=list)
    channel_start: int = 0


@dataclass
class BvhMotion:
    """A parsed BVH: joints (hierarchy order, parents first), frame time (s), values (T, C)."""

    joints: list[BvhJoint]
    frame_time: float
    values: np.ndarray
    end_sites: list[tuple[int, np.ndarray]] = field(default_factory=list)  # (joint, offset) of leaves

    def index(self, name: str) -> int | None:
        return next((i for i, j in enumerate(self.joints) if j.name == name), None)

    def rest_positions(self) -> np.ndarray:
        out = np.zeros((len(self.joints), 3))
        for i, j in enumerate(self.joints):
            out[i] = j.offset + (out[j.parent] if j.parent >= 0 else 0.0)
        return out

    def lowest_rest_point(self) -> float:
        """Lowest y of the rest skeleton, End Sites (toe tips) included."""
        rest = self.rest_positions()
        ends = [rest[j][1] + offset[1] for j, offset in self.end_sites]
        return float(min([rest[:, 1].min(), *ends]))

    def world_rotations(self) -> np.ndarray:
        """(T,J,3,3) world rotations away from the rest pose, in the file's axes."""
        frames = len(self.values)
        world = np.empty((frames, len(self.joints), 3, 3))
        for i, j in enumerate(self.joints):
            local = np.broadcast_to(np.eye(3), (frames, 3, 3)).copy()
            for k, channel in enumerate(j.channels):
                if channel.endswith("rotation"):
                    angle = np.radians(self.values[:, j.channel_start + k])
                    local = local @ axis_angle(_AXES[channel[0].upper()], angle)
            world[:, i] = local if j.parent < 0 else world[:, j.parent] @ local
        return world

    def root_positions(self) -> np.ndarray:
        """(T,3) root position: its rest offset plus its position channels, file units and axes."""
        root = self.joints[0]
        pos = np.broadcast_to(root.offset, (len(self.values), 3)).copy()
        for k, channel in enumerate(root.channels):
            if channel.endswith("position"):
                pos[:, "XYZ".index(channel[0].upper())] = self.values[:, root.channel_start + k]
        return pos


def parse_bvh(path) -> BvhMotion:
    """Parse ``path``; malformed files raise :class:`InputError` naming the line and the problem."""
    path = Path(path)
    if not path.is_file():
        raise InputError(path, "file does not exist")
    try:
        lines = path.read_text(errors="strict").splitlines()
    except (UnicodeDecodeError, OSError) as exc:
        raise InputError(path, f"cannot read as text ({exc})") from None
    tokens = [(n + 1, tok) for n, line in enumerate(lines) for tok in line.split()]
    pos = 0

    def take(what: str):
        nonlocal pos
        if pos >= len(tokens):
            raise InputError(path, f"unexpected end of file, expected {what}")
        pos += 1
        return tokens[pos - 1]

    def number(what: str) -> float:
        line, tok = take(what)
        try:
            value = float(tok)
        except ValueError:
            raise InputError(path, f"line {line}: expected {what}, got {tok!r}") from None
        if not np.isfinite(value):
            raise InputError(path, f"line {line}: {what} is not finite ({tok})")
        return value

    def expect(word: str) -> None:
        line, tok = take(word)
        if tok.upper() != word.upper():
            raise InputError(path, f"line {line}: expected {word!r}, got {tok!r}")

    expect("HIERARCHY")
    joints: list[BvhJoint] = []
    end_sites: list[tuple[int, np.ndarray]] = []
    channel_count = 0

    def joint(name: str, parent: int) -> None:
        nonlocal channel_count
        expect("{")
        expect("OFFSET")
        offset = np.array([number("OFFSET x"), number("OFFSET y"), number("OFFSET z")])
        expect("CHANNELS")
        line, tok = take("channel count")
        if not tok.isdigit():
            raise InputError(path, f"line {line}: expected a channel count, got {tok!r}")
        channels = [take("channel name")[1] for _ in range(int(tok))]
        for ch in channels:
            if ch.lower() not in _CHANNELS:
                raise InputError(path, f"line {line}: unknown channel {ch!r} of joint {name!r}")
        joints.append(BvhJoint(name, parent, offset, channels, channel_count))
        channel_count += len(channels)
        me = len(joints) - 1
        while True:
            line, tok = take("JOINT, End Site or }")
            if tok == "}":
                return
            if tok == "JOINT":
                joint(take("joint name")[1], me)
            elif tok == "End":
                expect("Site")
                expect("{")
                expect("OFFSET")
                end_sites.append((me, np.array([number(f"End Site OFFSET {axis}") for axis in "xyz"])))
                expect("}")
            else:
                raise InputError(path, f"line {line}: unexpected {tok!r} in joint {name!r}")

    expect("ROOT")
    joint(take("joint name")[1], -1)
    expect("MOTION")
    expect("Frames:")
    frames = number("the frame count")
    expect("Frame")
    expect("Time:")
    frame_time = number("the frame time")
    if frames < 1 or frames != int(frames):
        raise InputError(path, f"'Frames: {frames:g}' must be a positive integer")
    if not frame_time > 0:
        raise InputError(path, f"'Frame Time: {frame_time:g}' must be positive")
    rest = tokens[pos:]
    needed = int(frames) * channel_count
    if len(rest) != needed:
        raise InputError(
            path, f"MOTION holds {len(rest)} values, expected {int(frames)} frames × {channel_count} channels = {needed}"
        )
    try:
        values = np.array([float(t) for _, t in rest], dtype=np.float64).reshape(int(frames), channel_count)
    except ValueError:
        bad = next((line, t) for line, t in rest if not _is_float(t))
        raise InputError(path, f"line {bad[0]}: {bad[1]!r} is not a number") from None
    if not np.all(np.isfinite(values)):
        raise InputError(path, "MOTION contains NaN or infinite values")
    return BvhMotion(joints, frame_time, values, end_sites)


def _is_float(token: str) -> bool:
    try:
        float(token)
        return True
    except ValueError:
        return False


_REFERENCE_JUMP = np.radians(60.0)  # a first-frame jump this large is not motion but a reference pose


def _drop_reference_frame(motion: BvhMotion) -> None:
    """Many CMU conversions start with a reference (near-rest) pose before the capture proper;
    a joint turning by more than 60° in one frame step from it is not motion, so drop it."""
    if len(motion.values) < 3:
        return
    first_two = BvhMotion(motion.joints, motion.frame_time, motion.values[:2], motion.end_sites).world_rotations()
    if angle_between_rotations(first_two[0], first_two[1]).max() > _REFERENCE_JUMP:
        motion.values = motion.values[1:]


def load_bvh(path, skeleton: Skeleton) -> MotionClip:
    """Load a CMU-named BVH file as a :class:`MotionClip` on ``skeleton`` (see module docs)."""
    motion = parse_bvh(path)
    path = Path(path)
    _drop_reference_frame(motion)
    missing = [name for name in REQUIRED_JOINTS if motion.index(name) is None]
    if missing:
        names = ", ".join(j.name for j in motion.joints[:12])
        raise InputError(path, f"unknown skeleton: missing CMU joint(s) {', '.join(missing)} (file has {names}, ...)")
    rest = motion.rest_positions()
    left = rest[motion.index("LeftUpLeg")] - rest[motion.index("RightUpLeg")]
    up = np.array([0.0, 1.0, 0.0])
    left = left - (left @ up) * up
    if np.linalg.norm(left) < 1e-9:
        raise InputError(path, "LeftUpLeg and RightUpLeg rest at the same place: cannot tell left from right")
    left /= np.linalg.norm(left)
    axes = np.stack([left, up, np.cross(left, up)])  # rows: source directions of our X, Y, Z
    source_height = rest[0, 1] - motion.lowest_rest_point()
    if source_height <= 0:
        raise InputError(path, "the rest skeleton has no height (hips at the level of the feet)")
    scale = skeleton.leg_length() / source_height
    world = axes @ motion.world_rotations() @ axes.T
    position = motion.root_positions() @ axes.T * scale
    maps = []
    for bone, joint, end_joint, end_bone in CMU_TO_ANNY:
        j = motion.index(joint)
        if j is None:
            continue
        direction = None
        e = motion.index(end_joint) if end_joint else None
        d = None if e is None else axes @ (rest[e] - rest[j])
        if d is not None and np.linalg.norm(d) > 1e-6 * source_height:
            direction = tuple(d / np.linalg.norm(d))
        maps.append(BoneMap(bone, j, direction, end_bone if direction is not None else None))
    fps = 1.0 / motion.frame_time
    if abs(fps - round(fps)) < 1e-3 * fps:  # frame times are written rounded (.0083333 → 120 Hz)
        fps = float(round(fps))
    return retarget(skeleton, path.stem, fps, world, position, maps, loop=False)
