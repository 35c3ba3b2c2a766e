"""Tunables of the interactive viewer (``splatwear view``), kept beside it."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["ViewerSettings"]


@dataclass(frozen=True)
class ViewerSettings:
    """Viewer tunables. Pixel sizes are the longer image side; times in seconds."""

    full_resolution: int = 512  # px, longer side of a frame while the camera is still
    moving_scale: float = 0.5  # × full_resolution while the camera moves
    still_after_s: float = 0.3  # the camera counts as stopped this long after its last change
    jpeg_quality: int = 80  # of the streamed frames
    idle_sleep_s: float = 0.02  # render loop pause when there is nothing to draw
    fps_window_s: float = 2.0  # delivered fps averaged over this window
    stats_every_s: float = 0.5  # stats readout refresh period
    record_fps: int = 20  # MP4 frame rate of a recording (one video frame per delivered frame)
    max_speed: float = 4.0  # playback speed slider maximum (simulation steps per delivered frame)

    def __post_init__(self) -> None:
        from splatwear.errors import SplatwearError

        if not 16 <= self.full_resolution <= 4096:
            raise SplatwearError(f"viewer full_resolution must lie in 16…4096 px, got {self.full_resolution}")
        if not 0.05 <= self.moving_scale <= 1.0:
            raise SplatwearError(f"viewer moving_scale must lie in 0.05…1, got {self.moving_scale}")
        if not 1 <= self.jpeg_quality <= 100:
            raise SplatwearError(f"viewer jpeg_quality must lie in 1…100, got {self.jpeg_quality}")
        if self.record_fps <= 0:
            raise SplatwearError(f"viewer record_fps must be > 0, got {self.record_fps}")
