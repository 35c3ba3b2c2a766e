"""Commands never replace a user's file without --overwrite, refuse out-of-range values in the
parser, keep exit code 2 with --verbose, and print progress and notes as one line each."""

from __future__ import annotations

import json
import math
import os
import stat
import subprocess
import sys

import pytest
import torch

from splatwear.cli import main


def _existing(path, content=b"the user's own file"):
    path.write_bytes(content)
    return path


def test_export_refuses_an_existing_file(tiny_garment_paths, tmp_path):
    out = _existing(tmp_path / "mine.ply")
    assert main(["export", tiny_garment_paths[0], "--out", str(out), "--device", "cpu"]) == 2
    assert out.read_bytes() == b"the user's own file"
    assert main(["export", tiny_garment_paths[0], "--out", str(out), "--device", "cpu", "--overwrite"]) == 0
    assert out.read_bytes().startswith(b"ply")
    assert main(["export", tiny_garment_paths[0], "--out", tiny_garment_paths[0] + "/gaussians.ply", "--device", "cpu",
                 "--overwrite"]) == 2  # an input's own file  # fmt: skip


def test_garment_show_refuses_an_existing_file(tiny_garment_paths, tmp_path, capsys):
    out = _existing(tmp_path / "strip.png")
    assert main(["garment", "show", tiny_garment_paths[0], "--out", str(out), "--device", "cpu", "--no-body", "--size", "32"]) == 2
    assert "pass --overwrite" in capsys.readouterr().err and out.read_bytes() == b"the user's own file"


def test_motion_show_refuses_an_existing_file(tmp_path, capsys):
    out = _existing(tmp_path / "walk.png")
    assert main(["motion", "show", "walk", "--out", str(out), "--device", "cpu"]) == 2
    assert "pass --overwrite" in capsys.readouterr().err and out.read_bytes() == b"the user's own file"


def test_import_checks_its_preview_before_the_work(tmp_path, capsys):
    mesh = tmp_path / "shirt.obj"
    mesh.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    preview = _existing(tmp_path / "shirt.png")
    assert main(["garment", "import", str(mesh), "--out", str(tmp_path / "shirt.garment"), "--preview", str(preview), "--device", "cpu"]) == 2
    err = capsys.readouterr().err
    assert "--preview" in err and "pass --overwrite" in err and preview.read_bytes() == b"the user's own file"
    assert not (tmp_path / "shirt.garment").exists()


def test_demo_refuses_to_replace_an_earlier_demo(tiny_garment_paths, tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("SPLATWEAR_CACHE", str(tmp_path / "cache"))
    out = tmp_path / "out"
    out.mkdir()
    video = _existing(out / "demo.mp4")
    args = ["demo", "--device", "cpu", "--garments", tiny_garment_paths[0], "--frames", "1", "--resolution", "32x32", "--out", str(out),
            "--set", "garment.body_gaussians_cpu=2000", "--set", "layers.resolution_cpu=32"]  # fmt: skip
    assert main(args) == 2
    assert "demo.mp4 exists: pass --overwrite" in capsys.readouterr().err and video.read_bytes() == b"the user's own file"
    assert not (out / "compare.mp4").exists()
    assert main(args + ["--overwrite"]) == 0
    assert video.read_bytes() != b"the user's own file" and sorted(p.name for p in out.iterdir()) == ["compare.mp4", "contact.png", "demo.mp4"]


@pytest.mark.parametrize("argv", [
    ["fit", "data", "--out", "o", "--iterations", "-3"],
    ["fit", "data", "--out", "o", "--iterations", "0"],
    ["fit", "data", "--out", "o", "--minutes", "-1"],
    ["fit", "data", "--out", "o", "--minutes", "nan"],
    ["fit", "data", "--out", "o", "--resume", "--overwrite"],
    ["garment", "make", "--kind", "tee", "--out", "o", "--gaussians", "0"],
    ["garment", "import", "m.obj", "--out", "o", "--gaussians", "0"],
    ["garment", "show", "singlet", "--out", "o.png", "--size", "0"],
    ["demo", "--frames", "0"],
    ["motion", "show", "walk", "--out", "o.png", "--frames", "0"],
    ["capture", "prepare", "v.mp4", "--out", "o", "--frames", "-2"],
    ["capture", "build", "d", "--kind", "tee", "--out", "o", "--height", "-1"],
    ["webcam", "--fov", "5"],
    ["view", "--port", "0"],
    ["bench", "sim", "--frames", "0"],
    ["bench", "soak", "--minutes", "-5"],
])  # fmt: skip
def test_out_of_range_values_are_refused_by_the_parser(argv, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(argv)
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert "must lie in" in err or "must be" in err or "not allowed with" in err or "expected" in err, err


def test_verbose_keeps_exit_code_two(tmp_path, capsys):
    assert main(["fit", str(tmp_path / "nothing"), "--out", str(tmp_path / "o"), "--device", "cpu", "--verbose"]) == 2
    err = capsys.readouterr().err
    assert "Traceback" in err and err.strip().splitlines()[-1].startswith("splatwear: error:")


def test_progress_prints_lines_when_stderr_is_not_a_terminal(capsys, monkeypatch):
    from splatwear import progress as module
    from splatwear.progress import progress

    assert list(progress(range(3), "short")) == [0, 1, 2] and capsys.readouterr().err == ""  # under QUIET_SECONDS: nothing
    monkeypatch.setattr(module, "QUIET_SECONDS", 0.0)
    assert list(progress(range(3), "counting")) == [0, 1, 2]
    lines = capsys.readouterr().err.strip().splitlines()
    assert lines[0].startswith("splatwear: counting: 1 of 3 (") and lines[-1].startswith("splatwear: counting: done, 3 in"), lines
    assert list(progress(range(3), "quiet", enabled=False)) == [0, 1, 2] and capsys.readouterr().err == ""


def test_garment_folders_get_normal_permissions(tiny_scene, tmp_path):
    from splatwear.garment import save_garment

    _, garments, _ = tiny_scene
    umask = os.umask(0o022)
    try:
        path = save_garment(garments["singlet"], tmp_path / "g")
    finally:
        os.umask(umask)
    assert stat.S_IMODE(path.stat().st_mode) == 0o755


def _tiny_transforms(folder, missing_image: bool):
    from splatwear.capture.images import write_image
    from splatwear.core import OPENGL_TO_OPENCV, Camera

    (folder / "images").mkdir(parents=True)
    frames = []
    for i, a in enumerate(torch.linspace(0, 2 * math.pi, 9)[:-1].tolist()):
        cam = Camera.look_at((2.0 * math.sin(a), 0.3, 2.0 * math.cos(a)), (0, 0, 0), 24, 16, fov_y_deg=50.0)
        gl = cam.camera_to_world.double() @ OPENGL_TO_OPENCV
        frames.append({"file_path": f"images/f{i}.png", "transform_matrix": gl.tolist()})
        if not (missing_image and i == 3):
            write_image(folder / "images" / f"f{i}.png", torch.rand(16, 24, 3, generator=torch.Generator().manual_seed(i)))
    doc = {"camera_angle_x": 2 * math.atan(0.5 * 24 / cam.fx), "w": 24, "h": 16, "frames": frames}
    (folder / "transforms.json").write_text(json.dumps(doc))
    return folder


def test_our_warnings_are_one_note_line(tmp_path):
    data = _tiny_transforms(tmp_path / "data", missing_image=True)
    done = subprocess.run([sys.executable, "-m", "splatwear", "fit", str(data), "--out", str(tmp_path / "fit"), "--iterations", "1",
                           "--device", "cpu"], capture_output=True, text=True, timeout=600)  # fmt: skip
    assert done.returncode == 0, done.stderr
    notes = [line for line in done.stderr.splitlines() if "note:" in line]
    assert len(notes) == 1 and notes[0].startswith("splatwear: note:") and "f3" in notes[0], done.stderr
    assert "warnings.warn" not in done.stderr and "CaptureWarning" not in done.stderr
    assert all(line.startswith("splatwear: ") for line in done.stderr.splitlines()), done.stderr
