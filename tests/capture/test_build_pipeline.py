"""``capture build`` / ``capture run`` end to end on a tiny synthetic capture (few views, few
iterations): a valid .garment, capture.json, turntable, resumed stages and one-line errors."""

from __future__ import annotations

import json
import math

import pytest
import torch

from splatwear.config import Config, SynthCaptureConfig


def _tiny_config() -> Config:
    config = Config()
    b = config.capture_build
    b.fit1_iterations, b.template_iterations, b.fit2_iterations = 40, 15, 20
    b.template_vertices, b.template_samples, b.fit2_spacing = 1000, 1000, 0.02
    b.turntable_size, b.template_min_opacity = 64, 0.0
    config.fit.eval_every = 1000
    return config


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    from splatwear.capture.build import build_garment
    from splatwear.capture.synth import synth_capture

    root = tmp_path_factory.mktemp("build")
    synth = SynthCaptureConfig(long_side=48, views_per_ring=4, rings=(-0.1, 0.2), supersample=1, points=400, seed=1)
    capture = synth_capture("singlet", root / "cap", synth, show_progress=False)
    config = _tiny_config()
    report = build_garment(capture, "singlet", root / "mine.garment", config, show_progress=False)
    return root, capture, config, report


def test_build_writes_a_valid_wearable_garment(built):
    from splatwear.garment import load_garment

    root, _, _, report = built
    garment = load_garment(root / "mine.garment")  # validates mesh, binding, material
    assert garment.source == "captured" and garment.kind == "singlet" and garment.layer_hint == "inner"
    assert 900 <= len(garment.vertices) <= 2500
    assert (root / "mine.garment" / "turntable.png").is_file()
    stored = json.loads((root / "mine.garment" / "capture.json").read_text())
    assert set(stored["stages"]) == {"fit1", "world", "template", "fit2"}
    assert stored["mesh"]["vertices"] == len(garment.vertices) and stored["gaussians"] == len(garment.gaussians)
    assert stored["cleanup"]["kept"] == len(garment.gaussians) <= stored["cleanup"]["input"]
    assert report["psnr_heldout"] > 10.0
    assert all(stored["stages"][s]["stage_cpu_minutes"] > 0 for s in ("fit1", "template", "fit2"))
    assert report["cpu_minutes"] >= sum(stored["stages"][s]["stage_cpu_minutes"] for s in stored["stages"])
    assert (root / "mine.capture" / "fit1" / "fit.json").is_file() and (root / "mine.capture" / "template.npz").is_file()


def test_build_skips_finished_stages(built):
    from splatwear.capture.build import build_garment

    root, capture, config, _ = built
    (root / "mine.garment" / "capture.json").unlink()  # only the last stage is missing now
    import shutil

    shutil.rmtree(root / "mine.garment")
    report = build_garment(capture, "singlet", root / "mine.garment", config, show_progress=False)
    assert all(report["stages"][s].get("skipped") for s in ("fit1", "world", "template", "fit2"))


def test_run_on_a_dataset_folder_skips_prepare(built):
    from splatwear.capture.pipeline import is_dataset, run_capture

    root, capture, config, _ = built
    assert is_dataset(capture) and not is_dataset(root / "nothing-here")
    report = run_capture(capture, "singlet", root / "mine.garment", config, overwrite=True, show_progress=False)
    assert report["dataset_folder"] == str(capture) and report["kind"] == "singlet"
    assert all(report["stages"][s].get("skipped") for s in ("fit1", "world", "template", "fit2"))  # same inputs: only the garment is remade


def test_cli_errors_are_one_line(built, capsys):
    from splatwear.cli import main

    root, capture, _, _ = built
    assert main(["capture", "build", str(capture), "--kind", "dress", "--out", str(root / "x.garment")]) == 2
    assert main(["capture", "build", str(root / "missing"), "--kind", "tee", "--out", str(root / "y.garment")]) == 2
    assert main(["capture", "build", str(capture), "--kind", "tee", "--out", str(root / "z.garment"), "--transform", "1 2 3"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 3 and all("Traceback" not in line for line in err)


def test_run_refuses_a_missing_source(tmp_path):
    from splatwear.capture.pipeline import run_capture
    from splatwear.errors import SplatwearError

    with pytest.raises(SplatwearError):
        run_capture(tmp_path / "no-such-video.mp4", "tee", tmp_path / "x.garment")


def test_build_onto_a_finished_garment_is_refused_not_faked(built, capsys):
    from splatwear.cli import main

    root, capture, _, _ = built
    before = (root / "mine.garment" / "gaussians.ply").read_bytes()
    assert main(["capture", "build", str(root / "missing"), "--kind", "singlet", "--out", str(root / "mine.garment")]) == 2
    assert "does not exist" in capsys.readouterr().err
    for action, kind in (("build", "tee"), ("build", "singlet"), ("run", "singlet")):
        assert main(["capture", action, str(capture), "--kind", kind, "--out", str(root / "mine.garment")]) == 2
        assert "pass --overwrite" in capsys.readouterr().err
    assert (root / "mine.garment" / "gaussians.ply").read_bytes() == before


def test_a_changed_setting_reruns_its_stage_and_the_later_ones(built):
    import copy

    from splatwear.capture.build import build_garment

    root, capture, config, _ = built
    changed = copy.deepcopy(config)
    changed.capture_build.template_iterations += 5
    report = build_garment(capture, "singlet", root / "mine.garment", changed, overwrite=True, show_progress=False)
    assert [bool(report["stages"][s].get("skipped")) for s in ("fit1", "world", "template", "fit2")] == [True, True, False, False]


def test_input_errors_are_found_before_any_work_and_leave_nothing(tmp_path, capsys):
    from splatwear.capture import View, save_dataset
    from splatwear.cli import main
    from splatwear.core import Camera

    cams = [Camera.look_at((2 * math.sin(a), 0.3, 2 * math.cos(a)), (0, 0, 0), 24, 16, fov_y_deg=50.0) for a in (0.0, 1.5, 3.0, 4.5)]
    image = torch.rand(16, 24, 3, generator=torch.Generator().manual_seed(0))
    bare = save_dataset([View(f"v{i}", image, c) for i, c in enumerate(cams)], tmp_path / "bare")
    black = save_dataset([View(f"v{i}", image, c, torch.zeros(16, 24)) for i, c in enumerate(cams)], tmp_path / "black")
    good = save_dataset([View(f"v{i}", image, c, torch.ones(16, 24)) for i, c in enumerate(cams)], tmp_path / "good")
    out = ["--kind", "tee", "--out", str(tmp_path / "x.garment"), "--device", "cpu"]
    assert main(["capture", "build", str(bare), *out]) == 2
    assert "4 of 4 views have no mask" in capsys.readouterr().err
    assert main(["capture", "build", str(black), *out]) == 2
    assert "every mask is empty" in capsys.readouterr().err
    assert main(["capture", "build", str(good), *out, "--transform", " ".join(["0"] * 15 + ["1"])]) == 2
    assert "--transform" in capsys.readouterr().err
    user = tmp_path / "photos"
    user.mkdir()
    (user / "holiday.jpg").write_bytes(b"mine")
    assert main(["capture", "build", str(good), *out, "--work", str(user)]) == 2
    assert "not a splatwear capture work folder" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bare", "black", "good", "photos"]  # no x.capture/, no x.garment
    assert [p.name for p in user.iterdir()] == ["holiday.jpg"]


def test_overwrite_with_another_capture_rebuilds_every_stage_and_says_so(built, capsys):
    from splatwear.capture.build import build_garment
    from splatwear.capture.synth import synth_capture

    root, capture, config, first = built
    before = (root / "mine.garment" / "gaussians.ply").read_bytes()
    synth = SynthCaptureConfig(long_side=48, views_per_ring=4, rings=(-0.1, 0.2), supersample=1, points=400, seed=2)
    other = synth_capture("singlet", root / "cap2", synth, show_progress=False)
    capsys.readouterr()
    report = build_garment(other, "singlet", root / "mine.garment", config, overwrite=True)  # stderr is no terminal: stage lines
    assert not any(report["stages"][s].get("skipped") for s in ("fit1", "world", "template", "fit2"))
    assert report["keys"]["fit1"] != first["keys"]["fit1"]
    assert (root / "mine.garment" / "gaussians.ply").read_bytes() != before
    err = capsys.readouterr().err
    assert "splatwear: capture build [1/5] fit #1" in err and "splatwear: capture build [5/5] cleanup and garment: done" in err


def test_views_larger_than_fit_long_side_are_shrunk_for_the_build(built):
    """A phone clip's 720×1280 views are built at ``capture_build.fit_long_side`` (640 px):
    images, masks and cameras shrunk together; smaller views (the fixture's 48 px) as they are."""
    from splatwear.capture import PosedImages, View
    from splatwear.capture.build import fit_size
    from splatwear.core import Camera

    cam = Camera.look_at((0.0, 0.0, 0.9), (0.0, 0.0, 0.0), 720, 1280, fov_y_deg=60.0)
    mask = torch.zeros(1280, 720)
    mask[320:960, 180:540] = 1.0
    data = PosedImages([View(f"{i:05d}", torch.rand(1280, 720, 3), cam, mask) for i in range(2)])
    small = fit_size(data, 640)
    view = small.views[0]
    assert (view.camera.width, view.camera.height) == (360, 640) and view.image.shape == (640, 360, 3)
    assert view.mask.shape == (640, 360) and float(view.mask.mean()) == pytest.approx(float(mask.mean()), abs=0.01)
    assert float(view.camera.K[0, 0]) == pytest.approx(float(cam.K[0, 0]) / 2, rel=1e-3)
    assert fit_size(data, 0) is data and fit_size(data, 1280) is data
    _, _, config, report = built
    assert config.capture_build.fit_long_side == 640 and report["view_size"] == [27, 48]
