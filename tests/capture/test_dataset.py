"""Posed-image datasets: transforms.json, COLMAP (text and binary), our folder format."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import torch

from splatwear.capture import (
    CaptureWarning,
    load_colmap,
    load_dataset,
    load_transforms_json,
    save_dataset,
    undistort_image,
    write_image,
)
from splatwear.config import CaptureConfig
from splatwear.core import Camera, OPENGL_TO_OPENCV
from splatwear.errors import InputError, SplatwearError

W, H = 24, 16
POINT = torch.tensor([[0.1, 0.05, -0.1]])


def ring(n: int = 4) -> list[Camera]:
    return [Camera.look_at((2.0 * math.sin(a), 0.3, 2.0 * math.cos(a)), (0, 0, 0), W, H, fov_y_deg=50.0)
            for a in np.linspace(0, 2 * math.pi, n, endpoint=False)]  # fmt: skip


def noise(seed: int, channels: int = 3) -> torch.Tensor:
    return torch.rand(H, W, channels, generator=torch.Generator().manual_seed(seed))


def rotmat_to_quat(r: np.ndarray) -> list[float]:
    """(w, x, y, z) by Shepperd's method."""
    t = np.trace(r)
    if t > 0:
        s = 2 * math.sqrt(1 + t)
        return [0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s]
    i = int(np.argmax(np.diag(r)))
    j, k = (i + 1) % 3, (i + 2) % 3
    s = 2 * math.sqrt(1 + r[i, i] - r[j, j] - r[k, k])
    q = [0.0] * 4
    q[0] = (r[k, j] - r[j, k]) / s
    q[1 + i] = 0.25 * s
    q[1 + j] = (r[j, i] + r[i, j]) / s
    q[1 + k] = (r[k, i] + r[i, k]) / s
    return q


def assert_same_camera(a: Camera, b: Camera) -> None:
    assert (a.width, a.height) == (b.width, b.height)
    assert torch.allclose(a.viewmat, b.viewmat, atol=1e-5) and torch.allclose(a.K, b.K, atol=1e-4)
    assert torch.allclose(a.project(POINT)[0], b.project(POINT)[0], atol=1e-3)


# ---------------------------------------------------------------------- transforms.json
def write_transforms(folder, cams, frames_extra=None, shared_extra=None, missing=()):
    (folder / "images").mkdir(parents=True, exist_ok=True)
    frames = []
    for i, cam in enumerate(cams):
        c2w_gl = (cam.camera_to_world.double() @ OPENGL_TO_OPENCV).tolist()
        frames.append({"file_path": f"images/f{i}", "transform_matrix": c2w_gl, **(frames_extra or {}).get(i, {})})
        if i not in missing:
            write_image(folder / "images" / f"f{i}.png", noise(i, 4 if i == 1 else 3))
    doc = {"camera_angle_x": 2 * math.atan(0.5 * W / cams[0].fx), "w": W, "h": H, "aabb_scale": 4, "frames": frames}
    doc.update(shared_extra or {})
    (folder / "transforms.json").write_text(json.dumps(doc))
    return folder / "transforms.json"


def test_transforms_json_cameras_masks_and_missing_frames(tmp_path):
    cams = ring(5)
    (tmp_path / "masks").mkdir()
    write_image(tmp_path / "masks" / "m2.png", torch.ones(H, W))
    path = write_transforms(tmp_path, cams, frames_extra={3: {"fl_x": 30.0, "fl_y": 31.0, "cx": 11.0}, 2: {"mask_path": "masks/m2.png"}},
                            missing=(4,))  # fmt: skip
    with pytest.warns(CaptureWarning, match=r"1 of 5 frames skipped, image file missing \(images/f4\)"):
        data = load_transforms_json(path)
    assert len(data) == 4 and data.metadata["aabb_scale"] == 4
    for i in (0, 1, 2):
        assert_same_camera(data.views[i].camera, cams[i])
    per_frame = data.views[3].camera
    assert (per_frame.fx, per_frame.fy, per_frame.cx, per_frame.cy) == pytest.approx((30.0, 31.0, 11.0, H / 2))
    assert data.views[0].mask is None
    assert torch.allclose(data.views[1].mask, noise(1, 4)[..., 3], atol=1 / 255)  # RGBA alpha = mask
    assert data.views[2].mask is not None and float(data.views[2].mask.min()) == 1.0
    assert torch.allclose(data.views[0].image, noise(0), atol=1 / 255)


@pytest.mark.parametrize(
    "change, message",
    [
        ({"w": W + 2}, "image is 24×16 but its camera says 26×16"),
        ({"camera_model": "OPENCV_FISHEYE"}, "not supported"),
        ({"frames": []}, "no frames"),
        ({"camera_angle_x": None}, "no focal length"),
    ],
)
def test_transforms_json_bad_input_is_one_line(tmp_path, change, message):
    path = write_transforms(tmp_path, ring(2))
    doc = json.loads(path.read_text())
    doc.update(change)
    doc = {k: v for k, v in doc.items() if v is not None}
    path.write_text(json.dumps(doc))
    with pytest.raises(InputError, match=message) as info:
        load_transforms_json(path)
    assert "\n" not in str(info.value)


def test_unreadable_image_and_nothing_found(tmp_path):
    path = write_transforms(tmp_path, ring(2))
    (tmp_path / "images" / "f0.png").write_bytes(b"not a png")
    with pytest.raises(InputError, match=r"f0.png: unreadable image"):
        load_transforms_json(path)
    path = write_transforms(tmp_path / "b", ring(2), missing=(0, 1))
    with pytest.raises(InputError, match="none of the 2 frames"), pytest.warns(CaptureWarning):
        load_transforms_json(path)
    (tmp_path / "c").mkdir()
    with pytest.raises(InputError, match="no dataset here"):
        load_dataset(tmp_path / "c")


# ---------------------------------------------------------------------- COLMAP
def write_colmap_text(folder, cams, models):
    (folder / "sparse" / "0").mkdir(parents=True)
    (folder / "images").mkdir()
    lines_c, lines_i = [], []
    for i, (cam, (model, params)) in enumerate(zip(cams, models)):
        lines_c.append(f"{i + 1} {model} {W} {H} " + " ".join(f"{p:.10g}" for p in params))
        q = rotmat_to_quat(cam.viewmat[:3, :3].double().numpy())
        t = cam.viewmat[:3, 3].double().tolist()
        lines_i.append(f"{i + 1} " + " ".join(f"{v:.12g}" for v in q + t) + f" {i + 1} view{i}.png")
        lines_i.append("")  # no 2D points
        write_image(folder / "images" / f"view{i}.png", noise(10 + i))
    (folder / "sparse" / "0" / "cameras.txt").write_text("\n".join(lines_c) + "\n")
    (folder / "sparse" / "0" / "images.txt").write_text("\n".join(lines_i) + "\n")
    (folder / "sparse" / "0" / "points3D.txt").write_text("1 0.1 0.2 0.3 255 0 0 0.5\n2 -0.1 0.0 0.1 0 255 0 0.5\n")


MODELS = [("SIMPLE_PINHOLE", None), ("PINHOLE", None), ("SIMPLE_RADIAL", 0.02), ("RADIAL", (0.02, -0.01)), ("OPENCV", (0.02, -0.01, 0.001, 0.002))]


def colmap_params(cam: Camera, model: str, extra) -> list[float]:
    f = [cam.fx] if model.startswith("SIMPLE") or model == "RADIAL" else [cam.fx, cam.fy]
    extra = [] if extra is None else list(np.atleast_1d(extra))
    return f + [cam.cx, cam.cy] + extra


def test_colmap_text_and_binary_models(tmp_path):
    pycolmap = pytest.importorskip("pycolmap")
    cams = ring(5)
    models = [(m, colmap_params(c, m, e)) for c, (m, e) in zip(cams, MODELS)]
    write_colmap_text(tmp_path, cams, models)
    text = load_colmap(tmp_path)
    binary_dir = tmp_path / "bin" / "sparse" / "0"
    binary_dir.mkdir(parents=True)
    pycolmap.Reconstruction(str(tmp_path / "sparse" / "0")).write_binary(str(binary_dir))
    assert (binary_dir / "cameras.bin").is_file()
    binary = load_colmap(tmp_path / "bin", images=tmp_path / "images")
    for data in (text, binary):
        assert [v.name for v in data.views] == [f"view{i}" for i in range(5)]
        for view, cam in zip(data.views, cams):
            assert_same_camera(view.camera, cam)  # pose and K; distortion removed by undistorting
            assert view.camera.distortion is None
        assert torch.allclose(data.views[0].image, noise(10), atol=1 / 255)  # undistorted models untouched
        assert not torch.allclose(data.views[4].image, noise(14), atol=0.05)  # OPENCV: resampled
        assert torch.allclose(data.points, torch.tensor([[0.1, 0.2, 0.3], [-0.1, 0.0, 0.1]]))
        assert torch.allclose(data.point_colours[0], torch.tensor([1.0, 0.0, 0.0]))
    assert load_dataset(tmp_path).views[1].name == "view1"


def test_colmap_unsupported_model(tmp_path):
    pytest.importorskip("pycolmap")
    cam = ring(1)[0]
    write_colmap_text(tmp_path, [cam], [("FOV", [cam.fx, cam.fy, cam.cx, cam.cy, 0.1])])
    with pytest.raises(InputError, match="model FOV is not supported"):
        load_colmap(tmp_path)


def test_undistortion_recovers_the_pinhole_image():
    """A smooth pattern seen through k1/k2/p1/p2, undistorted, matches the pattern drawn by
    the pinhole camera (away from the border)."""
    w, h = 64, 48
    base = Camera.look_at((0, 0, 2), (0, 0, 0), w, h, fov_y_deg=60.0)
    cam = Camera(base.viewmat, base.K, w, h, distortion=(-0.15, 0.03, 0.004, -0.003))

    def pattern(xy):  # on normalised coordinates
        return torch.stack([0.5 + 0.5 * torch.sin(4 * xy[..., 0]), 0.5 + 0.5 * torch.cos(5 * xy[..., 1]), 0.5 + 0.4 * xy[..., 0] * xy[..., 1]], -1)

    # The distorted image: at distorted pixel p, the pattern at the undistorted point that maps there.
    pd = base.pixel_rays()  # normalised coordinates of the distorted image's pixel centres
    xy = pd.clone()
    for _ in range(30):  # fixed point: xy ← xy + (pd − distort(xy))
        xy = xy + (pd - cam.distort(xy.reshape(-1, 2)).reshape(h, w, 2))
    distorted = pattern(xy).float()
    restored = undistort_image(distorted, cam)
    truth = pattern(base.pixel_rays()).float()
    inner = (slice(6, -6), slice(8, -8))
    assert (restored[inner] - truth[inner]).abs().max() < 0.02
    assert (distorted[inner] - truth[inner]).abs().max() > 0.05  # the distortion was visible


# ---------------------------------------------------------------------- our format, split, downscale
def test_our_format_round_trip_split_and_downscale(tmp_path):
    path = write_transforms(tmp_path / "src", ring(10))
    data = load_transforms_json(path)
    data.points = torch.randn(7, 3)
    out = save_dataset(data, tmp_path / "ds", metadata={"garment": "tee"})
    with pytest.raises(SplatwearError, match="not empty"):
        save_dataset(data, out)
    back = load_dataset(out)
    assert back.metadata["garment"] == "tee" and torch.allclose(back.points, data.points)
    for a, b in zip(back.views, data.views):
        assert_same_camera(a.camera, b.camera)
        assert torch.allclose(a.image, b.image, atol=1 / 255)
    train, test = back.split(8)
    assert [v.name for v in test] == ["f0", "f8"] and len(train) == 8
    half = load_dataset(out, CaptureConfig(downscale=2.0))
    assert half.views[0].image.shape == (H // 2, W // 2, 3) and half.views[1].mask.shape == (H // 2, W // 2)
    assert torch.allclose(half.views[0].camera.project(POINT)[0], data.views[0].camera.project(POINT)[0] / 2, atol=1e-4)
    with pytest.raises(SplatwearError, match="downscale must be"):
        data.downscaled(0.5)
