"""Tiny try-on scenes: the anny body with two small procedural garments (3000 Gaussians each)
and 6000 body Gaussians, so a session frame costs tens of milliseconds on the CPU."""

from __future__ import annotations

import pytest

TINY_GAUSSIANS = 3000
TINY_BODY_GAUSSIANS = 6000


@pytest.fixture(scope="package")
def tiny_scene():
    """(body, {name: Garment} singlet and bad_books, (body GaussianSet, Binding))."""
    from splatwear.body import Body
    from splatwear.garment import WARDROBE, make_body_gaussians, make_garment
    from splatwear.garment.procedural import BodySurface

    body = Body()
    surface = BodySurface(body)
    items = {item.name: item for item in WARDROBE}
    garments = {}
    for name in ("singlet", "bad_books"):
        item = items[name]
        garments[name] = make_garment(body, item.kind, item.pattern, n_gaussians=TINY_GAUSSIANS, name=name, fur=item.fur,
                                      target_vertices=item.vertices, seed=item.seed, surface=surface)  # fmt: skip
    return body, garments, make_body_gaussians(body, TINY_BODY_GAUSSIANS, surface=surface)


@pytest.fixture
def tiny_config():
    """Defaults with a 128² layer rig and a short blend-in."""
    from splatwear.config import Config

    config = Config()
    config.layers.resolution_cpu = 128
    config.motion.blend_in_seconds = 0.1
    return config
