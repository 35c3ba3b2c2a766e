"""Draping a garment made on one body onto another (splatwear.garment.drape)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from tests.garment import _drape_scene as scene


def test_body_record_round_trip_and_old_assets_default():
    from splatwear.config import BodyConfig
    from splatwear.garment.drape import body_record, garment_body_config, same_body

    g = scene.tee()
    assert g.meta["body"] == body_record(scene.body(0).config)  # make_garment records its body
    assert same_body(garment_body_config(g), scene.body(0).config)
    old = type(g)(**{**g.__dict__, "meta": {k: v for k, v in g.meta.items() if k != "body"}})
    assert same_body(garment_body_config(old), BodyConfig())
    assert not same_body(BodyConfig(weight=0.6), BodyConfig())
    assert same_body(BodyConfig(always_visible=("head",)), BodyConfig())  # visibility is not shape


def test_drape_onto_a_larger_body_leaves_no_vertex_inside_and_no_rollback():
    from splatwear.garment import validate_garment
    from splatwear.garment.drape import body_record, drape_garment
    from splatwear.garment.procedural import BodySurface

    target = scene.body(2)
    draped, result = drape_garment(scene.tee(), target, scene.config(), source=scene.body(0))
    assert result.rollbacks == 0 and not result.cached
    sd = BodySurface(target).signed_distance(draped.vertices.numpy().astype(np.float64))[0]
    assert sd.min() >= 0.0  # every cloth vertex outside the target's skin
    moved = np.linalg.norm(draped.vertices.numpy() - scene.tee().vertices.numpy(), axis=1)
    assert np.median(moved) > 1e-3  # the cloth did move with the growing body
    validate_garment(draped)  # the Gaussians still sit on the (new) rest mesh
    assert draped.meta["body"] == body_record(target.config) and draped.meta["draped_from"] == body_record(scene.body(0).config)


def test_a_bottom_is_held_by_its_waistband_while_draped():
    """Trousers (held by the waist) draped onto a larger body stay at the waist, as in the walk:
    unheld, the 2 s of draping let them slide down the legs and off the feet."""
    from splatwear.garment import make_garment
    from splatwear.garment.drape import drape_garment
    from splatwear.garment.fitmap import fit_map
    from splatwear.garment.procedural import BodySurface

    trousers = make_garment(scene.body(0), "trousers", n_gaussians=500, target_vertices=600)
    assert trousers.held_by == "waist"
    target = scene.body(1)
    draped, result = drape_garment(trousers, target, scene.config(), source=scene.body(0))
    assert result.rollbacks == 0
    top = lambda v: float(np.asarray(v)[:, 1].max())  # noqa: E731 - the waistband's height, m
    assert abs(top(draped.vertices) - top(trousers.vertices)) < 0.03
    assert BodySurface(target).signed_distance(draped.vertices.numpy().astype(np.float64))[0].min() >= 0.0
    assert "hips" in fit_map(trousers, draped.vertices.numpy(), target, scene.config()).regions  # still round the hips


def test_draped_rest_shape_is_cached_per_body(tmp_path, monkeypatch):
    from splatwear.garment.drape import drape_garment

    monkeypatch.setenv("SPLATWEAR_CACHE", str(tmp_path))
    config = scene.config()
    config.drape.cache = True
    config.drape.settle_seconds = 0.25
    first, r1 = drape_garment(scene.tee(), scene.body(1), config, source=scene.body(0))
    second, r2 = drape_garment(scene.tee(), scene.body(1), config, source=scene.body(0))
    assert not r1.cached and r2.cached and r2.rollbacks == r1.rollbacks
    assert torch.equal(first.vertices, second.vertices)
    assert len(list((tmp_path / "drape").glob("*.npz"))) == 1
    third, r3 = drape_garment(scene.tee(), scene.body(2), config, source=scene.body(0))
    assert not r3.cached and not torch.equal(third.vertices, first.vertices)


def test_wear_on_keeps_a_garment_on_its_own_body_and_refuses_one_far_too_small():
    from splatwear.errors import SplatwearError
    from splatwear.garment.drape import wear_on

    g = scene.tee()
    assert wear_on(g, scene.body(0), scene.config()) is g
    with pytest.raises(SplatwearError, match="chest girth is too small"):
        wear_on(g, scene.body(3), scene.config())


def test_solver_capsule_radii_can_change_between_steps():
    from splatwear.errors import SplatwearError
    from splatwear.sim import ClothSolver

    b = scene.body(0)
    solver = ClothSolver([scene.tee()], b.capsules, device="cpu", rest_joints=b.rest_joints)
    bigger = (b.capsules.radius_a * 1.3, b.capsules.radius_b * 1.3)
    solver.set_capsule_radii(*bigger)
    inside_at_once = np.mean(solver.capsule_depths(b.rest_joints) < 0)  # depths against the new radii
    for _ in range(20):
        solver.step(b.rest_joints, b.rest_joints)
    inside_after = np.mean(solver.capsule_depths(b.rest_joints) < 0)
    assert inside_at_once > 0.2 and inside_after < inside_at_once / 3  # the cloth moved out of the grown capsules
    with pytest.raises(SplatwearError, match="capsule radii"):
        solver.set_capsule_radii(bigger[0][:-1], bigger[1])


@pytest.mark.slow  # the shared tiny scene and a session: ~80 s alone
def test_a_session_drapes_a_garment_path_made_on_another_body(tiny_scene, tiny_garment_paths, tmp_path, monkeypatch):
    from splatwear.garment import save_garment
    from splatwear.garment.drape import body_record
    from splatwear.tryon import Session

    monkeypatch.setenv("SPLATWEAR_CACHE", str(tmp_path / "cache"))
    body, _, body_gs = tiny_scene
    other = save_garment(scene.tee(), tmp_path / "slim_tee.garment")  # made on the slim body(0)
    session = Session(body, [tiny_garment_paths[0], str(other)], None, scene.config(), "cpu", body_gaussians=body_gs)
    own, draped = session.garments
    assert "draped_from" not in own.meta  # made on this body: worn as it is
    assert draped.meta["draped_from"] == body_record(scene.body(0).config) and draped.meta["body"] == body_record(body.config)
    assert not np.allclose(draped.vertices.numpy(), scene.tee().vertices.numpy())
    frame = session.step()
    assert np.isfinite(frame.image).all()
