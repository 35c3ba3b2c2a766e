"""Small shared inputs of the drape, fit-map and grading tests: bodies of growing chest girth
(built once per test process) and a close-fitting tee of ~500 vertices made on the smallest."""

from __future__ import annotations

from functools import lru_cache

# (weight, muscle) phenotypes of growing chest girth (the monotonicity test asserts it)
BODIES = ((0.0, 0.5), (0.5, 0.5), (1.0, 0.5), (1.0, 1.0))


@lru_cache(maxsize=None)
def body(index: int):
    from splatwear.body import Body
    from splatwear.config import BodyConfig

    weight, muscle = BODIES[index]
    return Body(BodyConfig(weight=weight, muscle=muscle))


@lru_cache(maxsize=None)
def tee(looseness: float = 0.003):
    """A tee made on body(0), ``looseness`` m off its skin (500 vertices, 3000 Gaussians)."""
    from splatwear.garment import make_garment

    return make_garment(body(0), "tee", looseness=looseness, n_gaussians=3000, target_vertices=500)


def config():
    """Settings with the drape cache off (tests measure fresh drapes unless they test the cache)."""
    from splatwear.config import Config

    c = Config()
    c.drape.cache = False
    return c
