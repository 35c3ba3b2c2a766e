"""The interactive viewer behind ``splatwear view``: a viser server, one render thread, one session.

    viewer = Viewer(session, wardrobe={"singlet": "singlet", ...}, motion="walk+arm_raise",
                    out_dir="splatwear-view", host="127.0.0.1", port=8080)
    viewer.start()          # render thread; the page is at viewer.url
    ...
    viewer.stop()

The session is simulated and rendered on the server; each connected browser gets JPEG frames
through ``client.scene.set_background_image``. One render thread serves all clients: per loop
iteration it advances the motion (when playing) by ``speed`` simulation steps (1/40 s each,
fractional speeds accumulate), then renders once per client whose picture is out of date, from
that client's camera. A :class:`threading.RLock` guards the session: GUI callbacks (viser's
thread pool) and the render thread take it around every use.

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

A failure inside a frame (or a GUI action) is logged, shown in the page (an error box at the
top of the panel) and pauses playback; the server keeps serving.
"""

from __future__ import annotations

import collections
import logging
import math
import threading
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from splatwear.app.settings import ViewerSettings
from splatwear.errors import SplatwearError
from splatwear.tryon.orbit import OrbitController

__all__ = ["Viewer", "camera_from_viser"]

log = logging.getLogger(__name__)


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


def _next_free(folder: Path, stem: str, suffix: str) -> Path:
    """``folder/stem-0001.suffix``, the first number not taken."""
    index = 1
    while (folder / f"{stem}-{index:04d}{suffix}").exists():
        index += 1
    return folder / f"{stem}-{index:04d}{suffix}"


class Viewer:
    """The viewer app: a viser server on ``host``:``port``, the GUI panels
    (:class:`splatwear.app.gui.ViewerGui`, as :attr:`gui`) and a render thread.

    Args:
        session: a :class:`splatwear.tryon.Session`, dressed in ``outfit``.
        wardrobe: display name → item :meth:`Session.set_garments` accepts (a sample name, a
            ``.garment`` path or a Garment object), in panel order.
        outfit: the display names of what the session wears, inner → outer (default: the
            session's garment names).
        motion: the session's current clip spec (shown selected in the clip picker).
        clips: clip specs for the picker (default: the built-in clips and ``motion``).
        out_dir: folder for snapshots (PNG) and recordings (MP4), created when first written.
        settings: :class:`ViewerSettings`.
        playing: start with the motion playing.
    """

    def __init__(self, session, wardrobe: dict, motion: str, out_dir="splatwear-view", clips=None, outfit=None,
                 settings: ViewerSettings | None = None, host: str = "127.0.0.1", port: int = 8080, playing: bool = True):  # fmt: skip
        import viser

        from splatwear.app.gui import ViewerGui

        self.session = session
        self.settings = settings or ViewerSettings()
        self.wardrobe = dict(wardrobe)
        if not self.wardrobe:
            raise SplatwearError("viewer: the wardrobe is empty")
        outfit = list(session.garment_names if outfit is None else outfit)
        unknown = [n for n in outfit if n not in self.wardrobe]
        if unknown or len(outfit) != len(session.garment_names):
            raise SplatwearError(f"viewer: the outfit {outfit} must be the session's {len(session.garment_names)} garments, named as in the wardrobe ({', '.join(self.wardrobe)})")
        self.outfit = outfit  # inner → outer, as simulated
        self.motion = str(motion)
        if clips is None:
            from splatwear.motion import builtin_clips

            clips = builtin_clips()
        self.clips = list(dict.fromkeys([self.motion, *clips]))
        self.out_dir = Path(out_dir)
        self.playing = bool(playing)
        self.speed = 1.0
        self.lock = threading.RLock()
        self.host, self.port = host, int(port)
        self.error: str | None = None
        self.frames_delivered = 0
        self.last_frame = None  # the last rendered splatwear.tryon.Frame
        self.last_image: np.ndarray | None = None  # (H,W,3) uint8 of the last delivered frame
        self.last_sim_ms = 0.0
        self.sim_step = -1  # simulation steps since the last restart − 1 (the session's frame)
        self.recorder = None
        self.record_path: Path | None = None
        self.last_output: Path | None = None
        self._record_size: tuple[int, int] | None = None
        self._acc = 0.0
        self._dirty = True
        self._views: dict[int, _ClientView] = {}
        self._delivered = collections.deque()
        self._stats_at = 0.0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        session.orbit.mode = "fixed"
        # A browser that leaves while its frame is being rendered just misses that frame.
        warnings.filterwarnings("ignore", message="Queued a .* on a closed connection", category=UserWarning)
        self.server = viser.ViserServer(host=host, port=self.port, verbose=False)
        self.port = self.server.get_port()
        self.server.gui.configure_theme(show_share_button=False, control_width="medium", dark_mode=False)
        self.server.scene.set_up_direction("+y")
        self.server.on_client_connect(self._on_connect)
        self.server.on_client_disconnect(lambda client: self._views.pop(client.client_id, None))
        self.gui = ViewerGui(self)

    # ------------------------------------------------------------------ lifecycle
    @property
    def url(self) -> str:
        return f"http://{self.host}:{self.port}"

    def start(self) -> "Viewer":
        """Start the render thread (the server already listens)."""
        if self._thread is None:
            self._thread = threading.Thread(target=self._run, name="splatwear-view-render", daemon=True)
            self._thread.start()
        return self

    def stop(self) -> None:
        """Stop the render thread, close a recording, stop the server."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=30)
            self._thread = None
        with self.lock:
            self._close_recorder()
        self.server.stop()

    def __enter__(self) -> "Viewer":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    def _on_connect(self, client) -> None:
        cam = self.session.orbit
        with client.atomic():
            client.camera.up_direction = (0.0, 1.0, 0.0)
            client.camera.position = tuple(float(x) for x in cam.eye())
            client.camera.look_at = tuple(float(x) for x in cam.target)
            client.camera.fov = math.radians(cam.fov_y_deg)
        self._dirty = True

    # ------------------------------------------------------------------ actions (GUI callbacks)
    def _action(self, name: str, fn, *args):
        """Run one GUI action under the lock; a SplatwearError is shown, the rest logged too."""
        with self.lock:
            try:
                result = fn(*args)
            except Exception as exc:  # noqa: BLE001 - the page shows it, the server goes on
                self.report_error(f"{name}: {exc}", exc)
                return None
            self.clear_error()
            self._dirty = True
            self.gui.refresh()
            return result

    def report_error(self, text: str, exc: BaseException | None = None) -> None:
        """Log ``text`` and show it in the page; pauses playback."""
        if exc is not None and not isinstance(exc, SplatwearError):
            log.error("splatwear view: %s", text, exc_info=exc)
        else:
            log.error("splatwear view: %s", text)
        self.playing = False
        self.gui.show_error(text)
        self.error = text  # last: whoever sees the error also sees the pause and the message

    def clear_error(self) -> None:
        if self.error is not None:
            self.error = None
            self.gui.show_error(None)

    def _dress(self, outfit: list[str]) -> None:
        self.session.set_garments([self.wardrobe[n] for n in outfit])  # raises → old outfit kept
        self.outfit = list(outfit)
        self._restarted()

    def _restarted(self) -> None:
        self.sim_step, self._acc = -1, 0.0

    def add_garment(self, name: str) -> None:
        """Put ``name`` on top (outermost layer)."""

        def run():
            if name not in self.wardrobe:
                raise SplatwearError(f"{name!r} is not in the wardrobe ({', '.join(self.wardrobe)})")
            if name in self.outfit:
                raise SplatwearError(f"{name!r} is already worn")
            self._dress(self.outfit + [name])

        self._action("add garment", run)

    def remove_garment(self, name: str) -> None:
        def run():
            if name not in self.outfit:
                raise SplatwearError(f"{name!r} is not worn")
            self._dress([n for n in self.outfit if n != name])

        self._action("remove garment", run)

    def move_garment(self, name: str, outward: bool) -> None:
        """Swap ``name`` with its outer (``outward``) or inner neighbour in the layer order."""

        def run():
            if name not in self.outfit:
                raise SplatwearError(f"{name!r} is not worn")
            order = list(self.outfit)
            i = order.index(name)
            j = i + 1 if outward else i - 1
            if 0 <= j < len(order):
                order[i], order[j] = order[j], order[i]
                self._dress(order)

        self._action("move garment", run)

    def set_method(self, method: str) -> None:
        self._action("method", setattr, self.session, "method", method)

    def set_sh(self, on: bool) -> None:
        self._action("SH", setattr, self.session, "sh", bool(on))

    def _rebuild_layers(self, field: str, value) -> None:
        """A new history length / view layout: the resolvers are rebuilt (set_garments does),
        so the motion restarts."""
        layers = self.session.config.layers
        before = getattr(layers, field)
        setattr(layers, field, value)
        try:
            self._dress(self.outfit)
        except Exception:
            setattr(layers, field, before)
            raise

    def set_history(self, frames: int) -> None:
        self._action("history", self._rebuild_layers, "history", int(frames))

    def set_views(self, layout: str) -> None:
        self._action("virtual views", self._rebuild_layers, "views", str(layout))

    def set_clip(self, spec: str) -> None:
        def run():
            self.session.set_clip(spec)
            self.motion = spec
            self._restarted()

        self._action("motion", run)

    def set_playing(self, playing: bool) -> None:
        def run():
            self.playing = bool(playing)

        self._action("play", run)

    def set_speed(self, speed: float) -> None:
        def run():
            if not 0.0 < float(speed) <= self.settings.max_speed:
                raise SplatwearError(f"speed must lie in (0, {self.settings.max_speed}] steps per frame, got {speed}")
            self.speed = float(speed)

        self._action("speed", run)

    @property
    def clip_frame(self) -> int:
        """The clip frame on screen (0 … clip.num_frames − 1)."""
        return self.session.clip.frame_index(max(self.sim_step, 0))

    def seek(self, frame: int) -> None:
        """Show clip frame ``frame``: simulate forward to it (from the start when it lies behind;
        the cloth needs its history)."""

        def run():
            clip = self.session.clip
            target = int(frame)
            if not 0 <= target < clip.num_frames:
                raise SplatwearError(f"frame must lie in 0…{clip.num_frames - 1}, got {frame}")
            if target == self.clip_frame and self.sim_step >= 0:
                return
            if self.sim_step < 0 or self.sim_step >= clip.num_frames or target < self.clip_frame:
                self.session.restart()
                self._restarted()
            while self.sim_step < target:
                self._sim_step()

        self._action("seek", run)

    def _sim_step(self) -> None:
        self.last_sim_ms = self.session.step(render=False).timings["sim"]
        self.sim_step += 1

    def snapshot(self) -> Path | None:
        """Render the current state at full resolution from the first browser's camera (or the
        session camera) and write ``out_dir/snapshot-NNNN.png``."""

        def run():
            import imageio.v2 as imageio

            client = next(iter(self.server.get_clients().values()), None)
            side = self.settings.full_resolution
            if client is not None:
                self._aim(client, side)
            else:  # no browser: the session camera's view and aspect at full resolution
                cam = self.session.orbit
                scale = side / max(cam.width, cam.height)
                cam.width, cam.height = max(16, round(cam.width * scale)), max(16, round(cam.height * scale))
            frame = self.session.render()
            self.out_dir.mkdir(parents=True, exist_ok=True)
            path = _next_free(self.out_dir, "snapshot", ".png")
            imageio.imwrite(path, frame.image_uint8())
            self.last_output = path
            log.info("splatwear view: wrote %s", path)
            return path

        return self._action("snapshot", run)

    def set_recording(self, on: bool) -> None:
        """Start (``out_dir/record-NNNN.mp4``) or finish a recording of the delivered frames."""

        def run():
            from splatwear.tryon.video import VideoWriter

            if on and self.recorder is None:
                self.record_path = _next_free(self.out_dir, "record", ".mp4")
                self.recorder = VideoWriter(self.record_path, self.settings.record_fps)
                self._record_size = None
            elif not on:
                self._close_recorder()

        self._action("record", run)

    def _close_recorder(self) -> None:
        if self.recorder is not None:
            recorder, self.recorder = self.recorder, None
            recorder.close()
            if recorder.frames:
                log.info("splatwear view: wrote %s (%d frames)", self.record_path, recorder.frames)
                self.last_output = self.record_path
            else:  # nothing was delivered while recording: no file
                log.info("splatwear view: recording stopped before any frame; nothing written")

    # ------------------------------------------------------------------ the loop
    def _aim(self, client, max_side: int) -> None:
        """Point the session camera along ``client``'s camera at ``max_side`` px."""
        c = client.camera
        self.session.orbit = camera_from_viser(c.position, c.look_at, c.fov, c.aspect, max_side)

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                drew = self.iterate()
            except Exception as exc:  # noqa: BLE001 - shown in the page; the server keeps serving
                with self.lock:
                    self.report_error(f"frame failed: {type(exc).__name__}: {exc}", exc)
                    self.gui.refresh()
                drew = False
            if not drew:
                self._stop.wait(self.settings.idle_sleep_s)

    def iterate(self) -> bool:
        """One loop iteration (the render thread calls it; tests may too): advance the motion
        when playing, render for every client whose picture is out of date. True when a frame
        was sent."""
        s = self.settings
        sent = False
        with self.lock:
            advanced = False
            if self.playing:
                self._acc += self.speed
                while self._acc >= 1.0:
                    self._acc -= 1.0
                    self._sim_step()
                    advanced = True
            dirty, self._dirty = self._dirty, False
            clients = list(self.server.get_clients().values())
            for index, client in enumerate(clients):
                view = self._views.setdefault(client.client_id, _ClientView())
                now = time.perf_counter()
                c = client.camera
                key = (tuple(np.round(c.position, 6)), tuple(np.round(c.look_at, 6)), round(c.fov, 6), round(c.aspect, 4))
                moved = key != view.key
                if moved:
                    view.key, view.moved_at = key, now
                recording = self.recorder is not None and index == 0
                full = recording or now - view.moved_at >= s.still_after_s
                if not (advanced or dirty or moved or (full and not view.shown_full)):
                    continue
                side = s.full_resolution if full else max(16, int(round(s.full_resolution * s.moving_scale)))
                self._aim(client, side)
                if recording and self._record_size is not None:
                    self.session.orbit.width, self.session.orbit.height = self._record_size
                frame = self.session.render()
                image = frame.image_uint8()
                client.scene.set_background_image(image, format="jpeg", jpeg_quality=s.jpeg_quality)
                if recording:
                    self._record_size = self._record_size or (image.shape[1], image.shape[0])
                    self.recorder.write(image)
                view.shown_full, view.frames = full, view.frames + 1
                self.last_frame, self.last_image = frame, image
                self.frames_delivered += 1
                self._delivered.append(time.perf_counter())
                sent = True
            now = time.perf_counter()
            while self._delivered and now - self._delivered[0] > s.fps_window_s:
                self._delivered.popleft()
            if now - self._stats_at >= s.stats_every_s:
                self._stats_at = now
                self.gui.refresh()
        return sent

    # ------------------------------------------------------------------ readout
    @property
    def fps(self) -> float:
        """Frames delivered per second over the last ``fps_window_s``."""
        d = self._delivered
        if len(d) < 2:
            return 0.0
        return (len(d) - 1) / max(d[-1] - d[0], 1e-9)

    def stats(self) -> dict:
        """The readout's numbers: fps, stage ms of the last frame, Gaussians drawn/total,
        particles, triangles culled, frame counter."""
        session, frame = self.session, self.last_frame
        timings = dict(frame.timings) if frame is not None else {}
        timings["sim"] = self.last_sim_ms
        triangles = session.num_triangles
        culled = session.triangles_culled()
        return {
            "fps": self.fps,
            "ms": timings,
            "drawn": frame.drawn if frame is not None else 0,
            "total": session.num_gaussians,
            "particles": session.solver.num_particles if session.solver is not None else 0,
            "triangles": triangles,
            "culled": culled,
            "frame": self.clip_frame,
            "frames": session.clip.num_frames,
            "step": self.sim_step,
            "method": session.method,
            "delivered": self.frames_delivered,
            "resolution": None if self.last_image is None else (self.last_image.shape[1], self.last_image.shape[0]),
        }
