"""The viewer's render loop: one thread that advances the motion and sends each browser its frame.

Per iteration (:meth:`RenderLoop.iterate`): the controller advances the motion when playing
(``speed`` simulation steps, fractional speeds accumulate); then every client whose picture is
out of date (the motion moved, an action changed something, its camera moved, or it has been
still for ``still_after_s`` and shows a reduced picture) is rendered once from its own camera
and sent as a JPEG background image. A recording takes the first client's frames at full
resolution, at the size of its first frame.

Camera mapping. The scene's up direction is +Y (splatwear's world, docs/design.md), so viser's orbit
controls turn about the avatar's vertical axis. A browser camera is its eye position p, its
look-at point t and its vertical field of view (radians) with the canvas aspect w/h; the
session's :class:`~splatwear.tryon.OrbitController` (mode ``fixed``) gets

    d = |p − t|,  elevation = asin((p − t)_y / d) (clamped to ±89°),
    azimuth = atan2((p − t)_x, (p − t)_z),  target = t,  fov_y = fov,

which is the inverse of its ``eye = t + d (cos e sin a, sin e, cos e cos a)``. Roll is not
carried over (viser's orbit controls keep the up direction). The image is
``ViewerSettings.full_resolution`` pixels on its longer side when the camera has been still for
``still_after_s``, and ``moving_scale`` × that while it moves (a recording always renders full).
"""

from __future__ import annotations

import collections
import math
import threading
import time
from dataclasses import dataclass

import numpy as np

from splatwear.tryon import OrbitController

__all__ = ["RenderLoop", "camera_from_viser"]


def camera_from_viser(position, look_at, fov_rad: float, aspect: float, max_side: int) -> OrbitController:
    """Map a viser camera (eye ``position`` (3,), ``look_at`` (3,) in world metres, vertical
    ``fov_rad``, canvas ``aspect`` = w/h) to a fixed :class:`~splatwear.tryon.OrbitController`
    (see the module docstring) with an image of ``max_side`` pixels on its longer side (≥ 16 px
    on the shorter)."""
    eye, target = np.asarray(position, dtype=np.float64), np.asarray(look_at, dtype=np.float64)
    d = eye - target
    dist = float(np.linalg.norm(d))
    if not dist > 1e-6:
        d, dist = np.array([0.0, 0.0, 1e-6]), 1e-6
    elevation = math.degrees(math.asin(max(-1.0, min(1.0, d[1] / dist))))
    azimuth = math.degrees(math.atan2(d[0], d[2])) % 360.0
    aspect = float(aspect) if aspect and math.isfinite(aspect) and aspect > 0 else 1.0
    if aspect >= 1.0:
        width, height = max_side, max(16, int(round(max_side / aspect)))
    else:
        width, height = max(16, int(round(max_side * aspect))), max_side
    return OrbitController(width, height, azimuth, max(-89.0, min(89.0, elevation)), dist, tuple(float(x) for x in target),
                           math.degrees(fov_rad), mode="fixed")  # fmt: skip


@dataclass
class _ClientView:
    """Per-browser state of the render loop."""

    key: tuple | None = None  # last camera (position, look_at, fov, aspect)
    moved_at: float = -1e9  # perf_counter of the last camera change
    shown_full: bool = False  # the picture on screen is full resolution
    frames: int = 0  # frames sent to this client


class RenderLoop:
    """Renders ``viewer``'s session for its server's clients (see the module docstring).

    The viewer provides ``lock``, ``session``, ``server``, ``settings``, ``gui``, ``recorder``,
    ``advance_playback()`` and ``report_error()``; the loop keeps the delivery statistics."""

    def __init__(self, viewer):
        self.viewer = viewer
        self.dirty = True  # something changed: every client gets a new frame
        self.frames_delivered = 0
        self.last_frame = None  # the last rendered splatwear.tryon.Frame
        self.last_image: np.ndarray | None = None  # (H,W,3) uint8 of the last delivered frame
        self.thread: threading.Thread | None = None
        self._views: dict[int, _ClientView] = {}
        self._delivered = collections.deque()
        self._stats_at = 0.0
        self._stop = threading.Event()

    # ------------------------------------------------------------------ thread
    def start(self) -> None:
        if self.thread is None:
            self._stop.clear()
            self.thread = threading.Thread(target=self._run, name="splatwear-view-render", daemon=True)
            self.thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self.thread is not None:
            self.thread.join(timeout=30)
            self.thread = None

    def forget(self, client) -> None:
        """A browser left."""
        self._views.pop(client.client_id, None)

    def _run(self) -> None:
        v = self.viewer
        while not self._stop.is_set():
            try:
                drew = self.iterate()
            except Exception as exc:  # noqa: BLE001 - shown in the page; the server keeps serving
                with v.lock:
                    v.report_error(f"frame failed: {type(exc).__name__}: {exc}", exc)
                    v.gui.refresh()
                drew = False
            if not drew:
                self._stop.wait(v.settings.idle_sleep_s)

    # ------------------------------------------------------------------ one iteration
    def aim(self, client, max_side: int) -> None:
        """Point the session camera along ``client``'s camera at ``max_side`` px."""
        c = client.camera
        self.viewer.session.orbit = camera_from_viser(c.position, c.look_at, c.fov, c.aspect, max_side)

    def iterate(self) -> bool:
        """Advance the motion when playing, render for every client whose picture is out of
        date. True when a frame was sent."""
        v = self.viewer
        s = v.settings
        sent = False
        with v.lock:
            advanced = v.advance_playback()
            dirty, self.dirty = self.dirty, False
            for index, client in enumerate(list(v.server.get_clients().values())):
                sent |= self._serve(client, index == 0, advanced or dirty)
            now = time.perf_counter()
            while self._delivered and now - self._delivered[0] > s.fps_window_s:
                self._delivered.popleft()
            if now - self._stats_at >= s.stats_every_s:
                self._stats_at = now
                v.gui.refresh()
        return sent

    def _serve(self, client, first: bool, changed: bool) -> bool:
        """Render and send ``client``'s frame when it is out of date; True when sent."""
        v = self.viewer
        s = v.settings
        view = self._views.setdefault(client.client_id, _ClientView())
        now = time.perf_counter()
        c = client.camera
        key = (tuple(np.round(c.position, 6)), tuple(np.round(c.look_at, 6)), round(c.fov, 6), round(c.aspect, 4))
        moved = key != view.key
        if moved:
            view.key, view.moved_at = key, now
        recorder = v.recorder if first else None
        full = recorder is not None or now - view.moved_at >= s.still_after_s
        if not (changed or moved or (full and not view.shown_full)):
            return False
        side = s.full_resolution if full else max(16, int(round(s.full_resolution * s.moving_scale)))
        self.aim(client, side)
        if recorder is not None and recorder.size is not None:
            v.session.orbit.width, v.session.orbit.height = recorder.size
        frame = v.session.render()
        image = frame.image_uint8()
        client.scene.set_background_image(image, format="jpeg", jpeg_quality=s.jpeg_quality)
        if recorder is not None:
            recorder.write(image)
        view.shown_full, view.frames = full, view.frames + 1
        self.last_frame, self.last_image = frame, image
        self.frames_delivered += 1
        self._delivered.append(time.perf_counter())
        return True

    @property
    def fps(self) -> float:
        """Frames delivered per second over the last ``fps_window_s``."""
        d = self._delivered
        if len(d) < 2:
            return 0.0
        return (len(d) - 1) / max(d[-1] - d[0], 1e-9)
