"""Every motion source loads onto anny, retargets joint by joint, and plays continuously."""

from __future__ import annotations


import numpy as np
import pytest

from motion_testutils import max_step_degrees, max_translation_step, write_amass, write_bvh, write_deepmimic
from splatwear.motion import builtin_clips, load_clip

from _realdata import DATA

CMU_BVH = DATA / "bvh" / "cmu_01_01_first480.bvh"


def _joints(clip, skeleton):
    return skeleton.forward(clip.rotations.double().numpy(), clip.root_translation.double().numpy())[1]


def _bend_degrees(joints, skeleton, a, b, c):
    """Angle (degrees, per frame) between segment a→b and b→c: 0 for a straight limb."""
    ia, ib, ic = (skeleton.index(n) for n in (a, b, c))
    u = joints[:, ib] - joints[:, ia]
    v = joints[:, ic] - joints[:, ib]
    cos = np.sum(u * v, -1) / np.linalg.norm(u, axis=-1) / np.linalg.norm(v, axis=-1)
    return np.degrees(np.arccos(np.clip(cos, -1, 1)))


def _direction_error(joints, skeleton, start, end, direction):
    d = joints[:, skeleton.index(end)] - joints[:, skeleton.index(start)]
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    return np.degrees(np.arccos(np.clip(d @ np.asarray(direction, dtype=float), -1, 1)))


@pytest.mark.parametrize("name", builtin_clips())
def test_builtin_clips_loop_and_blend_without_jumps(name, body, skeleton):
    clip = load_clip(name, body).resample(40.0)
    assert clip.loop and clip.num_bones == 104 and clip.fps == 40.0
    played = clip.with_blend_in(1.0)
    assert max_step_degrees(played, skeleton) <= 30.0
    assert max_translation_step(played) <= 0.1  # m per 1/40 s
    assert float((clip.rotations - clip.rotations[:1]).abs().max()) > 0.1  # it moves


@pytest.mark.parametrize("name", ["walk", "run", "mpfb_walk"])
def test_gaits_keep_feet_on_not_through_the_floor(name, body):
    clip = load_clip(name, body).resample(40.0)
    pose = body.pose(clip.rotations, clip.root_translation)
    lowest = pose.vertices[..., 1].min(dim=1).values.numpy()  # per frame, metres
    assert lowest.min() >= -0.02, f"a foot goes {-lowest.min() * 100:.1f} cm through the floor"
    assert np.median(lowest) <= 0.01  # and the feet do touch it


def test_bvh_knee_and_arms_transfer(tmp_path, skeleton, body):
    clip = load_clip(write_bvh(tmp_path / "knee.bvh"), body)
    assert clip.num_frames == 5 and clip.fps == pytest.approx(30.0) and not clip.loop
    joints = _joints(clip, skeleton)
    bend = _bend_degrees(joints, skeleton, "upperleg01.L", "lowerleg01.L", "foot.L")
    assert bend[-1] - bend[0] == pytest.approx(60.0, abs=3.0)
    other = _bend_degrees(joints, skeleton, "upperleg01.R", "lowerleg01.R", "foot.R")
    assert np.ptp(other) < 1.0
    # The source is a T-pose: anny's upper arms become horizontal (calibrated rest offsets).
    assert _direction_error(joints, skeleton, "upperarm01.L", "lowerarm01.L", (1, 0, 0))[0] < 8.0
    assert _direction_error(joints, skeleton, "upperarm01.R", "lowerarm01.R", (-1, 0, 0))[0] < 8.0
    # The hips moved 8 cm (source units) along the source's left = our +X, scaled by leg length.
    shift = clip.root_translation[-1, 0] - clip.root_translation[0, 0]
    assert float(shift) == pytest.approx(8.0 * skeleton.leg_length() / 90.0, rel=0.02)


def test_amass_both_layouts_agree_and_bend_the_knee(tmp_path, skeleton, body):
    split = load_clip(write_amass(tmp_path / "a.npz"), body)
    packed = load_clip(write_amass(tmp_path / "b.npz", layout="poses"), body)
    assert split.fps == 60.0 and split.num_frames == 6
    assert np.allclose(split.rotations.numpy(), packed.rotations.numpy(), atol=1e-6)
    joints = _joints(split, skeleton)
    bend = _bend_degrees(joints, skeleton, "upperleg01.L", "lowerleg01.L", "foot.L")
    assert bend[-1] - bend[0] == pytest.approx(50.0, abs=3.0)
    # Upright (Z-up world turned to Y-up): the head is above the pelvis; arms out (SMPL T-pose).
    assert joints[0, skeleton.index("head"), 1] > joints[0, 0, 1] + 0.4
    assert _direction_error(joints, skeleton, "upperarm01.L", "lowerarm01.L", (1, 0, 0))[0] < 8.0
    # Knee bends backward: the ankle moves behind the knee (−Z).
    knee, ankle = joints[-1, skeleton.index("lowerleg01.L")], joints[-1, skeleton.index("foot.L")]
    assert ankle[2] < knee[2] - 0.1


def test_deepmimic_wrap_loop_elbow_and_arms_down(tmp_path, skeleton, body):
    clip = load_clip(write_deepmimic(tmp_path / "dm.json"), body)
    assert clip.loop and clip.num_frames == 4 and clip.fps == pytest.approx(30.0)
    joints = _joints(clip, skeleton)
    elbow = _bend_degrees(joints, skeleton, "upperarm01.R", "lowerarm01.R", "wrist.R")
    assert elbow[2] - elbow[0] == pytest.approx(np.degrees(0.6), abs=3.0)
    knee = _bend_degrees(joints, skeleton, "upperleg01.R", "lowerleg01.R", "foot.R")
    assert knee[0] == pytest.approx(np.degrees(0.6), abs=6.0)
    # Rest pose arms hang straight down; the humanoid walked +X but the loop plays in place.
    assert _direction_error(joints, skeleton, "upperarm01.L", "lowerarm01.L", (0, -1, 0))[0] < 8.0
    assert np.abs(clip.root_translation[:, [0, 2]].numpy()).max() < 1e-4
    assert max_step_degrees(clip.resample(40.0), skeleton) <= 30.0


def test_real_cmu_bvh(body, skeleton):
    clip = load_clip(CMU_BVH, body)
    assert clip.fps == pytest.approx(120.0, rel=1e-3) and clip.num_frames == 479  # first frame: reference pose
    fine = clip.resample(40.0)
    assert max_step_degrees(fine, skeleton) <= 30.0
    world, joints = skeleton.forward(fine.rotations.double().numpy(), fine.root_translation.double().numpy())
    soles = skeleton.soles(world, joints)[..., 1].min(axis=1)
    assert abs(soles.min()) < 0.005  # grounded at 120 Hz: the lowest foot point of the clip is on the floor
    assert np.median(soles) < 0.05  # mostly standing, with jumps
    assert soles.max() > 0.1  # it does jump
    assert np.abs(fine.root_translation.numpy()).max() < 10.0


def test_playback_clip_follows_motion_config(body, skeleton):
    from splatwear.config import MotionConfig
    from splatwear.motion import playback_clip

    config = MotionConfig(clip="squat", blend_in_seconds=0.5, loop=False)
    clip = playback_clip(config, 40.0, body)
    assert clip.fps == 40.0 and not clip.loop and clip.loop_start == 20
    assert np.allclose(clip.rotations[0].numpy(), np.eye(3), atol=1e-6)
    assert clip.frame_index(10_000) == clip.num_frames - 1
    looping = playback_clip(MotionConfig(clip="squat"), 40.0, body)
    assert looping.loop and looping.frame_index(looping.num_frames) == looping.loop_start


def test_leg_raise_lifts_each_leg_in_turn_and_deep_squat_sits(body, skeleton):
    """leg_raise: the left foot, then the right, rises ≥ 30 cm (the thigh near horizontal) while
    the other stays on the floor; deep_squat: the pelvis ~40 cm lower, knees bent past 90°, the
    bottom held (a quarter of the clip within 2 cm of the lowest), the feet on the floor."""
    clip = load_clip("leg_raise", body).resample(40.0)
    joints = _joints(clip, skeleton)
    feet = {s: joints[:, skeleton.index(f"foot.{s}"), 1] - joints[0, skeleton.index(f"foot.{s}"), 1] for s in "LR"}
    half = clip.num_frames // 2
    assert feet["L"][:half].max() >= 0.3 and feet["R"][half:].max() >= 0.3
    assert np.abs(feet["R"][:half]).max() < 0.01 and np.abs(feet["L"][half:]).max() < 0.01
    for s in "LR":
        thigh = joints[:, skeleton.index(f"lowerleg01.{s}")] - joints[:, skeleton.index(f"upperleg01.{s}")]
        assert thigh[:, 1].max() > -0.1 * np.linalg.norm(thigh, axis=1).max()  # up to about horizontal
    clip = load_clip("deep_squat", body).resample(40.0)
    joints = _joints(clip, skeleton)
    pelvis = joints[:, skeleton.index("upperleg01.L"), 1]
    assert pelvis[0] - pelvis.min() >= 0.39
    assert np.mean(pelvis < pelvis.min() + 0.02) >= 0.25
    assert (180.0 - _bend_degrees(joints, skeleton, "upperleg01.L", "lowerleg01.L", "foot.L")).min() < 90.0
    lowest = body.pose(clip.rotations, clip.root_translation).vertices[..., 1].min(dim=1).values.numpy()
    assert np.abs(lowest).max() < 0.01
