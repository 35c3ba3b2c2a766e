"""Collision capsules: fit to the skin, symmetry, joint-driven endpoints, signed distance."""

from __future__ import annotations

import numpy as np
import torch
from scipy.spatial.transform import Rotation

from splatwear.body import PART_NAMES, capsule_signed_distance
from splatwear.config import BodyConfig

CAPSULE_PARTS = ("torso", "neck", "upperarm_l", "upperarm_r", "forearm_l", "forearm_r", "thigh_l", "thigh_r", "shin_l", "shin_r")


def test_every_listed_part_has_capsules(body):
    parts = {PART_NAMES[int(p)] for p in body.capsules.part}
    assert parts == set(CAPSULE_PARTS)
    caps = body.capsules
    assert caps.joint_a.dtype == torch.int64 and caps.radius_a.dtype == torch.float32
    assert len(caps) == len(caps.names) == caps.joint_a.shape[0] == caps.offsets.shape[0]
    assert (caps.radius_a >= 0).all() and (caps.radius_b >= 0).all() and float(caps.radius_a.max()) < 0.2


def test_capsule_fit(body):
    """Capsules stay inside the skin; report how much of each part lies within radius + 1 cm."""
    tolerance = BodyConfig().capsule_cover_tolerance
    assert tolerance == 0.01
    report = body.capsule_fit()
    print("\npart        vertices  within r+1cm  (any capsule)  inside  median gap")
    for part, row in report.items():
        print(f"{part:<11} {row['vertices']:>8}  {row['covered']:>12.1%}  {row['covered_any']:>13.1%}  {row['inside']:>6.1%}  {row['median_gap'] * 1000:>7.1f} mm")
    assert set(report) == set(CAPSULE_PARTS)
    for part, row in report.items():
        assert row["inside"] == 1.0, (part, row)  # no skin vertex inside any capsule at rest
        # At least half of each part's skin within 1 cm of its capsules (median gap ≤ 1 cm).
        assert row["covered"] >= 0.5 and row["median_gap"] <= tolerance, (part, row)
    for part in ("upperarm_l", "upperarm_r", "forearm_l", "forearm_r"):  # the arms: ≥ 90 % within 1 cm
        assert report[part]["covered"] >= 0.9, (part, report[part])


def test_capsules_left_right_symmetric(body):
    caps = body.capsules
    ends = caps.endpoints(body.rest_joints)
    mirror = torch.tensor([-1.0, 1.0, 1.0])
    close = 2.5e-3  # anny's skeleton itself is off the mid-plane by up to 1 mm (neck03 at x = 1.0 mm)
    for i, name in enumerate(caps.names):
        if name.endswith("_l"):
            j = caps.names.index(name[:-2] + "_r")
            assert torch.allclose(ends[i] * mirror, ends[j], atol=close), name
            assert torch.isclose(caps.radius_a[i], caps.radius_a[j]) and torch.isclose(caps.radius_b[i], caps.radius_b[j])
        elif not name.endswith("_r"):  # central capsules map onto themselves (ends possibly swapped)
            flipped = ends[i] * mirror
            assert torch.allclose(flipped, ends[i], atol=close) or torch.allclose(flipped.flip(0), ends[i], atol=close), name


def test_endpoints_move_rigidly_with_the_joints(body):
    caps = body.capsules
    R = torch.tensor(Rotation.from_rotvec([0.3, -1.1, 0.4]).as_matrix(), dtype=torch.float32)
    t = torch.tensor([0.5, -0.2, 1.0])
    moved = caps.endpoints(body.rest_joints @ R.T + t)
    assert torch.allclose(moved, caps.endpoints(body.rest_joints) @ R.T + t, atol=1e-5)
    batch = caps.endpoints(torch.stack([body.rest_joints, body.rest_joints + t]))
    assert batch.shape == (2, len(caps), 2, 3)
    assert torch.allclose(batch[1] - batch[0], t.expand(len(caps), 2, 3), atol=1e-5)


def test_capsules_follow_a_pose(body):
    """Bend the left elbow: the forearm capsule follows the forearm's skin."""
    rotations = body.identity_rotations()
    elbow = body.bone_names.index("lowerarm01.L")
    rotations[elbow] = torch.tensor(Rotation.from_rotvec([-1.2, 0.0, 0.0]).as_matrix(), dtype=torch.float32)
    pose = body.pose(rotations)
    posed = body.capsule_fit(pose)["forearm_l"]
    assert posed["covered"] >= 0.9 * body.capsule_fit()["forearm_l"]["covered"]
    # Only the skin folding into the elbow crease may enter a capsule (LBS collapses it).
    forearm = (body.vertex_part == PART_NAMES.index("forearm_l")) & body.skin
    points = pose.vertices[0, forearm]
    away = (points - pose.joints[0, elbow]).norm(dim=1) > 0.06
    sd = body.capsules.signed_distance(points[away], pose.joints[0])
    assert float(sd.min()) >= -1e-6


def test_signed_distance_reference_values():
    ends = torch.tensor([[[0.0, 0.0, 0.0], [0.0, 1.0, 0.0]]])
    r_a, r_b = torch.tensor([0.1]), torch.tensor([0.3])
    points = torch.tensor(
        [
            [0.0, 0.5, 0.0],  # on the axis, middle: −(0.1 + 0.3)/2
            [2.0, 0.5, 0.0],  # beside the middle: 2 − 0.2
            [0.0, -1.0, 0.0],  # beyond end a: 1 − 0.1
            [0.0, 1.0, 0.5],  # beside end b: 0.5 − 0.3
        ]
    )
    expected = torch.tensor([[-0.2], [1.8], [0.9], [0.2]])
    assert torch.allclose(capsule_signed_distance(points, ends, r_a, r_b), expected, atol=1e-6)


def test_capsules_plain_tensors_on_device(body, body_on, device):
    caps = body_on(device).capsules
    joints = body_on(device).rest_joints
    ends = caps.endpoints(joints)
    assert ends.device.type == torch.device(device).type
    assert np.allclose(ends.cpu().numpy(), body.capsules.endpoints(body.rest_joints).numpy(), atol=1e-5)


def test_capsule_frames_follow_their_own_limb(body):
    """Wrist and hinge-like elbow motions leave the upper arm's capsules where they were (to
    within 1 mm: upperarm02 sits slightly off the shoulder–elbow line, so those capsules' axes are
    not exactly the upper arm's)."""
    caps = body.capsules
    rest = caps.endpoints(body.rest_joints)
    j = body.rest_joints
    shoulder, elbow, wrist = (body.bone_names.index(n) for n in ("upperarm01.L", "lowerarm01.L", "wrist.L"))
    hinge = torch.linalg.cross(j[elbow] - j[shoulder], j[wrist] - j[elbow])
    hinge = hinge / hinge.norm()
    upper_arm = [i for i, n in enumerate(caps.names) if n.endswith("_l") and ("upperarm" in n or "deltoid" in n)]
    forearm = caps.names.index("forearm_l")
    for bone, rotvec in ((wrist, torch.tensor([0.5, 0.3, -0.6])), (elbow, 0.6 * hinge)):
        rotations = body.identity_rotations()
        rotations[bone] = torch.tensor(Rotation.from_rotvec(rotvec.numpy()).as_matrix(), dtype=torch.float32)
        posed = caps.endpoints(body.pose(rotations).joints[0])
        moved = (posed - rest).norm(dim=-1).amax(dim=-1)
        assert float(moved[upper_arm].max()) < 1e-3
        others = [i for i in range(len(caps)) if i not in upper_arm and i != forearm]
        assert float(moved[others].max()) < 1e-5
    assert float(moved[forearm]) > 0.01  # the elbow bend swings the forearm capsule


def test_fit_reproduces_the_cached_capsules(body):
    """Fitting afresh (here the forearm alone: it is its part's only capsule) gives what Body loaded."""
    from splatwear.body.capsules import CAPSULE_SPECS, fit_capsules

    spec = next(s for s in CAPSULE_SPECS if s[0] == "forearm_l")
    fresh = fit_capsules(
        body.rest_vertices.numpy().astype(np.float64),
        body.rest_joints.numpy().astype(np.float64),
        body.vertex_part.numpy(),
        body.skin.numpy(),
        body.bone_names,
        BodyConfig().capsule_cover_tolerance,
        specs=(spec,),
    )
    assert fresh.names == ("forearm_l", "forearm_r")
    for k, name in enumerate(fresh.names):
        i = body.capsules.names.index(name)
        assert torch.allclose(fresh.offsets[k], body.capsules.offsets[i], atol=1e-6)
        assert torch.isclose(fresh.radius_a[k], body.capsules.radius_a[i]) and torch.isclose(fresh.radius_b[k], body.capsules.radius_b[i])
        assert int(fresh.joint_a[k]) == int(body.capsules.joint_a[i]) and int(fresh.lateral_to[k]) == int(body.capsules.lateral_to[i])
