"""Loading anny's default body model once per process (the build is cached on disk)."""

from __future__ import annotations

import functools

__all__ = ["load_anny_model", "LOCAL_CHANGES"]

# BodyConfig field -> anny local change (MakeHuman's "measure" targets; value in [-1, 1], 0 = none,
# +1 the "-incr" target, -1 the "-decr" one). The fit to a person's measurements uses them
# where the six phenotype values cannot reach the girths (docs/body.md).
LOCAL_CHANGES: dict[str, str] = {
    "bust_change": "measure-bust-circ-incr",
    "waist_change": "measure-waist-circ-incr",
    "hips_change": "measure-hips-circ-incr",
}


@functools.lru_cache(maxsize=None)
def load_anny_model():
    """anny's default model (13,718 vertices, 104 bones) with the :data:`LOCAL_CHANGES` local
    changes, float64 (anny's default) on the CPU.

    The first call on a machine builds anny's cache under ``$ANNY_CACHE_DIR`` (~1 min, ~0.8 GB).
    """
    import splatwear  # noqa: F401 - sets ANNY_CACHE_DIR before anny is imported
    from splatwear.core import init_warp

    init_warp()  # quiet, before anny's Warp skinning module loads
    import anny

    return anny.Anny(local_changes=list(LOCAL_CHANGES.values()))
