import math

import numpy as np
import pytest
import torch

from splatwear.errors import SplatwearError
from splatwear.core import Camera
from splatwear.layers import VirtualCameraRig, rig_rotations


@pytest.mark.parametrize("layout, count", [("17", 17), ("D", 17), ("A", 5), ("B", 9), ("C", 9), ("E", 33), ("7", 7), ("1", 1)])
def test_layout_counts_and_rotations(layout, count):
    rot = rig_rotations(layout)
    assert rot.shape == (count, 3, 3)
    eye = torch.eye(3, dtype=torch.float64).expand(count, 3, 3)
    assert torch.allclose(rot @ rot.transpose(1, 2), eye, atol=1e-12)
    assert torch.allclose(torch.linalg.det(rot), torch.ones(count, dtype=torch.float64), atol=1e-12)
    # Head-on first: image right = +X, image down = −Y, looking along −Z at an avatar facing +Z.
    assert torch.allclose(rot[0], torch.tensor([[1.0, 0, 0], [0, -1.0, 0], [0, 0, -1.0]], dtype=torch.float64))
    # All viewing directions distinct.
    forward = rot[:, 2, :]
    gram = forward @ forward.T - torch.eye(count, dtype=torch.float64)
    assert gram.max() < 1 - 1e-6


def test_paper_rig_angles():
    forward = rig_rotations("17")[:, 2, :].numpy()
    # Cameras look at the centre; the direction to each camera is −forward.
    to_cam = -forward
    about_y = to_cam[1:9]  # rotations about Y stay in the horizontal plane
    assert np.allclose(about_y[:, 1], 0.0)
    angles_y = sorted(np.round(np.degrees(np.arctan2(about_y[:, 0], about_y[:, 2])), 6))
    assert angles_y == [-135.0, -90.0, -45.0, -22.5, 22.5, 45.0, 90.0, 135.0]
    about_x = to_cam[9:17]
    assert np.allclose(about_x[:, 0], 0.0)
    angles_x = sorted(np.round(np.degrees(np.arctan2(-about_x[:, 1], about_x[:, 2])), 6))
    assert angles_x == [-135.0, -90.0, -45.0, -22.5, 22.5, 45.0, 90.0, 135.0]


def test_unknown_layout_and_bad_user_camera():
    with pytest.raises(SplatwearError, match="unknown layout"):
        rig_rotations("Q")
    distorted = Camera(torch.eye(4), torch.tensor([[50.0, 0, 32], [0, 50.0, 32], [0, 0, 1]]), 64, 64, distortion=(0.1, 0.0, 0.0, 0.0))
    with pytest.raises(SplatwearError, match="undistorted"):
        VirtualCameraRig("A", resolution=32).views(torch.zeros(3), torch.tensor(1.0), distorted)


def test_framing_keeps_the_sphere_in_view(device):
    rig = VirtualCameraRig("E", resolution=64, device=device)
    center = torch.tensor([0.1, 0.9, -0.2], device=device)
    radius = torch.tensor(0.8, device=device)
    views = rig.views(center, radius)
    g = torch.Generator().manual_seed(1)
    d = torch.nn.functional.normalize(torch.randn(500, 3, generator=g), dim=-1).to(device)
    pts = center + 0.8 * d  # on the sphere
    cam = torch.einsum("vij,nj->vni", views.viewmats[:, :3, :3], pts) + views.viewmats[:, None, :3, 3]
    u = views.proj[:, None, 0] * cam[..., 0] + views.proj[:, None, 2]
    v = views.proj[:, None, 1] * cam[..., 1] + views.proj[:, None, 3]
    assert (cam[..., 2] > 0).all()
    assert (u >= 0).all() and (u <= 64).all() and (v >= 0).all() and (v <= 64).all()
    # The centre lands at the image centre of every view.
    c = torch.einsum("vij,j->vi", views.viewmats[:, :3, :3], center) + views.viewmats[:, :3, 3]
    assert torch.allclose(views.proj[:, 0] * c[:, 0] + views.proj[:, 2], torch.full((33,), 32.0, device=device), atol=1e-4)


def test_user_view_is_squeezed_into_the_square():
    user = Camera.look_at((0.3, 1.2, 2.0), (0.0, 1.0, 0.0), 320, 240, 40.0)
    K, view = user.K, user.viewmat
    rig = VirtualCameraRig("A", resolution=100)
    views = rig.views(torch.zeros(3), torch.tensor(1.0), user)
    assert views.count == 6 and views.user_index == 5 and int(views.ortho[5]) == 0
    p = torch.tensor([0.2, 1.1, 0.1])
    cam = view[:3, :3] @ p + view[:3, 3]
    u_full = K[0, 0] * cam[0] / cam[2] + K[0, 2]
    v_full = K[1, 1] * cam[1] / cam[2] + K[1, 2]
    f = views.proj[5]
    assert math.isclose(float(f[0] * cam[0] / cam[2] + f[2]), float(u_full) * 100 / 320, rel_tol=1e-5)
    assert math.isclose(float(f[1] * cam[1] / cam[2] + f[3]), float(v_full) * 100 / 240, rel_tol=1e-5)
