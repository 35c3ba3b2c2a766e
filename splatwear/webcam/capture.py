"""Frame input on its own thread: a webcam or a video file, handed on through :class:`Handoff`.

``cv2.VideoCapture`` opens a camera index and a video file through the same call; a camera
that is not there is reported by ``isOpened() == False`` (no exception), which becomes a
one-line :class:`~splatwear.errors.SplatwearError` saying what to try instead.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from splatwear.console import quiet_native_output
from splatwear.errors import InputError, SplatwearError

__all__ = ["Handoff", "CapturedFrame", "FrameSource", "ArraySource"]


@dataclass
class CapturedFrame:
    """``index`` in the input, ``time`` of capture (s, ``time.perf_counter``), ``rgb`` (H,W,3) uint8."""

    index: int
    time: float
    rgb: np.ndarray


class Handoff:
    """A one-slot (``keep_latest``: a newer item replaces an unread one, counted in ``dropped``)
    or small bounded queue between two threads; :meth:`close` ends it (``get`` then returns None)."""

    def __init__(self, keep_latest: bool, capacity: int = 2):
        self.keep_latest = keep_latest
        self.capacity = 1 if keep_latest else max(1, capacity)
        self._items: list = []
        self._closed = False
        self._cond = threading.Condition()
        self.dropped = 0

    def put(self, item) -> bool:
        """Hand ``item`` on (blocks while a bounded queue is full); False once closed."""
        with self._cond:
            while not self.keep_latest and len(self._items) >= self.capacity and not self._closed:
                self._cond.wait()
            if self._closed:
                return False
            if self.keep_latest and self._items:
                self._items.clear()
                self.dropped += 1
            self._items.append(item)
            self._cond.notify_all()
            return True

    def get(self, timeout: float | None = None):
        """The next item, or None when closed and empty (or on timeout)."""
        with self._cond:
            end = None if timeout is None else time.perf_counter() + timeout
            while not self._items and not self._closed:
                left = None if end is None else end - time.perf_counter()
                if left is not None and left <= 0:
                    return None
                self._cond.wait(left)
            if not self._items:
                return None
            item = self._items.pop(0)
            self._cond.notify_all()
            return item

    def close(self) -> None:
        with self._cond:
            self._closed = True
            self._cond.notify_all()

    @property
    def closed(self) -> bool:
        return self._closed


class FrameSource:
    """Reads a webcam (``camera`` index) or a video file on a thread into ``output``.

    Webcams and ``realtime`` files keep only the newest frame (a file is paced at its own
    frame rate, frames the consumer misses are dropped, as a webcam's would be); otherwise
    (``--offline``) every frame is delivered in order, as fast as the consumer takes them.
    ``max_frames`` stops after that many frames (0: no limit).
    """

    def __init__(self, camera: int | None = None, video=None, realtime: bool = True, max_frames: int = 0):
        import cv2

        if (camera is None) == (video is None):
            raise SplatwearError("give either a camera index (--camera N) or a video file (--video FILE)")
        self.live = camera is not None
        if video is not None:
            path = Path(video)
            if not path.is_file():
                raise InputError(path, "video file does not exist")
            from splatwear.capture.frames import IMAGE_SUFFIXES

            if path.suffix.lower() in IMAGE_SUFFIXES:
                raise InputError(path, "a single picture is not a video: give a video file (MP4/MOV) or --camera N")
            with quiet_native_output():  # FFmpeg's and OpenCV's own lines
                self._cap = cv2.VideoCapture(str(path))
            if not self._cap.isOpened():
                raise InputError(path, "cannot be opened as a video (OpenCV/FFmpeg could not read it)")
        else:
            with quiet_native_output():  # OpenCV tries each backend and logs every failure
                self._cap = cv2.VideoCapture(int(camera))
            if not self._cap.isOpened():
                raise SplatwearError(
                    f"no camera at index {camera} (cv2.VideoCapture({camera}) did not open): try another --camera N, "
                    "check that the device exists (/dev/video*) and is not in use, or play a file with --video FILE"
                )
        fps = float(self._cap.get(cv2.CAP_PROP_FPS) or 0.0)
        self.fps = fps if 1.0 <= fps <= 240.0 else None
        self.width = int(self._cap.get(cv2.CAP_PROP_FRAME_WIDTH))
        self.height = int(self._cap.get(cv2.CAP_PROP_FRAME_HEIGHT))
        self.realtime = bool(realtime) or self.live
        self.max_frames = int(max_frames)
        self.output = Handoff(keep_latest=self.realtime)
        self.frames_read = 0
        self._thread = threading.Thread(target=self._run, name="splatwear-capture", daemon=True)

    def start(self) -> "FrameSource":
        self._thread.start()
        return self

    def _run(self) -> None:
        import cv2

        start = time.perf_counter()
        try:
            while not self.output.closed and (self.max_frames <= 0 or self.frames_read < self.max_frames):
                if self.realtime and not self.live and self.fps:
                    wait = start + self.frames_read / self.fps - time.perf_counter()
                    if wait > 0:
                        time.sleep(wait)
                ok, bgr = self._cap.read()
                if not ok:
                    break
                frame = CapturedFrame(self.frames_read, time.perf_counter(), cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))
                self.frames_read += 1
                if not self.output.put(frame):
                    break
        finally:
            self._cap.release()
            self.output.close()

    def stop(self) -> None:
        self.output.close()
        self._thread.join(timeout=5.0)


class ArraySource:
    """The :class:`FrameSource` interface over in-memory frames (T,H,W,3) uint8, in order, for tests."""

    def __init__(self, frames, fps: float = 30.0):
        self._frames = np.asarray(frames)
        self.fps = fps
        self.live = False
        self.realtime = False
        self.height, self.width = self._frames.shape[1:3]
        self.output = Handoff(keep_latest=False)
        self.frames_read = 0
        self._thread = threading.Thread(target=self._run, name="splatwear-frames", daemon=True)

    def start(self) -> "ArraySource":
        self._thread.start()
        return self

    def _run(self) -> None:
        for i, rgb in enumerate(self._frames):
            self.frames_read += 1
            if not self.output.put(CapturedFrame(i, time.perf_counter(), np.ascontiguousarray(rgb))):
                break
        self.output.close()

    def stop(self) -> None:
        self.output.close()
        self._thread.join(timeout=5.0)
