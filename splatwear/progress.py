"""Progress bars for anything that takes more than a few seconds (tqdm on stderr)."""

from __future__ import annotations

import sys
from typing import Iterable, TypeVar

T = TypeVar("T")

__all__ = ["progress"]


def progress(iterable: Iterable[T], desc: str, total: int | None = None, enabled: bool | None = None) -> Iterable[T]:
    """Wrap ``iterable`` in a tqdm bar; disabled when stderr is not a terminal unless ``enabled``."""
    from tqdm.auto import tqdm

    if enabled is None:
        enabled = sys.stderr.isatty()
    return tqdm(iterable, desc=desc, total=total, disable=not enabled, leave=False, dynamic_ncols=True)
