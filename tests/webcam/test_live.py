"""The live try-on on exact landmarks (no MediaPipe): the session follows the fitted pose and
only garment pixels change in the composite."""

from __future__ import annotations

import time

import numpy as np
import torch

from splatwear.config import Config


def test_session_step_takes_a_pose(tiny_scene):
    from splatwear.tryon import Session

    body, garments, body_gaussians = tiny_scene
    session = Session(body, [garments["singlet"]], config=Config(), body_gaussians=body_gaussians)
    rotations = body.identity_rotations()
    rotations[body.bone_names.index("upperarm01.L")] = torch.tensor([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    translation = torch.tensor([0.05, 0.0, -0.02])
    session.step(render=False, pose=(rotations, translation))
    expected = body.pose(rotations, translation).vertices[0]
    torch.testing.assert_close(session.scene_vertices[session.vertex_slices[0]], expected)


def test_tryon_composites_only_garment_pixels_where_the_truth_puts_them(tiny_scene, fitter):
    from splatwear.motion.library import load_clip
    from splatwear.webcam.capture import CapturedFrame
    from splatwear.webcam.fit import FittedPose
    from splatwear.webcam.live import TrackedFrame, WebcamTryOn
    from splatwear.webcam.synthetic import avatar_landmarks, backdrop

    body, garments, _ = tiny_scene
    config = Config()
    config.webcam.fov_y_deg = fitter.config.fov_y_deg
    config.webcam.body_gaussians = 6000
    config.webcam.blend_in_seconds = 0.0
    size = (240, 320)
    runs = [WebcamTryOn(body, [garments["bad_books"]], config, "cpu", size) for _ in range(2)]
    clip = load_clip("walk", body)
    camera_root = np.array([0.0, -0.9, -3.0])
    picture = (backdrop(*size) * 255).astype(np.uint8)
    ious = []
    for i, k in enumerate(range(0, 12, 2)):
        rotations = clip.rotations[k].double().numpy()
        translation = clip.root_translation[k].double().numpy() + camera_root
        lm = avatar_landmarks(fitter, rotations, translation, size)
        frame = CapturedFrame(i, time.perf_counter(), picture)
        tracked = runs[0].process(TrackedFrame(frame, lm, lm, 0.0), frame_time=k * config.sim.dt)
        _, joints = fitter.skeleton.forward(rotations[None], translation[None])
        truth = FittedPose(rotations, translation, joints[0], 1.0, 1.6, 0.0)
        exact = runs[1].process(TrackedFrame(frame, lm, lm, 0.0, fitted=truth), frame_time=k * config.sim.dt)
        ga, gb = tracked.garment_mask > 0.5, exact.garment_mask > 0.5
        ious.append((ga & gb).sum() / max(1, (ga | gb).sum()))
        assert ga.sum() > 500  # the tee is on screen
        untouched = tracked.garment_mask == 0.0
        np.testing.assert_array_equal(tracked.image[untouched], picture[untouched])  # only garment pixels change
        assert tracked.fitted is not None and tracked.sim_steps == 1
    assert min(ious) >= 0.9, ious


def test_pushed_frames_come_one_later_and_equal_processed_ones(tiny_scene, fitter):
    """push() (sim + layers of frame k + 1 on the sim thread while frame k is drawn) gives
    process()'s composites, one call later; a frame with nobody in it flushes the waiting one."""
    import dataclasses

    from splatwear.motion.library import load_clip
    from splatwear.webcam.capture import CapturedFrame
    from splatwear.webcam.fit import FittedPose
    from splatwear.webcam.live import TrackedFrame, WebcamTryOn
    from splatwear.webcam.synthetic import avatar_landmarks, backdrop

    body, garments, _ = tiny_scene
    size = (160, 200)
    runs = []
    for pipeline in (False, True):
        config = Config()
        config.webcam = dataclasses.replace(config.webcam, fov_y_deg=fitter.config.fov_y_deg, body_gaussians=4000, blend_in_seconds=0.0, pipeline=pipeline)
        runs.append(WebcamTryOn(body, [garments["bad_books"]], config, "cpu", size))
    serial, piped = runs
    assert not serial.session.pipelined and piped.session.pipelined
    clip = load_clip("walk", body)
    picture = (backdrop(*size) * 255).astype(np.uint8)
    tracked = []
    for i, k in enumerate(range(0, 10, 2)):
        rotations = clip.rotations[k].double().numpy()
        translation = clip.root_translation[k].double().numpy() + np.array([0.0, -0.9, -3.0])
        lm = None if i == 3 else avatar_landmarks(fitter, rotations, translation, size)
        _, joints = fitter.skeleton.forward(rotations[None], translation[None])
        truth = None if lm is None else FittedPose(rotations, translation, joints[0], 1.0, 1.6, 0.0)
        tracked.append(TrackedFrame(CapturedFrame(i, time.perf_counter(), picture), lm, lm, 0.0, fitted=truth))
    expected = [serial.process(t, frame_time=t.frame.index * 2 * Config().sim.dt) for t in tracked]
    got = []
    counts = []
    for t in tracked:
        done = piped.push(t, frame_time=t.frame.index * 2 * Config().sim.dt)
        counts.append(len(done))
        got += done
    got += piped.flush()
    assert counts == [0, 1, 1, 2, 0]  # frame 3 had nobody: the waiting frame 2, then frame 3 itself
    assert piped.flush() == []
    assert [g.tracked.frame.index for g in got] == list(range(len(tracked)))
    for a, b in zip(expected, got):
        np.testing.assert_array_equal(a.image, b.image)
        assert (a.fitted is None) == (b.fitted is None) and a.sim_steps == b.sim_steps
    assert got[1].garment_mask.sum() > 100  # the tee is on screen
    piped.session.close()
