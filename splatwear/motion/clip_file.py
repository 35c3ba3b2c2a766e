"""A :class:`MotionClip` saved as ``.npz`` (``splatwear motion from-video --out clip.npz``) and read back.

Keys: ``splatwear_clip`` (the format version, 1), ``name``, ``fps`` (Hz), ``loop``, ``loop_start``,
``rotations`` (T,B,3,3) float32 local-ref deltas in our axes, ``root_translation`` (T,3) float32 m,
``bone_names`` (B,) the skeleton they pose. :func:`splatwear.motion.load_clip` tells such a file
from an AMASS ``.npz`` by the ``splatwear_clip`` key.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from splatwear.errors import InputError, SplatwearError
from splatwear.motion.clip import MotionClip
from splatwear.outputs import atomic_file

__all__ = ["save_clip", "load_saved_clip", "is_saved_clip", "FORMAT_KEY", "FORMAT_VERSION"]

FORMAT_KEY = "splatwear_clip"
FORMAT_VERSION = 1


def save_clip(clip: MotionClip, path, body=None) -> Path:
    """Write ``clip`` to ``path`` (.npz, atomically), for the skeleton of ``body`` (None: anny's default)."""
    from splatwear.motion.skeleton import skeleton_for

    names = list(skeleton_for(body).names)
    if len(names) != clip.num_bones:
        raise SplatwearError(f"save_clip: the clip has {clip.num_bones} bones, the skeleton {len(names)}")
    path = Path(path)
    with atomic_file(path) as tmp, open(tmp, "wb") as handle:
        np.savez_compressed(handle, **{FORMAT_KEY: np.int64(FORMAT_VERSION)}, name=np.str_(clip.name), fps=np.float64(clip.fps),
                            loop=np.bool_(clip.loop), loop_start=np.int64(clip.loop_start), rotations=clip.rotations.numpy(),
                            root_translation=clip.root_translation.numpy(), bone_names=np.array(names))  # fmt: skip
    return path


def is_saved_clip(path) -> bool:
    """Whether the ``.npz`` at ``path`` is a clip written by :func:`save_clip` (False for any other
    file, unreadable ones included: their loader reports them)."""
    try:
        with np.load(path, allow_pickle=False) as data:
            return FORMAT_KEY in data.files
    except Exception:  # not a zip archive, truncated, …
        return False


def load_saved_clip(path, skeleton) -> MotionClip:
    """The clip saved at ``path`` for ``skeleton``; a file of another version or skeleton, or one
    whose arrays are malformed, is an :class:`InputError`."""
    path = Path(path)
    with np.load(path, allow_pickle=False) as data:
        return _read(path, data, skeleton)


def _read(path: Path, data, skeleton) -> MotionClip:
    version = int(np.asarray(data[FORMAT_KEY]).reshape(-1)[0])
    if version != FORMAT_VERSION:
        raise InputError(path, f"splatwear clip format version {version}; this splatwear reads version {FORMAT_VERSION}")
    missing = [k for k in ("name", "fps", "loop", "loop_start", "rotations", "root_translation", "bone_names") if k not in data.files]
    if missing:
        raise InputError(path, f"splatwear clip without {', '.join(missing)}")
    names = [str(n) for n in data["bone_names"]]
    if names != list(skeleton.names):
        raise InputError(path, f"the clip poses another skeleton ({len(names)} bones; the avatar has {skeleton.num_bones})")
    try:
        return MotionClip(str(data["name"]), float(data["fps"]), np.asarray(data["rotations"], dtype=np.float32),
                          np.asarray(data["root_translation"], dtype=np.float32), bool(data["loop"]), int(data["loop_start"]))  # fmt: skip
    except (SplatwearError, ValueError, TypeError) as exc:
        raise InputError(path, str(exc)) from None
