"""Loading anny's default body model once per process (the build is cached on disk)."""

from __future__ import annotations

import functools

__all__ = ["load_anny_model"]


@functools.lru_cache(maxsize=None)
def load_anny_model():
    """anny's default model (13,718 vertices, 104 bones), float64 (anny's default) on the CPU.

    The first call on a machine builds anny's cache under ``$ANNY_CACHE_DIR`` (~1 min, ~0.8 GB).
    """
    import splatwear  # noqa: F401 - sets ANNY_CACHE_DIR before anny is imported
    from splatwear.core import init_warp

    init_warp()  # quiet, before anny's Warp skinning module loads
    import anny

    return anny.Anny()
