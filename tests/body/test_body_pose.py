"""Posing: identity = rest, agreement with anny, world-axis rotations, batching, bad input."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from splatwear.body import ANNY_TO_WORLD
from splatwear.errors import SplatwearError



def bone(body, name):
    return body.bone_names.index(name)


def random_rotations(frames, bones, max_angle, seed):
    rng = np.random.default_rng(seed)
    vecs = rng.normal(size=(frames * bones, 3))
    vecs *= (rng.uniform(0, max_angle, size=(frames * bones, 1)) / np.linalg.norm(vecs, axis=1, keepdims=True))
    return torch.tensor(Rotation.from_rotvec(vecs).as_matrix().reshape(frames, bones, 3, 3), dtype=torch.float32)


def descendants(body, index):
    out = {index}
    for child, parent in enumerate(body.bone_parents):
        if parent in out:
            out.add(child)
    return out


def test_identity_is_rest(body):
    pose = body.pose(body.identity_rotations())
    assert pose.vertices.shape == (1, 13718, 3) and pose.joints.shape == (1, 104, 3)
    assert pose.triangle_normals.shape == (1, 27420, 3)
    assert torch.allclose(pose.vertices[0], body.rest_vertices, atol=1e-6)
    assert torch.allclose(pose.joints[0], body.rest_joints, atol=1e-6)
    rest = body.rest_pose()
    assert torch.equal(rest.vertices[0], body.rest_vertices)
    assert body.identity_rotations(5).shape == (5, 104, 3, 3)


def test_rest_matches_anny_output(body, anny_model):
    """Our rest pose is anny's identity pose mapped by C (plus the floor lift), vertex for vertex."""
    out = anny_model(pose_parameters=torch.eye(4, dtype=anny_model.dtype).expand(1, 104, 4, 4))
    converted = out["vertices"][0].numpy() @ ANNY_TO_WORLD.T
    converted[:, 1] -= converted[:, 1].min()
    assert np.abs(converted - body.rest_vertices.numpy()).max() < 2e-5


def test_random_pose_matches_anny(body, anny_model):
    """Skinning and FK agree with anny's own forward pass for deltas converted by hand."""
    rotations = random_rotations(2, 104, 0.6, seed=1)
    translation = torch.tensor([[0.3, 0.1, -0.2], [0.0, 0.5, 1.0]])
    ours = body.pose(rotations, translation)
    C = torch.tensor(ANNY_TO_WORLD)
    delta = torch.eye(4, dtype=torch.float64).repeat(2, 104, 1, 1)
    delta[..., :3, :3] = C.T @ rotations.double() @ C  # our axes -> anny's (root reference is I)
    delta[:, 0, :3, 3] = translation.double() @ C  # Cᵀ t
    out = anny_model(pose_parameters=delta)
    lift = -float((anny_model(pose_parameters=torch.eye(4, dtype=torch.float64).expand(1, 104, 4, 4))["vertices"][0] @ C.T)[:, 1].min())
    expected = out["vertices"] @ C.T + torch.tensor([0.0, lift, 0.0], dtype=torch.float64)
    assert (ours.vertices.double() - expected).abs().max() < 1e-4
    joints = out["bone_poses"][..., :3, 3] @ C.T + torch.tensor([0.0, lift, 0.0], dtype=torch.float64)
    assert (ours.joints.double() - joints).abs().max() < 1e-4


def test_rotations_are_in_our_world_axes(body):
    """A delta R at the left shoulder rotates the arm's bone offsets by exactly R in our world."""
    rotations = body.identity_rotations()
    R = torch.tensor(Rotation.from_rotvec([0.0, 0.0, np.radians(60)]).as_matrix(), dtype=torch.float32)
    shoulder, elbow, wrist = bone(body, "upperarm01.L"), bone(body, "lowerarm01.L"), bone(body, "wrist.L")
    rotations[shoulder] = R
    joints = body.pose(rotations).joints[0]
    rest = body.rest_joints
    assert torch.allclose(joints[elbow] - joints[shoulder], R @ (rest[elbow] - rest[shoulder]), atol=1e-5)
    assert torch.allclose(joints[wrist] - joints[shoulder], R @ (rest[wrist] - rest[shoulder]), atol=1e-5)
    assert float(joints[wrist, 1]) > float(rest[wrist, 1]) + 0.2  # +60° about +Z raises the left arm


def test_root_rotation_and_translation(body):
    rotations = body.identity_rotations()
    R = torch.tensor(Rotation.from_rotvec([0.0, np.pi / 2, 0.0]).as_matrix(), dtype=torch.float32)
    rotations[0] = R
    t = torch.tensor([1.0, 0.0, 2.0])
    pose = body.pose(rotations, t)
    root = body.rest_joints[0]
    assert torch.allclose(pose.joints[0, 0], root + t, atol=1e-5)  # the root turns about itself
    assert torch.allclose(pose.vertices[0] - root - t, (body.rest_vertices - root) @ R.T, atol=1e-4)
    # Facing +Z turned by +90° about +Y faces +X: the toes now point along +X.
    toe, ankle = bone(body, "toe1-1.L"), bone(body, "foot.L")
    forward = pose.joints[0, toe] - pose.joints[0, ankle]
    assert float(forward[0]) > 0.1 and abs(float(forward[2])) < 0.05
    shifted = body.pose(body.identity_rotations(), t)
    assert torch.allclose(shifted.vertices[0], body.rest_vertices + t, atol=1e-5)


@pytest.mark.parametrize("name", ["lowerarm01.L", "upperleg01.R", "neck01"])
def test_bone_rotation_moves_only_descendants(body, name):
    index = bone(body, name)
    moving = sorted(descendants(body, index))
    rotations = body.identity_rotations()
    rotations[index] = torch.tensor(Rotation.from_rotvec([0.4, -0.3, 0.5]).as_matrix(), dtype=torch.float32)
    pose = body.pose(rotations)
    moved_joints = (pose.joints[0] - body.rest_joints).norm(dim=1) > 1e-5
    expected = torch.zeros(104, dtype=torch.bool)
    expected[moving[1:]] = True  # the bone's own head stays
    assert torch.equal(moved_joints, expected)
    # Vertices with no skinning weight on the subtree stay exactly; the subtree's own vertices move.
    from splatwear.body.anny_model import load_anny_model

    model = load_anny_model()
    subtree = torch.isin(model.vertex_bone_indices, torch.tensor(moving)) & (model.vertex_bone_weights > 0)
    weight = (model.vertex_bone_weights * subtree).sum(1)
    moved = (pose.vertices[0] - body.rest_vertices).norm(dim=1)
    assert float(moved[weight == 0].max()) < 1e-5
    assert float(moved[weight > 0.99].min()) > 1e-4


def test_batched_equals_per_frame(body):
    rotations = random_rotations(4, 104, 0.5, seed=2)
    translation = torch.tensor([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.0, 0.2, 0.0], [0.0, 0.0, -0.3]])
    batched = body.pose(rotations, translation)
    for k in range(4):
        single = body.pose(rotations[k], translation[k])
        assert torch.allclose(batched.vertices[k], single.vertices[0], atol=1e-5)
        assert torch.allclose(batched.joints[k], single.joints[0], atol=1e-5)
        assert torch.allclose(batched.triangle_normals[k], single.triangle_normals[0], atol=1e-4)


def test_triangle_normals_unit_and_consistent(body):
    pose = body.pose(random_rotations(1, 104, 0.3, seed=3))
    n = pose.triangle_normals[0]
    assert torch.allclose(n.norm(dim=1), torch.ones(len(n)), atol=1e-4)
    v, f = pose.vertices[0].double(), body.triangles
    reference = np.cross((v[f[:, 1]] - v[f[:, 0]]).numpy(), (v[f[:, 2]] - v[f[:, 0]]).numpy())
    reference /= np.linalg.norm(reference, axis=1, keepdims=True)
    assert np.abs(reference - n.numpy()).max() < 1e-3


def test_pose_on_device_matches_cpu(body, body_on, device):
    target = body_on(device)
    rotations = random_rotations(2, 104, 0.4, seed=4)
    pose = target.pose(rotations.to(device), torch.zeros(2, 3, device=device))
    assert pose.vertices.device.type == torch.device(device).type
    assert target.capsules.radius_a.device.type == torch.device(device).type
    reference = body.pose(rotations)
    assert torch.allclose(pose.vertices.cpu(), reference.vertices, atol=1e-4)


@pytest.mark.parametrize(
    "rotations, translation, message",
    [
        (torch.zeros(104, 3), None, "shape"),
        (torch.eye(3).expand(2, 103, 3, 3), None, "shape"),
        (torch.eye(3).expand(2, 104, 3, 3) * float("nan"), None, "NaN"),
        (torch.eye(3).expand(104, 3, 3) * 2.0, None, "not a rotation"),
        (-torch.eye(3).expand(104, 3, 3), None, "not a rotation"),
        ("upright", None, "numeric"),
        (torch.eye(3).expand(2, 104, 3, 3), torch.zeros(3, 3), "root_translation must have shape"),
        (torch.eye(3).expand(104, 3, 3), torch.tensor([0.0, float("nan"), 0.0]), "NaN"),
        (torch.eye(3).expand(104, 3, 3), torch.tensor([0.0, 0.0, 250.0]), "exceeds"),
    ],
)
def test_bad_pose_input_is_a_splatwear_error(body, rotations, translation, message):
    with pytest.raises(SplatwearError, match=message):
        body.pose(rotations, translation)


def test_pose_joints_equals_pose(body):
    rotations = random_rotations(3, 104, 0.5, seed=5)
    translation = torch.tensor([0.2, 0.0, -0.1]).expand(3, 3)
    assert torch.allclose(body.pose_joints(rotations, translation), body.pose(rotations, translation).joints, atol=1e-6)
    with pytest.raises(SplatwearError, match="NaN"):
        body.pose_joints(rotations * float("nan"))
