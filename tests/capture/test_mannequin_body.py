"""The mannequin's own body (splatwear/capture/mannequin.py): a synthetic capture on a heavier
anny body, aligned to the avatar, then its phenotype and similarity fitted to the mannequin points."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest


@pytest.fixture(scope="module")
def estimates(tmp_path_factory):
    """mannequin_body → (estimate, the alignment's similarity, truth.json, (points, on_garment)) on a test-size capture."""
    return {body: _estimate(tmp_path_factory.mktemp("mannequin"), body) for body in ("weight=0.9", "")}


def _estimate(root, mannequin_body: str):
    from splatwear.body import Body
    from splatwear.capture.dataset import load_dataset
    from splatwear.capture.mannequin import estimate_mannequin
    from splatwear.capture.synth import synth_capture
    from splatwear.capture.trainer import inside_masks
    from splatwear.capture.world import align_to_avatar
    from splatwear.config import BodyConfig, CaptureBuildConfig, SynthCaptureConfig
    from splatwear.garment.procedural import BodySurface

    synth = SynthCaptureConfig(long_side=48, views_per_ring=4, rings=(-0.1, 0.2), supersample=1, points=1500, seed=1,
                               mannequin_body=mannequin_body)  # fmt: skip
    folder = synth_capture("singlet", root / "cap", synth, show_progress=False)
    data, truth = load_dataset(folder), json.loads((folder / "truth.json").read_text())
    points = data.points.float()
    on_garment = inside_masks(points, data.views, 0.5).numpy()
    config = CaptureBuildConfig(world_yaw_starts=4, world_scale_refinements=1)  # fewer ICP starts: the test's time
    sim, _ = align_to_avatar(points.double().numpy(), [v.camera for v in data.views], BodySurface(Body()), config,
                             on_garment=on_garment, garment_gap=0.02)  # fmt: skip
    return estimate_mannequin(sim.points(points.double().numpy())[~on_garment], BodyConfig(), config), sim, truth, (points, on_garment)


def test_heavier_mannequin_body_is_recovered(estimates):
    from splatwear.body import Body
    from splatwear.body.measure import measure_body
    from splatwear.config import BodyConfig

    estimate, sim, truth, _ = estimates["weight=0.9"]
    assert estimate.accepted and estimate.rms_after < 0.85 * estimate.rms_start < 0.5 * estimate.rms_before  # measured 2.6, 3.4, 16.3 mm
    assert estimate.body.weight > 0.65  # the truth 0.9, the start 0.5
    true_body = dataclasses.replace(BodyConfig(), **{k: v for k, v in truth["mannequin"]["body"].items() if hasattr(BodyConfig, k)})
    chest = {name: measure_body(Body(c))["chest_cm"] for name, c in (("default", BodyConfig()), ("fit", estimate.body), ("truth", true_body))}
    assert abs(chest["fit"] - chest["truth"]) < 0.5 * abs(chest["default"] - chest["truth"]), chest
    assert abs(estimate.height_m - truth["mannequin"]["height_m"]) < 0.03  # measured +1.1 cm
    world_scale = estimate.refine.scale * sim.scale  # the true one: 1 / truth's dataset scale
    assert abs(world_scale * truth["scale"] - 1) < 0.02
    assert np.allclose(estimate.refine.rotation @ estimate.refine.rotation.T, np.eye(3))


def test_the_avatars_own_body_is_kept_and_the_scale_refined(estimates):
    """A mannequin of the avatar's body: the fitted phenotype is no better than the avatar's by
    the margin (not accepted, so no drape), while the refined similarity still corrects the
    alignment's scale (measured, over the truth's: 1.136 → 1.000 with the test's 4 ICP starts)."""
    from splatwear.config import BodyConfig

    estimate, sim, truth, _ = estimates[""]
    assert not estimate.accepted and estimate.rms_start < 0.5 * estimate.rms_before
    assert abs(estimate.refine.scale * sim.scale * truth["scale"] - 1) < 0.02
    assert abs(sim.scale * truth["scale"] - 1) > abs(estimate.refine.scale * sim.scale * truth["scale"] - 1)
    assert estimate.body.weight == pytest.approx(BodyConfig().weight, abs=0.05)


def test_the_garment_records_the_accepted_body(estimates):
    """capture build's meta["body"]: the mannequin's fitted body when accepted (the session
    drapes from it, garment_body_config reads it back), else the avatar's."""
    from types import SimpleNamespace

    from splatwear.capture.build import _made_on
    from splatwear.config import BodyConfig
    from splatwear.garment.drape import body_record, garment_body_config, same_body

    for name, estimate in ((name, e[0]) for name, e in estimates.items()):
        world = {"mannequin": estimate.report() | {"body": body_record(estimate.body)}}
        made_on = garment_body_config(SimpleNamespace(meta={"body": _made_on(world, SimpleNamespace(config=BodyConfig()))}))
        assert same_body(made_on, estimate.body if estimate.accepted else BodyConfig()), name
    assert not same_body(garment_body_config(SimpleNamespace(meta={"body": body_record(estimates["weight=0.9"][0].body)})), BodyConfig())


def test_the_world_stage_keeps_the_refined_similarity_when_the_body_is_not_accepted(estimates):
    """capture build's world stage applies the similarity refined on the avatar's body even when
    the fitted body is not accepted (before, it kept the alignment's scale then: 1.136 × the
    truth on this capture)."""
    from splatwear.capture.build import _mannequin_body
    from splatwear.config import Config

    _, sim, truth, (points, on_garment) = estimates[""]
    refined, record = _mannequin_body(sim, points.double().numpy()[~on_garment], Config(), None)
    assert not record["accepted"]
    assert abs(refined.scale * truth["scale"] - 1) < 0.02 < abs(sim.scale * truth["scale"] - 1)
