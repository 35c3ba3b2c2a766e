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
that client's camera. A :class:`threading.RLock` guards the session: the GUI actions (the
browsers' events on one worker thread, in arrival order; see :mod:`splatwear.app.gui`) and the
render thread take it around every use. The panels are shared by all browsers; the camera and
the picture are each browser's own.

The code is in four parts: this :class:`Viewer` (the server, its panels and the lifecycle), the
:class:`~splatwear.app.controller.ViewerController` it extends (the actions on the session),
the :class:`~splatwear.app.render_loop.RenderLoop` (the thread that renders and sends the
frames; the browser → session camera mapping) and :mod:`splatwear.app.recorder` (snapshots and
recordings).

A failure inside a frame (or a GUI action) is logged, shown in the page (an error box at the
top of the panel) and pauses playback; the server keeps serving.
"""

from __future__ import annotations

import math
import warnings

from splatwear.app.controller import ViewerController
from splatwear.app.render_loop import RenderLoop, camera_from_viser
from splatwear.app.settings import ViewerSettings

__all__ = ["Viewer", "camera_from_viser"]


class Viewer(ViewerController):
    """The viewer app: a viser server on ``host``:``port``, the GUI panels
    (:class:`splatwear.app.gui.ViewerGui`, as :attr:`gui`) and a render thread (:attr:`loop`).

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

        super().__init__(session, wardrobe, motion, out_dir, clips, outfit, settings, playing)
        self.host, self.port = host, int(port)
        self.loop = RenderLoop(self)
        # A browser that leaves while its frame is being rendered just misses that frame.
        warnings.filterwarnings("ignore", message="Queued a .* on a closed connection", category=UserWarning)
        self.server = viser.ViserServer(host=host, port=self.port, verbose=False)
        self.port = self.server.get_port()
        self.server.gui.configure_theme(show_share_button=False, control_width="medium", dark_mode=False)
        self.server.scene.set_up_direction("+y")
        self.server.on_client_connect(self._on_connect)
        self.server.on_client_disconnect(self.loop.forget)
        self.gui = ViewerGui(self)

    # ------------------------------------------------------------------ lifecycle
    @property
    def url(self) -> str:
        return f"http://{self.host}:{self.port}"

    def start(self) -> "Viewer":
        """Start the render thread (the server already listens)."""
        self.loop.start()
        return self

    def stop(self) -> None:
        """Stop the render thread and the server, drop the browsers' queued actions, close a
        recording."""
        self.loop.stop()
        self.server.stop()
        self.gui.close()
        with self.lock:
            self._close_recorder()

    def __enter__(self) -> "Viewer":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    def _on_connect(self, client) -> None:
        orbit = self.session.orbit
        with client.atomic():
            client.camera.up_direction = (0.0, 1.0, 0.0)
            client.camera.position = tuple(float(x) for x in orbit.eye())
            client.camera.look_at = tuple(float(x) for x in orbit.target)
            client.camera.fov = math.radians(orbit.fov_y_deg)
        self.loop.dirty = True

    # ------------------------------------------------------------------ the loop and its readout
    def iterate(self) -> bool:
        """One render-loop iteration (the render thread calls it; tests may too): see
        :meth:`RenderLoop.iterate`."""
        return self.loop.iterate()

    @property
    def fps(self) -> float:
        """Frames delivered per second over the last ``fps_window_s``."""
        return self.loop.fps

    @property
    def frames_delivered(self) -> int:
        return self.loop.frames_delivered

    def stats(self) -> dict:
        """The readout's numbers: fps, stage ms of the last frame, Gaussians drawn/total,
        particles, triangles culled, frame counter."""
        session, frame, image = self.session, self.loop.last_frame, self.loop.last_image
        timings = dict(frame.timings) if frame is not None else {}
        timings["sim"] = self.last_sim_ms
        return {
            "fps": self.fps,
            "ms": timings,
            "drawn": frame.drawn if frame is not None else 0,
            "total": session.num_gaussians,
            "particles": session.solver.num_particles if session.solver is not None else 0,
            "triangles": session.num_triangles,
            "culled": session.triangles_culled(),
            "frame": self.clip_frame,
            "frames": session.clip.num_frames,
            "step": self.sim_step,
            "method": session.method,
            "delivered": self.frames_delivered,
            "resolution": None if image is None else (image.shape[1], image.shape[0]),
        }
