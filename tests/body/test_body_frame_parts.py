"""Body in our world (Y-up, facing +Z, feet on the floor), part labels and the always-visible mask."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from scipy.spatial import cKDTree

from splatwear.body import ANNY_TO_WORLD, PART_NAMES, Body, mirror_part
from splatwear.config import BodyConfig
from splatwear.errors import SplatwearError


def joint(body, name):
    return body.rest_joints[body.bone_names.index(name)]


def test_sizes_and_dtypes(body):
    assert body.rest_vertices.shape == (13718, 3) and body.rest_vertices.dtype == torch.float32
    assert body.triangles.shape == (27420, 3) and body.triangles.dtype == torch.int64
    assert body.rest_joints.shape == (104, 3) and len(body.bone_names) == 104
    assert body.bone_parents[0] == -1
    assert all(0 <= p < i for i, p in enumerate(body.bone_parents) if i > 0)


def test_y_up_feet_on_floor_plausible_height(body):
    v = body.rest_vertices
    assert abs(float(v[:, 1].min())) < 1e-4  # feet on y = 0
    height = float(v[:, 1].max())
    assert 1.55 < height < 1.70, height  # anny: 1.625 m at phenotype 0.5
    assert float(joint(body, "head")[1]) > float(joint(body, "spine01")[1]) > float(joint(body, "root")[1])
    assert float(joint(body, "root")[1]) > float(joint(body, "lowerleg01.L")[1]) > float(joint(body, "foot.L")[1])
    # Horizontally centred on the root.
    assert abs(float(joint(body, "root")[0])) < 1e-4 and abs(float(joint(body, "root")[2])) < 1e-4


def test_faces_plus_z_left_is_plus_x(body):
    # Toes ahead of the ankle, the face ahead of the back of the head.
    for side in "LR":
        assert float(joint(body, f"toe1-1.{side}")[2]) > float(joint(body, f"foot.{side}")[2]) + 0.05
    head = body.rest_vertices[body.vertex_part == PART_NAMES.index("head")]
    head_joint_z = float(joint(body, "head")[2])  # the skull base, behind the face
    assert float(head[:, 2].max()) - head_joint_z > 0.08
    assert float(head[:, 2].max()) - head_joint_z > head_joint_z - float(head[:, 2].min())
    nose = head[head[:, 2].argmax()]  # the most forward head vertex lies on the mid-plane
    assert abs(float(nose[0])) < 0.01
    # Left (.L) bones at +X.
    assert float(joint(body, "upperarm01.L")[0]) > 0.1 and float(joint(body, "upperarm01.R")[0]) < -0.1


def test_frame_conversion_is_a_rotation():
    assert np.allclose(ANNY_TO_WORLD @ ANNY_TO_WORLD.T, np.eye(3)) and np.isclose(np.linalg.det(ANNY_TO_WORLD), 1.0)
    # anny up (+Z) -> our up (+Y); anny forward (-Y) -> our forward (+Z).
    assert np.allclose(ANNY_TO_WORLD @ [0, 0, 1], [0, 1, 0]) and np.allclose(ANNY_TO_WORLD @ [0, -1, 0], [0, 0, 1])


def test_triangles_wind_outward(body):
    v, f = body.rest_vertices.double(), body.triangles
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    volume = float((torch.linalg.cross(a, b) * c).sum()) / 6.0
    assert 0.03 < volume < 0.09  # m³, positive for outward winding (~55 kg body)
    normals = body.rest_pose().triangle_normals[0]
    top = body.rest_vertices[f].mean(1)[:, 1].argmax()
    assert float(normals[top, 1]) > 0.5  # the crown's normal points up


def test_parts_cover_every_triangle_and_vertex(body):
    for labels in (body.triangle_part, body.vertex_part):
        assert int(labels.min()) >= 0 and int(labels.max()) < len(PART_NAMES)
        counts = torch.bincount(labels, minlength=len(PART_NAMES))
        assert (counts > 0).all(), dict(zip(PART_NAMES, counts.tolist()))
    assert body.triangle_part.shape == (27420,) and body.vertex_part.shape == (13718,)


def test_parts_are_where_they_belong(body):
    v = body.rest_vertices
    centre = {name: v[body.vertex_part == i].mean(0) for i, name in enumerate(PART_NAMES)}
    assert float(centre["head"][1]) > float(centre["neck"][1]) > float(centre["torso"][1])
    assert float(centre["torso"][1]) > float(centre["thigh_l"][1]) > float(centre["shin_l"][1]) > float(centre["foot_l"][1])
    assert float(centre["upperarm_l"][1]) > float(centre["forearm_l"][1]) > float(centre["hand_l"][1])
    assert float(centre["upperarm_l"][0]) > 0.1 and float(centre["hand_l"][0]) > float(centre["forearm_l"][0]) > float(centre["upperarm_l"][0])
    assert float(v[body.vertex_part == PART_NAMES.index("foot_l"), 1].max()) < 0.2


def test_parts_left_right_symmetric(body):
    v = body.rest_vertices.numpy()
    mirrored = v * np.array([-1.0, 1.0, 1.0])
    dist, nearest = cKDTree(v).query(mirrored)
    assert np.median(dist) < 1e-4  # the mesh itself is symmetric
    parts = body.vertex_part.numpy()
    expected = np.array([mirror_part(int(p)) for p in parts])
    agree = (parts[nearest] == expected)[dist < 1e-3]
    assert agree.mean() > 0.995, agree.mean()
    assert (dist < 1e-3).mean() > 0.99


def test_face_masks_match_anny(body, anny_model):
    from anny.face_segmentation import get_face_segmentation_mask

    from splatwear.body.body import _face_masks

    ours = _face_masks(anny_model)
    for label in ("head", "hand.L", "foot.R"):
        assert np.array_equal(ours[label], get_face_segmentation_mask(anny_model, [label]).cpu().numpy())
    hands = torch.tensor(ours["hand.L"])
    assert (body.triangle_part[hands] == PART_NAMES.index("hand_l")).all()


def test_always_visible_follows_config(body):
    visible_parts = [PART_NAMES.index(n) for n in BodyConfig().always_visible]
    assert torch.equal(body.always_visible, torch.isin(body.triangle_part, torch.tensor(visible_parts)))
    assert not body.always_visible[body.triangle_part == PART_NAMES.index("torso")].any()
    assert body.always_visible[body.triangle_part == PART_NAMES.index("head")].all()


def test_bad_config_is_a_splatwear_error():
    with pytest.raises(SplatwearError, match="always_visible"):
        Body(BodyConfig(always_visible=("head", "tail")))
    with pytest.raises(SplatwearError, match=r"body\.height"):
        Body(BodyConfig(height=1.7))  # metres instead of anny's [0, 1] scale


def test_phenotype_changes_shape(body):
    tall = Body(BodyConfig(height=0.9, always_visible=("head",)))
    assert float(tall.rest_vertices[:, 1].max()) > float(body.rest_vertices[:, 1].max()) + 0.05
    assert abs(float(tall.rest_vertices[:, 1].min())) < 1e-4
    assert int(tall.always_visible.sum()) == int((tall.triangle_part == 0).sum())
