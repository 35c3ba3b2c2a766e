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
    _same(serial.step(), piped.step())
    piped.pipelined = True
    for s in (serial, piped):
        s.restart()
    for _ in range(2):
        _same(serial.step(), piped.step())
    # A new outfit drops the frames prepared ahead with the old one.
    body, garments, _ = tiny_scene
    for s in (serial, piped):
        s.set_garments([garments["bad_books"]])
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
