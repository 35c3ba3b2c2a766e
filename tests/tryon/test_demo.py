"""`splatwear demo` end to end at tiny size, the camera and motion sequences."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from splatwear.errors import SplatwearError


def test_demo_command_writes_its_three_files(tiny_garment_paths, tmp_path, monkeypatch, capsys):
    import imageio.v2 as imageio

    from splatwear.cli import main

    monkeypatch.setenv("SPLATWEAR_CACHE", str(tmp_path / "cache"))  # the small body Gaussians are built here
    out = tmp_path / "out"
    (out).mkdir()
    (out / "notes.txt").write_text("mine")
    code = main([
        "demo", "--device", "cpu", "--garments", ",".join(tiny_garment_paths), "--motion", "walk+arm_raise", "--frames", "3",
        "--resolution", "64x48", "--out", str(out), "--set", "garment.body_gaussians_cpu=4000", "--set", "layers.resolution_cpu=64",
    ])  # fmt: skip
    assert code == 0
    printed = capsys.readouterr().out
    assert "3 frames" in printed and "Gaussians drawn" in printed and "fps" in printed
    assert (out / "notes.txt").read_text() == "mine"  # other files in the folder are left alone
    demo = imageio.mimread(out / "demo.mp4")
    compare = imageio.mimread(out / "compare.mp4")
    assert len(demo) == 3 and demo[0].shape == (48, 64, 3)
    assert len(compare) == 3 and compare[0].shape[1] > 2 * 64
    sheet = imageio.imread(out / "contact.png")
    assert sheet.ndim == 3 and sheet.shape[0] >= 48
    assert np.asarray(demo[-1]).std() > 5  # not a blank frame


def test_demo_rejects_bad_options(tmp_path):
    from splatwear.cli import main
    from splatwear.parsing import parse_garments, parse_resolution

    assert parse_resolution("320x240") == (320, 240)
    with pytest.raises(SplatwearError, match="expected WxH"):
        parse_resolution("big")
    with pytest.raises(SplatwearError, match="empty name"):
        parse_garments("singlet,,fur_vest")
    assert parse_garments("") == []
    assert main(["demo", "--garments", "singlet,tuxedo", "--frames", "1", "--out", str(tmp_path / "o")]) == 2
    (tmp_path / "file").write_text("x")
    assert main(["demo", "--frames", "1", "--out", str(tmp_path / "file")]) == 2


def test_orbit_controller_geometry():
    from splatwear.tryon import OrbitController

    cam = OrbitController(azimuth_deg=0.0, elevation_deg=0.0, distance=2.0, target=(0.0, 1.0, 0.0), mode="orbit", degrees_per_second=90.0)
    assert torch.allclose(cam.eye(), torch.tensor([0.0, 1.0, 2.0]))  # in front of the avatar (+Z)
    camera = cam.camera()
    target_cam = camera.viewmat @ torch.tensor([0.0, 1.0, 0.0, 1.0])
    assert torch.allclose(target_cam[:3], torch.tensor([0.0, 0.0, 2.0]), atol=1e-6)  # straight ahead, 2 m
    assert (camera.width, camera.height, camera.model) == (cam.width, cam.height, "pinhole")
    assert camera.fov_y_deg == pytest.approx(cam.fov_y_deg)
    cam.advance(1.0)
    assert torch.allclose(cam.eye(), torch.tensor([2.0, 1.0, 0.0]), atol=1e-6)  # a quarter turn to the avatar's left
    fixed = OrbitController(mode="fixed")
    fixed.advance(5.0)
    assert fixed.azimuth_deg == 0.0
    with pytest.raises(SplatwearError, match="camera mode"):
        OrbitController(mode="dolly")


def test_joined_clips_play_in_order_and_loop_smoothly(tiny_scene):
    from splatwear.config import MotionConfig
    from splatwear.motion import load_clip
    from splatwear.tryon import session_clip

    body = tiny_scene[0]
    config = MotionConfig(blend_in_seconds=0.25)
    clip = session_clip("walk+arm_raise", body, config, 40.0, transition_seconds=0.5)
    walk = load_clip("walk", body).resample(40.0)
    raise_ = load_clip("arm_raise", body).resample(40.0)
    blend, trans = 10, 20
    walk_frames = walk.num_frames * math.ceil(80 / walk.num_frames)  # ≥ 2 s of walking
    assert clip.loop and clip.loop_start == blend
    assert clip.num_frames == blend + walk_frames + trans + raise_.num_frames + trans
    assert torch.allclose(clip.rotations[blend], walk.rotations[0], atol=1e-5)
    assert torch.allclose(clip.rotations[blend + walk_frames + trans], raise_.rotations[0], atol=1e-5)
    # no jumps: neighbouring frames (and the wrap back to the walk) differ by small rotations
    rot = torch.cat([clip.rotations, clip.rotations[clip.loop_start : clip.loop_start + 1]])
    step = (rot[1:] - rot[:-1]).abs().amax(dim=(1, 2, 3))
    assert float(step.max()) < 0.2, float(step.max())
    with pytest.raises(SplatwearError, match="joined with"):
        session_clip("walk++arm_raise", body, config, 40.0)
