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


TINY_GAUSSIANS = 3000
TINY_BODY_GAUSSIANS = 6000


@pytest.fixture(scope="session")
def tiny_scene():
    """The anny body in two small procedural garments (TINY_GAUSSIANS each) with TINY_BODY_GAUSSIANS
    body Gaussians, so a session frame costs tens of milliseconds on the CPU:
    (body, {name: Garment} singlet and bad_books, (body GaussianSet, Binding))."""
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


@pytest.fixture(scope="session")
def tiny_jeans(tiny_scene):
    """The sample jeans' cut on :func:`tiny_scene`'s body at tiny scale (1000 vertices,
    TINY_GAUSSIANS Gaussians): a bottom, held at the waist."""
    from splatwear.garment import WARDROBE, make_garment

    item = next(i for i in WARDROBE if i.name == "jeans")
    return make_garment(tiny_scene[0], item.kind, item.pattern, n_gaussians=TINY_GAUSSIANS, name="jeans", target_vertices=1000, seed=item.seed)


@pytest.fixture(scope="session")
def tiny_garment_paths(tiny_scene, tmp_path_factory):
    """The two garments of :func:`tiny_scene` saved as ``.garment`` folders: [singlet, bad_books] paths."""
    from splatwear.garment import save_garment

    _, garments, _ = tiny_scene
    root = tmp_path_factory.mktemp("garments")
    return [str(save_garment(garments[n], root / f"{n}.garment")) for n in ("singlet", "bad_books")]
