"""BVH files from other skeletons: joints by role across naming families, channel orders,
6-channel joints, units, and the joint-map file."""

import json
import logging

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from splatwear.bench.retarget import CANONICAL, END_SITES
from splatwear.errors import InputError
from splatwear.motion import load_clip
from splatwear.motion.bvh import detect_units
from splatwear.motion.joint_roles import find_roles, split_name

# One skeleton (metres, arms out along ±X, hips 0.95 m above the toe tips), by role:
# (role, parent role, offset from the parent): bench retarget's canonical skeleton.
TEMPLATE = CANONICAL


def _sided(pattern):
    return {f"{r}.{s}": pattern(r, s) for r in ("thigh", "shin", "foot", "toe", "shoulder", "upper_arm", "forearm", "hand") for s in "LR"}


_CMU = {"thigh": "UpLeg", "shin": "Leg", "foot": "Foot", "toe": "ToeBase", "shoulder": "Shoulder", "upper_arm": "Arm", "forearm": "ForeArm", "hand": "Hand"}
_UNITY = {"thigh": "UpperLeg", "shin": "LowerLeg", "foot": "Foot", "toe": "Toes", "shoulder": "Shoulder", "upper_arm": "UpperArm", "forearm": "LowerArm", "hand": "Hand"}
_SMPL = {"thigh": "Hip", "shin": "Knee", "foot": "Ankle", "toe": "Foot", "shoulder": "Collar", "upper_arm": "Shoulder", "forearm": "Elbow", "hand": "Wrist"}
_SIDE = {"L": "Left", "R": "Right"}
FAMILIES = {  # names, rotation channel order, 6 channels on every joint, metres per file unit
    "cmu": ({"hips": "Hips", "spine0": "LowerBack", "spine1": "Spine", "spine2": "Spine1", "neck": "Neck", "head": "Head",
             **_sided(lambda r, s: _SIDE[s] + _CMU[r])}, "ZYX", False, 0.01),
    "mixamo": ({"hips": "mixamorig:Hips", "spine0": "mixamorig:Spine", "spine1": "mixamorig:Spine1", "spine2": "mixamorig:Spine2",
                "neck": "mixamorig:Neck", "head": "mixamorig:Head", **_sided(lambda r, s: "mixamorig:" + _SIDE[s] + _CMU[r])}, "ZXY", True, 0.01),
    "unity": ({"hips": "Hips", "spine0": "Spine", "spine1": "Chest", "spine2": "UpperChest", "neck": "Neck", "head": "Head",
               **_sided(lambda r, s: f"{_UNITY[r]}_{s}")}, "XYZ", False, 0.0254),
    "blender": ({"hips": "hips", "spine0": "spine", "spine1": "spine.001", "spine2": "chest", "neck": "neck", "head": "head",
                 **_sided(lambda r, s: f"{r}.{s}")}, "YXZ", False, 1.0),
    "smpl": ({"hips": "Pelvis", "spine0": "Spine1", "spine1": "Spine2", "spine2": "Spine3", "neck": "Neck", "head": "Head",
              **_sided(lambda r, s: f"{s}_{_SMPL[r]}")}, "XZY", True, 1.0),
}  # fmt: skip


def _motion(frames=5, seed=3):
    """Random joint rotations (up to ~35°) and a root path (metres), one per frame."""
    rng = np.random.default_rng(seed)
    rotations = Rotation.from_rotvec(rng.normal(scale=0.35, size=(frames * len(TEMPLATE), 3))).as_matrix()
    rotations = rotations.reshape(frames, len(TEMPLATE), 3, 3)
    rotations[0] = np.eye(3)  # frame 0 is the rest pose
    root = np.array(TEMPLATE[0][2]) + np.cumsum(rng.normal(scale=0.03, size=(frames, 3)), axis=0)
    return rotations, root


def write_family_bvh(path, names, order="ZYX", six=False, metres_per_unit=1.0, motion=None):
    rotations, root = motion if motion is not None else _motion()
    u = 1.0 / metres_per_unit
    roles = [r for r, _, _ in TEMPLATE]
    lines, channels = ["HIERARCHY"], []
    rot_channels = [f"{a}rotation" for a in order]

    def emit(i, depth):
        role, _, offset = TEMPLATE[i]
        pad = "  " * depth
        head = "ROOT" if i == 0 else "JOINT"
        pos = i == 0 or six
        chans = (["Xposition", "Yposition", "Zposition"] if pos else []) + rot_channels
        channels.append((i, pos))
        lines.extend([f"{pad}{head} {names[role]}", f"{pad}{{", f"{pad}  OFFSET {' '.join(f'{x * u:.6f}' for x in offset)}",
                      f"{pad}  CHANNELS {len(chans)} {' '.join(chans)}"])  # fmt: skip
        kids = [k for k, (_, parent, _) in enumerate(TEMPLATE) if parent == role]
        for k in kids:
            emit(k, depth + 1)
        if role in END_SITES:
            lines.extend([f"{pad}  End Site", f"{pad}  {{", f"{pad}    OFFSET {' '.join(f'{x * u:.6f}' for x in END_SITES[role])}", f"{pad}  }}"])
        lines.append(f"{pad}}}")

    emit(0, 0)
    rows = []
    for t in range(len(rotations)):
        row = []
        for i, pos in channels:
            if pos:
                row += list((root[t] if i == 0 else np.array(TEMPLATE[i][2])) * u)
            row += list(Rotation.from_matrix(rotations[t, i]).as_euler(order.upper(), degrees=True))  # intrinsic: R = R1·R2·R3
        rows.append(" ".join(f"{v:.6f}" for v in row))
    lines += ["MOTION", f"Frames: {len(rows)}", "Frame Time: 0.033333"] + rows
    path.write_text("\n".join(lines) + "\n")
    assert roles[0] == "hips"
    return path


@pytest.mark.parametrize(
    "name, side, base",
    [("LeftUpLeg", "L", "upleg"), ("LHipJoint", "L", "hipjoint"), ("mixamorig:RightForeArm", "R", "forearm"),
     ("mixamorig_LeftHand", "L", "hand"), ("UpperArm_L", "L", "upperarm"), ("LowerLeg_R", "R", "lowerleg"),
     ("upper_arm.L", "L", "upperarm"), ("shin.R", "R", "shin"), ("L_Hip", "L", "hip"), ("R_Collar", "R", "collar"),
     ("Bip01 L Thigh", "L", "thigh"), ("Hand_Left", "L", "hand"), ("calf_r", "R", "calf"), ("LowerBack", None, "lowerback"),
     ("Spine1", None, "spine1"), ("Pelvis", None, "pelvis"), ("Root", None, "root"), ("LeftToe_End", "L", "toeend")],
)  # fmt: skip
def test_split_name(name, side, base):
    assert split_name(name) == (side, base)


@pytest.mark.parametrize("family", sorted(FAMILIES))
def test_roles_are_found_in_every_family(family):
    names, *_ = FAMILIES[family]
    joint_names = [names[r] for r, _, _ in TEMPLATE]
    roles_of = [r for r, _, _ in TEMPLATE]
    parents = [roles_of.index(p) if p else -1 for _, p, _ in TEMPLATE]
    roles = find_roles(joint_names, parents)
    for role in roles_of:
        if not role.startswith("spine"):
            assert roles[role] == roles_of.index(role), (family, role)
    assert roles["spine"] == [roles_of.index(f"spine{k}") for k in range(3)]


@pytest.fixture(scope="module")
def reference_clip(tmp_path_factory, body):
    names, order, six, unit = FAMILIES["cmu"]
    return load_clip(write_family_bvh(tmp_path_factory.mktemp("cmu") / "cmu.bvh", names, order, six, unit), body)


@pytest.mark.parametrize("family", ["mixamo", "unity", "blender", "smpl"])
def test_every_family_gives_the_same_clip(tmp_path, body, reference_clip, family, caplog):
    names, order, six, unit = FAMILIES[family]
    with caplog.at_level(logging.INFO, logger="splatwear.motion.bvh"):
        clip = load_clip(write_family_bvh(tmp_path / f"{family}.bvh", names, order, six, unit), body)
    assert np.allclose(clip.rotations.numpy(), reference_clip.rotations.numpy(), atol=1e-4)
    assert np.allclose(clip.root_translation.numpy(), reference_clip.root_translation.numpy(), atol=1e-4)
    expected = {1.0: "m", 0.01: "cm", 0.0254: "in"}[unit]
    assert f"units look like {expected} " in caplog.text
    # and it moves: the knee and elbow deltas are not the identity
    assert float((reference_clip.rotations[-1] - reference_clip.rotations[0]).abs().max()) > 0.2


def test_detect_units():
    assert detect_units(95.0) == ("cm", 0.01)
    assert detect_units(0.95) == ("m", 1.0)
    assert detect_units(37.0) == ("in", 0.0254)
    assert detect_units(910.0) == ("mm", 0.001)


def test_joint_map_file_maps_unknown_names(tmp_path, body, reference_clip):
    names = {role: f"Bone_{k:02d}" for k, (role, _, _) in enumerate(TEMPLATE)}
    path = write_family_bvh(tmp_path / "custom.bvh", names, "ZYX", False, 0.01)
    with pytest.raises(InputError, match=r"cannot tell which joint is the thigh.L, shin.L, foot.L.*--joint-map") as info:
        load_clip(path, body)
    assert "custom.bvh" in str(info.value) and "Bone_00" in str(info.value)
    mapping = {role: names[role] for role, _, _ in TEMPLATE if not role.startswith("spine")}
    joint_map = tmp_path / "map.json"
    joint_map.write_text(json.dumps(mapping))
    clip = load_clip(path, body, joint_map=joint_map)
    assert np.allclose(clip.rotations.numpy(), reference_clip.rotations.numpy(), atol=1e-4)


@pytest.mark.parametrize(
    "content, message",
    [("{not json", "not valid JSON"), ('["a"]', "JSON object of role"), ('{"elbow.L": "Bone_01"}', "unknown role"),
     ('{"thigh.L": "NoSuchBone"}', "NoSuchBone are not in the motion file")],
)  # fmt: skip
def test_bad_joint_maps(tmp_path, body, content, message):
    names, order, six, unit = FAMILIES["cmu"]
    path = write_family_bvh(tmp_path / "cmu.bvh", names, order, six, unit)
    joint_map = tmp_path / "map.json"
    joint_map.write_text(content)
    with pytest.raises(InputError, match=message):
        load_clip(path, body, joint_map=joint_map)
    with pytest.raises(InputError, match="does not exist"):
        load_clip(path, body, joint_map=tmp_path / "gone.json")
