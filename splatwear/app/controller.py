"""The viewer's controller: what the GUI can do to the session (outfit, motion, layer settings,
playback, outputs), each action under the session lock.

Every action runs through :meth:`ViewerController._action`: a failure is logged, shown in the
page (the error box) and pauses playback, and the old state is kept; a success clears the
error, marks every client's picture out of date and refreshes the panels. The
:class:`~splatwear.app.Viewer` adds the server, the panels (``gui``) and the render loop
(``loop``) this class refers to.
"""

from __future__ import annotations

import logging
import threading
from pathlib import Path

from splatwear.app.fitmap_view import FitMapView
from splatwear.app.recorder import Recorder, write_snapshot
from splatwear.app.settings import ViewerSettings
from splatwear.errors import SplatwearError

__all__ = ["ViewerController"]

log = logging.getLogger(__name__)


class ViewerController:
    """The session behind the viewer and the actions on it (see :class:`~splatwear.app.Viewer`
    for the arguments)."""

    def __init__(self, session, wardrobe: dict, motion: str, out_dir, clips, outfit, settings: ViewerSettings | None, playing: bool):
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
        self.error: str | None = None
        self.last_sim_ms = 0.0
        self.sim_step = -1  # simulation steps since the last restart − 1 (the session's frame)
        self.recorder: Recorder | None = None  # the recording in progress
        self.last_output: Path | None = None
        self._acc = 0.0
        self.fit_view = FitMapView(session, self.wardrobe)
        self.fit_map_on = False  # the garments coloured by their fit map's stretch
        session.orbit.mode = "fixed"

    # ------------------------------------------------------------------ errors
    def _action(self, name: str, fn, *args):
        """Run one GUI action under the lock; a SplatwearError is shown, the rest logged too."""
        with self.lock:
            try:
                result = fn(*args)
            except Exception as exc:  # noqa: BLE001 - the page shows it, the server goes on
                self.report_error(f"{name}: {exc}", exc)
                return None
            self.clear_error()
            self.loop.dirty = True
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

    # ------------------------------------------------------------------ outfit
    def _dress(self, outfit: list[str]) -> None:
        worn = [self.fit_view.painted(n) if self.fit_map_on else self.wardrobe[n] for n in outfit]
        self.session.set_garments(worn)  # raises → old outfit kept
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

    def set_fit_map(self, on: bool) -> None:
        """Colour the garments by their fit map's stretch on the body (on) or by their own
        Gaussians (off); re-dresses the outfit, so the motion restarts."""

        def run():
            if bool(on) == self.fit_map_on:
                return
            self.fit_map_on = bool(on)
            try:
                self._dress(self.outfit)
            except Exception:
                self.fit_map_on = not self.fit_map_on
                raise

        self._action("fit map", run)

    def fit_text(self) -> str:
        """The fit-map panel's markdown (legend and verdicts when on)."""
        if not self.fit_map_on:
            return "Colours the garments by their stretch on this body (docs/fit.md); a garment's first map drapes it (seconds), then it is cached."
        return self.fit_view.summary(self.outfit)

    # ------------------------------------------------------------------ layers
    def set_method(self, method: str) -> None:
        self._action("method", setattr, self.session, "method", method)

    def set_sh(self, on: bool) -> None:
        self._action("SH", setattr, self.session, "sh", bool(on))

    def _rebuild_layers(self, fields: dict) -> None:
        """A new history length / view layout (``fields`` of LayerConfig): the resolvers are
        rebuilt (set_garments does), so the motion restarts."""
        layers = self.session.config.layers
        before = {field: getattr(layers, field) for field in fields}
        for field, value in fields.items():
            setattr(layers, field, value)
        try:
            self._dress(self.outfit)
        except Exception:
            for field, value in before.items():
                setattr(layers, field, value)
            raise

    def set_history(self, frames: int) -> None:
        self._action("history", self._rebuild_layers, {"history": int(frames)})

    def set_views(self, layout: str) -> None:
        self._action("virtual views", self._rebuild_layers, {"views": str(layout), "views_ours": str(layout)})  # ours' rig and ours_paper's

    # ------------------------------------------------------------------ motion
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

    def advance_playback(self) -> bool:
        """When playing, ``speed`` more simulation steps (fractions accumulate); True when the
        motion moved. The render loop calls it under the lock once per iteration."""
        advanced = False
        if self.playing:
            self._acc += self.speed
            while self._acc >= 1.0:
                self._acc -= 1.0
                self._sim_step()
                advanced = True
        return advanced

    # ------------------------------------------------------------------ outputs
    def snapshot(self) -> Path | None:
        """Render the current state at full resolution from the first browser's camera (or the
        session camera) and write ``out_dir/snapshot-NNNN.png``."""

        def run():
            client = next(iter(self.server.get_clients().values()), None)
            side = self.settings.full_resolution
            if client is not None:
                self.loop.aim(client, side)
            else:  # no browser: the session camera's view and aspect at full resolution
                orbit = self.session.orbit
                scale = side / max(orbit.width, orbit.height)
                orbit.width, orbit.height = max(16, round(orbit.width * scale)), max(16, round(orbit.height * scale))
            self.last_output = write_snapshot(self.out_dir, self.session.render().image_uint8())
            return self.last_output

        return self._action("snapshot", run)

    def set_recording(self, on: bool) -> None:
        """Start (``out_dir/record-NNNN.mp4``) or finish a recording of the delivered frames."""

        def run():
            if on and self.recorder is None:
                self.recorder = Recorder(self.out_dir, self.settings.record_fps)
            elif not on:
                self._close_recorder()

        self._action("record", run)

    def _close_recorder(self) -> None:
        if self.recorder is not None:
            recorder, self.recorder = self.recorder, None
            self.last_output = recorder.close() or self.last_output
