"""Pipelined sessions (next frames simulated and resolved on two more threads) equal serial ones."""

from __future__ import annotations

import dataclasses

import torch


def _pair(tiny_scene, config, size=80):
    from splatwear.tryon import OrbitController, Session

    body, garments, body_gs = tiny_scene
    sessions = []
    for pipelined in (False, True):
        cfg = dataclasses.replace(config, session=dataclasses.replace(config.session, pipeline=pipelined))
        camera = OrbitController(width=size, height=size, degrees_per_second=30.0)
        sessions.append(Session(body, [garments["singlet"], garments["bad_books"]], None, cfg, "cpu", orbit=camera, body_gaussians=body_gs))
    return sessions


def _same(a, b) -> None:
    assert a.step == b.step and a.method == b.method and a.drawn == b.drawn
    assert torch.equal(a.image, b.image)
    assert torch.equal(a.dominant_id, b.dominant_id)


def test_pipelined_steps_equal_serial_steps(tiny_scene, tiny_config):
    serial, piped = _pair(tiny_scene, tiny_config)
    assert not serial.pipelined and piped.pipelined
    # The solver's own set-up thread only where the session keeps no threads of its own.
    assert serial.solver.cpu_threads == 2 and piped.solver.cpu_threads == 1
    # Rendered steps, a live method switch and back, the SH switch: bit-identical frames.
    plan = ["ours", "ours", "ours", "naive", "ours", "ours", "single_view_processed", "ours"]
    for k, method in enumerate(plan):
        for s in (serial, piped):
            s.method = method
            s.sh = k != 5
        a, b = serial.step(), piped.step()
        _same(a, b)
        assert serial.triangles_culled() == piped.triangles_culled()
        assert b.worker_timings is None if k == 0 else set(b.worker_timings) == {"sim", "layers", "sim_cpu", "layers_cpu"}
        assert b.timings["total"] >= b.timings["sim"] + b.timings["layers"] + b.timings["splat"] - 1e-6
    # The demo's pattern: simulate-only steps, then renders of the current state.
    for _ in range(3):
        serial.step(render=False), piped.step(render=False)
        for method in ("naive", "ours"):
            _same(serial.render(method=method), piped.render(method=method))
    assert torch.equal(serial.scene_vertices, piped.scene_vertices)
    # Switching the pipeline off keeps the frame simulated ahead; a restart drops it.
    piped.pipelined = False
    assert piped.solver.cpu_threads == 2
    _same(serial.step(), piped.step())
    piped.pipelined = True
    assert piped.solver.cpu_threads == 1
    for s in (serial, piped):
        s.restart()
    for _ in range(2):
        _same(serial.step(), piped.step())
    # A new outfit drops the frames prepared ahead with the old one.
    body, garments, _ = tiny_scene
    for s in (serial, piped):
        s.set_garments([garments["bad_books"]])
    assert serial.solver.cpu_threads == 2 and piped.solver.cpu_threads == 1
    for _ in range(3):
        _same(serial.step(), piped.step())
    piped.close()
    assert not piped._threads


def test_pipelined_camera_change_is_followed(tiny_scene, tiny_config):
    """A camera moved by hand between steps makes the prefetched layers stale: the frame is
    resolved again for the camera it is drawn from. The layer history then also holds the
    prefetched view, so the pipelined frame draws a superset of the serial frame's Gaussians."""
    serial, piped = _pair(tiny_scene, tiny_config)
    for s in (serial, piped):
        s.step()
        s.orbit.azimuth_deg += 90.0
    a, b = serial.step(), piped.step()
    assert a.step == b.step == 1 and a.drawn <= b.drawn
    assert torch.isin(serial.drawn_ids, piped.drawn_ids).all()
    assert not (serial._last_visible & ~piped._last_visible).any()  # triangles: a superset too


def _walk_poses(body, count: int):
    """``count`` (rotations, translation) poses of the walk clip, every other frame."""
    from splatwear.motion.library import load_clip

    clip = load_clip("walk", body)
    return [(clip.rotations[2 * k], clip.root_translation[2 * k] + torch.tensor([0.0, 0.0, 0.01 * k])) for k in range(count)]


def test_prepared_pose_frames_equal_serial_pose_steps(tiny_scene, tiny_config):
    """prepare/draw one frame behind (the webcam's pattern) draws what step(pose=...) draws,
    also for frames of two simulation steps and across a method switch."""
    serial, piped = _pair(tiny_scene, tiny_config)
    poses = _walk_poses(tiny_scene[0], 9)
    plan = [[poses[0]], [poses[1]], [poses[2], poses[3]], [poses[4]], [poses[5]], [poses[6], poses[7]], [poses[8]]]
    expected = []
    for k, frame_poses in enumerate(plan):
        serial.method = "naive" if k == 4 else "ours"
        for pose in frame_poses[:-1]:
            serial.step(render=False, pose=pose)
        frame = serial.step(pose=frame_poses[-1])
        expected.append((frame.image.clone(), frame.dominant_id.clone(), frame.step, frame.drawn))
    waiting = None
    drawn = []
    for k, frame_poses in enumerate(plan):
        piped.method = "naive" if k == 4 else "ours"
        prepared = piped.prepare(frame_poses)
        assert prepared.steps == len(frame_poses)
        if waiting is not None:
            drawn.append(piped.draw(waiting))
            assert set(drawn[-1].worker_timings) == {"wait", "sim", "layers", "sim_cpu", "layers_cpu"}
            image, dominant, step, count = expected[len(drawn) - 1]
            assert torch.equal(drawn[-1].image, image) and torch.equal(drawn[-1].dominant_id, dominant)
            assert (drawn[-1].step, drawn[-1].drawn) == (step, count)
        waiting = prepared
    last = piped.draw(waiting)
    assert torch.equal(last.image, expected[-1][0]) and last.step == expected[-1][2]
    piped.close()


def test_prepared_frames_are_drawn_in_order_and_block_other_steps(tiny_scene, tiny_config):
    import pytest

    from splatwear.errors import SplatwearError

    _, piped = _pair(tiny_scene, tiny_config)
    poses = _walk_poses(tiny_scene[0], 3)
    with pytest.raises(SplatwearError, match="at least one"):
        piped.prepare([])
    first, second = piped.prepare([poses[0]]), piped.prepare([poses[1]])
    with pytest.raises(RuntimeError, match="draw one first"):
        piped.prepare([poses[2]])
    with pytest.raises(RuntimeError, match="draw them first"):
        piped.step()
    with pytest.raises(RuntimeError, match="in the order"):
        piped.draw(second)
    piped.draw(first)
    piped.draw(second)
    with pytest.raises(RuntimeError, match="in the order"):
        piped.draw(second)
    piped.prepare([poses[2]])
    piped.restart()  # drops what was prepared: stepping works again
    assert piped.step().step == 0
    piped.close()
