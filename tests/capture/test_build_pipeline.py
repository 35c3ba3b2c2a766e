"""``capture build`` / ``capture run`` end to end on a tiny synthetic capture (few views, few
iterations): a valid .garment, capture.json, turntable, resumed stages and one-line errors."""

from __future__ import annotations

import json

import pytest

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
    report = run_capture(capture, "singlet", root / "mine.garment", config)  # all done: returns the stored report
    assert report["dataset_folder"] == str(capture) and report["kind"] == "singlet"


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
