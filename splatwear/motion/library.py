"""Finding clips by name or file: the built-in library and the file loaders by suffix."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from splatwear.errors import InputError, SplatwearError
from splatwear.motion.clip import MotionClip
from splatwear.motion.skeleton import skeleton_for

__all__ = ["builtin_clips", "check_clip_name", "deepmimic_clips", "describe", "load_clip", "playback_clip", "FILE_SUFFIXES"]

FILE_SUFFIXES = {".npz": "AMASS-style axis-angle poses, or a clip saved by `motion from-video`", ".bvh": "BVH (CMU, Mixamo, Blender, SMPL-style joint names; --joint-map for others)",
                 ".json": "DeepMimic humanoid clip", ".txt": "DeepMimic humanoid clip (pybullet's .txt)"}  # fmt: skip

_DESCRIPTIONS = {
    "walk": "procedural walk in place (loop)",
    "run": "procedural run in place (loop)",
    "arm_raise": "both arms up sideways and down (loop)",
    "wave": "right hand waving (loop)",
    "torso_twist": "upper body turning left and right (loop)",
    "squat": "knees bend, hips back, arms forward (loop)",
    "deep_squat": "a sitting-like squat, the bottom held (loop)",
    "leg_raise": "one thigh raised forward and lowered, then the other (loop)",
    "bend": "bending forward from the hips (loop)",
    "idle": "standing, slow weight shift (loop)",
    "mpfb_walk": "anny's bundled MPFB walk cycle, in place (loop)",
}


DEEPMIMIC_PREFIX = "deepmimic:"


def deepmimic_clips() -> dict[str, Path]:
    """``deepmimic:<name>`` → path of each humanoid clip shipped in pybullet's data (the
    ``deepmimic`` optional extra: ``pip install splatwear[deepmimic]``); empty without pybullet."""
    import importlib.util

    spec = importlib.util.find_spec("pybullet_data")
    if spec is None or not spec.submodule_search_locations:
        return {}
    folder = Path(next(iter(spec.submodule_search_locations))) / "data" / "motions"
    return {f"{DEEPMIMIC_PREFIX}{p.stem}": p for p in sorted(folder.glob("*.txt"))}


def builtin_clips() -> list[str]:
    """Names of the built-in clips, for :func:`load_clip`."""
    return list(_DESCRIPTIONS)


def describe(name: str) -> str:
    return _DESCRIPTIONS[name]


def check_clip_name(name_or_path) -> None:
    """Raise unless ``name_or_path`` is a built-in clip or an existing file of a known suffix
    (cheap: lets commands fail before building the body)."""
    text = str(name_or_path)
    if text in _DESCRIPTIONS:
        return
    if text.startswith(DEEPMIMIC_PREFIX):
        clips = deepmimic_clips()
        if not clips:
            raise SplatwearError(
                f"{text!r}: DeepMimic clips come with pybullet, the optional extra: pip install 'splatwear[deepmimic]'"
            )
        if text not in clips:
            raise SplatwearError(f"unknown DeepMimic clip {text!r}: known are {', '.join(clips)}")
        return
    path = Path(text)
    if path.suffix.lower() not in FILE_SUFFIXES:
        raise SplatwearError(
            f"unknown clip {text!r}: built-in clips are {', '.join(builtin_clips())}; "
            f"or give a motion file ({', '.join(FILE_SUFFIXES)})"
        )
    if not path.is_file():
        raise InputError(path, "motion file does not exist")


def load_clip(name_or_path, body=None, fps: float = 40.0, joint_map=None, retarget=None) -> MotionClip:
    """A built-in clip by name (sampled at ``fps``), or a motion file by suffix (its own rate).

    ``body`` (a :class:`splatwear.body.Body`) supplies the skeleton; None uses anny's default
    body. Files: ``.npz`` AMASS or a clip saved by :func:`~splatwear.motion.clip_file.save_clip`, ``.bvh`` BVH (joints by role; ``joint_map``: a JSON file of role →
    joint name for the rest; ``retarget``: a :class:`splatwear.config.RetargetConfig`, default
    settings when None), ``.json``/``.txt`` DeepMimic; ``deepmimic:<name>``
    picks a clip shipped with pybullet (optional extra, :func:`deepmimic_clips`). Unknown names and
    bad files raise :class:`SplatwearError` / :class:`InputError` saying what is known or wrong.
    """
    text = str(name_or_path)
    check_clip_name(text)
    skeleton = skeleton_for(body)
    if text in _DESCRIPTIONS:
        if text == "mpfb_walk":
            from splatwear.motion.mpfb import load_mpfb_walk

            return load_mpfb_walk(skeleton, fps=fps)
        from splatwear.motion.procedural import PROCEDURAL_CLIPS

        return PROCEDURAL_CLIPS[text](skeleton, fps=fps)
    path = deepmimic_clips()[text] if text.startswith(DEEPMIMIC_PREFIX) else Path(text)
    suffix = path.suffix.lower()
    if suffix == ".npz":
        from splatwear.motion.amass import load_amass
        from splatwear.motion.clip_file import is_saved_clip, load_saved_clip

        return load_saved_clip(path, skeleton) if is_saved_clip(path) else load_amass(path, skeleton)
    if suffix == ".bvh":
        from splatwear.motion.bvh import load_bvh

        return load_bvh(path, skeleton, joint_map=joint_map or None, settings=retarget)
    from splatwear.motion.deepmimic import load_deepmimic

    return load_deepmimic(path, skeleton)


def playback_clip(config, fps: float, body=None, name_or_path=None) -> MotionClip:
    """The clip a session plays, per :class:`splatwear.config.MotionConfig`: ``name_or_path`` (or
    ``config.clip``) resampled to ``fps`` (Hz; the simulation rate, 1 / ``SimConfig.dt``), looping
    only if ``config.loop``, with a ``config.blend_in_seconds`` blend from the rest pose prepended."""
    clip = load_clip(name_or_path if name_or_path is not None else config.clip, body, fps=fps, joint_map=config.joint_map)
    clip = clip.resample(fps)
    if clip.loop and not config.loop:
        clip = dataclasses.replace(clip, loop=False)
    return clip.with_blend_in(config.blend_in_seconds)
