"""Progress for anything that takes more than a few seconds, on stderr.

``enabled``: True draws a tqdm bar; None (the default) draws one on a terminal and, when stderr
is not a terminal (CI, a log file, a batch job), prints plain lines instead — a step that
lasts under ``QUIET_SECONDS`` prints nothing; a longer one a line once it has run that long,
one every ``LINE_SECONDS`` while it runs and one when it ends; False prints nothing.
"""

from __future__ import annotations

import sys
import time
from contextlib import contextmanager
from typing import Iterable, Iterator, TypeVar

T = TypeVar("T")

__all__ = ["progress", "progress_bar", "stage_line", "LINE_SECONDS", "QUIET_SECONDS"]

LINE_SECONDS = 30.0  # seconds between the plain progress lines of a long step
QUIET_SECONDS = 1.0  # a step shorter than this prints no plain lines


def stage_line(text: str) -> None:
    """One plain progress line on stderr (``splatwear: …``), flushed."""
    print(f"splatwear: {text}", file=sys.stderr, flush=True)


class _Lines:
    """The plain-line stand-in for a tqdm bar (``update``, ``set_postfix``, ``close``)."""

    def __init__(self, total: int | None, desc: str, initial: int = 0):
        self.total, self.desc, self.n = total, desc, initial
        self.start = time.perf_counter()
        self.last = None  # when the last line was printed (None: none yet)
        self.postfix = ""

    def update(self, n: int = 1) -> None:
        self.n += n
        now = time.perf_counter()
        due = now - self.start >= QUIET_SECONDS if self.last is None else now - self.last >= LINE_SECONDS
        if due:
            self.last = now
            of = f" of {self.total}" if self.total else ""
            stage_line(f"{self.desc}: {self.n}{of} ({now - self.start:.0f} s){self.postfix}")

    def set_postfix(self, **values) -> None:
        self.postfix = " " + " ".join(f"{k}={v}" for k, v in values.items()) if values else ""

    def set_postfix_str(self, text: str) -> None:
        self.postfix = f" {text}" if text else ""

    def close(self) -> None:
        seconds = time.perf_counter() - self.start
        if self.last is not None or seconds >= QUIET_SECONDS:
            stage_line(f"{self.desc}: done, {self.n} in {seconds:.1f} s")


def _make(total: int | None, desc: str, initial: int, enabled: bool | None, leave: bool):
    from tqdm.auto import tqdm

    if enabled is None and not sys.stderr.isatty():
        return _Lines(total, desc, initial)
    return tqdm(total=total, desc=desc, initial=initial, disable=enabled is False, leave=leave, dynamic_ncols=True)


@contextmanager
def progress_bar(total: int | None, desc: str, initial: int = 0, enabled: bool | None = None) -> Iterator:
    """A bar (or plain lines, see the module docstring) to ``update(n)`` by hand."""
    bar = _make(total, desc, initial, enabled, leave=True)
    try:
        yield bar
    finally:
        bar.close()


def progress(iterable: Iterable[T], desc: str, total: int | None = None, enabled: bool | None = None) -> Iterator[T]:
    """Iterate ``iterable`` with a bar (or plain lines, see the module docstring)."""
    if total is None and hasattr(iterable, "__len__"):
        total = len(iterable)
    bar = _make(total, desc, 0, enabled, leave=False)
    try:
        for item in iterable:
            yield item
            bar.update(1)
    finally:
        bar.close()
