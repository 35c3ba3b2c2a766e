"""What reaches the terminal: splatwear's own lines only, unless ``--verbose``.

- :func:`quiet_native_output`: native libraries (COLMAP's glog, OpenCV, FFmpeg, TF Lite) write
  to file descriptor 2 directly; inside this block that descriptor goes to ``/dev/null``, while
  Python's ``sys.stderr`` — splatwear's progress lines and errors — still reaches the
  terminal. With ``--verbose`` nothing is redirected: every native line shows.
- :func:`show_warnings_as_notes`: splatwear's own warnings print as one line
  (``splatwear: note: …``) without a source line; other packages' warnings only with ``--verbose``.
"""

from __future__ import annotations

import logging
import os
import sys
import threading
import warnings
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

__all__ = ["quiet_native_output", "show_warnings_as_notes", "verbose"]

_PACKAGE = str(Path(__file__).resolve().parent)
_python_showwarning = warnings.showwarning  # before show_warnings_as_notes replaces it
_lock = threading.Lock()
_state = {"depth": 0, "saved_fd": None, "stderr": None}


def verbose() -> bool:
    """Whether ``--verbose`` asked for details (splatwear's logger at DEBUG)."""
    return logging.getLogger("splatwear").isEnabledFor(logging.DEBUG)


def _start() -> None:
    sys.stderr.flush()
    saved = os.dup(2)
    null = os.open(os.devnull, os.O_WRONLY)
    os.dup2(null, 2)
    os.close(null)
    encoding = getattr(sys.stderr, "encoding", None) or "utf-8"
    _state.update(saved_fd=saved, stderr=sys.stderr)
    sys.stderr = os.fdopen(os.dup(saved), "w", buffering=1, encoding=encoding, errors="backslashreplace")


def _stop() -> None:
    replacement, saved = sys.stderr, _state["saved_fd"]
    sys.stderr = _state["stderr"]
    replacement.flush()  # not closed: a progress bar made inside the block may still write to it (it closes when unused)
    os.dup2(saved, 2)
    os.close(saved)
    _state.update(saved_fd=None, stderr=None)


@contextmanager
def quiet_native_output() -> Iterator[None]:
    """Silence what native code writes to stderr inside the block (see the module docstring);
    nests, and may be entered from several threads at once (fd 2 is restored when the last
    one leaves)."""
    if verbose() or not hasattr(os, "dup2"):
        yield
        return
    with _lock:
        if _state["depth"] == 0:
            _start()
        _state["depth"] += 1
    try:
        yield
    finally:
        with _lock:
            _state["depth"] -= 1
            if _state["depth"] == 0:
                _stop()


def show_warnings_as_notes(show_others: bool) -> None:
    """Print warnings raised from splatwear's code as ``splatwear: note: <message>`` (one line);
    other packages' warnings in their usual form when ``show_others``, else not at all."""
    default = _python_showwarning

    def show(message, category, filename, lineno, file=None, line=None):
        ours = category.__module__.startswith("splatwear") or str(Path(filename).resolve()).startswith(_PACKAGE)
        if ours:
            print(f"splatwear: note: {message}", file=sys.stderr, flush=True)
        elif show_others:
            default(message, category, filename, lineno, file, line)

    warnings.showwarning = show
