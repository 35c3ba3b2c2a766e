"""Cache locations. Everything splatwear writes at run time lives under ``$SPLATWEAR_CACHE``
(default ``~/.cache/splatwear``), never in the source tree:

- ``warp/``   Warp's compiled-kernel cache (``WARP_CACHE_PATH``)
- ``anny/``   anny's model build (``ANNY_CACHE_DIR``, ~0.8 GB, built once per machine)
- ``assets/`` built assets such as the sample wardrobe
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["cache_dir", "assets_dir", "configure_dependency_caches"]


def cache_dir() -> Path:
    """Root of splatwear's caches (created on demand)."""
    root = os.environ.get("SPLATWEAR_CACHE") or os.path.join(os.path.expanduser("~"), ".cache", "splatwear")
    path = Path(root)
    path.mkdir(parents=True, exist_ok=True)
    return path


def assets_dir() -> Path:
    """Directory for built assets (sample wardrobe, body Gaussians)."""
    path = cache_dir() / "assets"
    path.mkdir(parents=True, exist_ok=True)
    return path


def configure_dependency_caches() -> None:
    """Point Warp's kernel cache and anny's model cache into :func:`cache_dir`.

    Must run before ``warp`` or ``anny`` is imported; values the user already set win.
    """
    root = cache_dir()
    os.environ.setdefault("WARP_CACHE_PATH", str(root / "warp"))
    os.environ.setdefault("ANNY_CACHE_DIR", str(root / "anny"))
