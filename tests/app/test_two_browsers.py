"""Several clients steering one viewer at once (issue 32): the session stays consistent, every
browser shows the same panels, no action is lost or applied out of order, and the frames keep
coming.

In process: controller actions from two threads beside the render thread (as viser's callback
threads call them); a GUI write from Python while another thread refreshes the panels. In
headless Chromium: two pages on one viewer, one reordering the garments while the other changes
the clip and scrubs, then a burst of both while the session is busy.
"""

from __future__ import annotations

import logging
import threading

import pytest
from test_browser import ARGS, CHROMIUM, TIMEOUT_S, canvas_pixels, changed, settled, wait_for


class Outfit:
    """The outfit as the actions page A sends should leave it, inner → outer (a model of the
    controller's outfit actions)."""

    def __init__(self, names):
        self.names = list(names)

    def outward(self, name):
        i = self.names.index(name)
        if i + 1 < len(self.names):
            self.names[i], self.names[i + 1] = self.names[i + 1], self.names[i]

    def inward(self, name):
        i = self.names.index(name)
        if i > 0:
            self.names[i], self.names[i - 1] = self.names[i - 1], self.names[i]

    def remove(self, name):
        self.names.remove(name)

    def add(self, name):
        self.names.append(name)


@pytest.fixture
def server_errors(caplog):
    """The splatwear.app log records at ERROR (a failed action or frame logs one)."""
    caplog.set_level(logging.ERROR, logger="splatwear.app")
    return lambda: [r.getMessage() for r in caplog.records if r.name.startswith("splatwear.app") and r.levelno >= logging.ERROR]


def assert_consistent(viewer):
    """The controller, the session and the (shared) panels agree."""
    session, gui = viewer.session, viewer.gui
    assert viewer.outfit == session.garment_names
    assert viewer.motion == session.clip.name
    assert 0 <= viewer.clip_frame < session.clip.num_frames
    assert list(gui.worn.options) == (viewer.outfit or ["—"])
    assert list(gui.available.options) == ([n for n in viewer.wardrobe if n not in viewer.outfit] or ["—"])
    assert gui.clip.value == viewer.motion
    assert gui.frame.value == viewer.clip_frame and gui.frame.max == max(1, session.clip.num_frames - 1)
    for i, name in enumerate(viewer.outfit, start=1):
        assert f"{i}. {name}" in gui.layers.content


def test_actions_from_two_threads_leave_one_consistent_state(make_viewer, server_errors):
    """Thread A reorders, removes and re-adds garments while thread B switches clips, seeks and
    plays, the render thread advancing the motion beside them: no error, every action of each
    thread takes effect, and the render thread goes on."""
    viewer = make_viewer(playing=True, outfit=("singlet", "bad_books")).start()
    expected = Outfit(viewer.outfit)
    clips, targets = ["arm_raise", "walk", "arm_raise"], [7, 3, 12]
    failures = []

    def reorder():
        for _ in range(3):
            inner = expected.names[0]
            viewer.move_garment(inner, outward=True)
            expected.outward(inner)
            viewer.remove_garment(inner)
            expected.remove(inner)
            viewer.add_garment(inner)
            expected.add(inner)
            if viewer.outfit != expected.names:
                failures.append(f"outfit {viewer.outfit} after A's actions, expected {expected.names}")

    def steer_motion():
        for clip, frame in zip(clips, targets):
            viewer.set_clip(clip)
            viewer.seek(frame)
            viewer.set_playing(True)

    threads = [threading.Thread(target=reorder, name="A"), threading.Thread(target=steer_motion, name="B")]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(timeout=4 * TIMEOUT_S)
        assert not thread.is_alive(), f"thread {thread.name} still running: a deadlock?"
    viewer.set_playing(False)  # the state below holds still
    assert not failures, failures
    assert viewer.error is None and not server_errors(), server_errors()
    assert viewer.outfit == expected.names and viewer.motion == clips[-1]
    assert_consistent(viewer)
    step = viewer.sim_step
    viewer.set_playing(True)
    wait_for(lambda: viewer.sim_step > step, "the render thread to advance the motion")


class WatchedLock:
    """An RLock that records whether a thread had to wait for it."""

    def __init__(self):
        self._lock = threading.RLock()
        self.contended = threading.Event()

    def __enter__(self):
        if not self._lock.acquire(blocking=False):
            self.contended.set()
            self._lock.acquire()
        return self

    def __exit__(self, *exc):
        self._lock.release()


def test_a_python_write_during_another_threads_refresh_is_not_dropped(make_viewer):
    """Setting a handle from one thread while another thread refreshes the panels (as the
    render loop does every stats period) still runs its action: only the refreshing thread's
    own writes are ignored."""
    viewer = make_viewer()
    viewer.lock = WatchedLock()
    gui = viewer.gui
    inside, release = threading.Event(), threading.Event()
    stats_text = gui.stats_text

    def held_stats_text():  # refresh() calls it between marking itself active and writing
        inside.set()
        release.wait(TIMEOUT_S)
        return stats_text()

    gui.stats_text = held_stats_text

    def refresh():
        with viewer.lock:
            gui.refresh()

    refresher = threading.Thread(target=refresh)
    refresher.start()
    assert inside.wait(TIMEOUT_S)
    writer = threading.Thread(target=lambda: setattr(gui.speed, "value", 2.0))
    writer.start()
    wait_for(lambda: viewer.lock.contended.is_set() or not writer.is_alive(), "the write to wait for the lock or return")
    release.set()
    for thread in (refresher, writer):
        thread.join(TIMEOUT_S)
    assert viewer.speed == 2.0


def uuid(handle) -> str:
    """A viser handle's id: its element's DOM id, and the uuid of the messages about it."""
    return handle._impl.uuid


class SteeringPage:
    """One browser page on the viewer, acting through its panels. Each action waits until the page
    has sent its GUI message: viser's page sends at most one message per 50 ms and keeps only the
    latest of those waiting, so actions in quicker succession could merge into one."""

    def __init__(self, browser, viewer, errors: list):
        self.page = browser.new_context(viewport={"width": 1100, "height": 720}).new_page()
        self.page.set_default_timeout(TIMEOUT_S * 1000)
        self.page.on("pageerror", lambda exc: errors.append(str(exc)))
        with self.page.expect_websocket() as socket:
            self.page.goto(viewer.url, wait_until="load")
        self.socket = socket.value

    def sending(self, handle):
        """A context whose block must make the page send an update of ``handle``; waits for it."""
        import msgspec

        def about(payload):
            message = msgspec.msgpack.decode(payload) if isinstance(payload, bytes) else None
            return isinstance(message, dict) and message.get("type") == "GuiUpdateMessage" and message.get("uuid") == uuid(handle)

        return self.socket.expect_event("framesent", predicate=about)

    def shown(self, label: str) -> str:
        """The value the dropdown ``label`` shows."""
        return self.page.get_by_role("combobox", name=label).input_value()

    def pick(self, label: str, handle, option: str) -> None:
        """Select ``option`` in the dropdown ``label`` (``handle``), unless it shows it already."""
        if self.shown(label) != option:
            with self.sending(handle):
                self.page.get_by_role("combobox", name=label).click()
                self.page.get_by_role("option", name=option, exact=True).click()

    def click(self, handle, name: str) -> None:
        with self.sending(handle):
            self.page.get_by_role("button", name=name).click()

    def type_number(self, handle, value: int) -> None:
        """Type ``value`` into the number box beside the slider ``handle``."""
        box = self.page.locator(f"[id='{uuid(handle)}']").locator("xpath=../..").locator("input[type=text]")
        if box.input_value() != str(value):
            with self.sending(handle):
                box.fill(str(value))
                box.press("Enter")

    def slider(self, handle):
        """The thumb (role=slider) of the slider ``handle``."""
        return self.page.locator(f"[id='{uuid(handle)}'] [role=slider]")

    def scrub(self, handle, steps: int) -> None:
        """``steps`` arrow-key steps to the right on the slider ``handle``, each one sent."""
        thumb = self.slider(handle)
        thumb.focus()
        for _ in range(steps):
            with self.sending(handle):
                thumb.press("ArrowRight")

    def layer_list(self) -> list[str]:
        return self.page.locator("li.mantine-List-item").all_inner_texts()


@pytest.mark.slow
def test_two_browsers_steer_one_session(make_viewer, server_errors, capfd):
    """Page A reorders, removes and re-adds garments while page B switches the clip and scrubs
    the frame slider, two rounds back to back; then both act while the session is busy (the
    lock held, as by a long seek), and their queued actions must take effect in the order they
    arrived. Afterwards: no error on the server, the controller, the session and the panels
    agree, both pages show that state, and both still receive frames."""
    if not CHROMIUM.exists():
        pytest.skip(f"{CHROMIUM} is missing (apt-get install chromium)")
    sync_api = pytest.importorskip("playwright.sync_api", reason="the playwright package is missing (pip install playwright)")

    viewer = make_viewer(playing=False, outfit=("singlet", "bad_books")).start()
    gui = viewer.gui
    expected = Outfit(viewer.outfit)
    page_errors = []

    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=ARGS, timeout=TIMEOUT_S * 1000)
        try:
            a, b = SteeringPage(browser, viewer, page_errors), SteeringPage(browser, viewer, page_errors)  # two contexts: two clients
            wait_for(lambda: len(viewer.server.get_clients()) == 2, "both pages to connect")

            # Two rounds back to back. Neither page waits for the server, except where the next
            # step needs what the last action makes (an option to pick). B scrubs with the arrow
            # keys: a box it typed into could be overwritten meanwhile by A's restart.
            clip = viewer.motion
            for _ in range(2):
                inner = expected.names[0]
                a.pick("Worn", gui.worn, inner)
                a.click(gui.outward, "Move outward")
                expected.outward(inner)
                clip = "arm_raise" if clip == "walk" else "walk"
                b.pick("Clip", gui.clip, clip)
                a.click(gui.remove, "Remove")
                expected.remove(inner)
                b.scrub(gui.frame, 3)
                # The one garment not worn: the server selects it in Wardrobe once the removal is done.
                wait_for(lambda: a.shown("Wardrobe") == inner, f"page A to offer {inner}")
                a.click(gui.add, "Add on top")
                expected.add(inner)
                b.scrub(gui.frame, 2)
                outer = expected.names[-1]
                a.pick("Worn", gui.worn, outer)
                a.click(gui.inward, "Move inward")
                expected.inward(outer)

            # A burst while the session is busy: every event queues; A's arrive first, then B's.
            # B ends on the frame shown before the burst, which A's restarts move away from.
            wait_settled(viewer, (a, b), expected.names, clip, 0)
            target = 17
            b.type_number(gui.frame, target)
            wait_for(lambda: viewer.clip_frame == target, f"frame {target}")
            with viewer.lock:
                for _ in range(3):
                    name = expected.names[0]
                    a.pick("Worn", gui.worn, name)
                    a.click(gui.outward, "Move outward")
                    expected.outward(name)
                a.type_number(gui.speed, 2)
                wait_for(lambda: gui.speed.value == 2.0, "page A's events to reach the server")  # its last: the others came before
                clip = "arm_raise" if clip == "walk" else "walk"
                b.pick("Clip", gui.clip, clip)
                since = gui.frame.update_timestamp
                for frame in (5, 11, target):
                    b.type_number(gui.frame, frame)
                wait_for(lambda: gui.frame.value == target and gui.frame.update_timestamp > since, "page B's events to reach the server")
                gui.refresh()  # as the render loop does every stats period
                assert gui.clip.value == clip and gui.frame.value == target, "a queued choice was written over in the panels"

            wait_for(lambda: viewer.outfit == expected.names and viewer.clip_frame == target and viewer.speed == 2.0,
                     lambda: f"the outfit {expected.names}, frame {target} and speed 2 (now {viewer.outfit}, frame {viewer.clip_frame}, speed {viewer.speed})")  # fmt: skip
            assert viewer.motion == clip  # B's last clip: nobody else changed it
            with viewer.lock:
                assert_consistent(viewer)
            wait_settled(viewer, (a, b), expected.names, clip, target)

            # Both pages still receive frames: B plays, the picture changes on A and on B.
            before = [wait_for(lambda: settled(page.page), "a settled picture on each page") for page in (a, b)]
            b.click(gui.play, "Play")
            for page, picture in zip((a, b), before):
                wait_for(lambda: changed(picture, canvas_pixels(page.page)), "the picture to change on each page", timeout=3 * TIMEOUT_S)
        finally:
            browser.close()
    assert viewer.error is None and not server_errors(), server_errors()
    assert not page_errors, page_errors
    stderr = capfd.readouterr().err
    assert "Traceback" not in stderr, stderr  # viser prints a failed callback's traceback there


def wait_settled(viewer, pages, outfit: list[str], clip: str, frame: int) -> None:
    """Wait until every page shows ``outfit`` in its layer list, ``clip`` and ``frame``."""
    layers = ["body", *(_layer_label(i, n, len(outfit)) for i, n in enumerate(outfit, start=1))]
    for page in pages:
        wait_for(lambda: page.layer_list() == layers, f"the layer list {layers} on each page")
        wait_for(lambda: page.shown("Clip") == clip, f"clip {clip} on each page")
        wait_for(lambda: page.slider(viewer.gui.frame).get_attribute("aria-valuenow") == str(frame), f"frame {frame} on each page")


def _layer_label(index: int, name: str, count: int) -> str:
    """A line of the layer list as the page shows it (without its number)."""
    if count > 1 and index == 1:
        return f"{name} (innermost)"
    if count > 1 and index == count:
        return f"{name} (outermost)"
    return name
