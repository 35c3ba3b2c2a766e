"""Frames for a capture: chosen from a phone video (sharp, spread over the clip, no repeats) or
all photos of a folder, upright and at the working size.

Video frames are decoded with imageio-ffmpeg (ffmpeg applies the file's rotation metadata, so
portrait phone clips come out portrait; any codec its ffmpeg decodes: H.264, HEVC, in MP4, MOV,
…). Every coded frame is read once (``-fps_mode passthrough``): a variable-frame-rate clip is not
resampled to a constant rate, which would repeat or drop frames; frame times are nominal (index /
mean rate). Of ``count`` even slots over the clip, each takes the
sharpest frame (largest variance of the Laplacian of its grey image at 480 px) within
``sharpness_window`` of the slot spacing around the slot centre; a frame that barely differs
from the last kept one (mean absolute difference of 64 px thumbnails below both
``duplicate_threshold`` and ``duplicate_fraction`` of the median difference between consecutive
chosen frames, so that low-contrast views passing by at normal speed are not taken for a camera
at rest) is dropped. Photos (JPEG, PNG, …, and HEIC/HEIF with the
``capture`` extra's pillow-heif) are turned upright by their EXIF orientation; a HEIC's own
transform properties (rotation, mirror) are applied by libheif, which the HEIF standard makes
authoritative over its EXIF tag. Both are downscaled (area) to ``long_side``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from splatwear.config import PrepareConfig
from splatwear.errors import InputError, SplatwearError
from splatwear.progress import progress

__all__ = ["Frame", "IMAGE_SUFFIXES", "VIDEO_SUFFIXES", "read_video_frames", "read_image_folder", "check_resolution", "sharpness",
           "pick_sharp_slots"]

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".tif", ".tiff", ".bmp", ".webp", ".heic", ".heif")
_HEIF_SUFFIXES = (".heic", ".heif")
VIDEO_SUFFIXES = (".mp4", ".mov", ".m4v", ".avi", ".mkv", ".webm", ".3gp")
_ANALYSIS_SIDE = 480  # px: sharpness is measured on frames of this long side
_THUMB_SIDE = 64


@dataclass
class Frame:
    """One chosen frame: ``name`` (file stem to write it under), ``image`` (H, W, 3) uint8 RGB at
    the working size, ``index`` in the source (video frame number or photo order), ``time`` (s,
    video only) and ``sharpness`` (variance of the Laplacian at 480 px, grey in [0, 1])."""

    name: str
    image: np.ndarray
    index: int
    time: float | None = None
    sharpness: float = 0.0


def _grey(image: np.ndarray) -> np.ndarray:
    return image[..., :3].astype(np.float32) @ np.array([0.299, 0.587, 0.114], np.float32) / 255.0


def _resize(image: np.ndarray, long_side: int) -> np.ndarray:
    """Area-downscale (H, W, C) uint8 so that its long side is at most ``long_side``."""
    from PIL import Image

    h, w = image.shape[:2]
    scale = long_side / max(h, w)
    if scale >= 1.0:
        return image
    size = (max(1, round(w * scale)), max(1, round(h * scale)))
    return np.asarray(Image.fromarray(image).resize(size, Image.Resampling.BOX))


def sharpness(image: np.ndarray) -> float:
    """Variance of the 4-neighbour Laplacian of the grey image (H, W, 3) uint8, measured at
    480 px long side: larger is sharper."""
    g = _grey(_resize(image, _ANALYSIS_SIDE))
    lap = g[1:-1, :-2] + g[1:-1, 2:] + g[:-2, 1:-1] + g[2:, 1:-1] - 4 * g[1:-1, 1:-1]
    return float(lap.var())


def _thumbnail(image: np.ndarray) -> np.ndarray:
    return _grey(_resize(image, _THUMB_SIDE))


def pick_sharp_slots(scores: np.ndarray, count: int, window: float) -> list[int]:
    """Indices of the sharpest frame near each of ``count`` even slots over ``len(scores)``
    frames: slot k is centred at (k + ½)·F/count and searches ± ``window``/2 of the spacing.
    All frames when there are no more than ``count``."""
    total = len(scores)
    if total <= count:
        return list(range(total))
    spacing = total / count
    half = max(0.0, 0.5 * window * spacing)
    chosen = []
    for k in range(count):
        centre = (k + 0.5) * spacing
        lo, hi = max(0, int(np.ceil(centre - half - 0.5))), min(total, int(np.floor(centre + half - 0.5)) + 1)
        lo, hi = (lo, hi) if hi > lo else (int(centre), int(centre) + 1)
        order = np.arange(lo, hi)[np.argsort(np.abs(np.arange(lo, hi) + 0.5 - centre), kind="stable")]
        chosen.append(int(order[np.argmax(scores[order])]))  # ties: the frame nearest the slot centre
    return sorted(set(chosen))


def _open_video(path: Path):
    import imageio_ffmpeg

    try:
        reader = imageio_ffmpeg.read_frames(str(path), output_params=["-fps_mode", "passthrough"])
        meta = next(reader)
    except (OSError, RuntimeError, StopIteration) as exc:
        detail = str(exc).strip().splitlines()[-1] if str(exc).strip() else type(exc).__name__
        raise InputError(path, f"not a readable video ({detail[:120]}); give an MP4/MOV file or a folder of photos") from None
    return reader, meta


def _decode(path: Path, what: str, show_progress: bool | None):
    """Yield (index, (H, W, 3) uint8) of every frame, upright; and the metadata first."""
    reader, meta = _open_video(path)
    w, h = meta["size"]
    total = int(round(meta.get("duration", 0) * meta.get("fps", 0))) or None
    yield meta
    try:
        for i, raw in enumerate(progress(reader, what, total=total, enabled=show_progress)):
            yield i, np.frombuffer(raw, np.uint8).reshape(h, w, 3)
    finally:
        reader.close()


def read_video_frames(path: str | Path, config: PrepareConfig, count: int | None = None,
                      show_progress: bool | None = None) -> tuple[list[Frame], dict]:  # fmt: skip
    """Choose ``count`` (default ``config.frames``) frames of a video: two decoding passes, one
    to score every frame (sharpness, thumbnail), one to keep the chosen ones at the working
    size. Returns (frames, info) with info = {source_frames, fps, size, duplicates}."""
    path = Path(path)
    if not path.is_file():
        raise InputError(path, "video file does not exist")
    count = config.frames if count is None else count
    if count < 1:
        raise SplatwearError(f"--frames must be ≥ 1, got {count}")
    frames_iter = _decode(path, "scoring frames", show_progress)
    meta = next(frames_iter)
    check_resolution(path, *meta["size"], config)
    scores, thumbs = [], []
    for _, image in frames_iter:
        scores.append(sharpness(image))
        thumbs.append(_thumbnail(image))
    if not scores:
        raise InputError(path, "the video has no frames; give an MP4/MOV file or a folder of photos")
    chosen = pick_sharp_slots(np.array(scores), count, config.sharpness_window)
    steps = [float(np.abs(thumbs[b] - thumbs[a]).mean()) for a, b in zip(chosen, chosen[1:])]
    threshold = min(config.duplicate_threshold, config.duplicate_fraction * float(np.median(steps))) if steps else 0.0
    kept, duplicates, last = [], 0, None
    for i in chosen:  # a near-repeat of the previous kept frame (camera at rest) adds nothing
        if last is not None and float(np.abs(thumbs[i] - thumbs[last]).mean()) < threshold:
            duplicates += 1
            continue
        kept.append(i)
        last = i
    fps = float(meta.get("fps") or 0.0)
    wanted, frames = set(kept), []
    frames_iter = _decode(path, "reading frames", show_progress)
    next(frames_iter)
    for i, image in frames_iter:
        if i in wanted:
            time = i / fps if fps > 0 else None
            frames.append(Frame(f"{i:05d}", _resize(image, config.long_side).copy(), i, time, scores[i]))
    info = {"source_frames": len(scores), "fps": fps, "size": list(meta["size"]), "duplicates": duplicates}
    _check_count(path, frames, config, "usable frames", "film a longer orbit around the garment (about 20 s, the camera always moving)")
    return frames, info


def read_image_folder(folder: str | Path, config: PrepareConfig, show_progress: bool | None = None) -> list[Frame]:
    """Every image in ``folder`` (sorted by name), turned upright by its EXIF orientation and
    downscaled to the working size; names are the file stems."""
    from PIL import Image, ImageOps, UnidentifiedImageError

    folder = Path(folder)
    files = sorted(p for p in folder.iterdir() if p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES)
    stems = [p.stem for p in files]
    if len(set(stems)) != len(stems):
        raise InputError(folder, "two images share a file name stem (e.g. a.jpg and a.png); keep one of each")
    if any(p.suffix.lower() in _HEIF_SUFFIXES for p in files):
        _register_heif(folder)
    frames = []
    for i, p in enumerate(progress(files, "reading photos", total=len(files), enabled=show_progress)):
        try:
            with Image.open(p) as im:
                image = np.asarray(ImageOps.exif_transpose(im).convert("RGB"))
        except (OSError, UnidentifiedImageError) as exc:
            raise InputError(p, f"unreadable image ({exc})") from None
        if i == 0:
            check_resolution(p, image.shape[1], image.shape[0], config)
        image = _resize(image, config.long_side).copy()
        frames.append(Frame(p.stem, image, i, None, sharpness(image)))
    _check_count(folder, frames, config, "photos", "take more photos around the garment")
    if len({f.image.shape for f in frames}) > 1:
        raise InputError(folder, "photos differ in size or orientation after EXIF rotation; use photos from one camera setting")
    return frames


def _register_heif(folder: Path) -> None:
    """Let Pillow open HEIC/HEIF (an iPhone's photos) through pillow-heif."""
    try:
        from pillow_heif import register_heif_opener
    except ImportError:
        raise InputError(folder, "the folder holds HEIC/HEIF photos, which need pillow-heif: pip install 'splatwear[capture]' "
                                 "(or convert them to JPEG)") from None  # fmt: skip
    register_heif_opener()


def check_resolution(source: Path, width: int, height: int, config: PrepareConfig) -> None:
    """Refuse frames too small for SfM to find enough features on a garment (long side under
    ``config.min_long_side`` px), before any slow step."""
    if max(width, height) < config.min_long_side:
        raise InputError(source, f"frames are {width}×{height} px: too few pixels on the garment for the camera poses (need a long "
                                 f"side of at least prepare.min_long_side = {config.min_long_side} px); film at 720p or more")  # fmt: skip


def _check_count(source: Path, frames: list[Frame], config: PrepareConfig, what: str, advice: str) -> None:
    if len(frames) < config.min_frames:
        raise InputError(source, f"only {len(frames)} {what} (need ≥ {config.min_frames}); {advice}")
