"""Try-on test settings (the tiny scene itself is shared: ``tiny_scene`` in tests/conftest.py)."""

from __future__ import annotations

import pytest


@pytest.fixture
def tiny_config():
    """Defaults with a 128² layer rig and a short blend-in."""
    from splatwear.config import Config

    config = Config()
    config.layers.resolution_cpu = 128
    config.motion.blend_in_seconds = 0.1
    return config
