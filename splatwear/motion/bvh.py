"""BVH motion capture retargeted onto anny by rest frames, joints found by role (any naming family).

A BVH file is a joint hierarchy (``ROOT``/``JOINT`` with ``OFFSET`` from the parent and
``CHANNELS``; ``End Site`` leaves) followed by ``MOTION``: ``Frames: N``, ``Frame Time: dt`` and N
lines of channel values (positions in the file's units, rotations in degrees). A joint's local
rotation is the product of its rotation channels in the order listed (``Zrotation Yrotation
Xrotation`` → Rz·Ry·Rx); its world rotation is the parent's times its own. Nothing says the
zero pose is a person standing: in rigs whose bones run along their joint's local X (or a rolled
local Y) the zero pose is a straight line and the standing pose lives in the rotations.

So the **rest pose** is found first: ``RetargetConfig.rest_frame`` (``--rest-frame N``), else
the zero pose if a person stands in it (legs down, hips level, elbows straight, within
``standing_tolerance_deg``), else the clip frame closest to that. Every joint's world rotation
is then taken relative to its rest one, and each mapped anny bone gets a rest-frame offset
(:func:`splatwear.motion.retarget.rest_frame_offset`, direction and twist; see
:func:`_rest_offsets`). The source's axes come from the rest pose: up from the feet to the neck
(snapped to a file axis, so Z-up files work), left from the right to the left thigh (which must
rest a margin apart sideways) and upper arm. Root positions are scaled by anny's hip height over
the source's (rest hips above the lowest joint or End Site), so any unit works; the unit that
makes the source an adult (m, cm, mm or inches) is reported. With the zero pose as rest, a
leading reference-pose frame (a > 60° one-step jump, common in CMU conversions) is dropped.
Feet: while the source's feet touch its floor (``contact_height``) the lowest sole touches y = 0.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from splatwear.errors import InputError
from splatwear.motion.clip import MotionClip
from splatwear.motion.joint_roles import REQUIRED_ROLES, SIDES, find_roles, read_joint_map
from splatwear.config import RetargetConfig
from splatwear.motion.retarget import BoneMap, rest_frame_offset, retarget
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

    def forward_kinematics(self) -> tuple[np.ndarray, np.ndarray, dict[int, np.ndarray]]:
        """World rotations (T,J,3,3), joint positions (T,J,3) and End Site positions {joint:
        (T,3)} of every frame, in the file's axes and units (root from its channels, other joints
        at their OFFSET from the parent)."""
        world = self.world_rotations()
        joints = np.empty(world.shape[:2] + (3,))
        joints[:, 0] = self.root_positions()
        for i, j in enumerate(self.joints[1:], start=1):
            joints[:, i] = joints[:, j.parent] + world[:, j.parent] @ j.offset
        ends = {j: joints[:, j] + world[:, j] @ offset for j, offset in self.end_sites}
        return world, joints, ends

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


def _bone_rows(motion: BvhMotion, roles: dict) -> list[tuple[str, int, int | None, str | None]]:
    """(anny bone, source joint, source joint ending its segment, anny bone ending it) for every
    found role; ends are None where the segment runs to a descendant or End Site (hand, foot
    without a toe) or where the bone takes no segment (root, head)."""
    rows: list[tuple[str, int, int | None, str | None]] = [("root", int(roles["hips"]), None, None)]
    spine = list(roles["spine"])
    neck_joint = roles.get("neck")
    if spine:
        picks = [spine[int(round(i))] for i in np.linspace(0, len(spine) - 1, min(len(spine), len(SPINE_BONES)))]
        bones = SPINE_BONES[: len(picks)] if len(picks) == len(SPINE_BONES) else (SPINE_BONES[0], SPINE_BONES[-1])[: len(picks)]
        for k, (bone, joint) in enumerate(zip(bones, picks)):
            last = k == len(picks) - 1
            rows.append((bone, joint, (neck_joint if last else picks[k + 1]), ("neck01" if last else bones[k + 1])))
    if neck_joint is not None:
        neck = [int(neck_joint)]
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
    return rows


def _tip(motion: BvhMotion, rest: np.ndarray, ends: dict[int, np.ndarray], joint: int, min_length: float) -> np.ndarray | None:
    """Rest position of the first descendant (following first children) or End Site at least
    ``min_length`` from ``joint``; None if there is none (e.g. a zero-length End Site)."""
    children = {i: [k for k, j in enumerate(motion.joints) if j.parent == i] for i in range(len(motion.joints))}
    j = joint
    while children[j]:
        j = children[j][0]
        if np.linalg.norm(rest[j] - rest[joint]) >= min_length:
            return rest[j]
    if j in ends and np.linalg.norm(ends[j] - rest[joint]) >= min_length:
        return ends[j]
    return None


def _rest_offsets(motion, roles, rest, ends, skeleton: Skeleton, min_length: float) -> list[BoneMap]:
    """A :class:`BoneMap` with its rest-frame offset for every anny bone a role drives.

    ``rest`` (J,3) and ``ends`` ({joint: (3,)}) are the source's rest joints and End Sites in our
    axes (up +Y, left +X). Each bone's rest frame is its segment direction (to the next mapped
    joint, or to the tip for a hand) with a second axis: the body's forward (up when the segment
    runs forwards) for limbs and clavicles, the body's left for the spine and neck. The root's
    frame is the hip line with the torso; the head's the body's axes; a foot's is its sole (toe
    direction along the floor, and up), so a flat foot stays flat whatever the toe joint's
    height; a hand without a tip takes its forearm's offset."""
    anny = skeleton.rest_joints
    up, left, forward = np.eye(3)[1], np.eye(3)[0], np.eye(3)[2]

    def flat(v):
        v = v - (v @ up) * up
        return v if np.linalg.norm(v) > 1e-9 else forward

    neck = roles.get("neck", roles["spine"][-1] if roles["spine"] else None)
    maps: list[BoneMap] = []
    offsets: dict[str, np.ndarray] = {}
    for bone, joint, end, end_bone in _bone_rows(motion, roles):
        b = skeleton.index(bone)
        if bone == "root":
            top = rest[neck] if neck is not None else 0.5 * (rest[roles["upper_arm.L"]] + rest[roles["upper_arm.R"]])
            source = (rest[roles["thigh.L"]] - rest[roles["thigh.R"]], top - rest[joint])
            target = (anny[skeleton.index("upperleg01.L")] - anny[skeleton.index("upperleg01.R")], anny[skeleton.index("neck01")] - anny[b])
        elif end_bone is None:  # the head, a neck without a head: the body's axes
            source = target = (up, left)
        elif bone.startswith("foot."):
            tip = rest[end] if end is not None else _tip(motion, rest, ends, joint, min_length)
            source = (flat(tip - rest[joint]) if tip is not None else forward, up)
            target = (flat(anny[skeleton.index(end_bone)] - anny[b]), up)
        else:
            tip = rest[end] if end is not None and np.linalg.norm(rest[end] - rest[joint]) >= min_length else _tip(motion, rest, ends, joint, min_length)
            if tip is None:  # e.g. a hand whose End Site has zero length: it continues the forearm
                parent = bone.replace("wrist", "lowerarm01")
                maps.append(BoneMap(bone, joint, offset=offsets.get(parent, np.eye(3))))
                continue
            second = left if bone.startswith(("spine", "neck")) else forward
            source = (tip - rest[joint], second)
            target = (anny[skeleton.index(end_bone)] - anny[b], second)
        offsets[bone] = rest_frame_offset(source, target)
        maps.append(BoneMap(bone, joint, offset=offsets[bone]))
    return maps


def _ancestors(motion: BvhMotion, j: int) -> list[int]:
    out = []
    while j >= 0:
        out.append(j)
        j = motion.joints[j].parent
    return out[::-1]


def _standing_error(positions: np.ndarray, roles: dict) -> np.ndarray:
    """How far poses (T,J,3) are from a person standing in a T or A pose: the mean (degrees, (T,))
    of each thigh's and shin's angle from down (down: from the neck towards the hips), the hip
    line's angle from horizontal and each elbow's bend. A straight-line zero pose scores ~180."""

    def unit(v):
        n = np.linalg.norm(v, axis=-1, keepdims=True)
        return v / np.maximum(n, 1e-12)

    def angle(a, b):
        return np.degrees(np.arccos(np.clip(np.sum(unit(a) * unit(b), axis=-1), -1.0, 1.0)))

    hips = positions[:, roles["hips"]]
    top = positions[:, roles["neck"]] if "neck" in roles else 0.5 * (positions[:, roles["upper_arm.L"]] + positions[:, roles["upper_arm.R"]])
    down = hips - top
    terms = []
    for side in SIDES:
        thigh, shin, foot = (positions[:, roles[f"{r}.{side}"]] for r in ("thigh", "shin", "foot"))
        terms += [angle(shin - thigh, down), angle(foot - shin, down)]
        arm, fore, hand = (positions[:, roles.get(f"{r}.{side}", -1)] for r in ("upper_arm", "forearm", "hand"))
        if f"hand.{side}" in roles:
            terms.append(angle(fore - arm, hand - fore))
    hip_line = positions[:, roles["thigh.L"]] - positions[:, roles["thigh.R"]]
    terms.append(np.abs(90.0 - angle(hip_line, down)))
    return np.mean(terms, axis=0)


def _choose_rest(motion: BvhMotion, roles: dict, settings: RetargetConfig, path: Path) -> tuple[np.ndarray, np.ndarray, dict, str]:
    """The source's rest pose: (world rotations (J,3,3), joints (J,3), End Sites {joint: (3,)} in
    the file's axes, and what it is in words): ``settings.rest_frame`` if given, else the zero
    pose if a person stands in it, else the clip frame closest to a standing T/A pose."""
    frames = len(motion.values)
    if settings.rest_frame >= frames:
        raise InputError(path, f"rest frame {settings.rest_frame} is past the clip's last frame ({frames - 1})")
    zero = BvhMotion(motion.joints, motion.frame_time, np.zeros((1, motion.values.shape[1])), motion.end_sites)
    if settings.rest_frame >= 0:
        chosen, what = BvhMotion(motion.joints, motion.frame_time, motion.values[settings.rest_frame : settings.rest_frame + 1], motion.end_sites), f"frame {settings.rest_frame} (as asked)"
    else:
        _, zero_joints, _ = zero.forward_kinematics()
        if _standing_error(zero_joints, roles)[0] <= settings.standing_tolerance_deg:
            chosen, what = zero, "the zero pose"
        else:
            _, joints, _ = motion.forward_kinematics()
            error = _standing_error(joints, roles)
            best = int(np.argmin(error))
            if error[best] > settings.standing_tolerance_deg:
                raise InputError(
                    path,
                    f"no frame looks like a standing rest pose (closest: frame {best}, {error[best]:.0f}° off); give the frame where the person stands with --rest-frame N",
                )
            chosen, what = BvhMotion(motion.joints, motion.frame_time, motion.values[best : best + 1], motion.end_sites), f"frame {best} (closest to a standing T/A pose)"
    rotations, joints, ends = chosen.forward_kinematics()
    return rotations[0], joints[0], {j: e[0] for j, e in ends.items()}, what


def _body_axes(rest: np.ndarray, ends: dict, roles: dict, settings: RetargetConfig, path: Path) -> tuple[np.ndarray, float]:
    """(rows: the file's directions of our X (left), Y (up), Z (forward); the rest hip height in
    file units) from the rest pose (J,3): up from the feet to the neck (snapped to a file axis
    within ``settings.up_snap_deg``), left from the right to the left thigh and upper arm."""
    feet = 0.5 * (rest[roles["foot.L"]] + rest[roles["foot.R"]])
    top = rest[roles["neck"]] if "neck" in roles else 0.5 * (rest[roles["upper_arm.L"]] + rest[roles["upper_arm.R"]])
    up = top - feet
    if np.linalg.norm(up) < 1e-9:
        raise InputError(path, "the rest skeleton has no height (the neck at the level of the feet)")
    up /= np.linalg.norm(up)
    axis = int(np.argmax(np.abs(up)))
    if np.degrees(np.arccos(min(1.0, abs(up[axis])))) <= settings.up_snap_deg:
        up = np.sign(up[axis]) * np.eye(3)[axis]
    points = [rest[j] for j in range(len(rest))] + list(ends.values())
    hip_height = float(rest[roles["hips"]] @ up - min(p @ up for p in points))
    if hip_height <= 0:
        raise InputError(path, "the rest skeleton has no height (hips at the level of the feet)")
    thighs = rest[roles["thigh.L"]] - rest[roles["thigh.R"]]
    thighs -= (thighs @ up) * up
    if np.linalg.norm(thighs) < settings.left_right_margin * hip_height:
        raise InputError(
            path,
            f"the left and right thighs rest {np.linalg.norm(thighs):.3g} units apart sideways, under "
            f"{settings.left_right_margin:g} of the hip height: cannot tell left from right (give the frame where the person stands with --rest-frame N)",
        )
    left = thighs
    if "upper_arm.L" in roles and "upper_arm.R" in roles:
        arms = rest[roles["upper_arm.L"]] - rest[roles["upper_arm.R"]]
        arms -= (arms @ up) * up
        if arms @ thighs > 0:  # the arms agree with the legs on which side is left
            left = thighs / np.linalg.norm(thighs) + arms / max(np.linalg.norm(arms), 1e-12)
    left /= np.linalg.norm(left)
    return np.stack([left, up, np.cross(left, up)]), hip_height


def _contact(motion: BvhMotion, roles: dict, axes: np.ndarray, rest_joints: np.ndarray, rest_ends: dict, scale: float, height: float) -> np.ndarray:
    """(T,) bool: frames where a source foot point (ankle, toe, their End Sites) is within
    ``height`` metres (avatar scale) of its rest height above the source's floor (its lowest
    such point over the clip)."""
    _, joints, ends = motion.forward_kinematics()
    up = axes[1]
    foot_joints = [int(roles[r]) for side in SIDES for r in (f"foot.{side}", f"toe.{side}") if r in roles]
    rises = [joints[:, j] @ up - rest_joints[j] @ up for j in foot_joints]
    rises += [ends[j] @ up - rest_ends[j] @ up for j in foot_joints if j in ends]
    rise = np.min(rises, axis=0) * scale
    return rise - rise.min() <= height


def load_bvh(path, skeleton: Skeleton, joint_map=None, settings: RetargetConfig | None = None) -> MotionClip:
    """Load a BVH file as a :class:`MotionClip` on ``skeleton``: joints found by role
    (:mod:`splatwear.motion.joint_roles`, or ``joint_map``, a JSON file of role → joint name),
    any rotation order, 3 or 6 channels per joint, retargeted by rest frames (``settings``:
    :class:`splatwear.config.RetargetConfig`); see the module docs."""
    settings = settings or RetargetConfig()
    motion = parse_bvh(path)
    path = Path(path)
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
    rest_rotations, rest_joints, rest_ends, what = _choose_rest(motion, roles, settings, path)
    axes, source_height = _body_axes(rest_joints, rest_ends, roles, settings, path)
    if settings.rest_frame < 0:
        _drop_reference_frame(motion)
    unit, metres = detect_units(source_height)
    scale = skeleton.leg_length() / source_height
    log.info(
        "%s: rest pose: %s; units look like %s (rest hips %.3g m above the feet in %s); root motion scaled by %.3g to the avatar's legs",
        path.name, what, unit, source_height * metres, unit, scale,
    )
    # Each joint's world rotation away from its rest pose, in our axes.
    world = axes @ motion.world_rotations() @ np.swapaxes(rest_rotations, -1, -2) @ axes.T
    position = motion.root_positions() @ axes.T * scale
    maps = _rest_offsets(motion, roles, rest_joints @ axes.T, {j: e @ axes.T for j, e in rest_ends.items()}, skeleton, 1e-2 * source_height)
    contact = _contact(motion, roles, axes, rest_joints, rest_ends, scale, settings.contact_height) if settings.ground_contact else None
    fps = 1.0 / motion.frame_time
    if abs(fps - round(fps)) < 1e-3 * fps:  # frame times are written rounded (.0083333 → 120 Hz)
        fps = float(round(fps))
    return retarget(skeleton, path.stem, fps, world, position, maps, loop=False, contact=contact, single_offset=not settings.ground_contact)
