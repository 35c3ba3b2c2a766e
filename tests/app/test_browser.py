"""The viewer in headless Chromium (Debian ``chromium``, SwiftShader WebGL) driven by Playwright,
against a tiny viewer this test starts on a free 127.0.0.1 port and stops.

Checks: the page loads without console errors and requests nothing but 127.0.0.1; a frame
arrives; an orbit drag on the canvas changes the camera and the picture; "Add on top" changes
the layer list and the picture; "Play" advances the frame counter; "Record (MP4)" on and off
writes a video of the delivered frames. Skips (with the reason) when
/usr/bin/chromium or the playwright package is missing; CI installs both.

``SPLATWEAR_VIEWER_SCREENSHOT=path.png`` also saves a screenshot of the page at the end.
"""

from __future__ import annotations

import io
import os
import re
import time
from pathlib import Path
from urllib.parse import urlparse

import imageio.v2 as imageio
import numpy as np
import pytest

CHROMIUM = Path("/usr/bin/chromium")
ARGS = ["--headless", "--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--disable-background-networking",
        "--disable-component-update", "--disable-sync", "--no-first-run", "--disable-quic"]  # fmt: skip
TIMEOUT_S = 30.0


def wait_for(condition, what, timeout: float = TIMEOUT_S, every: float = 0.1):
    """Poll ``condition()`` until it returns a truthy value (returned) or fail after ``timeout``
    saying ``what`` (a string, or a function giving it then)."""
    deadline = time.time() + timeout
    while True:
        value = condition()
        if (value is not None) if isinstance(value, np.ndarray) else bool(value):
            return value
        if time.time() > deadline:
            pytest.fail(f"timed out after {timeout:.0f} s waiting for {what() if callable(what) else what}")
        time.sleep(every)


def canvas_pixels(page) -> np.ndarray:
    """(H,W,3) uint8 screenshot of the 3D canvas."""
    from PIL import Image

    png = page.locator("canvas").first.screenshot(timeout=TIMEOUT_S * 1000)
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))


def changed(a: np.ndarray, b: np.ndarray, fraction: float = 0.005) -> bool:
    """More than ``fraction`` of the pixels differ by > 24 grey levels."""
    return a.shape != b.shape or float((np.abs(a.astype(np.int16) - b.astype(np.int16)).max(axis=2) > 24).mean()) > fraction


def test_viewer_in_headless_chromium(make_viewer):
    if not CHROMIUM.exists():
        pytest.skip(f"{CHROMIUM} is missing (apt-get install chromium)")
    sync_api = pytest.importorskip("playwright.sync_api", reason="the playwright package is missing (pip install playwright)")

    viewer = make_viewer(playing=False).start()
    errors, outside = [], []

    def on_console(message):
        if message.type == "error":
            errors.append(message.text)

    def on_request(request):
        host = urlparse(request.url).hostname
        if request.url.startswith(("http:", "https:", "ws:", "wss:")) and host != "127.0.0.1":
            outside.append(request.url)

    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=ARGS, timeout=TIMEOUT_S * 1000)
        try:
            page = browser.new_page(viewport={"width": 1100, "height": 720})
            page.set_default_timeout(TIMEOUT_S * 1000)
            page.on("console", on_console)
            page.on("pageerror", lambda exc: errors.append(str(exc)))
            page.on("request", on_request)
            page.goto(viewer.url, wait_until="load")

            # A frame arrives: the server sent one and the canvas shows the avatar (dark pixels on white).
            wait_for(lambda: viewer.frames_delivered > 0, "the first frame to be sent")
            wait_for(lambda: (lambda im: im if float((im.min(axis=2) < 100).mean()) > 0.002 else None)(canvas_pixels(page)),
                             "the avatar to appear on the canvas")  # fmt: skip
            wait_for(lambda: viewer.stats()["resolution"] == _full(viewer), "a full-resolution frame")
            before = wait_for(lambda: settled(page), "a settled picture")

            # Orbit: drag across the canvas.
            box = page.locator("canvas").first.bounding_box()
            cx, cy = box["x"] + box["width"] * 0.5, box["y"] + box["height"] * 0.5
            key = viewer.session.orbit.azimuth_deg
            page.mouse.move(cx, cy)
            page.mouse.down()
            for i in range(1, 11):
                page.mouse.move(cx + 20 * i, cy + 2 * i)
            page.mouse.up()
            wait_for(lambda: abs(viewer.session.orbit.azimuth_deg - key) > 5.0, "the session camera to follow the drag")
            wait_for(lambda: changed(before, canvas_pixels(page)), "the picture to change after the orbit drag")

            # Add a garment: the layer list and the picture change.
            before = wait_for(lambda: settled(page), "a settled picture")
            assert "2. bad_books" not in page.content()
            page.get_by_role("button", name="Add on top").click()
            wait_for(lambda: viewer.outfit == ["singlet", "bad_books"], "the garment to be added")
            wait_for(lambda: "bad_books (outermost)" in page.locator("body").inner_text(), "the layer list to show bad_books on top")
            wait_for(lambda: changed(before, canvas_pixels(page)), "the picture to change after adding a garment")

            # Play: the frame counter in the page advances.
            start = _frame_counter(page)
            page.get_by_role("button", name="Play").click()
            # A liveness wait, not a speed check: three CPU frames of the viewer took > 30 s on a 2-core machine at load 15.
            wait_for(lambda: (_frame_counter(page) or 0) >= (start or 0) + 3, "the frame counter to advance", timeout=3 * TIMEOUT_S)

            # Record while playing: an MP4 of the delivered frames.
            page.get_by_text("Record (MP4)").click()
            wait_for(lambda: viewer.recorder is not None and viewer.recorder.frames >= 3, "three recorded frames")
            page.get_by_text("Record (MP4)").click()
            # Liveness again: stopping waits for the frame in flight, then encodes (> 30 s once with two test runs on the 2 cores).
            wait_for(lambda: viewer.recorder is None and viewer.last_output is not None, "the recording to be written", timeout=3 * TIMEOUT_S)
            if os.environ.get("SPLATWEAR_VIEWER_SCREENSHOT"):
                page.screenshot(path=os.environ["SPLATWEAR_VIEWER_SCREENSHOT"])
        finally:
            browser.close()
    assert viewer.error is None
    video = imageio.get_reader(viewer.last_output)
    assert viewer.last_output.suffix == ".mp4" and video.count_frames() >= 3
    video.close()
    assert not errors, f"console errors: {errors}"
    assert not outside, f"requests to other hosts: {outside}"


def _full(viewer):
    side = viewer.settings.full_resolution
    width, height = viewer.session.camera.width, viewer.session.camera.height
    return (width, height) if max(width, height) == side else None


def settled(page):
    """A canvas screenshot equal to the next one (no frame in flight), or None."""
    a = canvas_pixels(page)
    time.sleep(0.3)
    return a if not changed(a, canvas_pixels(page), 0.0005) else None


def _frame_counter(page) -> int | None:
    match = re.search(r"frame (\d+) / \d+", page.locator("body").inner_text())
    return int(match.group(1)) if match else None
