"""The viewer's outputs: numbered snapshot PNGs and MP4 recordings of the delivered frames."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

__all__ = ["Recorder", "next_free", "write_snapshot"]

log = logging.getLogger(__name__)


def next_free(folder: Path, stem: str, suffix: str) -> Path:
    """``folder/stem-0001.suffix``, the first number not taken."""
    index = 1
    while (folder / f"{stem}-{index:04d}{suffix}").exists():
        index += 1
    return folder / f"{stem}-{index:04d}{suffix}"


def write_snapshot(folder: Path, image: np.ndarray) -> Path:
    """Write (H, W, 3) uint8 ``image`` as the next free ``folder/snapshot-NNNN.png``."""
    import imageio.v2 as imageio

    folder.mkdir(parents=True, exist_ok=True)
    path = next_free(folder, "snapshot", ".png")
    imageio.imwrite(path, image)
    log.info("splatwear view: wrote %s", path)
    return path


class Recorder:
    """One recording, ``folder/record-NNNN.mp4`` at ``fps``: every frame has the size of the first
    (:attr:`size`, (width, height) px, None before it), so the render loop draws the recorded
    client at that size."""

    def __init__(self, folder: Path, fps: int):
        from splatwear.tryon import VideoWriter

        self.path = next_free(folder, "record", ".mp4")
        self._writer = VideoWriter(self.path, fps)
        self.size: tuple[int, int] | None = None

    @property
    def frames(self) -> int:
        return self._writer.frames

    def write(self, image: np.ndarray) -> None:
        """Append (H, W, 3) uint8 ``image`` (the first one fixes :attr:`size`)."""
        self.size = self.size or (image.shape[1], image.shape[0])
        self._writer.write(image)

    def close(self) -> Path | None:
        """Finish the file: its path, or None when no frame was written."""
        self._writer.close()
        if self.frames:
            log.info("splatwear view: wrote %s (%d frames)", self.path, self.frames)
            return self.path
        log.info("splatwear view: recording stopped before any frame; nothing written")
        return None
