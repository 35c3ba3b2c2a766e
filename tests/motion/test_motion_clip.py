"""MotionClip: validation, resampling (slerp/lerp), loops and the blend from rest."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from splatwear.errors import SplatwearError
from splatwear.motion import MotionClip
from splatwear.core import angle_between_rotations, rot_y, rot_z, slerp


def _spin_clip(frames=8, bones=3, fps=10.0, loop=True):
    """Bone 1 turns once about Y over the clip (uniformly); the root moves on a circle."""
    angles = 2 * np.pi * np.arange(frames) / frames
    rot = np.broadcast_to(np.eye(3), (frames, bones, 3, 3)).copy()
    rot[:, 1] = rot_y(angles)
    trans = np.stack([np.cos(angles), np.zeros(frames), np.sin(angles)], axis=-1)
    return MotionClip("spin", fps, rot, trans, loop=loop)


def test_slerp_halfway_and_shorter_arc():
    mid = slerp(np.eye(3), rot_z(np.pi / 2), 0.5)
    assert np.allclose(mid, rot_z(np.pi / 4), atol=1e-9)
    # 350° the long way is 10° the short way.
    a, b = rot_z(np.radians(5.0)), rot_z(np.radians(-5.0))
    assert np.degrees(angle_between_rotations(slerp(a, b, 0.5), np.eye(3))) < 1e-6


def test_resample_loop_keeps_period_and_interpolates_across_the_seam():
    clip = _spin_clip(frames=8, fps=10.0)
    fine = clip.resample(40.0)
    assert fine.num_frames == 32 and fine.fps == 40.0 and fine.loop
    assert fine.duration == pytest.approx(clip.duration)
    # Every step turns bone 1 by the same 360°/32, the seam included.
    rot = fine.rotations[:, 1].double().numpy()
    steps = np.degrees(angle_between_rotations(rot, np.roll(rot, -1, axis=0)))
    assert np.allclose(steps, 360.0 / 32, atol=0.05)
    # Halfway between old frames 7 and 0 (the seam) the translation is the chord midpoint.
    t = fine.root_translation.double().numpy()
    expected = 0.5 * (clip.root_translation[7].double().numpy() + clip.root_translation[0].double().numpy())
    assert np.allclose(t[30], expected, atol=1e-6)


def test_resample_one_shot_keeps_first_and_last_instant():
    clip = _spin_clip(frames=9, fps=30.0, loop=False)
    out = clip.resample(40.0)
    assert out.num_frames == int(8 / 30 * 40) + 1
    assert torch.allclose(out.rotations[0], clip.rotations[0], atol=1e-6)
    # Frame k of the new clip is at old position 0.75 k: check one interior sample (k=2 → 1.5).
    expected = slerp(clip.rotations[1, 1].double().numpy(), clip.rotations[2, 1].double().numpy(), 0.5)
    assert np.allclose(out.rotations[2, 1].double().numpy(), expected, atol=1e-5)


def test_blend_in_starts_at_rest_and_reaches_the_first_frame():
    clip = _spin_clip(frames=8, fps=40.0)
    clip.rotations[:, 2] = torch.tensor(rot_z(np.radians(120.0)), dtype=torch.float32)
    blended = clip.with_blend_in(0.5)
    n = 20
    assert blended.num_frames == clip.num_frames + n and blended.loop_start == n
    assert torch.allclose(blended.rotations[0], torch.eye(3).expand(3, 3, 3))
    assert torch.allclose(blended.root_translation[0], torch.zeros(3))
    assert torch.allclose(blended.rotations[n:], clip.rotations)
    # Smooth: no step of the 120° bone above 1.5 × 120°/20 (smoothstep's peak slope).
    rot = blended.rotations[: n + 1, 2].double().numpy()
    steps = np.degrees(angle_between_rotations(rot[1:], rot[:-1]))
    assert steps.max() <= 1.5 * 120.0 / n + 1e-6
    # Playback wraps to loop_start, not to the blend.
    assert blended.frame_index(blended.num_frames) == n
    assert blended.frame_index(blended.num_frames + 3) == n + 3
    one_shot = MotionClip("x", 40.0, clip.rotations, clip.root_translation, loop=False)
    assert one_shot.frame_index(100) == one_shot.num_frames - 1


def test_resample_after_blend_keeps_the_blend_out_of_the_loop():
    clip = _spin_clip(frames=8, fps=10.0).with_blend_in(1.0)
    fine = clip.resample(40.0)
    assert fine.loop_start == 40 and fine.num_frames == 40 + 32


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda r, t: (r, t.clone().fill_(float("nan"))), "NaN"),
        (lambda r, t: (r, t + torch.tensor([150.0, 0.0, 0.0])), "100 m"),
        (lambda r, t: (r * 2.0, t), "rotation"),
        (lambda r, t: (r[:, :, :2], t), "shape"),
        (lambda r, t: (r, t[:-1]), "shape"),
    ],
)
def test_bad_clips_are_rejected(change, message):
    clip = _spin_clip()
    rot, trans = change(clip.rotations.clone(), clip.root_translation.clone())
    with pytest.raises(SplatwearError, match=message):
        MotionClip("bad", 40.0, rot, trans)


def test_bad_fps_is_rejected():
    clip = _spin_clip()
    with pytest.raises(SplatwearError, match="frame rate"):
        MotionClip("bad", 0.0, clip.rotations, clip.root_translation)
