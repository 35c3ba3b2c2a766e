"""Devices and Warp interop for every stage: device selection, Warp initialisation, device
names, torch ↔ Warp views and the one stream policy.

Device selection: ``"cpu"`` or ``"cuda"`` (default: cuda when available), :func:`resolve_device`.

Stream policy. Stages hand each other torch tensors, so a stage's Warp launches run on the
Warp stream of **torch's current CUDA stream** (:func:`torch_stream`, or the
:func:`on_torch_stream` scope): ordered with the torch ops before and after them, no host
synchronisation (skin, splat). The cloth solver replays a captured graph on its own Warp
stream and orders it against torch's stream with stream waits on both sides (no host sync).
Host synchronisation (:func:`synchronize`) is for timings and for reading results on the host
only. The layer stage's public methods launch the same way (:func:`launches_on_torch_stream`).
On the CPU all of this is a no-op: launches run in order on the calling thread.
"""

from __future__ import annotations

import contextlib
import functools
import logging
import os
import sys
import tempfile

import torch

from splatwear.errors import SplatwearError

__all__ = ["resolve_device", "cuda_available", "warp_device", "synchronize", "init_warp", "torch_stream", "on_torch_stream", "launches_on_torch_stream", "warp_view", "torch_threads"]

log = logging.getLogger(__name__)
_warp_ready = False


def cuda_available() -> bool:
    return torch.cuda.is_available()


def resolve_device(device: str | None = None) -> str:
    """Return ``"cpu"`` or ``"cuda"``; ``None``/``"auto"`` picks cuda when available."""
    if device in (None, "auto"):
        return "cuda" if cuda_available() else "cpu"
    name = str(device)
    if name.startswith("cuda"):
        if not cuda_available():
            raise SplatwearError(f"device {name!r} requested but CUDA is not available (use --device cpu)")
        return name
    if name != "cpu":
        raise SplatwearError(f"unknown device {name!r}: expected 'cpu' or 'cuda'")
    return name


def warp_device(device) -> str:
    """Warp's name for a torch device or device string (``"cuda"`` → ``"cuda:0"``)."""
    if not isinstance(device, str):  # a torch.device
        return "cpu" if device.type == "cpu" else f"cuda:{device.index or 0}"
    return "cuda:0" if device == "cuda" else device


def torch_stream(device):
    """The Warp stream of torch's current CUDA stream on ``device`` (torch device or string), or
    None on the CPU: pass it as ``wp.launch(..., stream=...)`` (see the stream policy above)."""
    device = torch.device(device)
    if device.type != "cuda":
        return None
    import warp as wp

    return wp.stream_from_torch(torch.cuda.current_stream(device))


@contextlib.contextmanager
def on_torch_stream(device):
    """Scope in which Warp launches without ``stream=`` run on torch's current CUDA stream of
    ``device`` (no-op on the CPU)."""
    stream = torch_stream(device)
    if stream is None:
        yield
        return
    import warp as wp

    with wp.ScopedStream(stream):
        yield


def launches_on_torch_stream(method):
    """Decorator for a method of an object with a ``device``: the Warp launches inside it run on
    torch's current CUDA stream of that device (:func:`on_torch_stream`; no-op on the CPU)."""

    @functools.wraps(method)
    def wrapper(self, *args, **kwargs):
        with on_torch_stream(self.device):
            return method(self, *args, **kwargs)

    return wrapper


def warp_view(tensor, dtype=None):
    """A zero-copy Warp array over a torch tensor (``dtype`` e.g. ``wp.vec3`` for (N, 3) float32);
    the tensor must stay alive while the view is used."""
    wp = init_warp()
    return wp.from_torch(tensor, dtype=dtype) if dtype is not None else wp.from_torch(tensor)


def synchronize(device: str) -> None:
    """Wait for queued work on ``device`` (torch and Warp), so timings are true."""
    if str(device).startswith("cuda"):
        import warp as wp

        wp.synchronize_device(warp_device(device))
        torch.cuda.synchronize()


@contextlib.contextmanager
def _native_output_to_log():
    """Send what native code writes to stdout/stderr (file descriptors 1 and 2) to the debug log."""
    sys.stdout.flush()
    sys.stderr.flush()
    with tempfile.TemporaryFile(mode="w+b") as sink:
        saved = os.dup(1), os.dup(2)
        try:
            os.dup2(sink.fileno(), 1)
            os.dup2(sink.fileno(), 2)
            yield
        finally:
            sys.stdout.flush()
            sys.stderr.flush()
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            os.close(saved[0])
            os.close(saved[1])
            sink.seek(0)
            for line in sink.read().decode(errors="replace").splitlines():
                log.debug("warp: %s", line)


def init_warp():
    """Initialise Warp once and return the module. Quiet unless splatwear's logger is at DEBUG
    (``--verbose``): no init banner, no per-module load lines, and the native "could not find
    the CUDA driver" note of CPU-only machines goes to the debug log."""
    global _warp_ready
    import warp as wp

    verbose = log.isEnabledFor(logging.DEBUG)
    if hasattr(wp, "LOG_WARNING"):  # Warp ≥ 1.19 routes banner and load lines through its logger
        wp.config.log_level = wp.LOG_DEBUG if verbose and hasattr(wp, "LOG_DEBUG") else (wp.LOG_INFO if verbose else wp.LOG_WARNING)
    wp.config.quiet = not verbose
    if not _warp_ready:
        if verbose:
            wp.init()
        else:
            with _native_output_to_log():
                wp.init()
        _warp_ready = True
    return wp


@contextlib.contextmanager
def torch_threads(count: int):
    """Run the block with ``count`` torch intra-op threads (0: unchanged)."""
    before = torch.get_num_threads()
    if count > 0:
        torch.set_num_threads(count)
    try:
        yield
    finally:
        torch.set_num_threads(before)
