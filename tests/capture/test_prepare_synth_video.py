"""The synthetic handheld phone video (capture synth --video with video_frames): motion blur
against the sharp render, continuity of the true cameras, plain backdrop, files. A toy scene
(a sphere 'garment' on a box 'mannequin') keeps it fast."""

from __future__ import annotations

import json
import math
from types import SimpleNamespace

import numpy as np
import pytest
import torch

from splatwear.body.parts import part_index
from splatwear.capture import synth
from splatwear.config import SynthCaptureConfig
from splatwear.core import Camera


def _sphere(radius, centre, rings=10, segments=16):
    verts = []
    for i in range(rings + 1):
        t = math.pi * i / rings
        for j in range(segments):
            p = 2 * math.pi * j / segments
            verts.append([centre[0] + radius * math.sin(t) * math.cos(p), centre[1] + radius * math.cos(t),
                          centre[2] + radius * math.sin(t) * math.sin(p)])  # fmt: skip
    tris = []
    for i in range(rings):
        for j in range(segments):
            a, b = i * segments + j, i * segments + (j + 1) % segments
            tris += [[a, a + segments, b], [b, a + segments, b + segments]]
    return torch.tensor(verts, dtype=torch.float32), torch.tensor(tris, dtype=torch.int64)


@pytest.fixture(scope="module")
def toy_scene():
    gv, gf = _sphere(0.15, (0.0, 1.3, 0.0))
    bv, bf = _sphere(0.08, (0.0, 1.5, 0.0), 6, 8)
    bv = torch.cat([bv, torch.tensor([[0.0, 0.4, 0.0]])])  # the floor lies below
    garment = SimpleNamespace(name="ball", vertices=gv, triangles=gf,
                              meta={"pattern": {"kind": "stripes", "colors": [[0.8, 0.2, 0.1], [0.1, 0.1, 0.7]]}})  # fmt: skip
    body = SimpleNamespace(rest_vertices=bv, triangles=bf, triangle_part=torch.full((len(bf),), part_index("torso")))
    return synth.SceneMeshes(garment, body)


def test_blur_with_a_still_camera_is_the_sharp_render(toy_scene):
    config = SynthCaptureConfig(long_side=64, supersample=1, backdrop="plain")
    cam = Camera.look_at((0.0, 1.35, 0.9), (0.0, 1.3, 0.0), 36, 64, fov_y_deg=50.0)
    sharp, sharp_mask = synth.render_view(toy_scene, cam, config)
    still, still_mask = synth.render_blurred_view(toy_scene, [cam, cam, cam], config)
    assert torch.allclose(still, sharp, atol=1e-5) and torch.allclose(still_mask, sharp_mask, atol=1e-5)
    moved = [Camera.look_at((x, 1.35, 0.9), (x, 1.3, 0.0), 36, 64, fov_y_deg=50.0) for x in (-0.02, 0.0, 0.02)]
    blurred, blurred_mask = synth.render_blurred_view(toy_scene, moved, config)
    # a sideways move smears along x: the mask's horizontal edges soften, the vertical profile hardly changes
    soft = ((blurred_mask > 0.05) & (blurred_mask < 0.95)).sum()
    assert soft > 1.5 * ((sharp_mask > 0.05) & (sharp_mask < 0.95)).sum()
    assert abs(float(blurred_mask.sum() - sharp_mask.sum())) < 0.05 * float(sharp_mask.sum())


def _clip(toy_scene, tmp_path, monkeypatch, **options):
    """A handheld clip of the toy scene (plain backdrop, 48 px renders): (folder, its config, its video truth)."""
    monkeypatch.setattr(synth, "build_scene", lambda name, config=None: toy_scene)
    config = SynthCaptureConfig(long_side=48, supersample=1, views_per_ring=1, rings=(0.3,), video_render_long_side=48,
                                backdrop="plain", seed=1, **options)  # fmt: skip
    folder = synth.synth_capture("ball", tmp_path / "cap", config, video=True, show_progress=False)
    return folder, config, json.loads((folder / "truth.json").read_text())["video"]


def test_handheld_video_files_and_truth(toy_scene, tmp_path, monkeypatch):
    import imageio.v3 as iio

    folder, _, video = _clip(toy_scene, tmp_path, monkeypatch, video_frames=6, video_fps=6, video_long_side=48)
    assert video["frames"] == 6 and len(video["cameras"]) == 6 and video["orbit_radius"] == 0.9
    frames = iio.imread(folder / "orbit.mp4")
    assert frames.shape == (6, 48, 28, 3)
    centres = np.array([Camera.from_dict(c).centre.numpy() for c in video["cameras"]])
    step = np.linalg.norm(np.diff(centres, axis=0), axis=1)
    assert np.allclose(step, 2 * math.pi * 0.9 * 1.1 / 6, rtol=0.25)  # a continuous orbit, 1.1 turns
    masks = sorted((folder / "video_masks").glob("*.png"))
    assert [m.name for m in masks] == [f"{i:05d}.png" for i in range(6)]
    mask = iio.imread(masks[0])
    assert 0.02 < (mask > 127).mean() < 0.6
    backdrop = frames[0][:, :27][mask[:, :27] == 0].astype(float)  # plain: one chroma, shading only
    chroma = backdrop / backdrop.sum(1, keepdims=True).clip(1)
    assert chroma.std(0).max() < 0.03
    assert len(list((folder / "images").glob("*.png"))) == 1  # the stills are still written


def test_the_clip_is_upscaled_to_the_phone_size_with_its_masks_and_cameras(toy_scene, tmp_path, monkeypatch):
    import imageio.v3 as iio

    folder, config, video = _clip(toy_scene, tmp_path, monkeypatch, video_frames=3, video_fps=30, video_long_side=96)
    assert iio.imread(folder / "orbit.mp4").shape == (3, 96, 54, 3) and video["fps"] == 30 and video["rendered_long_side"] == 48
    assert iio.imread(folder / "video_masks" / "00000.png").shape[:2] == (96, 54)
    camera = Camera.from_dict(video["cameras"][0])
    assert (camera.width, camera.height) == (54, 96)
    small = synth.handheld_orbit(toy_scene.centre, config, np.random.default_rng([config.seed, 1]))(0.0)
    assert np.allclose(camera.K[1, 1].item(), 2 * small.K[1, 1].item())  # the same view, twice the pixels


def test_harsher_phone_effects_exposure_steps_defocus_and_a_rotation_flag(toy_scene, tmp_path, monkeypatch):
    """The phone's failings a real clip has: auto-exposure steps, autofocus hunts, and a portrait
    clip stored as landscape pixels with a display rotation — each in the file and in the truth."""
    from splatwear.capture.frames import read_video_frames, sharpness
    from splatwear.config import PrepareConfig

    options = dict(video_frames=12, video_fps=12, video_long_side=48, noise=0.0, exposure_drift=0.0, white_balance_drift=0.0)
    plain, _, _ = _clip(toy_scene, tmp_path / "plain", monkeypatch, **options)
    harsh, _, video = _clip(toy_scene, tmp_path / "harsh", monkeypatch, video_exposure_jumps=1, video_exposure_jump=0.3,
                            video_defocus_runs=1, video_defocus_frames=4, video_defocus_sigma=2.0, video_rotation_flag=True, **options)  # fmt: skip
    phone = video["phone"]
    assert phone["rotation_flag"] and len(phone["exposure_steps"]) == 1 and 1 <= len(phone["defocused_frames"]) <= 4
    config = PrepareConfig(frames=12, min_frames=1, min_long_side=16)
    a = {f.index: f for f in read_video_frames(plain / "orbit.mp4", config, show_progress=False)[0]}
    b = {f.index: f for f in read_video_frames(harsh / "orbit.mp4", config, show_progress=False)[0]}
    assert all(f.image.shape == (48, 28, 3) for f in b.values())  # read upright, as the plain clip
    step, gain = phone["exposure_steps"][0]
    before = [i for i in a if i < step and i in b and i not in phone["defocused_frames"]]
    after = [i for i in a if i >= step and i in b and i not in phone["defocused_frames"]]
    ratio = lambda i: b[i].image.astype(float).mean() / a[i].image.astype(float).mean()  # noqa: E731
    assert all(abs(ratio(i) - 1) < 0.05 for i in before) and all(abs(ratio(i) - gain) < 0.1 * gain for i in after)
    hunted = [i for i in phone["defocused_frames"] if i in a and i in b]
    assert hunted and all(sharpness(b[i].image) < 0.8 * sharpness(a[i].image) for i in hunted)
