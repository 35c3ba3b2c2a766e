"""The mannequin's own body (splatwear/capture/mannequin.py): a synthetic capture on a heavier
anny body, aligned to the avatar, then its phenotype and similarity fitted to the mannequin points."""

from __future__ import annotations

import dataclasses
import json

import numpy as np


def test_heavier_mannequin_body_is_recovered(tmp_path):
    from splatwear.body import Body
    from splatwear.body.measure import measure_body
    from splatwear.capture.dataset import load_dataset
    from splatwear.capture.mannequin import estimate_mannequin
    from splatwear.capture.synth import synth_capture
    from splatwear.capture.trainer import inside_masks
    from splatwear.capture.world import align_to_avatar
    from splatwear.config import BodyConfig, CaptureBuildConfig, SynthCaptureConfig
    from splatwear.garment.procedural import BodySurface

    synth = SynthCaptureConfig(long_side=48, views_per_ring=4, rings=(-0.1, 0.2), supersample=1, points=1500, seed=1,
                               mannequin_body="weight=0.9")  # fmt: skip
    folder = synth_capture("singlet", tmp_path / "cap", synth, show_progress=False)
    data, truth = load_dataset(folder), json.loads((folder / "truth.json").read_text())
    points = data.points.float()
    on_garment = inside_masks(points, data.views, 0.5).numpy()
    config = CaptureBuildConfig()
    sim, _ = align_to_avatar(points.double().numpy(), [v.camera for v in data.views], BodySurface(Body()), config,
                             on_garment=on_garment, garment_gap=0.02)  # fmt: skip
    estimate = estimate_mannequin(sim.points(points.double().numpy())[~on_garment], BodyConfig(), config)

    assert estimate.accepted and estimate.rms_after < 0.5 * estimate.rms_before
    assert estimate.body.weight > 0.65  # the truth 0.9, the start 0.5
    true_body = dataclasses.replace(BodyConfig(), **{k: v for k, v in truth["mannequin"]["body"].items() if hasattr(BodyConfig, k)})
    chest = {name: measure_body(Body(c))["chest_cm"] for name, c in (("default", BodyConfig()), ("fit", estimate.body), ("truth", true_body))}
    assert abs(chest["fit"] - chest["truth"]) < 0.5 * abs(chest["default"] - chest["truth"]), chest
    assert abs(estimate.height_m - truth["mannequin"]["height_m"]) < 0.03  # measured +1.1 cm
    world_scale = estimate.refine.scale * sim.scale  # the true one: 1 / truth's dataset scale
    assert abs(world_scale * truth["scale"] - 1) < 0.02
    assert np.allclose(estimate.refine.rotation @ estimate.refine.rotation.T, np.eye(3))
