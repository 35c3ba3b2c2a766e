"""The motion skeleton: FK agrees with Body.pose, IK reaches its targets without flipping."""

from __future__ import annotations

import numpy as np

from splatwear.motion.posing import Poser
from splatwear.core import rotvec_to_matrix


def test_forward_kinematics_matches_body_pose(body, skeleton):
    rng = np.random.default_rng(0)
    deltas = rotvec_to_matrix(rng.normal(scale=0.3, size=(3, skeleton.num_bones, 3)))
    translation = rng.normal(scale=0.2, size=(3, 3))
    _, joints = skeleton.forward(deltas, translation)
    posed = body.pose(deltas, translation).joints.numpy()
    assert np.abs(joints - posed).max() < 1e-4  # m (float32 in Body)


def test_two_bone_ik_reaches_targets_and_bends_forwards(skeleton):
    rng = np.random.default_rng(1)
    frames = 16
    pose = Poser(skeleton, frames)
    pose.rotate("root", rotvec_to_matrix(rng.normal(scale=0.2, size=(frames, 3))))
    ankle = skeleton.rest_joints[skeleton.index("foot.L")]
    offsets = np.stack([rng.uniform(-0.1, 0.1, frames), rng.uniform(0.0, 0.35, frames), rng.uniform(-0.3, 0.3, frames)], -1)
    pose.translation[:, 1] = -0.05
    target = ankle + offsets
    pose.solve_limb("leg", "L", target, end_world=np.broadcast_to(np.eye(3), (frames, 3, 3)).copy())
    world, joints = pose.forward()
    assert np.abs(joints[:, skeleton.index("foot.L")] - target).max() < 1e-3
    assert np.allclose(world[:, skeleton.index("foot.L")], np.eye(3), atol=1e-9)
    # The knee points forwards (along the pelvis' +Z) of the hip→ankle line: no flipped knees.
    hip, knee = joints[:, skeleton.index("upperleg01.L")], joints[:, skeleton.index("lowerleg01.L")]
    line = (target - hip) / np.linalg.norm(target - hip, axis=-1, keepdims=True)
    off_line = (knee - hip) - np.sum((knee - hip) * line, -1, keepdims=True) * line
    forward = world[:, 0] @ np.array([0.0, 0.0, 1.0])
    assert np.all(np.sum(off_line * forward, -1) > 0.0)


def test_out_of_reach_targets_straighten_the_limb(skeleton):
    pose = Poser(skeleton, 1)
    far = skeleton.rest_joints[skeleton.index("foot.L")] + np.array([[0.0, -0.5, 0.0]])
    pose.solve_limb("leg", "L", far)
    _, joints = pose.forward()
    hip, knee, ankle = (joints[0, skeleton.index(n)] for n in ("upperleg01.L", "lowerleg01.L", "foot.L"))
    reach = np.linalg.norm(ankle - hip)
    assert reach > 0.99 * (np.linalg.norm(knee - hip) + np.linalg.norm(ankle - knee))
    direction = (ankle - hip) / reach
    wanted = (far[0] - hip) / np.linalg.norm(far[0] - hip)
    assert direction @ wanted > 0.9999
