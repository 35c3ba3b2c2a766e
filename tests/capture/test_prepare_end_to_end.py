"""capture prepare end to end on a small synthetic handheld video (tests/data/capture/synth_video,
made by tests/data/capture/make_synth_clips.py: 32 frames, 288×512, half an orbit): poses against the
truth after a similarity alignment, keyed masks against the true garment masks, the overview
files, user masks through an import. Skips without pycolmap / OpenCV.

The issue's targets (rotation ≤ 1°, centre ≤ 1 % of the orbit radius, IoU ≥ 0.95) are measured
at full size by ``splatwear bench capture-prepare``. At this test size (a quarter of the pixels,
~400 SIFT features a frame) two runs measured rotation 0.9–1.4° median / 1.7–2.3° worst, centres
1 % / 3.2–3.4 % of the radius and mask IoU 0.926–0.951 mean / 0.906–0.938 worst (the SfM differs
between runs: threads): the bounds below are that level with some margin, not the targets.
The SfM here runs on one thread (with the mapper's fixed seed), so that the test gives the same
numbers every run: multi-threaded runs occasionally fell outside the bounds (centre max 5.1 %,
mask IoU min 0.856); the one-thread run scores rotation 0.76° / 1.75°, centres 0.95 % / 3.2 %,
IoU 0.951 / 0.933 (three identical runs)."""

from __future__ import annotations

import dataclasses

import json
from pathlib import Path

import numpy as np
import pytest

import PIL.Image  # noqa: E402,F401  (before pycolmap: see splatwear.capture.dataset.import_pycolmap)

pytest.importorskip("pycolmap")
pytest.importorskip("cv2")

from splatwear.bench.capture_prepare import score_against_truth  # noqa: E402
from splatwear.capture import load_dataset, prepare_capture  # noqa: E402
from splatwear.config import PrepareConfig  # noqa: E402

VIDEO = Path(__file__).resolve().parents[1] / "data" / "capture" / "synth_video"
ROOM = Path(__file__).resolve().parents[1] / "data" / "capture" / "synth_room"


pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def prepared(tmp_path_factory):
    out = tmp_path_factory.mktemp("prepare") / "data"
    config = PrepareConfig(frames=24, init_min_inliers=60, register_min_inliers=20, sequential_overlap=4, threads=1)
    return prepare_capture(VIDEO / "orbit.mp4", out, config, key="auto", show_progress=False)


def test_poses_and_keyed_masks_match_the_truth(prepared):
    report = json.loads((prepared / "prepare.json").read_text())
    assert report["sfm"]["registered_fraction"] >= 0.9
    assert report["sfm"]["reprojection_error_px"] < 1.0
    scores = score_against_truth(prepared, VIDEO)
    assert scores["rotation_error_deg"]["median"] <= 2.0 and scores["rotation_error_deg"]["max"] <= 3.5
    assert scores["centre_error_radius"]["median"] <= 0.02 and scores["centre_error_radius"]["max"] <= 0.05
    assert scores["mask_iou"]["mean"] >= 0.9 and scores["mask_iou"]["min"] >= 0.88


def test_outputs_are_a_fit_dataset_with_an_overview(prepared):
    import imageio.v3 as iio

    data = load_dataset(prepared)
    report = json.loads((prepared / "prepare.json").read_text())
    assert len(data) == report["sfm"]["registered"] and all(v.mask is not None for v in data.views)
    assert data.points is not None and len(data.points) > 100
    assert set(report["masks"]["coverage"]) == {v.name for v in data.views}
    assert len(list((prepared / "masked").glob("*.png"))) == len(data)
    masked = iio.imread(prepared / "masked" / "0000.png")
    mask = iio.imread(prepared / "masks" / "0000.png")
    assert masked[mask == 0].max() == 0  # garment on black
    for name in ("contact_sheet.png", "camera_path.png"):
        image = iio.imread(prepared / name)
        assert image.ndim == 3 and image.shape[0] > 100 and image.std() > 5
    assert {"frames", "sfm", "masks", "write", "total"} <= set(report["timings"])


def test_user_masks_on_an_imported_dataset(prepared, tmp_path):
    data = load_dataset(prepared)
    out = prepare_capture(prepared, tmp_path / "again", masks=VIDEO / "video_masks", show_progress=False)
    again = load_dataset(out)
    assert [v.name for v in again.views] == [v.name for v in data.views]
    assert np.allclose(again.views[0].camera.viewmat.numpy(), data.views[0].camera.viewmat.numpy(), atol=1e-5)
    scores = score_against_truth(out, VIDEO)
    assert scores["mask_iou"]["min"] > 0.99  # the true masks themselves (resampled)


def test_the_dataset_is_marked_with_its_inputs_key(prepared):
    from splatwear.capture.masks import parse_key
    from splatwear.capture.prepare import prepare_key
    from splatwear.outputs import read_marker

    config = PrepareConfig(frames=24, init_min_inliers=60, register_min_inliers=20, sequential_overlap=4, threads=1)
    marker = read_marker(prepared)
    assert marker["what"] == "dataset" and marker["key"] == prepare_key(VIDEO / "orbit.mp4", config, key=parse_key("auto"))
    assert marker["key"] != prepare_key(VIDEO / "orbit.mp4", config)  # no key: other masks, another dataset
    faster = dataclasses.replace(config, threads=-1, write_threads=1, png_compression=6)
    assert prepare_key(VIDEO / "orbit.mp4", faster, key=parse_key("auto")) == marker["key"]  # how fast, not what: the same dataset
    assert prepare_key(VIDEO / "orbit.mp4", dataclasses.replace(config, frames=config.frames - 1), key=parse_key("auto")) != marker["key"]


def test_capture_run_prepares_a_video_once_with_automatic_masks(tmp_path, monkeypatch):
    from splatwear.capture import pipeline
    from splatwear.capture import prepare as prepare_module
    from splatwear.config import Config

    calls, built = [], []
    real = prepare_module.prepare_capture

    def counting(source, out, config, **options):
        calls.append(source)
        return real(source, out, config, **options)

    def build(dataset, kind, out, config, **options):  # the build itself is tested elsewhere: here, what it is given
        built.append(load_dataset(dataset))
        return {}

    monkeypatch.setattr(prepare_module, "prepare_capture", counting)
    monkeypatch.setattr(pipeline, "build_garment", build)
    config = Config()
    config.prepare = PrepareConfig(frames=24, init_min_inliers=60, register_min_inliers=20, sequential_overlap=4, threads=1)
    for _ in range(2):
        pipeline.run_capture(VIDEO / "orbit.mp4", "tee", tmp_path / "x.garment", config, show_progress=False)
    assert len(calls) == 1  # the second run found the dataset prepared from the same video and settings
    assert len(built) == 2 and all(v.mask is not None for v in built[0].views)  # masks without asking
    report = json.loads((tmp_path / "x.capture" / "dataset" / "prepare.json").read_text())
    assert report["masks"]["method"] == "key" and report["masks"]["automatic"]  # a plain backdrop: keyed
    scores = score_against_truth(tmp_path / "x.capture" / "dataset", VIDEO)
    assert scores["mask_iou"]["mean"] >= 0.9
    pipeline.run_capture(VIDEO / "orbit.mp4", "tee", tmp_path / "x.garment", config, show_progress=False,
                         prepare_options={"no_masks": True})  # fmt: skip
    assert len(calls) == 2 and all(v.mask is None for v in built[-1].views)  # other options: prepared again


def test_the_command_prints_only_its_own_lines(tmp_path, capfd):
    """COLMAP's glog lines, pycolmap's and OpenCV's never reach the terminal without --verbose."""
    from splatwear.cli import main

    assert main(["capture", "prepare", str(VIDEO / "orbit.mp4"), "--out", str(tmp_path / "data"), "--frames", "24", "--key", "auto",
                 "--set", "prepare.threads=1", "--device", "cpu"]) == 0  # fmt: skip
    captured = capfd.readouterr()
    lines = [line for line in captured.err.splitlines() if line.strip()]
    assert lines and all(line.startswith("splatwear: ") for line in lines), captured.err
    assert "frames posed" in captured.out


def test_automatic_masks_in_a_room_come_from_the_geometry(tmp_path):
    """A black tee on a white mannequin in a lived-in room (tests/data/capture/synth_room: 40
    frames, 288×512, half an orbit): no colour key can tell the room from the garment, the SfM
    points can. Measured (one thread, so every run is the same): 18 of 32 frames posed (the
    tee's plain back loses SfM), mask IoU 0.981 mean / 0.953 worst with the garment/mannequin
    split from the object's points (0.966 / 0.924 before it; 0.964 / 0.909 with the two-view
    points kept too: the worst then a poster beside an arm, with only a half orbit to carve it)."""
    config = PrepareConfig(frames=32, init_min_inliers=60, register_min_inliers=20, sequential_overlap=4, threads=1)
    out = prepare_capture(ROOM / "orbit.mp4", tmp_path / "room", config, show_progress=False)
    report = json.loads((out / "prepare.json").read_text())
    assert report["masks"]["method"] == "geometry" and report["masks"]["key_agreement"] < 0.75
    scores = score_against_truth(out, ROOM)
    assert scores["mask_iou"]["mean"] >= 0.95 and scores["mask_iou"]["min"] >= 0.915, scores["mask_iou"]
    keyed = prepare_capture(ROOM / "orbit.mp4", tmp_path / "keyed", config, key="auto", show_progress=False)
    assert score_against_truth(keyed, ROOM)["mask_iou"]["mean"] < scores["mask_iou"]["mean"] - 0.1  # what the key alone does here
    assert any("orbit is covered" in w for w in report["warnings"])  # half an orbit: the report says so
