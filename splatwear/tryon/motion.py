"""The motion a session plays: one clip, or several joined into a sequence (``"walk+arm_raise"``)."""

from __future__ import annotations

import math

import numpy as np

from splatwear.errors import SplatwearError

__all__ = ["session_clip", "join_clips"]

_MIN_SEGMENT_SECONDS = 2.0  # a looping clip in a sequence repeats until it lasts at least this long


def session_clip(spec: str, body, motion_config, fps: float, transition_seconds: float = 0.5):
    """The clip for ``spec`` at ``fps`` Hz (the simulation rate, 1 / ``SimConfig.dt``): a built-in
    name or motion file, or several joined with ``+``.

    The first clip gets :func:`splatwear.motion.playback_clip`'s blend-in from the rest pose;
    a sequence is joined by :func:`join_clips` and loops over all its parts.
    """
    from splatwear.motion import load_clip, playback_clip

    parts = [p.strip() for p in str(spec).split("+")]
    if not parts or any(not p for p in parts):
        raise SplatwearError(f"motion {spec!r}: expected a clip name or file, or names joined with '+' (e.g. walk+arm_raise)")
    first = playback_clip(motion_config, fps, body, parts[0])
    if len(parts) == 1:
        return first
    rest = [load_clip(p, body, fps=fps, joint_map=motion_config.joint_map).resample(fps) for p in parts[1:]]
    return join_clips([first, *rest], int(round(transition_seconds * fps)), name=str(spec))


def _segment(clip) -> tuple[np.ndarray, np.ndarray]:
    """The frames a clip contributes to a sequence: a loop's body repeated to ≥ 2 s, a one-shot once."""
    rot, trans = clip.rotations.double().numpy(), clip.root_translation.double().numpy()
    if not clip.loop:
        return rot, trans
    head, body_rot, body_trans = clip.loop_start, rot[clip.loop_start :], trans[clip.loop_start :]
    cycles = max(1, math.ceil(_MIN_SEGMENT_SECONDS * clip.fps / len(body_rot) - 1e-9))
    return (np.concatenate([rot[:head]] + [body_rot] * cycles), np.concatenate([trans[:head]] + [body_trans] * cycles))


def _transition(rot_a, trans_a, rot_b, trans_b, frames: int) -> tuple[np.ndarray, np.ndarray]:
    """``frames`` in-between poses from pose a (B,3,3) to pose b, smoothstep-eased, ends excluded."""
    from splatwear.core import slerp

    s = np.arange(1, frames + 1) / (frames + 1)
    w = s * s * (3.0 - 2.0 * s)
    rot = slerp(np.broadcast_to(rot_a, (frames, *rot_a.shape)), np.broadcast_to(rot_b, (frames, *rot_b.shape)), w[:, None])
    trans = trans_a[None] * (1.0 - w[:, None]) + trans_b[None] * w[:, None]
    return rot, trans


def join_clips(clips, transition_frames: int, name: str = "sequence"):
    """One looping clip playing ``clips`` (same fps and bones) one after another.

    Each looping clip repeats its cycle until it lasts ≥ 2 s; ``transition_frames`` eased
    in-between frames join consecutive clips and the last clip back to the first (the
    sequence loops from the first clip's ``loop_start``, after its blend-in).
    """
    from splatwear.motion import MotionClip

    if not clips:
        raise SplatwearError("join_clips: no clips")
    fps, bones = clips[0].fps, clips[0].num_bones
    for clip in clips[1:]:
        if abs(clip.fps - fps) > 1e-6 or clip.num_bones != bones:
            raise SplatwearError(f"join_clips: clip {clip.name!r} has {clip.fps} fps / {clip.num_bones} bones, expected {fps} / {bones}")
    segments = [_segment(c) for c in clips]
    loop_start = clips[0].loop_start if clips[0].loop else 0
    rots, transes = [], []
    for i, (rot, trans) in enumerate(segments):
        rots.append(rot)
        transes.append(trans)
        nxt_rot, nxt_trans = segments[i + 1] if i + 1 < len(segments) else (segments[0][0][loop_start:], segments[0][1][loop_start:])
        if transition_frames > 0:
            r, t = _transition(rot[-1], trans[-1], nxt_rot[0], nxt_trans[0], transition_frames)
            rots.append(r)
            transes.append(t)
    return MotionClip(name, fps, np.concatenate(rots), np.concatenate(transes), loop=True, loop_start=loop_start)
