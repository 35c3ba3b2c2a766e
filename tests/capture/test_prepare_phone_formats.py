"""capture prepare on inputs as phones write them: a portrait clip stored landscape with a
display-rotation flag, HEVC in a MOV, a 60 fps clip, a variable-frame-rate clip and a folder of
HEIC photos — each a twin of the small synthetic handheld clip (tests/data/capture/synth_video,
H.264 MP4, 32 frames at 8 fps) made here with the ffmpeg that imageio-ffmpeg ships, and each must
register the same number of frames (± 5 %) as the H.264 clip itself. Skips without pycolmap /
OpenCV / pillow-heif."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest

import PIL.Image  # noqa: F401  (before pycolmap: see splatwear.capture.dataset.import_pycolmap)

pytest.importorskip("pycolmap")
pytest.importorskip("cv2")

from splatwear.capture import prepare_capture  # noqa: E402
from splatwear.capture.frames import read_image_folder, read_video_frames  # noqa: E402
from splatwear.config import PrepareConfig  # noqa: E402

CLIP = Path(__file__).resolve().parents[1] / "data" / "capture" / "synth_video" / "orbit.mp4"
FRAMES = 32  # every frame of the clip
pytestmark = pytest.mark.slow


def _config() -> PrepareConfig:
    return PrepareConfig(frames=FRAMES, init_min_inliers=60, register_min_inliers=20, sequential_overlap=4, threads=1)


def _ffmpeg(*args: str) -> None:
    import imageio_ffmpeg

    subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-y", "-loglevel", "error", *args], check=True)


def _twin(kind: str, folder: Path) -> Path:
    """The clip re-encoded the way a phone of that kind writes it."""
    src = str(CLIP)
    if kind == "portrait_flag":  # the sensor's landscape pixels, shown upright by a display matrix
        _ffmpeg("-i", src, "-vf", "transpose=1", "-c:v", "libx264", "-crf", "16", str(folder / "landscape.mp4"))
        _ffmpeg("-display_rotation", "90", "-i", str(folder / "landscape.mp4"), "-c", "copy", str(folder / "portrait.mp4"))
        return folder / "portrait.mp4"
    if kind == "hevc_mov":  # an iPhone's default: HEVC in QuickTime, tagged hvc1
        _ffmpeg("-i", src, "-c:v", "libx265", "-crf", "18", "-tag:v", "hvc1", "-x265-params", "log-level=error", str(folder / "clip.mov"))
        return folder / "clip.mov"
    if kind == "60fps":  # the same camera path filmed at 60 fps (in-between frames blended)
        _ffmpeg("-i", src, "-vf", "minterpolate=fps=60:mi_mode=blend", "-c:v", "libx264", "-crf", "16", str(folder / "clip60.mp4"))
        return folder / "clip60.mp4"
    if kind == "vfr":  # uneven frame times, as a phone writes when the light changes
        _ffmpeg("-i", src, "-vf", "setpts='(N+0.4*mod(N\\,3))/8/TB'", "-fps_mode", "vfr", "-c:v", "libx264", "-crf", "16",
                str(folder / "vfr.mp4"))  # fmt: skip
        return folder / "vfr.mp4"
    if kind == "heic_folder":  # an iPhone's photos: every frame of the clip as HEIC
        heif = pytest.importorskip("pillow_heif")
        import imageio.v3 as iio
        from PIL import Image

        photos = folder / "photos"
        photos.mkdir()
        for i, frame in enumerate(iio.imiter(CLIP)):
            heif.from_pillow(Image.fromarray(frame)).save(photos / f"IMG_{i:04d}.HEIC", quality=92)
        return photos
    raise AssertionError(kind)


def _registered(source: Path, out: Path) -> int:
    prepared = prepare_capture(source, out, _config(), no_masks=True, show_progress=False)
    return json.loads((prepared / "prepare.json").read_text())["sfm"]["registered"]


@pytest.fixture(scope="module")
def plain_registered(tmp_path_factory) -> int:
    return _registered(CLIP, tmp_path_factory.mktemp("plain") / "data")


@pytest.mark.parametrize("kind", ["portrait_flag", "hevc_mov", "60fps", "vfr", "heic_folder"])
def test_a_phone_twin_registers_like_the_h264_clip(kind, plain_registered, tmp_path):
    source = _twin(kind, tmp_path)
    if source.is_dir():
        frames = read_image_folder(source, _config(), show_progress=False)
    else:
        frames, info = read_video_frames(source, _config(), show_progress=False)
        if kind == "vfr":
            assert info["source_frames"] == FRAMES  # every coded frame once: none repeated to a constant rate
    import imageio.v3 as iio

    plain_first = next(iio.imiter(CLIP))
    assert all(f.image.shape == plain_first.shape for f in frames)  # upright: portrait, not the stored landscape
    if kind != "60fps":  # frame 0 is the clip's frame 0 (at 60 fps the frame numbers differ)
        first = next(f.image for f in frames if f.index == 0)
        assert np.abs(first.astype(int) - plain_first.astype(int)).mean() < 6
    registered = _registered(source, tmp_path / "data")
    assert abs(registered - plain_registered) <= max(1, round(0.05 * plain_registered)), (registered, plain_registered)
