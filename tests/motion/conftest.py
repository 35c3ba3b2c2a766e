"""Fixtures of the motion tests: one Body and its skeleton per session."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def body():
    from splatwear.body import Body

    return Body()


@pytest.fixture(scope="session")
def skeleton(body):
    from splatwear.motion import skeleton_for

    return skeleton_for(body)
