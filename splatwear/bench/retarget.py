"""``splatwear bench retarget``: how closely a BVH clip from many kinds of rig is reproduced on anny.

Test rigs (:data:`TEST_RIGS`) are written here from one known motion (a wave and a walk of a
canonical skeleton, :func:`canonical_motion`): a CMU-style rig whose zero pose is its T-pose,
"bones along local X" and Blender-style rolled "bones along local Y" rigs whose standing pose
exists only in the rotations (frame 0 is that pose), Mixamo names with six channels on every
joint, a Z-up A-pose rig, and a rig with zero-length End Sites; plus the CMU file of the tests.

The source side is this module's own forward kinematics of the file (:func:`source_fk`, scipy
Euler angles, written apart from :mod:`splatwear.motion.bvh`); the avatar side is the clip that
``load_clip`` makes, posed by :meth:`Skeleton.forward`. One yaw about the vertical is fitted
between the two (frame 0 of a clip is turned to face +Z; that is not an error). Per rig, over all
frames of both motions:

- **direction** (°): torso (hips → neck), hip line, neck → head, upper arm, forearm, hand,
  thigh, shin, and the foot's forward along the sole;
- **twist** (°): the elbow's and knee's bend-plane normal (source joints; frames bent ≥ 20°)
  against the avatar's hinge axis carried by its upper and lower bone (about the bone), and the
  sole normal;
- **ankle_cm**: the ankle's height change from the standing rest pose, avatar against source
  (scaled by leg length).
"""

from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from splatwear.bench.registry import fill_options, machine_summary

__all__ = ["DESCRIPTION", "add_arguments", "options_from_args", "run", "to_markdown", "RetargetBenchOptions", "TestRig",
           "TEST_RIGS", "canonical_motion", "write_rig_bvh", "source_fk", "measure_clip"]  # fmt: skip

DESCRIPTION = "BVH retargeting onto anny from many rig conventions: direction, twist and ankle-height errors"

# The canonical skeleton at its T-pose (metres, Y-up, facing +Z, its left +X): (role, parent, offset).
CANONICAL = [
    ("hips", None, (0.0, 0.95, 0.0)),
    ("thigh.L", "hips", (0.09, -0.05, 0.0)), ("shin.L", "thigh.L", (0.0, -0.42, 0.0)),
    ("foot.L", "shin.L", (0.0, -0.42, 0.0)), ("toe.L", "foot.L", (0.0, -0.06, 0.12)),
    ("thigh.R", "hips", (-0.09, -0.05, 0.0)), ("shin.R", "thigh.R", (0.0, -0.42, 0.0)),
    ("foot.R", "shin.R", (0.0, -0.42, 0.0)), ("toe.R", "foot.R", (0.0, -0.06, 0.12)),
    ("spine0", "hips", (0.0, 0.1, 0.0)), ("spine1", "spine0", (0.0, 0.12, 0.0)), ("spine2", "spine1", (0.0, 0.12, 0.0)),
    ("neck", "spine2", (0.0, 0.14, 0.0)), ("head", "neck", (0.0, 0.1, 0.0)),
    ("shoulder.L", "spine2", (0.04, 0.1, 0.0)), ("upper_arm.L", "shoulder.L", (0.14, 0.0, 0.0)),
    ("forearm.L", "upper_arm.L", (0.28, 0.0, 0.0)), ("hand.L", "forearm.L", (0.25, 0.0, 0.0)),
    ("shoulder.R", "spine2", (-0.04, 0.1, 0.0)), ("upper_arm.R", "shoulder.R", (-0.14, 0.0, 0.0)),
    ("forearm.R", "upper_arm.R", (-0.28, 0.0, 0.0)), ("hand.R", "forearm.R", (-0.25, 0.0, 0.0)),
]  # fmt: skip
END_SITES = {"toe.L": (0.0, 0.0, 0.05), "toe.R": (0.0, 0.0, 0.05), "head": (0.0, 0.12, 0.0), "hand.L": (0.08, 0.0, 0.0), "hand.R": (-0.08, 0.0, 0.0)}
# The child a joint's bone points at in the "bones along an axis" rigs (default: its first child).
_MAIN_CHILD = {"hips": "spine0", "spine2": "neck"}
ROLES = [r for r, _, _ in CANONICAL]
PARENTS = [ROLES.index(p) if p else -1 for _, p, _ in CANONICAL]
FPS = 30.0
_Y_UP_TO_Z_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])  # Rx(+90°): our Y → file Z

_SIDE_WORD = {"L": "Left", "R": "Right"}
_CMU = {"thigh": "UpLeg", "shin": "Leg", "foot": "Foot", "toe": "ToeBase", "shoulder": "Shoulder", "upper_arm": "Arm", "forearm": "ForeArm", "hand": "Hand"}
_UNITY = {"thigh": "UpperLeg", "shin": "LowerLeg", "foot": "Foot", "toe": "Toes", "shoulder": "Shoulder", "upper_arm": "UpperArm", "forearm": "LowerArm", "hand": "Hand"}
_SMPL = {"thigh": "Hip", "shin": "Knee", "foot": "Ankle", "toe": "Foot", "shoulder": "Collar", "upper_arm": "Shoulder", "forearm": "Elbow", "hand": "Wrist"}


def _names(centre: dict[str, str], sided) -> dict[str, str]:
    out = dict(centre)
    for role in ROLES:
        if "." in role:
            base, side = role.split(".")
            out[role] = sided(base, side)
    return out


_CMU_NAMES = _names({"hips": "Hips", "spine0": "LowerBack", "spine1": "Spine", "spine2": "Spine1", "neck": "Neck", "head": "Head"},
                    lambda r, s: _SIDE_WORD[s] + _CMU[r])  # fmt: skip


@dataclass(frozen=True)
class TestRig:
    """One way of writing the canonical skeleton as BVH.

    ``frames``: the joints' axes at the standing rest pose — "world" (world-aligned: the zero
    pose is the rest pose), "along_x" (each bone along its joint's local +X) or "rolled_y" (along
    local +Y with a random roll about it, as Blender exports); for the last two the zero pose is
    not a person and frame 0 of the file is the rest pose. ``rest``: "T" or "A" (arms 45° down).
    ``up``: the file's vertical axis; ``unit``: metres per file unit; ``zero_end_sites``: every
    End Site has zero length."""

    name: str
    names: dict[str, str]
    order: str = "ZYX"
    six_channels: bool = False
    unit: float = 0.01
    up: str = "Y"
    rest: str = "T"
    frames: str = "world"
    zero_end_sites: bool = False

    @property
    def reference_frame(self) -> int | None:
        """The file frame where the rig stands at rest (None: the zero pose)."""
        return None if self.frames == "world" else 0


TEST_RIGS = (
    TestRig("cmu_tpose", _CMU_NAMES),
    TestRig("bones_along_x", _names({"hips": "Hips", "spine0": "Spine", "spine1": "Chest", "spine2": "UpperChest", "neck": "Neck", "head": "Head"},
                                    lambda r, s: f"{_UNITY[r]}_{s}"), order="XYZ", unit=0.0254, frames="along_x"),  # fmt: skip
    TestRig("blender_rolled", _names({"hips": "hips", "spine0": "spine", "spine1": "spine.001", "spine2": "chest", "neck": "neck", "head": "head"},
                                     lambda r, s: f"{r}.{s}"), order="YXZ", unit=1.0, frames="rolled_y"),  # fmt: skip
    TestRig("mixamo_6ch", {role: "mixamorig:" + name for role, name in _CMU_NAMES.items()}
            | {"spine0": "mixamorig:Spine", "spine1": "mixamorig:Spine1", "spine2": "mixamorig:Spine2"}, order="ZXY", six_channels=True),  # fmt: skip
    TestRig("zup_apose", _CMU_NAMES, order="XYZ", unit=1.0, up="Z", rest="A"),
    TestRig("zup_apose_along_x", _CMU_NAMES, order="ZXY", up="Z", rest="A", frames="along_x"),
    TestRig("smpl_zero_end_sites", _names({"hips": "Pelvis", "spine0": "Spine1", "spine1": "Spine2", "spine2": "Spine3", "neck": "Neck", "head": "Head"},
                                          lambda r, s: f"{s}_{_SMPL[r]}"), order="XZY", unit=1.0, zero_end_sites=True),  # fmt: skip
)
MOTIONS = ("wave", "walk")


def _rot(axis, degrees) -> np.ndarray:
    """(T,3,3) rotations about a fixed ``axis`` by ``degrees`` (T,)."""
    return Rotation.from_rotvec(np.radians(np.asarray(degrees, dtype=float))[:, None] * np.asarray(axis, dtype=float)).as_matrix()


def canonical_motion(name: str, frames: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The known motion: (local rotations (T,J,3,3) in the T-pose's world-aligned joint frames,
    root position (T,3) m, with the lowest foot point on y = 0 in every frame).

    "wave": the left arm down at the side, the right arm raised with the upper arm turned 90°
    about itself so the elbow bends upwards, the forearm waving ±25°, a nod and a sway;
    "walk": 1.2 s strides (hips ±25°, knees 5–60°, ankles ±12°), arms swinging, pelvis and chest
    turning against each other, travelling +Z at 1.2 m/s."""
    count = frames or (60 if name == "wave" else 72)
    t = np.arange(count) / FPS
    local = np.broadcast_to(np.eye(3), (count, len(ROLES), 3, 3)).copy()
    root = np.zeros((count, 3))
    X, Y, Z = np.eye(3)

    def put(role, rotation):
        local[:, ROLES.index(role)] = rotation @ local[:, ROLES.index(role)]

    if name == "wave":
        s = np.sin(2 * np.pi * t / 0.8)
        put("upper_arm.L", _rot(Z, np.full(count, -75.0)))
        put("forearm.L", _rot(-Y, np.full(count, 15.0)))
        put("upper_arm.R", _rot(Z, np.full(count, -30.0)) @ _rot(X, np.full(count, -90.0)))
        put("forearm.R", _rot(Y, 75.0 + 25.0 * s))
        put("hand.R", _rot(Y, 10.0 * s))
        put("head", _rot(X, 8.0 * np.sin(2 * np.pi * t / 2.0)))
        put("spine1", _rot(Z, 4.0 * np.sin(2 * np.pi * t / 2.0)))
        put("foot.L", _rot(X, np.full(count, 0.0)))
    elif name == "walk":
        phase = 2 * np.pi * t / 1.2
        for side, shift, sign in (("L", 0.0, 1.0), ("R", np.pi, -1.0)):
            p = phase + shift
            put(f"thigh.{side}", _rot(-X, 25.0 * np.sin(p)))
            put(f"shin.{side}", _rot(X, 5.0 + 55.0 * np.clip(np.sin(p + 1.2), 0.0, None)))
            put(f"foot.{side}", _rot(X, 12.0 * np.sin(p - 0.6)))
            put(f"upper_arm.{side}", _rot(X, 20.0 * np.sin(p)) @ _rot(Z, np.full(count, -80.0 * sign)))
            put(f"forearm.{side}", _rot(-Y * sign, 20.0 + 10.0 * np.sin(p)))
        put("hips", _rot(Y, 6.0 * np.sin(phase)))
        put("spine1", _rot(Y, -8.0 * np.sin(phase)))
        put("head", _rot(Y, 2.0 * np.sin(phase)))
        root[:, 2] = 1.2 * t
    else:
        raise ValueError(f"unknown canonical motion {name!r}")
    world = _chain(local)
    offsets = np.array([o for _, _, o in CANONICAL])
    root[:, 1] = offsets[0, 1]
    positions = _positions(world, root, offsets)
    feet = [positions[:, ROLES.index(r)] for r in ("foot.L", "foot.R", "toe.L", "toe.R")]
    feet += [positions[:, ROLES.index(r)] + world[:, ROLES.index(r)] @ np.array(END_SITES[r]) for r in ("toe.L", "toe.R")]
    root[:, 1] -= np.min([f[:, 1] for f in feet], axis=0)
    return local, root


def _chain(local: np.ndarray) -> np.ndarray:
    world = np.empty_like(local)
    for j, p in enumerate(PARENTS):
        world[:, j] = local[:, j] if p < 0 else world[:, p] @ local[:, j]
    return world


def _positions(world: np.ndarray, root: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """Joint positions (T,J,3) of the canonical chain: world rotations (T,J,3,3) away from the
    offsets' pose, root position (T,3), offsets (J,3) in that pose's world-aligned frames."""
    out = np.empty(world.shape[:2] + (3,))
    for j, p in enumerate(PARENTS):
        out[:, j] = root if p < 0 else out[:, p] + world[:, p] @ offsets[j]
    return out


def _rest_pose(rest: str) -> np.ndarray:
    """World rotations (J,3,3) away from the T-pose of the rig's rest pose ("T" or "A")."""
    local = np.broadcast_to(np.eye(3), (1, len(ROLES), 3, 3)).copy()
    if rest == "A":
        local[0, ROLES.index("upper_arm.L")] = _rot((0, 0, 1), [-45.0])[0]
        local[0, ROLES.index("upper_arm.R")] = _rot((0, 0, 1), [45.0])[0]
    return _chain(local)[0]


def _joint_axes(rig: TestRig, rest_positions: np.ndarray, up: np.ndarray, forward: np.ndarray, seed: int = 7) -> np.ndarray:
    """The joints' axes (J,3,3), columns in the file's world, at the rig's rest pose."""
    if rig.frames == "world":
        return np.broadcast_to(np.eye(3), (len(ROLES), 3, 3)).copy()
    rng = np.random.default_rng(seed)
    axes = np.empty((len(ROLES), 3, 3))
    for j, role in enumerate(ROLES):
        kids = [k for k, p in enumerate(PARENTS) if p == j]
        main = ROLES.index(_MAIN_CHILD[role]) if role in _MAIN_CHILD else (kids[0] if kids else None)
        if main is not None:
            bone = rest_positions[main] - rest_positions[j]
        else:  # a leaf bone continues its parent's
            bone = rest_positions[j] - rest_positions[PARENTS[j]]
        bone /= np.linalg.norm(bone)
        reference = up if abs(bone @ up) < 0.9 else forward
        side = reference - (reference @ bone) * bone
        side /= np.linalg.norm(side)
        if rig.frames == "along_x":
            axes[j] = np.stack([bone, side, np.cross(bone, side)], axis=1)
        else:  # rolled_y: Y along the bone, X a random roll of the reference about it
            roll = Rotation.from_rotvec(rng.uniform(-np.pi, np.pi) * bone).as_matrix()
            x = roll @ side
            axes[j] = np.stack([x, bone, np.cross(x, bone)], axis=1)
    return axes


def write_rig_bvh(rig: TestRig, motion: str, path, frames: int | None = None):
    """Write the canonical ``motion`` as ``rig`` writes it, to ``path`` (returned)."""
    local, root = canonical_motion(motion, frames)
    motion_world = _chain(local)  # world rotations away from the T-pose
    rest_world = _rest_pose(rig.rest)
    offsets_t = np.array([o for _, _, o in CANONICAL])
    file_from_ours = _Y_UP_TO_Z_UP if rig.up == "Z" else np.eye(3)
    rest_positions = _positions(rest_world[None], offsets_t[:1], offsets_t)[0] @ file_from_ours.T
    axes = _joint_axes(rig, rest_positions, file_from_ours @ [0.0, 1.0, 0.0], file_from_ours @ [0.0, 0.0, 1.0])
    # World orientation of each joint in the file: (delta from the rig's rest, in file axes) · rest axes.
    delta = file_from_ours @ motion_world @ np.swapaxes(rest_world, -1, -2) @ file_from_ours.T
    joint_world = delta @ axes
    positions = root @ file_from_ours.T
    if rig.reference_frame is not None:  # frame 0: the rest pose, which lives in the rotations
        joint_world = np.concatenate([axes[None], joint_world])
        positions = np.concatenate([rest_positions[:1], positions])
    file_local = joint_world.copy()
    for j, p in enumerate(PARENTS):
        if p >= 0:
            file_local[:, j] = np.swapaxes(joint_world[:, p], -1, -2) @ joint_world[:, j]
    scale = 1.0 / rig.unit
    lines = ["HIERARCHY"]
    rotation_channels = [f"{a}rotation" for a in rig.order]

    def emit(j: int, depth: int) -> None:
        pad = "  " * depth
        parent = PARENTS[j]
        offset = rest_positions[j] - (rest_positions[parent] if parent >= 0 else 0.0)
        if parent >= 0:
            offset = axes[parent].T @ offset
        has_position = parent < 0 or rig.six_channels
        channels = (["Xposition", "Yposition", "Zposition"] if has_position else []) + rotation_channels
        lines.extend([f"{pad}{'ROOT' if parent < 0 else 'JOINT'} {rig.names[ROLES[j]]}", f"{pad}{{",
                      f"{pad}  OFFSET {' '.join(f'{v * scale:.6f}' for v in offset)}", f"{pad}  CHANNELS {len(channels)} {' '.join(channels)}"])  # fmt: skip
        for k, p in enumerate(PARENTS):
            if p == j:
                emit(k, depth + 1)
        if ROLES[j] in END_SITES:
            end = np.zeros(3) if rig.zero_end_sites else axes[j].T @ (file_from_ours @ rest_world[j] @ END_SITES[ROLES[j]])
            lines.extend([f"{pad}  End Site", f"{pad}  {{", f"{pad}    OFFSET {' '.join(f'{v * scale:.6f}' for v in end)}", f"{pad}  }}"])
        lines.append(f"{pad}}}")

    emit(0, 0)
    rows = []
    euler = {}
    with warnings.catch_warnings():  # gimbal lock: scipy picks one of the equivalent angle sets
        warnings.simplefilter("ignore", UserWarning)
        for j in range(len(ROLES)):
            euler[j] = Rotation.from_matrix(file_local[:, j]).as_euler(rig.order, degrees=True)  # intrinsic: R1·R2·R3
    for t in range(len(file_local)):
        row = []
        for j, parent in enumerate(PARENTS):
            if parent < 0:
                row += list(positions[t] * scale)
            elif rig.six_channels:
                row += list(axes[parent].T @ (rest_positions[j] - rest_positions[parent]) * scale)
            row += list(euler[j][t])
        rows.append(" ".join(f"{v:.6f}" for v in row))
    lines += ["MOTION", f"Frames: {len(rows)}", f"Frame Time: {1.0 / FPS:.6f}"] + rows
    Path(path).write_text("\n".join(lines) + "\n")
    return path


@dataclass
class SourceFk:
    """A BVH file's own forward kinematics, in the file's axes and units: joint world rotations
    (T,J,3,3), joint positions (T,J,3), End Site positions {joint: (T,3)}."""

    rotations: np.ndarray
    positions: np.ndarray
    end_sites: dict[int, np.ndarray] = field(default_factory=dict)


def source_fk(motion, zero_pose: bool = False) -> SourceFk:
    """Forward kinematics of a parsed BVH (:class:`splatwear.motion.bvh.BvhMotion`): each joint's
    local rotation from its rotation channels as intrinsic Euler angles in the listed order, its
    local translation from its position channels where it has them, else its OFFSET.
    ``zero_pose``: one frame, no rotation, every joint at its OFFSET."""
    if zero_pose:
        motion = type(motion)([dataclasses.replace(j, channels=[]) for j in motion.joints], motion.frame_time, np.zeros((1, 0)), motion.end_sites)
    frames, joints = len(motion.values), motion.joints
    rotations = np.empty((frames, len(joints), 3, 3))
    positions = np.empty((frames, len(joints), 3))
    for i, joint in enumerate(joints):
        names = [c.lower() for c in joint.channels]
        columns = motion.values[:, joint.channel_start : joint.channel_start + len(names)]
        order = "".join(c[0].upper() for c in names if c.endswith("rotation"))
        angles = columns[:, [k for k, c in enumerate(names) if c.endswith("rotation")]]
        local = Rotation.from_euler(order, angles, degrees=True).as_matrix() if order else np.broadcast_to(np.eye(3), (frames, 3, 3))
        translation = np.broadcast_to(joint.offset, (frames, 3)).copy()
        for k, c in enumerate(names):
            if c.endswith("position"):
                translation[:, "xyz".index(c[0])] = columns[:, k]
        if joint.parent < 0:
            rotations[:, i], positions[:, i] = local, translation
        else:
            parent = rotations[:, joint.parent]
            rotations[:, i] = parent @ local
            positions[:, i] = positions[:, joint.parent] + np.einsum("tij,tj->ti", parent, translation)
    ends = {j: positions[:, j] + rotations[:, j] @ offset for j, offset in motion.end_sites}
    return SourceFk(rotations, positions, ends)


_BENT_DEGREES = 20.0  # elbows/knees bent less than this have no bend plane to compare


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-12)


def _angles(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.degrees(np.arccos(np.clip(np.sum(_unit(a) * _unit(b), axis=-1), -1.0, 1.0)))


def _about(v: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """``v`` with its component along the unit ``axis`` (…,3) removed."""
    return v - np.sum(v * axis, axis=-1, keepdims=True) * axis


def measure_clip(path, clip, skeleton, up: str = "Y", reference_frame: int | None = None) -> dict:
    """Errors of ``clip`` (what ``load_clip`` made of the BVH at ``path``) against the file's own
    FK: {"direction": (N,) degrees, "twist": (M,) degrees, "ankle_cm": (K,), "by_part": {part:
    median degrees}}. ``up``: the file's vertical axis; ``reference_frame``: the file frame where
    it stands at rest with flat feet (None: the zero pose). The last ``clip.num_frames`` file
    frames are compared (a leading reference frame may have been dropped)."""
    from splatwear.motion.bvh import parse_bvh
    from splatwear.motion.joint_roles import find_roles

    motion = parse_bvh(path)
    names = [j.name for j in motion.joints]
    roles = find_roles(names, [j.parent for j in motion.joints])
    ours_from_file = _Y_UP_TO_Z_UP.T if up == "Z" else np.eye(3)
    fk = source_fk(motion)
    if reference_frame is None:
        ref = source_fk(motion, zero_pose=True)
    else:
        ref = source_fk(type(motion)(motion.joints, motion.frame_time, motion.values[reference_frame : reference_frame + 1], motion.end_sites))
    ref_rot = ours_from_file @ ref.rotations[0] @ ours_from_file.T
    ref_pos = ref.positions[0] @ ours_from_file.T
    ref_lowest = min(float(ref_pos[:, 1].min()), *(float(e[0] @ ours_from_file[1]) for e in ref.end_sites.values()))
    count = clip.num_frames
    rot = ours_from_file @ fk.rotations[-count:] @ ours_from_file.T
    pos = fk.positions[-count:] @ ours_from_file.T
    ends = {j: e[-count:] @ ours_from_file.T for j, e in fk.end_sites.items()}
    delta = rot @ np.swapaxes(ref_rot, -1, -2)  # (T,J,3,3) world rotation away from the rest pose
    world, joints = skeleton.forward(clip.rotations.double().numpy(), clip.root_translation.double().numpy())
    bone = skeleton.index
    rest = skeleton.rest_joints
    up_axis = np.array([0.0, 1.0, 0.0])

    def src(role) -> int:
        return int(roles[role])

    def src_segment(a, b):
        return pos[:, src(b)] - pos[:, src(a)]

    def flat(v):
        return _unit(_about(np.asarray(v, dtype=float), up_axis))

    def src_hand(side):
        j = k = src(f"hand.{side}")
        while True:  # the first descendant (first children) or End Site away from the wrist
            kids = [c for c, jt in enumerate(motion.joints) if jt.parent == k]
            if kids:
                k = kids[0]
                if np.linalg.norm(ref_pos[k] - ref_pos[j]) > 1e-6:
                    return pos[:, k] - pos[:, j]
            elif k in ends and np.linalg.norm(ref.end_sites[k][0] @ ours_from_file.T - ref_pos[j]) > 1e-6:
                return ends[k] - pos[:, j]
            else:  # zero-length tip: the hand continues the forearm
                return delta[:, j] @ (ref_pos[j] - ref_pos[src(f"forearm.{side}")])

    def src_foot_forward(side):
        j = src(f"foot.{side}")
        toe = src(f"toe.{side}") if f"toe.{side}" in roles else None
        forward = flat(ref_pos[toe] - ref_pos[j]) if toe is not None else np.array([0.0, 0.0, 1.0])
        return delta[:, j] @ forward

    def avatar_foot_forward(side):
        b = bone(f"foot.{side}")
        return world[:, b] @ flat(rest[bone(f"toe3-1.{side}")] - rest[b])

    neck = roles.get("neck", roles["spine"][-1] if roles["spine"] else roles["hips"])
    parts = {
        "torso": (pos[:, int(neck)] - pos[:, src("hips")], joints[:, bone("neck01")] - joints[:, 0]),
        "hip line": (src_segment("thigh.R", "thigh.L"), joints[:, bone("upperleg01.L")] - joints[:, bone("upperleg01.R")]),
    }
    if "head" in roles and "neck" in roles:
        parts["neck→head"] = (src_segment("neck", "head"), joints[:, bone("head")] - joints[:, bone("neck01")])
    for side in "LR":
        parts[f"upper arm.{side}"] = (src_segment(f"upper_arm.{side}", f"forearm.{side}"), joints[:, bone(f"lowerarm01.{side}")] - joints[:, bone(f"upperarm01.{side}")])
        parts[f"forearm.{side}"] = (src_segment(f"forearm.{side}", f"hand.{side}"), joints[:, bone(f"wrist.{side}")] - joints[:, bone(f"lowerarm01.{side}")])
        parts[f"hand.{side}"] = (src_hand(side), joints[:, bone(f"finger3-1.{side}")] - joints[:, bone(f"wrist.{side}")])
        parts[f"thigh.{side}"] = (src_segment(f"thigh.{side}", f"shin.{side}"), joints[:, bone(f"lowerleg01.{side}")] - joints[:, bone(f"upperleg01.{side}")])
        parts[f"shin.{side}"] = (src_segment(f"shin.{side}", f"foot.{side}"), joints[:, bone(f"foot.{side}")] - joints[:, bone(f"lowerleg01.{side}")])
        parts[f"foot.{side}"] = (src_foot_forward(side), avatar_foot_forward(side))
    # One yaw about the vertical, fitted over every direction: the clip's heading is free.
    s_all = np.concatenate([_unit(s) for s, _ in parts.values()])
    a_all = np.concatenate([_unit(a) for _, a in parts.values()])
    yaw = np.arctan2(np.sum(a_all[:, 0] * s_all[:, 2] - a_all[:, 2] * s_all[:, 0]), np.sum(a_all[:, 0] * s_all[:, 0] + a_all[:, 2] * s_all[:, 2]))
    turn = Rotation.from_rotvec([0.0, yaw, 0.0]).as_matrix()
    by_part = {part: _angles(s @ turn.T, a) for part, (s, a) in parts.items()}

    twists = {}
    for side in "LR":
        for joint, (upper, lower, end, a_upper, a_lower, a_end) in {
            "elbow": (f"upper_arm.{side}", f"forearm.{side}", f"hand.{side}", f"upperarm01.{side}", f"lowerarm01.{side}", f"wrist.{side}"),
            "knee": (f"thigh.{side}", f"shin.{side}", f"foot.{side}", f"upperleg01.{side}", f"lowerleg01.{side}", f"foot.{side}"),
        }.items():  # fmt: skip
            u, w = src_segment(upper, lower), src_segment(lower, end)
            bent = _angles(u, w) >= _BENT_DEGREES
            normal = _unit(np.cross(u, w)) @ turn.T
            rest_upper = rest[bone(a_lower)] - rest[bone(a_upper)]
            hinge = np.array([1.0, 0.0, 0.0]) if joint == "knee" else np.cross(rest_upper, [0.0, 0.0, 1.0])
            errors = []
            for carrier, tail in ((a_upper, a_lower), (a_lower, a_end)):
                axis = _unit(joints[:, bone(tail)] - joints[:, bone(carrier)])
                carried = world[:, bone(carrier)] @ _unit(_about(hinge, _unit(rest[bone(tail)] - rest[bone(carrier)])))
                errors.append(_angles(_about(normal, axis), _about(carried, axis))[bent])
            twists[f"{joint}.{side}"] = np.concatenate(errors)
        sole = delta[:, src(f"foot.{side}")] @ up_axis @ turn.T
        twists[f"sole.{side}"] = _angles(sole, world[:, bone(f"foot.{side}")] @ up_axis)

    floor = min(float(pos[..., 1].min()), *(float(e[:, 1].min()) for e in ends.values()))
    scale = skeleton.leg_length() / (ref_pos[src("hips"), 1] - ref_lowest)
    ankle = []
    for side in "LR":
        j, b = src(f"foot.{side}"), bone(f"foot.{side}")
        source_rise = (pos[:, j, 1] - floor) - (ref_pos[j, 1] - ref_lowest)
        avatar_rise = joints[:, b, 1] - rest[b, 1]
        ankle.append(np.abs(avatar_rise - scale * source_rise) * 100.0)
    return {
        "direction": np.concatenate(list(by_part.values())),
        "twist": np.concatenate(list(twists.values())),
        "ankle_cm": np.concatenate(ankle),
        "by_part": {k: float(np.median(v)) for k, v in {**by_part, **twists}.items() if len(v)},
    }


@dataclass
class RetargetBenchOptions:
    """What ``splatwear bench retarget`` measures (the command-line options; see ``--help``)."""

    device: str = "cpu"
    cmu_file: str = ""  # a real BVH measured beside the test rigs ("": the CMU file of the tests, when present)


def add_arguments(parser) -> None:
    parser.add_argument("--cmu-file", default="", metavar="FILE.bvh",
                        help="a Y-up BVH whose zero pose is its rest pose, measured beside the test rigs (default: tests/data's CMU 01_01)")  # fmt: skip


def options_from_args(args) -> RetargetBenchOptions:
    """The parsed command line as :class:`RetargetBenchOptions`."""
    return fill_options(RetargetBenchOptions, args)


def _summary(values: np.ndarray) -> dict:
    return {"median": float(np.median(values)), "p90": float(np.percentile(values, 90)), "samples": int(len(values))}


def _default_cmu_file():
    path = Path(__file__).resolve().parents[2] / "tests" / "data" / "bvh" / "cmu_01_01_first480.bvh"
    return path if path.is_file() else None


def run(options: RetargetBenchOptions, config) -> dict:
    import tempfile

    from splatwear.body import Body
    from splatwear.errors import InputError
    from splatwear.motion import load_clip, skeleton_for

    body = Body(config.body, device="cpu")
    skeleton = skeleton_for(body)
    rigs = []
    with tempfile.TemporaryDirectory(prefix="splatwear-bench-retarget-") as folder:
        for rig in TEST_RIGS:
            measured = []
            for motion in MOTIONS:
                path = write_rig_bvh(rig, motion, Path(folder) / f"{rig.name}_{motion}.bvh")
                clip = load_clip(path, body)
                measured.append(measure_clip(path, clip, skeleton, rig.up, rig.reference_frame))
            rigs.append(_rig_row(rig.name, f"{', '.join(MOTIONS)}; {_describe(rig)}", measured))
    cmu = Path(options.cmu_file) if options.cmu_file else _default_cmu_file()
    if cmu is not None:
        if not cmu.is_file():
            raise InputError(cmu, "BVH file does not exist")
        rigs.append(_rig_row(cmu.stem, "real capture, Y-up, zero pose = rest", [measure_clip(cmu, load_clip(cmu, body), skeleton)]))
    return {"machine": machine_summary("cpu"), "rigs": rigs,
            "targets": {"direction": {"median": 3.0, "p90": 8.0}, "twist": {"median": 10.0, "p90": 20.0}, "ankle_cm": {"median": 2.0}}}  # fmt: skip


def _describe(rig: TestRig) -> str:
    frames = {"world": "zero pose = rest", "along_x": "bones along local X, rest in frame 0", "rolled_y": "bones along local Y, rolled, rest in frame 0"}
    extras = [f"{rig.up}-up", f"{rig.rest}-pose rest", frames[rig.frames], f"{rig.order} order"]
    extras += ["6 channels per joint"] if rig.six_channels else []
    extras += ["zero-length End Sites"] if rig.zero_end_sites else []
    return ", ".join(extras)


def _rig_row(name: str, description: str, measured: list[dict]) -> dict:
    row = {"name": name, "what": description}
    for key in ("direction", "twist", "ankle_cm"):
        row[key] = _summary(np.concatenate([m[key] for m in measured]))
    parts = {}
    for m in measured:
        for part, value in m["by_part"].items():
            parts.setdefault(part, []).append(value)
    row["median_by_part"] = {part: float(np.mean(v)) for part, v in parts.items()}
    return row


def to_markdown(result: dict) -> str:
    targets = result["targets"]
    lines = [
        "# BVH retargeting (`splatwear bench retarget`)",
        "",
        result["machine"],
        "",
        "Each test rig writes the same known motion (a wave and a walk) in its own conventions; the "
        "source side is the file's own forward kinematics, the avatar side the loaded clip posed on anny. "
        "Direction: torso, hip line, neck→head, upper arm, forearm, hand, thigh, shin, foot (forward "
        "along the sole); twist: elbow/knee bend-plane normal against the avatar's hinge carried by "
        "both limb bones, and the sole normal; ankle: height change from rest, avatar vs source "
        "scaled by leg length. Degrees / cm, median and 90th percentile over all samples. Targets: "
        f"direction ≤ {targets['direction']['median']:g}° / {targets['direction']['p90']:g}°, twist ≤ "
        f"{targets['twist']['median']:g}° / {targets['twist']['p90']:g}°, ankle median ≤ {targets['ankle_cm']['median']:g} cm.",
        "",
        "| rig | direction median | p90 | twist median | p90 | ankle cm median | p90 | what |",
        "|---|---:|---:|---:|---:|---:|---:|---|",
    ]
    for r in result["rigs"]:
        d, t, a = r["direction"], r["twist"], r["ankle_cm"]
        lines.append(f"| {r['name']} | {d['median']:.2f} | {d['p90']:.2f} | {t['median']:.2f} | {t['p90']:.2f} | "
                     f"{a['median']:.2f} | {a['p90']:.2f} | {r['what']} |")  # fmt: skip
    parts = list(dict.fromkeys(p for r in result["rigs"] for p in r["median_by_part"]))
    lines += ["", "## Median error by part (°)", "", "| rig | " + " | ".join(parts) + " |", "|---|" + "---:|" * len(parts)]
    for r in result["rigs"]:
        lines.append(f"| {r['name']} | " + " | ".join(f"{r['median_by_part'][p]:.1f}" if p in r["median_by_part"] else "–" for p in parts) + " |")
    lines.append("")
    return "\n".join(lines)
