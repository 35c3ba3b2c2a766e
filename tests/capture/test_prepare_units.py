"""capture prepare, the parts: frame choice, video rotation, EXIF, SfM pairs, key parsing,
user masks, the similarity alignment, one-line errors."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from splatwear.capture.frames import pick_sharp_slots, read_image_folder, read_video_frames, sharpness
from splatwear.capture.masks import KeyColours, masks_from_folder, parse_key
from splatwear.capture.metrics import mask_iou, pose_errors, umeyama
from splatwear.capture.prepare import prepare_capture
from splatwear.capture.sfm import sequential_pairs
from splatwear.config import PrepareConfig
from splatwear.errors import SplatwearError


def _pattern(h, w, seed, blur=0):
    rng = np.random.default_rng(seed)
    image = rng.random((h // 8, w // 8, 3))
    image = np.kron(image, np.ones((8, 8, 1)))
    if blur:
        k = np.ones(blur) / blur
        image = np.apply_along_axis(lambda r: np.convolve(r, k, mode="same"), 1, image)
    return (image * 255).astype(np.uint8)


def _write_video(path, frames, fps=10):
    from splatwear.tryon import VideoWriter

    with VideoWriter(path, fps, quality=9) as video:
        for f in frames:
            video.write(f)


def test_sharp_slots_pick_the_sharpest_near_each_slot():
    scores = np.ones(100)
    scores[[3, 27, 55, 80]] = 5.0  # sharp frames inside the windows of slots centred at 12.5, 37.5, 62.5, 87.5
    assert pick_sharp_slots(scores, 4, window=1.0) == [3, 27, 55, 80]
    assert pick_sharp_slots(scores, 4, window=0.2) == [12, 37, 62, 87]  # too far from the slot: its centre wins
    assert pick_sharp_slots(scores, 200, window=0.5) == list(range(100))


def test_sharpness_prefers_the_sharp_image():
    assert sharpness(_pattern(96, 64, 0)) > 2 * sharpness(_pattern(96, 64, 0, blur=9))


def test_video_frames_spread_sharp_deduplicated_and_rotated(tmp_path):
    import subprocess

    import imageio_ffmpeg

    still = _pattern(48, 80, 0)  # 20 frames at rest, then 40 moving ones, every other one blurred
    frames = [still] * 20 + [_pattern(48, 80, 100 + i, blur=1 if i % 2 == 0 else 7) for i in range(40)]
    _write_video(tmp_path / "clip.mp4", frames)
    config = PrepareConfig(frames=30, min_frames=5, long_side=64, min_long_side=16)
    chosen, info = read_video_frames(tmp_path / "clip.mp4", config)  # 30 slots of 2 frames
    assert info["source_frames"] == 60 and info["duplicates"] == 9  # the rest gives one frame, not ten
    assert len(chosen) == 21 and all(f.image.shape == (38, 64, 3) for f in chosen)  # long side 80 → 64
    assert all(f.index % 2 == 0 for f in chosen[1:])  # each moving slot took its sharp frame
    assert [f.name for f in chosen] == [f"{f.index:05d}" for f in chosen]
    loose = PrepareConfig(frames=30, min_frames=5, long_side=64, duplicate_threshold=1.0, min_long_side=16)  # every step is "small" in absolute terms
    assert read_video_frames(tmp_path / "clip.mp4", loose)[1]["duplicates"] == 9  # the clip's median step still tells rest from motion
    rotated = tmp_path / "rotated.mp4"  # a phone's portrait clip: landscape pixels + display rotation
    subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-y", "-loglevel", "error", "-display_rotation", "90", "-i",
                    str(tmp_path / "clip.mp4"), "-c", "copy", str(rotated)], check=True)  # fmt: skip
    config = PrepareConfig(frames=10, min_frames=5, long_side=80, min_long_side=16)
    upright, _ = read_video_frames(rotated, config)
    plain, _ = read_video_frames(tmp_path / "clip.mp4", config)
    assert upright[0].image.shape == (80, 48, 3)
    assert np.abs(upright[0].image.astype(int) - np.rot90(plain[0].image).astype(int)).mean() < 2  # counter-clockwise 90°


def test_image_folder_honours_exif_orientation(tmp_path):
    from PIL import Image

    folder = tmp_path / "photos"
    folder.mkdir()
    base = _pattern(40, 64, 1)
    for i in range(4):
        exif = Image.Exif()
        exif[0x0112] = 6 if i == 0 else 1  # 6: the camera was turned, show rotated 90° clockwise
        Image.fromarray(base if i == 0 else np.rot90(base, -1).copy()).save(folder / f"p{i}.jpg", exif=exif, quality=95)
    frames = read_image_folder(folder, PrepareConfig(min_frames=4, min_long_side=16))
    assert [f.name for f in frames] == ["p0", "p1", "p2", "p3"]
    assert all(f.image.shape == (64, 40, 3) for f in frames)
    assert np.abs(frames[0].image.astype(int) - frames[1].image.astype(int)).mean() < 4


def test_sequential_pairs_have_overlap_jumps_and_loops():
    names = [f"{i}" for i in range(40)]
    pairs = set(sequential_pairs(names, overlap=3, loop_every=10))
    assert ("0", "3") in pairs and ("0", "4") not in pairs and ("0", "6") in pairs and ("0", "12") in pairs
    assert ("10", "30") in pairs and ("0", "30") in pairs and ("1", "31") not in pairs
    assert len(pairs) == len(sequential_pairs(names, 3, 10))  # no repeats


def test_parse_key():
    assert parse_key("auto") == KeyColours()
    k = parse_key("backdrop=#336699,mannequin=e0d0c0")
    assert k.backdrop == pytest.approx((0x33 / 255, 0x66 / 255, 0x99 / 255)) and k.mannequin[0] == pytest.approx(0xE0 / 255)
    assert parse_key("backdrop=#00ff00").mannequin is None
    for bad in ("green", "backdrop=#12345", "floor=#000000"):
        with pytest.raises(SplatwearError, match="expected auto or backdrop"):
            parse_key(bad)


def test_masks_from_folder_match_by_name_and_resize(tmp_path):
    from splatwear.capture.images import write_image

    folder = tmp_path / "masks"
    m = torch.zeros(40, 20)
    m[10:30, 5:15] = 1
    write_image(folder / "00003.png", m)
    write_image(folder / "00007.png", m)
    out = masks_from_folder(["00003", "00007"], [(10, 20), (10, 20)], folder)
    assert out[0].shape == (20, 10) and float(out[0].mean()) == pytest.approx(0.25, abs=0.02)
    with pytest.raises(SplatwearError, match=r"masks do not match the frames: 1 of 3 frames have no mask \(first: 00009\)"):
        masks_from_folder(["00003", "00007", "00009"], [(10, 20)] * 3, folder)
    with pytest.raises(SplatwearError, match="another aspect ratio"):
        masks_from_folder(["00003"], [(20, 20)], folder)


def test_umeyama_and_pose_errors_recover_a_similarity():
    rng = np.random.default_rng(0)
    pts = rng.normal(size=(20, 3))
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    rot = q * np.sign(np.linalg.det(q))
    s, r, t = umeyama(pts, 2.5 * pts @ rot.T + [1, 2, 3])
    assert s == pytest.approx(2.5) and np.allclose(r, rot) and np.allclose(t, [1, 2, 3])
    from splatwear.core import Camera

    truth, moved = [], []
    for k in range(8):  # an orbit, and the same orbit in a similarity frame with the 3rd camera turned by 2°
        a = 2 * math.pi * k / 8
        cam = Camera.look_at((math.sin(a), 0.1 * k, math.cos(a)), (0, 0, 0), 32, 32, fov_y_deg=50.0).viewmat.double().numpy()
        truth.append(cam)
        m = cam.copy()
        m[:3, :3] = cam[:3, :3] @ rot.T
        m[:3, 3] = 2.5 * cam[:3, 3] - m[:3, :3] @ np.array([1.0, 2, 3])
        if k == 2:
            c, sn = math.cos(math.radians(2)), math.sin(math.radians(2))
            m[:3, :] = np.array([[c, -sn, 0], [sn, c, 0], [0, 0, 1]]) @ m[:3, :]
        moved.append(m)
    rot_err, centre_err = pose_errors(moved, truth)
    assert rot_err[2] == pytest.approx(2.0, abs=0.01) and np.delete(rot_err, 2).max() < 0.01  # the turned centre nudges the fit a little
    assert centre_err.max() < 1e-6  # turned about its own centre
    assert mask_iou(torch.tensor([[1.0, 1.0], [0, 0]]), torch.tensor([[1.0, 0.0], [0, 0]])) == 0.5


def test_bad_inputs_are_one_line_errors(tmp_path):
    not_video = tmp_path / "notes.mp4"
    not_video.write_text("hello")
    with pytest.raises(SplatwearError, match="not a readable video") as err:
        prepare_capture(not_video, tmp_path / "out")
    assert "\n" not in str(err.value)
    short = tmp_path / "short.mp4"
    _write_video(short, [_pattern(48, 80, i) for i in range(12)])
    small = PrepareConfig(min_long_side=16)
    with pytest.raises(SplatwearError, match=r"only 12 usable frames \(need ≥ 20\)"):
        prepare_capture(short, tmp_path / "out", small)
    with pytest.raises(SplatwearError, match=r"frames are 80×48 px: too few pixels .* at least prepare.min_long_side = 360 px"):
        prepare_capture(short, tmp_path / "out")  # refused at the first frame, before any slow step
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x").write_text("")
    with pytest.raises(SplatwearError, match="not empty"):
        prepare_capture(short, tmp_path / "full")
    with pytest.raises(SplatwearError, match="does not exist"):
        prepare_capture(tmp_path / "missing.mov", tmp_path / "out")
    with pytest.raises(SplatwearError, match="either --masks DIR or --key"):
        prepare_capture(short, tmp_path / "out", masks=tmp_path, key="auto")
    with pytest.raises(SplatwearError, match="sam2"):
        prepare_capture(short, tmp_path / "out", sam2_checkpoint=tmp_path / "sam2.pt")
    assert not (tmp_path / "out").exists()


def test_sfm_registering_too_few_frames_is_an_error(tmp_path, monkeypatch):
    from PIL import Image

    from splatwear.capture import prepare
    from splatwear.capture.sfm import SfmResult

    folder = tmp_path / "photos"
    folder.mkdir()
    for i in range(20):
        Image.fromarray(_pattern(40, 64, i)).save(folder / f"p{i:02d}.png")
    calls = []

    def fake_sfm(image_dir, names, work, config, video, show_progress=None):
        calls.append((sorted(p.name for p in image_dir.iterdir()), names, video))
        return SfmResult(work, names[:8], names[8:], 0.5, 100)

    monkeypatch.setattr(prepare, "run_sfm", fake_sfm)
    with pytest.raises(SplatwearError, match=r"SfM registered only 8 of 20 frames \(40% < 50%\): film slower"):
        prepare_capture(folder, tmp_path / "out", PrepareConfig(min_long_side=16))
    files, names, video = calls[0]
    assert files == names == [f"p{i:02d}.png" for i in range(20)] and video is False  # photos: one camera each
    assert not (tmp_path / "out").exists() and not list(tmp_path.glob(".out*"))  # nothing half-written


def test_colour_model_distances_match_plain_mahalanobis():
    cv2 = pytest.importorskip("cv2")
    from splatwear.capture.masks import _ColourModel, _quadratic_features

    rng = np.random.default_rng(3)
    samples = np.concatenate([rng.normal((40, 10, -5), (3, 2, 4), (400, 3)), rng.normal((70, -20, 30), (5, 1, 2), (400, 3))])
    model = _ColourModel(samples, 2, cv2)
    pixels = rng.normal((55, 0, 10), (20, 20, 20), (300, 3)).astype(np.float32)
    plain = []
    for mean in model.means:  # the clusters' covariances, recomputed from the samples nearest each mean
        part = samples[np.linalg.norm(samples[:, None] - np.array(model.means)[None], axis=2).argmin(1) == len(plain)]
        cov = np.cov(part.T) + np.eye(3)
        diff = pixels - mean
        plain.append(np.einsum("ni,ij,nj->n", diff, np.linalg.inv(cov), diff))
    plain = np.array(plain)
    features = _quadratic_features(pixels)
    np.testing.assert_allclose(model.per_cluster(features), plain, rtol=1e-4, atol=1e-3)
    np.testing.assert_allclose(model.distance(features), plain.min(0), rtol=1e-4, atol=1e-3)


def test_write_images_in_threads_round_trip_at_any_compression(tmp_path):
    from splatwear.capture.images import read_image, write_images

    rng = np.random.default_rng(0)
    ramp = np.add.outer(np.arange(128), np.arange(96))[..., None] + np.array([0, 40, 80])
    smooth = ((ramp + rng.integers(0, 4, ramp.shape)) % 256).astype(np.uint8)
    items = [(tmp_path / f"l{level}" / f"{i}.png", smooth) for level in (1, 9) for i in range(3)]
    write_images(items[:3], compress_level=1, threads=2)
    write_images(items[3:], compress_level=9, threads=1)
    for path, image in items:
        assert np.array_equal((read_image(path).numpy() * 255).round().astype(np.uint8), image)
    assert (tmp_path / "l1" / "0.png").stat().st_size > (tmp_path / "l9" / "0.png").stat().st_size
    (tmp_path / "not_a_folder").write_text("")
    with pytest.raises(OSError):  # a failure in a worker thread reaches the caller
        write_images([(tmp_path / "not_a_folder" / f"{i}.png", smooth) for i in range(2)], threads=2)


def test_final_filter_removes_far_observations_only():
    pycolmap = pytest.importorskip("pycolmap")
    from splatwear.capture.sfm import _drop_far_observations

    rec = pycolmap.Reconstruction()
    camera = pycolmap.Camera.create_from_model_name(1, "SIMPLE_PINHOLE", 100.0, 100, 100)
    rec.add_camera_with_trivial_rig(camera)
    points = np.array([[0.0, 0.0, 5.0], [1.0, 0.0, 5.0], [0.0, 1.0, 5.0]])
    for i in range(3):  # three cameras side by side; image 2 sees point 0 shifted by `shift` px
        pose = pycolmap.Rigid3d(pycolmap.Rotation3d(), np.array([-0.5 * i, 0.0, 0.0]))
        shift = {0: 1.5, 1: 0.0, 2: 5.0}[i]
        uv = [camera.img_from_cam(pose * p) + (np.array([shift, 0.0]) if j == 0 else 0.0) for j, p in enumerate(points)]
        image = pycolmap.Image(name=f"{i}.png", points2D=pycolmap.Point2DList([pycolmap.Point2D(u) for u in uv]), camera_id=1, image_id=i + 1)
        rec.add_image_with_trivial_frame(image, pose)
    for j, p in enumerate(points):
        track = pycolmap.Track()
        for i in range(3):
            track.add_element(i + 1, j)
        rec.add_point3D(p, track)
    assert _drop_far_observations(rec, 2.0) == 1  # 5 px goes, 1.5 px stays
    assert sorted(pt.track.length() for pt in rec.points3D.values()) == [2, 3, 3]
    assert _drop_far_observations(rec, 1.0) == 1 and rec.num_points3D() == 2  # left with one observation: the point goes


def test_fill_holes_up_to_a_fraction_of_the_area():
    cv2 = pytest.importorskip("cv2")
    from splatwear.capture.masks import _fill_holes

    mask = np.zeros((60, 60), bool)
    mask[5:55, 5:55] = True  # 2500 px
    mask[10:13, 10:13] = False  # 9 px hole
    mask[20:40, 20:40] = False  # 400 px hole
    mask[50:55, 0:5] = False  # a notch at the border: not a hole
    filled = _fill_holes(mask, cv2, 0.02)
    assert filled[10:13, 10:13].all() and not filled[20:40, 20:40].any()
    assert _fill_holes(mask, cv2)[20:40, 20:40].all()  # no bound: every hole
    assert not filled[0:5, 0:5].any()


def test_keying_keeps_a_print_in_the_mannequins_colour():
    """Motifs of a print that match the mannequin's colour are enclosed by the garment: keyed
    as garment, not as mannequin."""
    cv2 = pytest.importorskip("cv2")
    from splatwear.capture.masks import _key_models, _key_one

    backdrop, skin, cloth = np.array([0.2, 0.5, 0.25]), np.array([0.85, 0.7, 0.6]), np.array([0.4, 0.6, 0.85])
    images, truths = [], []
    for shift in range(4):
        img = np.tile(backdrop, (160, 120, 1)).astype(np.float32)
        x0 = 30 + 2 * shift
        img[10:40, x0 + 15 : x0 + 45] = skin  # head and neck
        img[40:150, x0 - 5 : x0 + 65] = skin  # the mannequin under the garment, arms out at the sides
        img[40:150, x0 : x0 + 60] = cloth
        truth = np.zeros((160, 120), bool)
        truth[40:150, x0 : x0 + 60] = True
        for y in range(50, 140, 14):
            for x in range(x0 + 6, x0 + 54, 12):
                img[y : y + 5, x : x + 5] = skin  # the print
        images.append(img)
        truths.append(truth)
    config = PrepareConfig(grabcut_iterations=1)
    models = _key_models(images, config, None, cv2)
    for img, truth in zip(images, truths):
        garment, _ = _key_one(img, models, config, cv2)
        assert mask_iou(torch.from_numpy(garment.astype(np.float32)), torch.from_numpy(truth.astype(np.float32))) > 0.97


def _small_dataset(folder, masks: bool = True):
    """A four-view dataset in our format (as ``capture prepare`` would write it)."""
    from splatwear.capture import View, save_dataset
    from splatwear.core import Camera

    views = []
    for i in range(4):
        cam = Camera.look_at((2.0 * math.sin(i), 0.3, 2.0 * math.cos(i)), (0, 0, 0), 24, 16, fov_y_deg=50.0)
        image = torch.from_numpy(_pattern(16, 24, i)).float() / 255
        views.append(View(f"v{i}", image, cam, torch.ones(16, 24) if masks else None))
    return save_dataset(views, folder)


def test_overwrite_never_deletes_the_source_or_a_user_folder(tmp_path, monkeypatch, capsys):
    from splatwear.cli import main

    source = _small_dataset(tmp_path / "parent" / "src")
    (source / "notes.txt").write_text("mine")
    before = sorted(p.name for p in source.rglob("*"))
    monkeypatch.chdir(tmp_path / "parent")
    for out, why in ((source, "is the input"), (tmp_path / "parent", "contains the input"), (".", "contains the input")):
        assert main(["capture", "prepare", str(source), "--out", str(out), "--overwrite", "--device", "cpu"]) == 2
        assert why in capsys.readouterr().err
        assert sorted(p.name for p in source.rglob("*")) == before and (source / "notes.txt").read_text() == "mine"
    user = tmp_path / "photos"
    user.mkdir()
    (user / "holiday.jpg").write_bytes(b"mine")
    assert main(["capture", "prepare", str(source), "--out", str(user), "--overwrite", "--device", "cpu"]) == 2
    assert "not made by splatwear" in capsys.readouterr().err
    assert main(["capture", "synth", "--garment", "singlet", "--out", str(user), "--overwrite", "--device", "cpu"]) == 2
    assert "not made by splatwear" in capsys.readouterr().err
    assert [p.name for p in user.iterdir()] == ["holiday.jpg"]
    assert main(["capture", "prepare", str(source), "--out", str(tmp_path / "again"), "--device", "cpu"]) == 0
    assert main(["capture", "prepare", str(source), "--out", str(tmp_path / "again"), "--overwrite", "--device", "cpu"]) == 0  # ours: replaced


def test_prepare_checks_frames_and_the_output_before_any_work(tmp_path, capsys):
    from pathlib import Path

    from splatwear.cli import main

    video = Path(__file__).parents[1] / "data" / "capture" / "synth_video" / "orbit.mp4"
    assert main(["capture", "prepare", str(video), "--out", str(tmp_path / "o"), "--frames", "5", "--device", "cpu"]) == 2
    err = capsys.readouterr().err
    assert "--frames 5" in err and "prepare.min_frames = 20" in err and "scoring frames" not in err
    (tmp_path / "afile").write_text("x")
    assert main(["capture", "prepare", str(video), "--out", str(tmp_path / "afile"), "--device", "cpu"]) == 2
    err = capsys.readouterr().err
    assert "is a file: give a folder" in err and "scoring frames" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile"]


def test_all_black_masks_are_refused(tmp_path, capsys):
    from PIL import Image

    from splatwear.cli import main

    source = _small_dataset(tmp_path / "src", masks=False)
    black = tmp_path / "masks"
    black.mkdir()
    for i in range(4):
        Image.fromarray(np.zeros((16, 24), dtype=np.uint8)).save(black / f"v{i}.png")
    assert main(["capture", "prepare", str(source), "--out", str(tmp_path / "o"), "--masks", str(black), "--device", "cpu"]) == 2
    assert "every mask is empty" in capsys.readouterr().err and not (tmp_path / "o").exists()


def _ring_of_views():
    """12 empty 32×48 views on a ring of radius 3 m around the origin, looking at it."""
    from splatwear.capture.dataset import View
    from splatwear.core import Camera

    cams = [Camera.look_at((3 * math.sin(a), 0.0, 3 * math.cos(a)), (0, 0, 0), 32, 48, fov_y_deg=40.0)
            for a in np.linspace(0, 2 * math.pi, 12, endpoint=False)]  # fmt: skip
    return [View(f"v{i}", torch.zeros(48, 32, 3), c, None) for i, c in enumerate(cams)]


def test_object_points_leave_out_the_floor_and_strays():
    """The automatic masks' object: the SfM points near the orbit's centre, without the floor it
    stands on (a wide slab below the centre) and without isolated mismatches, which would stretch
    every view's hull of the points (a full-size room clip's silhouettes took in half the wall)."""
    from splatwear.capture.masks import _object_points

    rng = np.random.default_rng(0)
    views = _ring_of_views()
    body = rng.normal(0, [0.15, 0.3, 0.12], (2000, 3))  # the garment on its mannequin, around the centre
    floor = np.c_[rng.uniform(-1.4, 1.4, 3000), np.full(3000, -0.9) + rng.normal(0, 0.01, 3000), rng.uniform(-1.4, 1.4, 3000)]
    strays = rng.uniform(-1.2, 1.2, (60, 3))
    points = torch.from_numpy(np.concatenate([body, floor, strays])).float()
    kept = _object_points(views, points, PrepareConfig())
    is_body = np.isin(kept.round(4), body.astype(np.float32).round(4)).all(1)
    assert is_body.mean() > 0.97 and is_body.sum() > 0.9 * len(body)
    assert (kept[:, 1] < -0.85).sum() == 0  # no floor
    hull_before = np.ptp(np.concatenate([body, strays])[np.linalg.norm(np.concatenate([body, strays]), axis=1) < 1.5], 0)
    assert (np.ptp(kept, 0) < hull_before).all()  # strays no longer stretch the extent


def test_object_points_leave_out_two_view_points():
    """A halo of points seen in only two views, noisy in depth around the surface and as dense
    as it (what SfM made of a full-size room clip), passes the density stray test but not the
    track-length test; without track lengths (an older points.npz) every point is kept."""
    from splatwear.capture.masks import _object_points

    rng = np.random.default_rng(1)
    views = _ring_of_views()
    surface = rng.normal(0, 1, (2000, 3))
    surface = surface / np.linalg.norm(surface, axis=1, keepdims=True) * [0.15, 0.3, 0.12]  # the garment's surface
    halo = rng.normal(0, 1, (600, 3))
    halo = halo / np.linalg.norm(halo, axis=1, keepdims=True) * [0.15, 0.3, 0.12] * rng.uniform(1.1, 1.6, (600, 1))  # off it in depth
    points = torch.from_numpy(np.concatenate([surface, halo])).float()
    lengths = torch.from_numpy(np.concatenate([rng.integers(3, 40, len(surface)), np.full(len(halo), 2)]))

    def radial(p):
        return np.linalg.norm(p / [0.15, 0.3, 0.12], axis=1)

    assert (radial(_object_points(views, points, PrepareConfig())) > 1.05).sum() > 0.9 * len(halo)  # the density test keeps the halo
    kept = _object_points(views, points, PrepareConfig(), lengths)
    assert (radial(kept) > 1.05).sum() == 0 and len(kept) > 0.95 * len(surface)


def test_points_keep_their_track_lengths_and_errors_through_a_dataset(tmp_path):
    """points.npz carries SfM's per-point track length and reprojection error; an older file
    without them still loads (with None)."""
    from splatwear.capture import load_dataset, save_dataset
    from splatwear.capture.dataset import PosedImages

    views = load_dataset(_small_dataset(tmp_path / "a")).views
    points, lengths, errors = torch.rand(30, 3), torch.arange(2, 32), torch.rand(30)
    back = load_dataset(save_dataset(PosedImages(views, points, None, "", {}, lengths, errors), tmp_path / "b"))
    assert torch.equal(back.point_track_lengths, lengths) and torch.allclose(back.point_errors, errors)
    assert torch.allclose(back.points, points)
    with np.load(tmp_path / "b" / "points.npz") as npz:
        xyz, rgb = npz["xyz"], npz["rgb"]
    np.savez(tmp_path / "b" / "points.npz", xyz=xyz, rgb=rgb)  # as written before track lengths
    old = load_dataset(tmp_path / "b")
    assert old.point_track_lengths is None and old.point_errors is None and torch.allclose(old.points, points)


def test_heic_photos_without_pillow_heif_name_the_extra(tmp_path, monkeypatch):
    import sys

    folder = tmp_path / "photos"
    folder.mkdir()
    (folder / "IMG_0001.HEIC").write_bytes(b"\x00\x00\x00\x18ftypheic")
    monkeypatch.setitem(sys.modules, "pillow_heif", None)  # as if the capture extra were not installed
    with pytest.raises(SplatwearError, match=r"HEIC/HEIF photos, which need pillow-heif: pip install 'splatwear\[capture\]'"):
        read_image_folder(folder, PrepareConfig(min_frames=1, min_long_side=16))
