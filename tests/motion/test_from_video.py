"""``splatwear motion from-video``: the saved clip format, zero-phase smoothing, the CLI's errors,
and (with the 'webcam' extra) the closed loop on the avatar's own rendered walk."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest

from splatwear.cli import main
from splatwear.errors import InputError, SplatwearError


def test_a_saved_clip_loads_back_as_it_was(body, skeleton, tmp_path):
    from splatwear.motion import load_clip
    from splatwear.motion.clip_file import save_clip

    clip = load_clip("wave", body)
    path = save_clip(clip, tmp_path / "wave.npz", body)
    back = load_clip(path, body)
    assert (back.name, back.fps, back.loop, back.loop_start) == (clip.name, clip.fps, clip.loop, clip.loop_start)
    assert np.array_equal(back.rotations.numpy(), clip.rotations.numpy())
    assert np.array_equal(back.root_translation.numpy(), clip.root_translation.numpy())
    from splatwear.config import MotionConfig
    from splatwear.tryon import session_clip

    played = session_clip(str(path), body, MotionConfig(blend_in_seconds=0.5), 40.0)  # what `demo --motion wave.npz` plays
    assert played.loop_start == 20 and np.allclose(played.rotations[20:].numpy(), clip.rotations.numpy(), atol=1e-6)


def test_a_saved_clip_of_another_skeleton_or_version_is_refused(body, tmp_path):
    from splatwear.motion import load_clip
    from splatwear.motion.clip_file import save_clip

    path = save_clip(load_clip("idle", body), tmp_path / "idle.npz", body)
    data = dict(np.load(path))
    np.savez(tmp_path / "other.npz", **(data | {"bone_names": data["bone_names"][::-1]}))
    with pytest.raises(InputError, match="another skeleton"):
        load_clip(tmp_path / "other.npz", body)
    np.savez(tmp_path / "v9.npz", **(data | {"splatwear_clip": np.int64(9)}))
    with pytest.raises(InputError, match="version 9"):
        load_clip(tmp_path / "v9.npz", body)
    np.savez(tmp_path / "nan.npz", **(data | {"root_translation": np.full_like(data["root_translation"], np.nan)}))
    with pytest.raises(InputError, match="NaN"):
        load_clip(tmp_path / "nan.npz", body)


def _track(values: np.ndarray, tracked: np.ndarray, fps: float = 20.0):
    """A :class:`VideoTrack` whose every landmark's world x (and image u) is ``values`` (T,)."""
    from splatwear.motion.from_video import VideoTrack
    from splatwear.webcam import PoseLandmarks

    landmarks = []
    for i, (v, seen) in enumerate(zip(values, tracked)):
        world, image = np.zeros((33, 3)), np.zeros((33, 2))
        world[:, 0], image[:, 0] = v, 100.0 * v
        landmarks.append(PoseLandmarks(world, image, np.ones(33), (64, 64), i / fps) if seen else None)
    return VideoTrack(landmarks, fps, (64, 64), 0)


def test_landmark_smoothing_fills_gaps_and_keeps_the_timing():
    from splatwear.motion.from_video import smooth_landmarks

    t = np.arange(41)
    bump = np.exp(-0.5 * ((t - 20) / 3.0) ** 2)
    tracked = np.ones(41, bool)
    tracked[[5, 6, 30]] = False
    out = smooth_landmarks(_track(bump, tracked), seconds=0.1)
    x = np.array([lm.world[0, 0] for lm in out])
    assert int(np.argmax(x)) == 20  # zero-phase: the peak is not delayed (a causal filter would move it later)
    assert 0.5 < x.max() < 0.99  # ... but it is smoothed
    assert np.allclose([lm.image[0, 0] for lm in out], 100.0 * x)
    assert out[5].visibility.max() == 0.0 and abs(x[5] - bump[5]) < 0.01  # a gap is filled from its neighbours
    with pytest.raises(SplatwearError, match="found in 10 of the 41 frames"):
        smooth_landmarks(_track(bump, t < 10), seconds=0.1, min_tracked=0.5)


def test_from_video_without_the_extra_names_it(monkeypatch, capsys, tmp_path):
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a, **k: None if name in ("mediapipe", "cv2") else real(name, *a, **k))
    assert main(["motion", "from-video", str(tmp_path / "x.mp4"), "--out", str(tmp_path / "x.npz")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "'webcam' extra" in err[0] and "splatwear[webcam]" in err[0]


def test_from_video_bad_inputs_are_one_line_errors(capsys, tmp_path):
    pytest.importorskip("mediapipe", reason="needs the 'webcam' extra")
    pytest.importorskip("cv2", reason="needs the 'webcam' extra")
    video = tmp_path / "v.mp4"
    assert main(["motion", "from-video", str(video), "--out", str(tmp_path / "c.npz")]) == 2
    assert "video file does not exist" in capsys.readouterr().err
    video.write_bytes(b"not checked before the outputs")
    assert main(["motion", "from-video", str(video), "--out", str(tmp_path / "c.bvh")]) == 2
    assert "expected a .npz file" in capsys.readouterr().err
    assert main(["motion", "from-video", str(video), "--out", str(tmp_path / "c.npz"), "--preview", str(tmp_path / "s.jpg")]) == 2
    assert "expected a .png file" in capsys.readouterr().err
    picture = tmp_path / "p.png"
    picture.write_bytes(b"")
    assert main(["motion", "from-video", str(picture), "--out", str(tmp_path / "c.npz")]) == 2
    assert "not a video" in capsys.readouterr().err


@pytest.fixture(scope="module")
def walk_video(body, tmp_path_factory):
    """The avatar's walk (16 frames at 20 fps, 320×400, the webcam closed loop's camera) as an MP4, and its truth joints."""
    pytest.importorskip("mediapipe", reason="needs the 'webcam' extra")
    pytest.importorskip("cv2", reason="needs the 'webcam' extra")
    from splatwear.motion import load_clip
    from splatwear.tryon import VideoWriter
    from splatwear.webcam.synthetic import render_avatar_video

    clip = load_clip("walk", body)
    frames = [(2 * i) % clip.num_frames for i in range(16)]
    video = render_avatar_video(body, clip, frames, width=320, height=400, fov_y_deg=50.0)
    path = tmp_path_factory.mktemp("video") / "walk.mp4"
    with VideoWriter(path, 20) as writer:
        for image in video.frames:
            writer.write(image)
    return path, video.joints


def test_from_video_closed_loop_recovers_the_walk(body, skeleton, walk_video, tmp_path, capsys):
    """The clip tracked from the avatar's own rendered walk: tracked-bone world directions within
    12° (median) of the truth, feet on the floor, the preview written, outputs not replaced."""
    from splatwear.bench.motion_from_video import TRACKED_BONES, direction_errors
    from splatwear.motion import load_clip

    path, truth = walk_video
    out, strip = tmp_path / "walk.npz", tmp_path / "walk.png"
    args = ["motion", "from-video", str(path), "--out", str(out), "--preview", str(strip), "--frames", "2", "--fov", "50"]
    assert main(args) == 0
    assert "a person found in 16 of 16 frames" in capsys.readouterr().out
    clip = load_clip(out, body)
    assert clip.num_frames == 16 and clip.fps == 20.0 and not clip.loop
    world, joints = skeleton.forward(clip.rotations.double().numpy(), clip.root_translation.double().numpy())
    errors = np.concatenate(list(direction_errors(joints, truth, skeleton, TRACKED_BONES).values()))
    assert np.median(errors) <= 12.0, f"tracked bones: median {np.median(errors):.1f}°, p90 {np.percentile(errors, 90):.1f}°"
    lowest = skeleton.soles(world, joints)[..., 1].min(axis=1)
    assert lowest.min() > -0.005 and np.median(lowest) < 0.02  # feet on the floor
    assert strip.stat().st_size > 0
    assert main(args) == 2
    assert "exists: pass --overwrite" in capsys.readouterr().err
