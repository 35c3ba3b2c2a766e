"""The capture report (splatwear.capture.report): it warns on a half orbit, a blurred run of frames,
a cut-off garment and poor registration, and stays quiet on a good full orbit. Captures are built
directly (cameras on a ring, a textured blob as the garment), no SfM."""

import json
import math

import numpy as np
import pytest
import torch

from splatwear.capture import PosedImages, View
from splatwear.capture.report import capture_findings, detail_ratio, orbit_angles, write_report
from splatwear.config import CaptureReportConfig
from splatwear.core import Camera

W, H = 36, 64  # portrait, as a phone films


def ring_capture(n=40, arc_deg=360.0, garment_px=9.0, blurred=(), tilt=None, seed=0) -> PosedImages:
    """``n`` cameras on an ``arc_deg`` arc of radius 0.9 m round a garment at the origin, views
    named like video frames ("00000", "00002", …): a noise-textured backdrop, a textured disc of
    radius ``garment_px`` as the garment and its mask; views whose index is in ``blurred`` are
    smeared (3×3 box). ``tilt``: a 3×3 rotation applied to the whole scene (axis not world y)."""
    rng = np.random.default_rng(seed)
    rot = np.eye(3) if tilt is None else np.asarray(tilt)
    views = []
    yy, xx = np.mgrid[0:H, 0:W] + 0.5
    for i in range(n):
        a = math.radians(arc_deg * i / (n if arc_deg >= 360 else max(1, n - 1)))
        eye = rot @ np.array([0.9 * math.sin(a), 0.1 + 0.02 * rng.standard_normal(), 0.9 * math.cos(a)])
        cam = Camera.look_at(eye.tolist(), [0.0, 0.0, 0.0], W, H, fov_y_deg=50.0, up=(rot @ [0.0, 1.0, 0.0]).tolist())
        mask = np.clip(garment_px + 0.5 - np.hypot(xx - W / 2, yy - H / 2), 0, 1)
        texture = rng.random((H, W, 3))
        image = 0.5 * texture + 0.3 * mask[..., None] * np.array([0.8, 0.2, 0.2]) + 0.1
        if i in blurred:
            padded = np.pad(image, ((1, 1), (1, 1), (0, 0)), mode="edge")
            image = sum(padded[dy:dy + H, dx:dx + W] for dy in range(3) for dx in range(3)) / 9
        views.append(View(f"{2 * i:05d}", torch.tensor(image, dtype=torch.float32), cam, torch.tensor(mask, dtype=torch.float32)))
    return PosedImages(views)


def prepare_of(data: PosedImages, total=None, dropped=(), error=0.5) -> dict:
    """A prepare.json dict for ``data``: ``total`` chosen frames of which ``dropped`` SfM lost."""
    names = sorted({v.name for v in data.views} | set(dropped))
    return {"frames": {"names": names}, "sfm": {"registered": len(data.views), "total": total or len(names),
                                                "reprojection_error_px": error, "dropped": list(dropped)},
            "masks": {"method": "folder"}}  # fmt: skip


CONFIG = CaptureReportConfig()


def test_good_full_orbit_is_quiet():
    data = ring_capture()
    f = capture_findings(data, prepare_of(data), CONFIG)
    assert f["warnings"] == []
    assert f["orbit"]["covered_deg"] == pytest.approx(360 - 9, abs=1.0)  # 40 cameras: 9° apart
    assert f["orbit"]["gaps"] == []
    assert f["registration"]["fraction"] == 1.0 and f["registration"]["dropped_runs"] == []
    assert f["blur"]["runs"] == [] and f["cut_off"]["fraction"] == 0.0
    json.dumps(f)  # JSON-able as it is


def test_half_orbit_warns_with_the_gap_and_its_frames():
    data = ring_capture(n=21, arc_deg=180.0)
    f = capture_findings(data, prepare_of(data), CONFIG)
    assert f["orbit"]["covered_deg"] == pytest.approx(180, abs=1.0)
    assert f["orbit"]["largest_gap_deg"] == pytest.approx(180, abs=1.0)
    assert f["orbit"]["largest_gap_between"] == ["00000", "00040"]  # the two ends of the arc, in capture order
    assert len(f["warnings"]) == 1
    assert f["warnings"][0].startswith("only 180° of the orbit is covered (largest gap 180° between frames 00000 and 00040)")
    assert "walk all the way round" in f["warnings"][0]


def test_orbit_axis_follows_the_ring_not_world_up():
    """A tilted scene (the ring's axis 50° from world y) measures the same coverage and spacing."""
    c, s = math.cos(math.radians(50)), math.sin(math.radians(50))
    tilt = np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    data = ring_capture(n=24, arc_deg=270.0, tilt=tilt)
    angles, xy, axes, target = orbit_angles(data.views)
    assert np.allclose(target, 0.0, atol=1e-3)
    steps = np.sort(np.diff(np.append(np.sort(angles), np.sort(angles)[0] + 360)))
    assert np.allclose(steps[:-1], 270 / 23, atol=0.5) and steps[-1] == pytest.approx(90, abs=0.5)
    assert capture_findings(data, None, CONFIG)["orbit"]["covered_deg"] == pytest.approx(270, abs=1.5)


def test_blurred_run_warns_and_short_runs_do_not():
    data = ring_capture(blurred=set(range(10, 18)) | {30, 31})
    f = capture_findings(data, prepare_of(data), CONFIG)
    assert f["blur"]["runs"] == [{"first": "00020", "last": "00034", "frames": 8}]
    assert set(f["blur"]["blurred"]) == {f"{2 * i:05d}" for i in (*range(10, 18), 30, 31)}
    assert f["warnings"] == ["frames 00020–00034 are blurred: move slower or film in more light"]


def test_detail_ratio_drops_with_blur_not_with_contrast():
    image = ring_capture(n=1, arc_deg=0.0).views[0].image
    sharp = detail_ratio(image, 480)
    assert detail_ratio(0.2 * image + 0.4, 480) == pytest.approx(sharp, rel=1e-4)  # a plain, dim view is not blurred
    smeared = ring_capture(n=1, arc_deg=0.0, blurred={0}).views[0].image
    assert detail_ratio(smeared, 480) < 0.5 * sharp


def test_cut_off_garment_warns():
    good, big = ring_capture(), ring_capture(garment_px=40.0)  # the disc overflows the 36 px frame
    views = [b if i % 5 < 2 else g for i, (g, b) in enumerate(zip(good.views, big.views))]  # 40 % cut off
    data = PosedImages(views)
    f = capture_findings(data, prepare_of(data), CONFIG)
    assert f["cut_off"]["fraction"] == pytest.approx(0.4)
    assert f["cut_off"]["frames"][:2] == ["00000", "00002"]
    assert f["warnings"] == ["the garment touches the frame edge in 40 % of frames (00000, 00002, 00010, …): step back so all of it "
                             "stays in view"]  # fmt: skip


def test_colour_masks_without_a_mannequin_warn():
    """Automatic masks that told no mannequin apart (one material: the whole object is the
    garment) warn with the fix; a split that found one does not."""
    data = ring_capture()
    for clusters, warned in ((0, True), (2, False)):
        prepare = prepare_of(data) | {"masks": {"method": "geometry", "mannequin_clusters": clusters, "mannequin_share": 0.0}}
        f = capture_findings(data, prepare, CONFIG)
        assert f["masks"]["mannequin_found"] is not warned
        assert any("no mannequin" in w for w in f["warnings"]) is warned, f["warnings"]


def test_poor_registration_warns_posed_count_dropped_run_and_error():
    full = ring_capture(n=50)
    lost = [v.name for v in full.views[20:36]]  # 16 in a row
    data = PosedImages([v for v in full.views if v.name not in lost])
    f = capture_findings(data, prepare_of(data, dropped=lost, error=2.1), CONFIG)
    reg = f["registration"]
    assert (reg["posed"], reg["total"], reg["fraction"]) == (34, 50, 0.68)
    assert reg["dropped_runs"] == [{"first": "00040", "last": "00070", "frames": 16}]
    assert f["warnings"][0].startswith("only 238° of the orbit is covered (largest gap 122° between frames 00038 and 00072)")  # 17 × 7.2°
    assert f["warnings"][1:] == [
        "SfM posed only 34 of 50 frames (68 %): film slower with more overlap between frames and keep textured surroundings in view",
        "SfM lost 16 frames in a row (00040–00070): go slower there and keep the surroundings in view",
        "reprojection error 2.10 px (over 1.5 px): the camera poses are unsure; film sharp frames in steady light, nothing moving in view"]


def _picture_checks(path):
    from PIL import Image

    with Image.open(path) as im:
        picture = np.asarray(im.convert("RGB")).astype(float)
    assert picture.shape[1] == 1500 and picture.shape[0] > 800
    assert picture.std() > 20  # a picture, not a blank page
    return picture


def test_write_report_files_good_and_bad(tmp_path):
    good = ring_capture()
    report = write_report(tmp_path / "good", good, prepare_of(good), CONFIG)
    assert json.loads((tmp_path / "good" / "report.json").read_text()) == report
    quiet = _picture_checks(tmp_path / "good" / "report.png")
    bad = ring_capture(n=21, arc_deg=180.0, garment_px=40.0, blurred=set(range(5, 12)))
    report = write_report(tmp_path / "bad", bad, None, CONFIG)
    assert len(report["warnings"]) == 3
    loud = _picture_checks(tmp_path / "bad" / "report.png")
    red = (loud[..., 0] > 180) & (loud[..., 1] < 80) & (loud[..., 2] < 80)  # warnings, the gap arc, cut-off frames
    assert red.sum() > 20 * ((quiet[..., 0] > 180) & (quiet[..., 1] < 80) & (quiet[..., 2] < 80)).sum() + 1000


def test_write_report_with_a_build(tmp_path):
    from PIL import Image

    data = ring_capture()
    data.points = torch.randn(200, 3, dtype=torch.float64) * 0.1
    work = tmp_path / "work"
    (work / "fit1").mkdir(parents=True)
    Image.fromarray(np.full((128, 256, 3), 90, np.uint8)).save(work / "fit1" / "heldout.png")
    v = np.array([[0, 0, 0], [0.3, 0, 0], [0, 0.4, 0], [0.3, 0.4, 0.1]], float)
    np.savez(work / "template.npz", vertices=v, triangles=np.array([[0, 1, 2], [1, 3, 2]]))
    (work / "world.json").write_text(json.dumps({"matrix": np.eye(4).tolist()}))
    build = {"psnr_heldout": 31.25, "gaussians": 1234, "minutes": 5.5, "mesh": {"min_angle_deg": 12.0},
             "stages": {"fit1": {"psnr_heldout": 28.5}, "world": {"trimmed_rms_m": 0.004}}}
    report = write_report(tmp_path / "out", data, prepare_of(data), CONFIG, build=build, work=work)
    assert report["build"] == {"psnr_heldout_fit1": 28.5, "psnr_heldout_fit2": 31.25, "world_trimmed_rms_m": 0.004, "gaussians": 1234,
                               "mesh_min_angle_deg": 12.0, "minutes": 5.5}  # fmt: skip
    with_build = _picture_checks(tmp_path / "out" / "report.png")
    write_report(tmp_path / "plain", data, prepare_of(data), CONFIG)
    assert with_build.shape[0] > _picture_checks(tmp_path / "plain" / "report.png").shape[0] + 400  # the build row
