"""Shared fixtures: devices to fan tests out over, and one anny model per test session."""

from __future__ import annotations

import pytest

import splatwear  # noqa: F401 - points Warp/anny caches into $SPLATWEAR_CACHE first


def _devices() -> list[str]:
    import torch

    return ["cpu", "cuda"] if torch.cuda.is_available() else ["cpu"]


DEVICES = _devices()


@pytest.fixture(params=DEVICES)
def device(request) -> str:
    """Each test taking ``device`` runs on the CPU, and on CUDA when present."""
    return request.param


@pytest.fixture(scope="session")
def anny_model():
    from splatwear.body.anny_model import load_anny_model

    return load_anny_model()
