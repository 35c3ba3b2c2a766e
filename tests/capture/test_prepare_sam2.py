"""The optional Segment Anything 2 path of capture prepare, against a fake ``sam2`` package
injected through ``sys.modules`` (the real model needs a checkpoint download): the predictor
calls (config, checkpoint, JPEG folder, box prompt on the first frame from the auto key) and
the masks it returns reaching the views; the one-line errors without the package or file."""

from __future__ import annotations

import json
import sys
import types
from pathlib import Path

import numpy as np
import pytest
import torch

from splatwear.capture.dataset import View
from splatwear.capture.frames import read_video_frames
from splatwear.capture.masks import check_sam2, parse_box, sam2_config_name, sam2_masks
from splatwear.capture.metrics import mask_iou
from splatwear.capture.prepare import prepare_capture
from splatwear.config import PrepareConfig
from splatwear.core import Camera
from splatwear.errors import SplatwearError

VIDEO = Path(__file__).resolve().parents[1] / "data" / "capture" / "synth_video"


class FakePredictor:
    """Records the calls; each frame's "mask" is the prompt box shifted right by 2 px per frame."""

    def __init__(self, calls):
        self.calls = calls

    def init_state(self, video_path):
        names = sorted(p.name for p in Path(video_path).iterdir())
        import imageio.v3 as iio

        self.calls["frames"] = names
        self.calls["size"] = iio.imread(Path(video_path) / names[0]).shape[:2]
        return {"count": len(names)}

    def add_new_points_or_box(self, inference_state, frame_idx, obj_id, box):
        self.calls["prompt"] = (frame_idx, obj_id, [float(v) for v in box])
        self.box = np.asarray(box)
        return frame_idx, [obj_id], self._logits(frame_idx)

    def propagate_in_video(self, inference_state):
        for i in range(inference_state["count"]):
            yield i, [1], self._logits(i)

    def _logits(self, i):
        h, w = self.calls["size"]
        x0, y0, x1, y1 = self.box
        ys, xs = torch.meshgrid(torch.arange(h) + 0.5, torch.arange(w) + 0.5, indexing="ij")
        inside = (xs > x0 + 2 * i) & (xs < x1 + 2 * i) & (ys > y0) & (ys < y1)
        return torch.where(inside, 8.0, -8.0)[None, None]


@pytest.fixture
def fake_sam2(monkeypatch):
    calls = {}

    def build_sam2_video_predictor(config_file, ckpt_path=None, device="cuda"):
        calls["build"] = (config_file, ckpt_path, device)
        return FakePredictor(calls)

    package, build_sam = types.ModuleType("sam2"), types.ModuleType("sam2.build_sam")
    build_sam.build_sam2_video_predictor = build_sam2_video_predictor
    package.build_sam = build_sam
    monkeypatch.setitem(sys.modules, "sam2", package)
    monkeypatch.setitem(sys.modules, "sam2.build_sam", build_sam)
    return calls


@pytest.fixture(scope="module")
def views():
    pytest.importorskip("cv2")
    frames, _ = read_video_frames(VIDEO / "orbit.mp4", PrepareConfig(frames=4, min_frames=1))
    out = []
    for f in frames:
        h, w = f.image.shape[:2]
        k = torch.tensor([[w, 0, w / 2], [0, w, h / 2], [0, 0, 1.0]], dtype=torch.float64)
        camera = Camera(torch.eye(4, dtype=torch.float64), k, w, h)
        out.append(View(f.name, torch.from_numpy(f.image.astype(np.float32) / 255), camera))
    return out


def _true_mask(view):
    from splatwear.capture import read_image, resize_image

    truth = json.loads((VIDEO / "truth.json").read_text())["video"]
    m = read_image(VIDEO / truth["masks"] / f"{int(view.name):05d}.png")[..., :1]
    return resize_image(m, view.camera.width, view.camera.height)[..., 0]


def test_sam2_box_from_the_auto_key_propagates_through_the_frames(fake_sam2, views, tmp_path):
    checkpoint = tmp_path / "sam2.1_hiera_small.pt"
    checkpoint.write_bytes(b"weights")
    masks, report = sam2_masks(views, checkpoint, PrepareConfig(), show_progress=False)
    assert fake_sam2["build"] == ("configs/sam2.1/sam2.1_hiera_s.yaml", str(checkpoint), "cpu")
    assert fake_sam2["frames"] == [f"{i:05d}.jpg" for i in range(len(views))]
    frame, obj, box = fake_sam2["prompt"]
    assert frame == 0 and obj == 1 and report["box"] == [round(v, 1) for v in box]
    truth = _true_mask(views[0]) >= 0.5  # the prompt is the garment's bounding box on the first frame
    rows, cols = np.flatnonzero(truth.any(1).numpy()), np.flatnonzero(truth.any(0).numpy())
    assert np.allclose(box, [cols[0], rows[0], cols[-1] + 1, rows[-1] + 1], atol=0.03 * views[0].camera.height)
    for i, (view, mask) in enumerate(zip(views, masks)):  # each frame's mask is what the predictor gave for it
        expected = torch.zeros_like(mask)
        x0, y0, x1, y1 = (round(v) for v in box)
        expected[y0:y1, x0 + 2 * i : x1 + 2 * i] = 1
        assert mask.shape == (view.camera.height, view.camera.width) and mask.dtype == torch.float32
        assert mask_iou(mask, expected) > 0.97


def test_sam2_user_box_and_errors(fake_sam2, views, tmp_path):
    checkpoint = tmp_path / "sam2_hiera_tiny.pt"
    checkpoint.write_bytes(b"weights")
    masks, report = sam2_masks(views[:2], checkpoint, PrepareConfig(), box=(10, 20, 60, 90), show_progress=False)
    assert fake_sam2["build"][0] == "configs/sam2/sam2_hiera_t.yaml" and report["box"] == [10, 20, 60, 90]
    assert mask_iou(masks[0], _box(masks[0], 10, 20, 60, 90)) > 0.97
    with pytest.raises(SplatwearError, match="outside the first frame"):
        sam2_masks(views[:2], checkpoint, PrepareConfig(), box=(10, 20, 6000, 90))
    with pytest.raises(SplatwearError, match="does not exist"):
        check_sam2(tmp_path / "missing.pt")
    odd = tmp_path / "my_model.pt"
    odd.write_bytes(b"")
    with pytest.raises(SplatwearError, match="--sam2-config"):
        check_sam2(odd)
    assert check_sam2(odd, "configs/x.yaml")[1] == "configs/x.yaml"
    assert parse_box("1,2,30,40") == (1, 2, 30, 40)
    for bad in ("1,2,3", "5,2,3,40", "a,b,c,d"):
        with pytest.raises(SplatwearError, match="x0,y0,x1,y1"):
            parse_box(bad)
    with pytest.raises(SplatwearError, match="--sam2-checkpoint"):
        prepare_capture(VIDEO / "orbit.mp4", tmp_path / "out", sam2_box="1,2,30,40")


def _box(like, x0, y0, x1, y1):
    out = torch.zeros_like(like)
    out[y0:y1, x0:x1] = 1
    return out


def test_sam2_missing_package_is_one_line(monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "sam2", None)  # import sam2 → ImportError
    with pytest.raises(SplatwearError, match="pip install") as error:
        check_sam2(tmp_path / "sam2.1_hiera_small.pt")
    assert "\n" not in str(error.value)
    assert sam2_config_name("sam2.1_hiera_base_plus.pt") == "configs/sam2.1/sam2.1_hiera_b+.yaml"
