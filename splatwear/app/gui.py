"""The viewer's panels (viser GUI handles) and their callbacks into :class:`~splatwear.app.Viewer`.

Panels, top to bottom: an error box (hidden unless a frame or an action failed), Wardrobe
(the layer order as simulated, **inner → outer, the first line next to the skin**; select a
worn garment to move it inward/outward or remove it; add any other wardrobe garment on top),
Motion (clip, play/pause, frame slider, speed), Layers (method, SH, history length, virtual
view layout), Output (snapshot PNG, record MP4), Body (tape measurements), Fit map (colour the
garments by their stretch on the body) and Stats.

Every callback goes through one Viewer method (which takes the session lock), so setting a
handle's ``value`` from Python drives the app exactly as a click in the page does (at once, in
the writing thread). The panels are shared by every connected browser (``server.gui``). A
browser's event is read as it arrives (the value it sent, the garment selected when it clicked)
and queued; one worker thread runs the queue, so the actions of all browsers take effect in the
order the server received them. Until its action starts, a queued value is not written over by
:meth:`ViewerGui.refresh`, which writes the app's state back (frame slider, option lists) and
whose writes fire no action.
"""

from __future__ import annotations

import collections
import logging
import threading
from concurrent.futures import ThreadPoolExecutor

__all__ = ["ViewerGui", "NONE"]

NONE = "—"  # dropdown entry when a list is empty

log = logging.getLogger(__name__)


class ViewerGui:
    """Builds the panels on ``viewer.server`` and keeps them in step with ``viewer``."""

    def __init__(self, viewer) -> None:
        from splatwear.layers import METHODS, LAYOUTS

        self.viewer = viewer
        self._refreshing = threading.local()  # .active: this thread is inside refresh()
        self.events = ThreadPoolExecutor(max_workers=1, thread_name_prefix="splatwear-view-gui")  # browsers' actions, in arrival order
        self._queued = collections.Counter()  # id(handle) → browser events queued and not started
        self._queued_lock = threading.Lock()
        gui = viewer.server.gui
        session = viewer.session
        self.error = gui.add_markdown("", visible=False)
        with gui.add_folder("Wardrobe"):
            self.layers = gui.add_markdown(self._layer_text())
            self.worn = gui.add_dropdown("Worn", self._worn_options())
            self.inward = gui.add_button("Move inward")
            self.outward = gui.add_button("Move outward")
            self.remove = gui.add_button("Remove")
            self.available = gui.add_dropdown("Wardrobe", self._available_options())
            self.add = gui.add_button("Add on top")
        with gui.add_folder("Motion"):
            self.clip = gui.add_dropdown("Clip", viewer.clips, initial_value=viewer.motion)
            self.play = gui.add_button(self._play_label())
            self.frame = gui.add_slider("Frame", min=0, max=max(1, session.clip.num_frames - 1), step=1, initial_value=0)
            self.speed = gui.add_slider("Speed", min=0.25, max=viewer.settings.max_speed, step=0.25, initial_value=viewer.speed,
                                        hint="simulation steps (1/40 s) per delivered frame")  # fmt: skip
        with gui.add_folder("Layers"):
            self.method = gui.add_dropdown("Method", list(METHODS), initial_value=session.method)
            self.sh = gui.add_checkbox("SH (view-dependent colour)", initial_value=session.sh)
            self.history = gui.add_number("History (frames)", initial_value=session.config.layers.history, min=1, max=30, step=1)
            views = str(session.config.layers.views_ours)
            self.views = gui.add_dropdown("Virtual views", list(dict.fromkeys([views, *LAYOUTS])), initial_value=views)
        with gui.add_folder("Output"):
            self.snapshot = gui.add_button("Snapshot (PNG)")
            self.record = gui.add_checkbox("Record (MP4)", initial_value=False)
            self.output = gui.add_markdown(f"Output folder: `{viewer.out_dir}`")
        with gui.add_folder("Body"):
            self.body = gui.add_markdown(_body_text(session.body))
        with gui.add_folder("Fit map"):
            self.fit_map = gui.add_checkbox("Colour by stretch", initial_value=viewer.fit_map_on,
                                            hint="the garments coloured by their fit map's stretch on this body")  # fmt: skip
            self.fit_text = gui.add_markdown(viewer.fit_text())
        with gui.add_folder("Stats"):
            self.stats = gui.add_markdown("waiting for a browser…")
        self._wire()

    # ------------------------------------------------------------------ callbacks
    def _wire(self) -> None:
        v = self.viewer

        def on(handle, fn, click=False, read=None):
            """``fn(read())`` for each event of ``handle`` (``read`` defaults to its value)."""
            read = read or (lambda: handle.value)
            key = id(handle)

            async def from_browser(event):  # on viser's event loop, right after it stored the event
                if event.client is not None:
                    with self._queued_lock:
                        self._queued[key] += 1
                    self.events.submit(self._run_queued, key, fn, read()).add_done_callback(_log_failure)

            def from_python(event):  # a write from Python, in the writing thread (for a browser's event viser calls it too: skipped)
                if event.client is None and not getattr(self._refreshing, "active", False):
                    fn(read())

            register = handle.on_click if click else handle.on_update
            register(from_browser)
            register(from_python)

        def picked(handle):
            """A reader of the name selected in ``handle`` (None for the empty entry)."""
            return lambda: None if handle.value == NONE else handle.value

        on(self.add, lambda name: name and v.add_garment(name), click=True, read=picked(self.available))
        on(self.remove, lambda name: name and v.remove_garment(name), click=True, read=picked(self.worn))
        on(self.inward, lambda name: name and v.move_garment(name, outward=False), click=True, read=picked(self.worn))
        on(self.outward, lambda name: name and v.move_garment(name, outward=True), click=True, read=picked(self.worn))
        on(self.clip, v.set_clip)
        on(self.play, lambda _: v.set_playing(not v.playing), click=True)
        on(self.frame, lambda value: int(value) != v.clip_frame and v.seek(int(value)))
        on(self.speed, v.set_speed)
        on(self.method, v.set_method)
        on(self.sh, v.set_sh)
        on(self.history, lambda value: int(value) != v.session.config.layers.history and v.set_history(int(value)))
        on(self.views, lambda value: value != str(v.session.config.layers.views_ours) and v.set_views(value))
        on(self.snapshot, lambda _: v.snapshot(), click=True)
        on(self.record, v.set_recording)
        on(self.fit_map, v.set_fit_map)

    def _run_queued(self, key: int, fn, value) -> None:
        """Run a browser's queued action; from its start, refresh() may write its handle again."""
        with self.viewer.lock:
            with self._queued_lock:
                self._queued[key] -= 1
            fn(value)

    # ------------------------------------------------------------------ readout
    def _layer_text(self) -> str:
        from splatwear.garment.layering import waist_notes

        outfit = self.viewer.outfit
        worn = self.viewer.session.garments
        notes = waist_notes(worn) if len(worn) == len(outfit) else [""] * len(outfit)  # bottoms: which top is tucked in
        lines = ["**Layer order, as simulated: inner (next to the skin) → outer**", "", "0. body"]
        for i, (name, note) in enumerate(zip(outfit, notes), start=1):
            where = " (innermost)" if i == 1 and len(outfit) > 1 else " (outermost)" if i == len(outfit) and len(outfit) > 1 else ""
            lines.append(f"{i}. {name}{where}" + (f" — {note}" if note else ""))
        if not outfit:
            lines.append("*(no garments: the bare avatar)*")
        return "\n".join(lines)

    def _worn_options(self) -> list[str]:
        return list(self.viewer.outfit) or [NONE]

    def _available_options(self) -> list[str]:
        return [n for n in self.viewer.wardrobe if n not in self.viewer.outfit] or [NONE]

    def _play_label(self) -> str:
        return "Pause" if self.viewer.playing else "Play"

    def show_error(self, text: str | None) -> None:
        """Show ``text`` in the error box (None hides it)."""
        if text is None:
            self.error.visible = False
        else:
            self.error.content = f"**Error:** {text}"
            self.error.visible = True

    def stats_text(self) -> str:
        st = self.viewer.stats()
        ms = st["ms"]
        stage = " · ".join(f"{k} {ms.get(k, 0.0):.1f}" for k in ("sim", "layers", "skin", "splat"))
        res = "" if st["resolution"] is None else f" · {st['resolution'][0]}×{st['resolution'][1]} px"
        state = "playing" if self.viewer.playing else "paused"
        return "\n\n".join([
            f"**frame {st['frame']} / {st['frames']}** · step {st['step']} · {state}",
            f"fps {st['fps']:.1f} delivered{res} · {st['delivered']} frames sent",
            f"ms: {stage}",
            f"Gaussians drawn {st['drawn']:,} / {st['total']:,} ({st['method']})",
            f"particles {st['particles']:,} · triangles culled {st['culled']:,} / {st['triangles']:,}",
        ])  # fmt: skip

    def refresh(self) -> None:
        """Write the app's state into the panels (callbacks ignore these writes), except the
        value of a handle whose browser event is still queued."""
        v = self.viewer
        self._refreshing.active = True
        try:
            worn = self._worn_options()
            keep = self.worn.value if self.worn.value in worn else worn[-1]
            for handle, attr, value in (
                (self.layers, "content", self._layer_text()),
                (self.worn, "options", tuple(worn)),
                (self.worn, "value", keep),
                (self.available, "options", tuple(self._available_options())),
                (self.play, "label", self._play_label()),
                (self.frame, "max", max(1, v.session.clip.num_frames - 1)),
                (self.frame, "value", v.clip_frame),
                (self.method, "value", v.session.method),
                (self.sh, "value", v.session.sh),
                (self.history, "value", v.session.config.layers.history),
                (self.views, "value", str(v.session.config.layers.views_ours)),
                (self.clip, "value", v.motion),
                (self.record, "value", v.recorder is not None),
                (self.fit_map, "value", v.fit_map_on),
                (self.fit_text, "content", v.fit_text()),
                (self.output, "content", f"Output folder: `{v.out_dir}`" + (f" · last written: `{v.last_output.name}`" if v.last_output else "")),
                (self.stats, "content", self.stats_text()),
            ):
                if attr == "value" and self._queued[id(handle)]:
                    continue
                current = getattr(handle, attr)
                if (tuple(current) if attr == "options" else current) != value:
                    setattr(handle, attr, value)
        finally:
            self._refreshing.active = False

    def close(self) -> None:
        """Drop the browsers' queued actions; wait for the one running."""
        self.events.shutdown(wait=True, cancel_futures=True)


def _body_text(body) -> str:
    """The avatar's tape measurements (:func:`splatwear.body.measure_body`) as a markdown table."""
    from splatwear.body import measure_body

    rows = [f"| {name.rsplit('_', 1)[0]} | {value:.1f} {name.rsplit('_', 1)[1]} |" for name, value in measure_body(body).items()]
    return "\n".join(["Tape measurements; `--body FILE.toml` fits the avatar to a person's (docs/body.md)", "",
                      "| | |", "|---|---:|", *rows])  # fmt: skip


def _log_failure(future) -> None:
    """Log an exception that escaped a queued action (the actions report their own errors)."""
    if not future.cancelled() and future.exception() is not None:
        exc = future.exception()
        log.error("splatwear view: a GUI event failed: %s", exc, exc_info=exc)
