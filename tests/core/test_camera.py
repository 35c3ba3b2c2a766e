"""The one Camera: constructors agree on the same pose, projection, scaling, distortion."""

from __future__ import annotations

import math

import pytest
import torch

from splatwear.core import Camera
from splatwear.errors import SplatwearError
from splatwear.splat.camera import intrinsics_from_fov, look_at
from splatwear.core import quat_to_matrix as quat_to_rotmat


def rotmat_to_quat(r: torch.Tensor) -> torch.Tensor:
    """(w, x, y, z) of a rotation matrix (trace > 0 branch suffices for the poses used here)."""
    w = 0.5 * math.sqrt(1.0 + float(r.trace()))
    return torch.tensor([w, (r[2, 1] - r[1, 2]) / (4 * w), (r[0, 2] - r[2, 0]) / (4 * w), (r[1, 0] - r[0, 1]) / (4 * w)])


def test_look_at_matches_the_rasterizer_helpers_and_sees_the_target():
    cam = Camera.look_at((0.3, 1.2, 2.5), (0.0, 1.0, 0.0), 64, 48, fov_y_deg=50.0)
    assert torch.allclose(cam.viewmat, look_at((0.3, 1.2, 2.5), (0.0, 1.0, 0.0)), atol=1e-6)
    assert torch.allclose(cam.K, intrinsics_from_fov(64, 48, 50.0))
    uv, z = cam.project(torch.tensor([[0.0, 1.0, 0.0], [0.0, 2.0, 0.0]]))
    assert torch.allclose(uv[0], torch.tensor([32.0, 24.0]), atol=1e-4)  # target at the image centre
    assert uv[1, 1] < 24.0 and z[0] > 0  # world up is up on screen (smaller v)
    assert torch.allclose(cam.centre, torch.tensor([0.3, 1.2, 2.5]), atol=1e-6)
    assert cam.fov_y_deg == pytest.approx(50.0, abs=1e-4)


def test_roll_turns_the_image_about_the_view_axis():
    plain = Camera.look_at((0, 0, 3), (0, 0, 0), 64, 64)
    rolled = Camera.look_at((0, 0, 3), (0, 0, 0), 64, 64, roll_deg=90.0)
    up = torch.tensor([[0.0, 0.5, 0.0]])
    (u0, v0), (u1, v1) = plain.project(up)[0][0] - 32, rolled.project(up)[0][0] - 32
    assert abs(float(u0)) < 1e-4 and v0 < 0  # plain: up is up
    assert abs(float(v1)) < 1e-4 and abs(float(u1)) == pytest.approx(abs(float(v0)), rel=1e-5)


def test_colmap_and_opengl_constructors_give_the_same_camera():
    ref = Camera.look_at((1.0, 0.5, -2.0), (0.1, 0.2, 0.3), 80, 60, fov_y_deg=45.0)
    qvec = rotmat_to_quat(ref.viewmat[:3, :3].double())
    assert torch.allclose(quat_to_rotmat(qvec.float()), ref.viewmat[:3, :3], atol=1e-6)
    col = Camera.from_colmap(qvec, ref.viewmat[:3, 3].double(), 80, 60, ref.fx, ref.fy, ref.cx, ref.cy)
    c2w_gl = torch.linalg.inv(ref.viewmat.double()) @ torch.diag(torch.tensor([1.0, -1.0, -1.0, 1.0], dtype=torch.float64))
    assert c2w_gl[:3, 2] @ (torch.tensor([0.1, 0.2, 0.3], dtype=torch.float64) - c2w_gl[:3, 3]) < 0  # GL looks down −z
    gl = Camera.from_transforms_json(c2w_gl, 80, 60, ref.fx, ref.fy, ref.cx, ref.cy)
    points = torch.randn(20, 3) * 0.3 + torch.tensor([0.1, 0.2, 0.3])
    for other in (col, gl):
        assert torch.allclose(other.viewmat, ref.viewmat, atol=1e-5)
        assert torch.allclose(other.project(points)[0], ref.project(points)[0], atol=1e-3)
    assert torch.allclose(gl.camera_to_world.double() @ ref.viewmat.double(), torch.eye(4, dtype=torch.float64), atol=1e-5)


def test_scaled_keeps_pixel_centres_consistent():
    cam = Camera.look_at((0, 0, 2), (0, 0, 0), 100, 60)
    half = cam.scaled(0.5)
    assert (half.width, half.height) == (50, 30)
    p = torch.tensor([[0.2, -0.1, 0.3]])
    assert torch.allclose(half.project(p)[0], cam.project(p)[0] * 0.5, atol=1e-4)


def test_distortion_follows_opencv_and_the_undistort_map_inverts_it():
    plain = Camera.look_at((0, 0, 2), (0, 0, 0), 40, 30)
    cam = Camera(plain.viewmat, plain.K, 40, 30, distortion=(0.1, -0.05, 0.01, 0.02))
    assert cam.distortion.shape == (5,) and float(cam.distortion[4]) == 0.0
    x, y = 0.3, -0.2
    r2 = x * x + y * y
    radial = 1 + 0.1 * r2 - 0.05 * r2 * r2
    expected = [x * radial + 2 * 0.01 * x * y + 0.02 * (r2 + 2 * x * x), y * radial + 0.01 * (r2 + 2 * y * y) + 2 * 0.02 * x * y]
    assert torch.allclose(cam.distort(torch.tensor([[x, y]])), torch.tensor([expected]), atol=1e-6)
    # The undistort map sends an undistorted pixel centre to where project() draws its ray.
    ray = cam.pixel_rays()[7, 11]
    world = cam.camera_to_world.double() @ torch.tensor([float(ray[0]) * 1.5, float(ray[1]) * 1.5, 1.5, 1.0], dtype=torch.float64)
    uv, _ = cam.project(world[:3].float()[None])
    assert torch.allclose(cam.undistort_map()[7, 11].float(), uv[0], atol=1e-3)
    assert not torch.allclose(uv[0], torch.tensor([11.5, 7.5]), atol=0.1)  # the distortion moved it
    with pytest.raises(SplatwearError, match="undistort"):
        cam.rasterizer_args()
    assert cam.undistorted().rasterizer_args()["camera"] == "perspective"


def test_orthographic_and_device_move():
    cam = Camera.look_at((0, 0, 5), (0, 0, 0), 64, 32, ortho_half_height=0.5)
    assert cam.orthographic and cam.rasterizer_args()["camera"] == "orthographic"
    uv, _ = cam.project(torch.tensor([[0.0, 0.5, 0.0]]))
    assert float(uv[0, 1]) == pytest.approx(0.0, abs=1e-4)  # half height at the top edge
    moved = cam.to("cpu")
    assert moved.device.type == "cpu" and torch.equal(moved.viewmat, cam.viewmat)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"viewmat": torch.eye(3)}, "viewmat must have shape"),
        ({"K": torch.zeros(3, 3)}, "positive focal"),
        ({"model": "fisheye"}, "model must be"),
        ({"width": 0}, "size must be positive"),
        ({"viewmat": torch.diag(torch.tensor([2.0, 1.0, 1.0, 1.0]))}, "rotation"),
        ({"distortion": (0.1, 0.2)}, "distortion must be"),
    ],
)
def test_bad_cameras_raise_one_line_errors(kwargs, message):
    args = {"viewmat": torch.eye(4), "K": torch.eye(3), "width": 8, "height": 8, **kwargs}
    with pytest.raises(SplatwearError, match=message):
        Camera(**args)


def test_dict_round_trip():
    cam = Camera(Camera.look_at((1, 2, 3), (0, 0, 0), 30, 20).viewmat, torch.eye(3) * 20 + torch.tensor([[0, 0, 15.0], [0, 0, 10], [0, 0, -19]]),
                 30, 20, distortion=(0.1, 0.0, 0.0, 0.01, 0.002))  # fmt: skip
    back = Camera.from_dict(cam.to_dict())
    assert torch.equal(back.viewmat, cam.viewmat) and torch.equal(back.K, cam.K) and torch.equal(back.distortion, cam.distortion)
    with pytest.raises(SplatwearError, match="bad camera record"):
        Camera.from_dict({"K": [[1]]})
