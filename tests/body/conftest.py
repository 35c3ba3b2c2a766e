"""One Body per device for the whole body test folder (anny loads once per session)."""

from __future__ import annotations

import pytest

_BODIES: dict[str, object] = {}


def get_body(device: str = "cpu"):
    from splatwear.body import Body

    if device not in _BODIES:
        _BODIES[device] = Body(device=device)
    return _BODIES[device]


@pytest.fixture(scope="session")
def body(anny_model):
    """The default Body on the CPU."""
    return get_body("cpu")


@pytest.fixture(scope="session")
def body_on(anny_model):
    """``body_on(device)``: the default Body on ``device``, built once."""
    return get_body
