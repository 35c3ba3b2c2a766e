"""BVH motion capture retargeted onto anny, joints found by role (any common naming family).

A BVH file is a joint hierarchy (``ROOT``/``JOINT`` with ``OFFSET`` from the parent and
``CHANNELS``; ``End Site`` leaves) followed by ``MOTION``: ``Frames: N``, ``Frame Time: dt`` and N
lines of channel values (positions in the file's units, rotations in degrees). A joint's local
rotation is the product of its rotation channels in the order listed (``Zrotation Yrotation
Xrotation`` → Rz·Ry·Rx); its world rotation is the parent's times its own; at rest every
rotation is identity and the joint frames are world-aligned.

Joints are found by role (:mod:`splatwear.motion.joint_roles`: CMU, Mixamo, ``UpperArm_L``,
Blender ``upper_arm.L``, SMPL ``L_Hip`` names, or a ``joint_map`` file). The source's axes come
from its rest pose: up is +Y (the BVH convention), the avatar's left points from the right thigh
to the left thigh, forward = left × up. Root positions are scaled by anny's hip height over the
source's (rest hips above the lowest joint or End Site), so any unit works; the unit that makes
the source an adult (m, cm, mm or inches) is reported.
A leading reference-pose frame (a > 60° one-step jump, common in CMU conversions) is dropped.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from splatwear.errors import InputError
from splatwear.motion.clip import MotionClip
from splatwear.motion.joint_roles import REQUIRED_ROLES, SIDES, find_roles, read_joint_map
from splatwear.motion.retarget import BoneMap, retarget
from splatwear.core import angle_between_rotations, axis_angle
from splatwear.motion.skeleton import Skeleton

__all__ = ["BvhJoint", "BvhMotion", "parse_bvh", "load_bvh", "detect_units", "LIMB_BONES"]

# anny bone ← source role, and the (source role, anny bone) pair ending the segment, for the
# rest-pose calibration. Toes follow the foot: toe rotations of mocap are too jittery (CMU's
# > 30° per 1/40 s), the toe only gives the foot's direction.
LIMB_BONES = [
    (bone, role, end_role, end_bone)
    for side in SIDES
    for bone, role, end_role, end_bone in (
        (f"upperleg01.{side}", f"thigh.{side}", f"shin.{side}", f"lowerleg01.{side}"),
        (f"lowerleg01.{side}", f"shin.{side}", f"foot.{side}", f"foot.{side}"),
        (f"foot.{side}", f"foot.{side}", f"toe.{side}", f"toe3-1.{side}"),
        (f"clavicle.{side}", f"shoulder.{side}", f"upper_arm.{side}", f"upperarm01.{side}"),
        (f"upperarm01.{side}", f"upper_arm.{side}", f"forearm.{side}", f"lowerarm01.{side}"),
        (f"lowerarm01.{side}", f"forearm.{side}", f"hand.{side}", f"wrist.{side}"),
        (f"wrist.{side}", f"hand.{side}", None, f"finger3-1.{side}"),
    )
]
SPINE_BONES = ("spine05", "spine03", "spine01")  # anny bones the source spine chain drives
NECK_BONES = ("neck01", "neck03")
# metres per unit, and the rest hip height (above the feet) of an adult in metres
UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254}
ADULT_HIP_HEIGHT = 0.9

log = logging.getLogger(__name__)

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
    reader = _BvhReader(path, [(n + 1, tok) for n, line in enumerate(lines) for tok in line.split()])
    reader.expect("HIERARCHY")
    reader.expect("ROOT")
    reader.joint(reader.take("joint name")[1], -1)
    frame_time, values = reader.motion()
    return BvhMotion(reader.joints, frame_time, values, reader.end_sites)


class _BvhReader:
    """A cursor over a BVH file's (line number, token) pairs; each read names what it expected."""

    def __init__(self, path: Path, tokens: list[tuple[int, str]]):
        self.path, self.tokens, self.pos = path, tokens, 0
        self.joints: list[BvhJoint] = []
        self.end_sites: list[tuple[int, np.ndarray]] = []
        self.channel_count = 0

    def take(self, what: str) -> tuple[int, str]:
        if self.pos >= len(self.tokens):
            raise InputError(self.path, f"unexpected end of file, expected {what}")
        self.pos += 1
        return self.tokens[self.pos - 1]

    def number(self, what: str) -> float:
        line, tok = self.take(what)
        try:
            value = float(tok)
        except ValueError:
            raise InputError(self.path, f"line {line}: expected {what}, got {tok!r}") from None
        if not np.isfinite(value):
            raise InputError(self.path, f"line {line}: {what} is not finite ({tok})")
        return value

    def expect(self, word: str) -> None:
        line, tok = self.take(word)
        if tok.upper() != word.upper():
            raise InputError(self.path, f"line {line}: expected {word!r}, got {tok!r}")

    def joint(self, name: str, parent: int) -> None:
        """A joint's block (offset, channels, children, end sites), recursively."""
        self.expect("{")
        self.expect("OFFSET")
        offset = np.array([self.number("OFFSET x"), self.number("OFFSET y"), self.number("OFFSET z")])
        self.expect("CHANNELS")
        line, tok = self.take("channel count")
        if not tok.isdigit():
            raise InputError(self.path, f"line {line}: expected a channel count, got {tok!r}")
        channels = [self.take("channel name")[1] for _ in range(int(tok))]
        for ch in channels:
            if ch.lower() not in _CHANNELS:
                raise InputError(self.path, f"line {line}: unknown channel {ch!r} of joint {name!r}")
        self.joints.append(BvhJoint(name, parent, offset, channels, self.channel_count))
        self.channel_count += len(channels)
        me = len(self.joints) - 1
        while True:
            line, tok = self.take("JOINT, End Site or }")
            if tok == "}":
                return
            if tok == "JOINT":
                self.joint(self.take("joint name")[1], me)
            elif tok == "End":
                self.expect("Site")
                self.expect("{")
                self.expect("OFFSET")
                self.end_sites.append((me, np.array([self.number(f"End Site OFFSET {axis}") for axis in "xyz"])))
                self.expect("}")
            else:
                raise InputError(self.path, f"line {line}: unexpected {tok!r} in joint {name!r}")

    def motion(self) -> tuple[float, np.ndarray]:
        """The MOTION section: (frame time s, values (frames, channels) float64)."""
        path = self.path
        self.expect("MOTION")
        self.expect("Frames:")
        frames = self.number("the frame count")
        self.expect("Frame")
        self.expect("Time:")
        frame_time = self.number("the frame time")
        if frames < 1 or frames != int(frames):
            raise InputError(path, f"'Frames: {frames:g}' must be a positive integer")
        if not frame_time > 0:
            raise InputError(path, f"'Frame Time: {frame_time:g}' must be positive")
        rest = self.tokens[self.pos :]
        needed = int(frames) * self.channel_count
        if len(rest) != needed:
            raise InputError(
                path, f"MOTION holds {len(rest)} values, expected {int(frames)} frames × {self.channel_count} channels = {needed}"
            )
        try:
            values = np.array([float(t) for _, t in rest], dtype=np.float64).reshape(int(frames), self.channel_count)
        except ValueError:
            bad = next((line, t) for line, t in rest if not _is_float(t))
            raise InputError(path, f"line {bad[0]}: {bad[1]!r} is not a number") from None
        if not np.all(np.isfinite(values)):
            raise InputError(path, "MOTION contains NaN or infinite values")
        return frame_time, values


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


def detect_units(hip_height: float) -> tuple[str, float]:
    """The unit (name, metres per unit) that makes a rest hip height (hips above the lowest
    point, file units) closest to an adult's, from :data:`UNITS`."""
    return min(UNITS.items(), key=lambda u: abs(np.log(hip_height * u[1] / ADULT_HIP_HEIGHT)))


def _segment_end(motion: BvhMotion, rest: np.ndarray, joint: int, end: int | None, min_length: float) -> np.ndarray | None:
    """Rest position ending the segment of ``joint``: ``end``'s, else the first descendant (or
    End Site) at least ``min_length`` away, following first children; None if there is none."""
    if end is not None:
        return rest[end]
    children = {i: [k for k, j in enumerate(motion.joints) if j.parent == i] for i in range(len(motion.joints))}
    sites = dict(motion.end_sites)
    j = joint
    while True:
        if children[j]:
            j = children[j][0]
            if np.linalg.norm(rest[j] - rest[joint]) >= min_length:
                return rest[j]
        elif j in sites and np.linalg.norm(rest[j] + sites[j] - rest[joint]) >= min_length:
            return rest[j] + sites[j]
        else:
            return None


def _bone_maps(motion: BvhMotion, roles: dict, rest: np.ndarray, axes: np.ndarray, height: float) -> list[BoneMap]:
    """The anny bones each found role drives, with their calibration directions."""
    rows: list[tuple[str, int, int | None, str | None]] = [("root", int(roles["hips"]), None, None)]  # (bone, joint, end joint, end bone)
    spine = list(roles["spine"])
    if spine:
        picks = [spine[int(round(i))] for i in np.linspace(0, len(spine) - 1, min(len(spine), len(SPINE_BONES)))]
        bones = SPINE_BONES[: len(picks)] if len(picks) == len(SPINE_BONES) else (SPINE_BONES[0], SPINE_BONES[-1])[: len(picks)]
        for k, (bone, joint) in enumerate(zip(bones, picks)):
            last = k == len(picks) - 1
            rows.append((bone, joint, None if last else picks[k + 1], None if last else bones[k + 1]))
    if "neck" in roles:
        neck = [int(roles["neck"])]
        if "head" in roles:
            between = [j for j in _ancestors(motion, int(roles["head"])) if j not in _ancestors(motion, neck[0])]
            neck += between[:-1][: len(NECK_BONES) - 1]
        for k, joint in enumerate(neck):
            nxt = neck[k + 1] if k + 1 < len(neck) else roles.get("head")
            rows.append((NECK_BONES[k], joint, nxt, NECK_BONES[k + 1] if k + 1 < len(neck) else ("head" if nxt is not None else None)))
    if "head" in roles:
        rows.append(("head", int(roles["head"]), None, None))
    for bone, role, end_role, end_bone in LIMB_BONES:
        if role in roles:
            rows.append((bone, int(roles[role]), roles.get(end_role) if end_role else None, end_bone))
    maps = []
    for bone, joint, end, end_bone in rows:
        direction = None
        if end_bone is not None:
            point = _segment_end(motion, rest, joint, end, 1e-3 * height)
            d = None if point is None else axes @ (point - rest[joint])
            if d is not None and np.linalg.norm(d) > 1e-6 * height:
                direction = tuple(d / np.linalg.norm(d))
        maps.append(BoneMap(bone, joint, direction, end_bone if direction is not None else None))
    return maps


def _ancestors(motion: BvhMotion, j: int) -> list[int]:
    out = []
    while j >= 0:
        out.append(j)
        j = motion.joints[j].parent
    return out[::-1]


def load_bvh(path, skeleton: Skeleton, joint_map=None) -> MotionClip:
    """Load a BVH file as a :class:`MotionClip` on ``skeleton``: joints found by role
    (:mod:`splatwear.motion.joint_roles`, or ``joint_map``, a JSON file of role → joint name),
    any rotation order, 3 or 6 channels per joint; see the module docs."""
    motion = parse_bvh(path)
    path = Path(path)
    _drop_reference_frame(motion)
    names = [j.name for j in motion.joints]
    mapping = read_joint_map(joint_map, names) if joint_map else None
    roles = find_roles(names, [j.parent for j in motion.joints], mapping)
    missing = [role for role in REQUIRED_ROLES if role not in roles]
    if missing:
        raise InputError(
            path,
            f"cannot tell which joint is the {', '.join(missing)} (file has {', '.join(names[:12])}{', ...' if len(names) > 12 else ''}); "
            'name them in a joint map, --joint-map FILE.json: {"thigh.L": "JointName", ...}',
        )
    rest = motion.rest_positions()
    left = rest[roles["thigh.L"]] - rest[roles["thigh.R"]]
    up = np.array([0.0, 1.0, 0.0])
    left = left - (left @ up) * up
    if np.linalg.norm(left) < 1e-9:
        raise InputError(path, "the left and right thighs rest at the same place: cannot tell left from right")
    left /= np.linalg.norm(left)
    axes = np.stack([left, up, np.cross(left, up)])  # rows: source directions of our X, Y, Z
    source_height = rest[roles["hips"], 1] - motion.lowest_rest_point()
    if source_height <= 0:
        raise InputError(path, "the rest skeleton has no height (hips at the level of the feet)")
    unit, metres = detect_units(source_height)
    scale = skeleton.leg_length() / source_height
    log.info(
        "%s: units look like %s (rest hips %.3g m above the feet in %s); root motion scaled by %.3g to the avatar's legs",
        path.name, unit, source_height * metres, unit, scale,
    )
    world = axes @ motion.world_rotations() @ axes.T
    position = motion.root_positions() @ axes.T * scale
    maps = _bone_maps(motion, roles, rest, axes, source_height)
    fps = 1.0 / motion.frame_time
    if abs(fps - round(fps)) < 1e-3 * fps:  # frame times are written rounded (.0083333 → 120 Hz)
        fps = float(round(fps))
    return retarget(skeleton, path.stem, fps, world, position, maps, loop=False)
