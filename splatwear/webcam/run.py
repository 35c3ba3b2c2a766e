"""The ``splatwear webcam`` loop: source → tracking thread → try-on → outputs, with statistics."""

from __future__ import annotations

import os
import statistics
import tempfile
import time
from pathlib import Path

from splatwear.errors import SplatwearError
from splatwear.outputs import publish
from splatwear.webcam.live import LIVE_STAGES

__all__ = ["run_webcam", "AtomicVideo"]


class AtomicVideo:
    """An MP4 written to a private temporary file beside ``path`` and renamed onto it when closed
    without error (no frames, or a failed run: removed, ``path`` untouched)."""

    def __init__(self, path, fps: float):
        from splatwear.tryon import VideoWriter

        self.path = Path(path)
        handle, name = tempfile.mkstemp(prefix=f".{self.path.stem}.", suffix=".mp4", dir=self.path.parent)
        os.close(handle)
        self._tmp = Path(name)
        self._writer = VideoWriter(self._tmp, max(1, round(fps)))

    def write(self, frame) -> None:
        self._writer.write(frame)

    def close(self, keep: bool = True) -> None:
        self._writer.close()
        if keep and self._writer.frames:
            publish(self._tmp, self.path)
        else:
            self._tmp.unlink(missing_ok=True)


def _median(values) -> float:
    return round(float(statistics.median(values)), 2) if values else 0.0


def run_webcam(tryon, source, config, out=None, debug_out=None, viewer=None, progress_bar: bool | None = None) -> dict:
    """Run until the source ends (or Ctrl-C on a webcam); returns the statistics: frame counts,
    fps (composites per second from the first composite to the last), median latency and stage
    ms (wall), median CPU ms of the caller's and the tracking thread per frame, and the whole
    process's CPU ms per composited frame (all threads, dropped frames' work included).

    ``source``: a started-or-not :class:`~splatwear.webcam.capture.FrameSource` (or
    ``ArraySource``); ``out``/``debug_out``: MP4 paths (composite; side-by-side debug view);
    ``viewer``: an object with ``show(image)`` (e.g. the viser stream), or None.
    """
    from splatwear.progress import progress
    from splatwear.webcam.live import TrackingThread

    offline = not source.realtime
    fps_in = source.fps or float(config.webcam.video_fps)
    timeline = (lambda frame: frame.index / fps_in) if offline else None
    # The tracker hands on through a one-slot queue that blocks: it tracks the newest captured frame while the
    # caller renders the previous one, and never tracks frames the caller would drop (CPU the renderer needs).
    tracker = TrackingThread(source.output, config, keep_latest=False, timeline=timeline, fitter=tryon.fitter)
    videos = []
    try:
        video = AtomicVideo(out, fps_in if offline else config.webcam.video_fps) if out else None
        debug = AtomicVideo(debug_out, fps_in if offline else config.webcam.video_fps) if debug_out else None
        videos = [v for v in (video, debug) if v is not None]
        stats = {k: [] for k in LIVE_STAGES} | {"latency": [], "sim_steps": [], "cpu_main": [], "cpu_tracking": [], "wait": [], "tracked": 0, "frames": 0}
        cpu_start = time.process_time()
        tracker.start()
        source.start()
        start = None
        first_done = None
        bar = progress(iter(int, 1), desc="webcam", enabled=progress_bar)  # counts frames; ends with the source
        ok = False
        try:
            for _ in bar:
                item = tracker.output.get()
                if item is None:
                    break
                if start is None:
                    start = item.frame.time
                for result in tryon.push(item, frame_time=timeline(item.frame) if timeline else None):
                    first_done = _deliver(result, stats, first_done, video, debug, viewer, tryon)
            for result in tryon.flush():
                first_done = _deliver(result, stats, first_done, video, debug, viewer, tryon)
            ok = True
        except KeyboardInterrupt:
            ok = source.live  # stopping a webcam with Ctrl-C is the normal way out
            if not ok:
                raise
        finally:
            end = time.perf_counter()
            cpu_total = time.process_time() - cpu_start
            bar.close()
            tracker.stop()
            source.stop()
            for v in videos:
                v.close(keep=ok and stats["tracked"] > 0)  # no person: nothing was tried on, nothing is kept
        if tracker.error is not None:
            raise tracker.error
    except BaseException:
        tracker.stop()
        raise
    if stats["frames"] == 0:
        raise SplatwearError("no frames were read from the input")
    if stats["tracked"] == 0:
        raise SplatwearError(f"no person was found in any of the {stats['frames']} frames, so nothing was tried on or written: "
                             "film the whole body (head to knees at least), facing the camera, in even light")  # fmt: skip
    return _summary(stats, source, tracker, videos, start, first_done, end, cpu_total)


def _deliver(result, stats: dict, first_done, video, debug, viewer, tryon):
    """Count one composited frame in ``stats`` and send it to the outputs; returns the time of
    the first composite (``first_done``, or now for the first)."""
    from splatwear.webcam.views import debug_view

    stats["frames"] += 1
    if result.fitted is not None:
        stats["tracked"] += 1
        for key in LIVE_STAGES:
            stats[key].append(result.timings[key])
        stats["latency"].append(result.latency_ms)
        stats["sim_steps"].append(result.sim_steps)
        stats["cpu_main"].append(result.cpu_ms)
        stats["cpu_tracking"].append(result.tracked.cpu_ms)
        stats["wait"].append(result.wait_ms)
    if first_done is None:
        first_done = time.perf_counter()
    if video is not None:
        video.write(result.image)
    if debug is not None:
        debug.write(debug_view(result, tryon))
    if viewer is not None:
        viewer.show(result.image)
    return first_done


def _summary(stats: dict, source, tracker, videos, start, first_done, end: float, cpu_total: float) -> dict:
    """:func:`run_webcam`'s result from the collected ``stats`` and the run's clock readings."""
    # Throughput over the steady part: from the first composite to the last (the first frame pays warm-up).
    span = end - first_done if first_done is not None else 0.0
    fps = (stats["frames"] - 1) / span if stats["frames"] > 1 and span > 0 else 0.0
    return {
        "frames_read": source.frames_read,
        "frames_composited": stats["frames"],
        "frames_tracked": stats["tracked"],
        "frames_dropped_capture": source.output.dropped,
        "frames_dropped_tracking": tracker.output.dropped,
        "fps": round(fps, 2),
        "latency_ms": _median(stats["latency"]),
        "ms": {k: _median(stats[k]) for k in LIVE_STAGES},
        "sim_steps_per_frame": _median(stats["sim_steps"]),
        "wait_ms": _median(stats["wait"]),  # pipelined: the caller's wait for the sim thread
        "cpu_ms_main_thread": _median(stats["cpu_main"]),
        "cpu_ms_tracking_thread": _median(stats["cpu_tracking"]),
        "cpu_ms_per_composite": round(1e3 * cpu_total / stats["frames"], 1),
        # Everything but the caller's thread (capture decoding, BlazePose and its worker threads, the fit), per tracked frame.
        "cpu_ms_other_per_tracked": round((1e3 * cpu_total - sum(stats["cpu_main"])) / max(1, tracker.frames), 1),
        "wall_seconds": round(end - (start or end), 2),
        "outputs": [str(v.path) for v in videos],
    }
