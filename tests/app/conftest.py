"""A tiny viewer: the shared ``tiny_scene`` (tests/conftest.py), 96-pixel frames, a 64² layer
rig, on a free 127.0.0.1 port."""

from __future__ import annotations

import socket

import pytest


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def make_viewer(tiny_scene, tmp_path):
    """make_viewer(playing=False, outfit=("singlet",)) → an unstarted Viewer (stopped after the test)."""
    from splatwear.app import Viewer, ViewerSettings
    from splatwear.config import Config
    from splatwear.tryon import Session, session_clip

    body, garments, body_gaussians = tiny_scene
    made = []

    def make(playing=False, outfit=("singlet",)):
        config = Config()
        config.layers.resolution_cpu = 64
        config.motion.blend_in_seconds = 0.1
        clip = session_clip("walk", body, config.motion, 1.0 / config.sim.dt)
        session = Session(body, [garments[n] for n in outfit], clip, config, "cpu", body_gaussians=body_gaussians)
        viewer = Viewer(session, garments, "walk", out_dir=tmp_path / "out", clips=["walk", "arm_raise"], outfit=list(outfit),
                        settings=ViewerSettings(full_resolution=96, still_after_s=0.2), port=free_port(), playing=playing)  # fmt: skip
        made.append(viewer)
        return viewer

    yield make
    for viewer in made:
        viewer.stop()
