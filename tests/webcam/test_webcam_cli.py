"""``splatwear webcam``: the missing extra, a missing camera/video, output files (exit codes)."""

from __future__ import annotations

import importlib.util
import os

import numpy as np
import pytest

from splatwear.cli import main


def test_without_the_extra_the_command_names_it(monkeypatch, capsys, tmp_path):
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a, **k: None if name in ("mediapipe", "cv2") else real(name, *a, **k))
    assert main(["webcam", "--video", str(tmp_path / "x.mp4")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "'webcam' extra" in err[0] and "pip install" in err[0] and "splatwear[webcam]" in err[0]
    assert main(["bench", "webcam"]) == 2
    assert "'webcam' extra" in capsys.readouterr().err


def test_bad_inputs_are_one_line_errors(capfd, tmp_path):
    capsys = capfd  # file-descriptor level: OpenCV's and FFmpeg's own lines would show here
    pytest.importorskip("mediapipe", reason="needs the 'webcam' extra")
    pytest.importorskip("cv2", reason="needs the 'webcam' extra")
    assert main(["webcam", "--video", str(tmp_path / "missing.mp4")]) == 2
    assert "video file does not exist" in capsys.readouterr().err
    bad = tmp_path / "bad.mp4"
    bad.write_bytes(b"not a video")
    assert main(["webcam", "--video", str(bad)]) == 2
    assert "cannot be opened as a video" in capsys.readouterr().err
    assert main(["webcam", "--camera", "97"]) == 2
    err = capsys.readouterr().err
    assert "no camera at index 97" in err and "--video" in err and len(err.strip().splitlines()) == 1, err
    existing = tmp_path / "out.mp4"
    existing.write_bytes(b"keep me")
    assert main(["webcam", "--video", str(bad), "--out", str(existing)]) == 2
    assert "--overwrite" in capsys.readouterr().err
    assert existing.read_bytes() == b"keep me"
    with pytest.raises(SystemExit) as exit_:  # refused by the parser, with the range
        main(["webcam", "--video", str(bad), "--fov", "5"])
    assert exit_.value.code == 2 and "must lie in [10.0, 150.0]" in capsys.readouterr().err
    picture = tmp_path / "person.jpg"
    picture.write_bytes(b"\xff\xd8 not even a real jpeg")
    assert main(["webcam", "--video", str(picture)]) == 2
    assert "a single picture is not a video" in capsys.readouterr().err


def test_webcam_command_writes_the_videos(tmp_path, capsys):
    """End to end through the CLI: a short avatar video, offline, composite + debug view."""
    pytest.importorskip("mediapipe", reason="needs the 'webcam' extra")
    pytest.importorskip("cv2", reason="needs the 'webcam' extra")
    import imageio.v2 as imageio

    from splatwear.body import Body
    from splatwear.motion.library import load_clip
    from splatwear.tryon import VideoWriter
    from splatwear.webcam.synthetic import render_avatar_video

    body = Body()
    video = render_avatar_video(body, load_clip("idle", body), range(0, 12, 2), width=320, height=240, fov_y_deg=55.0, distance=3.0)
    source = tmp_path / "person.mp4"
    with VideoWriter(source, 10) as writer:
        for frame in video.frames:
            writer.write(frame)
    out, debug = tmp_path / "result.mp4", tmp_path / "debug.mp4"
    code = main(["webcam", "--video", str(source), "--offline", "--fov", "55", "--out", str(out), "--debug-out", str(debug), "--set", "webcam.body_gaussians=6000"])
    assert code == 0
    printed = capsys.readouterr().out
    assert "6 frames composited (6 with a person)" in printed
    frames = imageio.mimread(out)
    assert len(frames) == 6 and frames[0].shape == (240, 320, 3)
    wide = imageio.mimread(debug)
    assert wide[0].shape[1] > 3 * 320  # frame | landmarks + avatar | composite
    changed = np.abs(frames[-1].astype(int) - video.frames[-1].astype(int)).sum(-1) > 60
    assert changed.sum() > 300  # the garment is composited
    assert sorted(p.name for p in tmp_path.iterdir()) == ["debug.mp4", "person.mp4", "result.mp4"]  # no temporary file left


def test_a_video_with_no_person_is_an_error_and_writes_nothing(tmp_path, capfd):
    capsys = capfd  # file-descriptor level: MediaPipe's and TF Lite's own start-up lines would show here
    pytest.importorskip("mediapipe", reason="needs the 'webcam' extra")
    pytest.importorskip("cv2", reason="needs the 'webcam' extra")
    from splatwear.tryon import VideoWriter

    source = tmp_path / "empty_room.mp4"
    with VideoWriter(source, 10) as writer:
        for shade in range(60, 120, 10):
            writer.write(np.full((240, 320, 3), shade, dtype=np.uint8))
    out = tmp_path / "result.mp4"
    assert main(["webcam", "--video", str(source), "--offline", "--out", str(out), "--set", "webcam.body_gaussians=6000"]) == 2
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert "no person was found in any of the 6 frames" in lines[-1], err
    assert all(line.startswith("splatwear: ") for line in lines), err  # progress lines and the error only: no native log
    assert sorted(p.name for p in tmp_path.iterdir()) == ["empty_room.mp4"]  # no result.mp4, no partial file


def test_view_stream_sends_to_clients():
    from splatwear.webcam.stream import VideoStream

    stream = VideoStream(port=8700 + (os.getpid() % 200))
    try:
        stream.show(np.zeros((32, 48, 3), dtype=np.uint8))
        assert stream.frames == 1
    finally:
        stream.close()
