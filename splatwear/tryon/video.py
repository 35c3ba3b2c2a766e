"""Video outputs of a session: MP4 (imageio-ffmpeg), PNG contact sheet, side-by-side frames."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from splatwear.console import verbose
from splatwear.errors import SplatwearError

__all__ = ["VideoWriter", "side_by_side", "contact_sheet", "label_image"]


class VideoWriter:
    """Writes (H,W,3) uint8 frames to an H.264 MP4 at ``fps`` (``quality`` 0–10, imageio-ffmpeg's
    scale); use as a context manager.

    H.264 wants even sizes: odd widths/heights are padded by one row/column of the edge colour.
    """

    def __init__(self, path, fps: int = 20, quality: float = 8.0):
        import imageio.v2 as imageio

        self.path = Path(path)
        if fps <= 0:
            raise SplatwearError(f"video fps must be > 0, got {fps}")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        level = "warning" if verbose() else "error"  # ffmpeg writes to the terminal itself: its warnings only with --verbose
        self._writer = imageio.get_writer(str(self.path), fps=fps, codec="libx264", quality=quality, macro_block_size=1, pixelformat="yuv420p",
                                          ffmpeg_log_level=level)  # fmt: skip
        self.frames = 0

    def write(self, frame: np.ndarray) -> None:
        frame = np.asarray(frame)
        if frame.ndim != 3 or frame.shape[2] != 3 or frame.dtype != np.uint8:
            raise SplatwearError(f"video frames must be (H,W,3) uint8, got {frame.shape} {frame.dtype}")
        pad_h, pad_w = frame.shape[0] % 2, frame.shape[1] % 2
        if pad_h or pad_w:
            frame = np.pad(frame, ((0, pad_h), (0, pad_w), (0, 0)), mode="edge")
        self._writer.append_data(frame)
        self.frames += 1

    def close(self) -> None:
        self._writer.close()

    def __enter__(self) -> "VideoWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def label_image(image: np.ndarray, text: str) -> np.ndarray:
    """A copy of ``image`` (H,W,3) uint8 with ``text`` in a dark band at its top-left."""
    from PIL import Image, ImageDraw

    picture = Image.fromarray(np.ascontiguousarray(image))
    draw = ImageDraw.Draw(picture)
    box = draw.textbbox((4, 3), text)
    draw.rectangle((0, 0, box[2] + 4, box[3] + 3), fill=(30, 30, 30))
    draw.text((4, 3), text, fill=(255, 255, 255))
    return np.asarray(picture)


def side_by_side(left: np.ndarray, right: np.ndarray, gap: int = 4) -> np.ndarray:
    """Two (H,W,3) uint8 images of the same height next to each other, a white ``gap`` between."""
    if left.shape[0] != right.shape[0]:
        raise SplatwearError(f"side_by_side: heights differ ({left.shape[0]} vs {right.shape[0]})")
    spacer = np.full((left.shape[0], gap, 3), 255, dtype=np.uint8)
    return np.concatenate([left, spacer, right], axis=1)


def contact_sheet(frames: list[np.ndarray], columns: int = 4, captions: list[str] | None = None, gap: int = 4) -> np.ndarray:
    """A grid of same-size (H,W,3) uint8 frames, row-major, ``columns`` wide, optional captions."""
    if not frames:
        raise SplatwearError("contact_sheet: no frames")
    h, w = frames[0].shape[:2]
    if any(f.shape[:2] != (h, w) for f in frames):
        raise SplatwearError("contact_sheet: frames differ in size")
    columns = max(1, min(columns, len(frames)))
    rows = -(-len(frames) // columns)
    sheet = np.full((rows * h + (rows - 1) * gap, columns * w + (columns - 1) * gap, 3), 255, dtype=np.uint8)
    for i, frame in enumerate(frames):
        if captions is not None:
            frame = label_image(frame, captions[i])
        r, c = divmod(i, columns)
        sheet[r * (h + gap) : r * (h + gap) + h, c * (w + gap) : c * (w + gap) + w] = frame
    return sheet
