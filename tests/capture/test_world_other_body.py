"""The world stage on a mannequin unlike the avatar: another anny body with a head, a garment band
hiding its torso, filmed from a camera ring that leans (a handheld phone orbit's did by 8°).

Measured on a phone clip (`bench capture --mannequins phenotype`, 117 posed frames): 709 of the
2114 orbited SfM points lay outside the garment masks, mostly on the mannequin's head; aligned
to a headless surface with a turn about up only, the build put the cameras at 0.68 × their true
distance with the garment 176° round. Here the same kind of points, made from a known body."""

from __future__ import annotations

import math

import numpy as np
import torch

from splatwear.capture.world import Similarity, rotation_onto_y


def _capture_of_another_body(seed: int):
    """(points in the capture frame (N, 3), on_garment (N,), cameras, the true similarity capture
    → this body's world): a heavier, female anny body's head, neck, torso and upper arms, the
    torso from 0.85 to 1.45 m inside a garment 12 mm off it, the ring of cameras leaning 8°."""
    from splatwear.body import Body
    from splatwear.capture.synth import orbit_cameras, random_similarity
    from splatwear.capture.world import ALIGN_PARTS, mannequin_surface
    from splatwear.config import BodyConfig, SynthCaptureConfig
    from splatwear.garment.geometry import triangle_normals
    from splatwear.garment.procedural import BodySurface
    from splatwear.garment.sampling import uniform_surface_sample

    rng = np.random.default_rng(seed)
    v, f = mannequin_surface(BodySurface(Body(BodyConfig(gender=0.1, weight=0.7))), ALIGN_PARTS)
    points, tri = uniform_surface_sample(v, f, 900, rng)
    on_garment = (points[:, 1] > 0.85) & (points[:, 1] < 1.45) & (np.abs(points[:, 0]) < 0.2)  # the torso under a tee
    points[on_garment] += 0.012 * triangle_normals(v, f)[tri[on_garment]]
    points += rng.normal(0, 0.002, points.shape)
    centre = v[np.unique(f)].mean(0)
    lean = Similarity(1.0, rotation_onto_y(np.array([math.sin(math.radians(8)), math.cos(math.radians(8)), 0.0])), np.zeros(3))
    lean.translation = centre - lean.rotation @ centre  # about the body's centre
    ring = [lean.camera(c) for c in orbit_cameras(torch.from_numpy(centre).float(), SynthCaptureConfig(views_per_ring=8), rng)]
    true = Similarity(*random_similarity(rng))  # this body's world → the capture frame
    return true.points(points), on_garment, [true.camera(c) for c in ring], true.inverse()


def test_a_mannequin_with_a_head_on_a_leaning_ring_is_placed_upright_at_its_size():
    from splatwear.body import Body
    from splatwear.capture.world import align_to_avatar
    from splatwear.config import CaptureBuildConfig
    from splatwear.garment.procedural import BodySurface

    points, on_garment, cameras, true = _capture_of_another_body(3)
    sim, report = align_to_avatar(points, cameras, BodySurface(Body()), CaptureBuildConfig(), on_garment=on_garment, garment_gap=0.012)
    error = true.inverse().then(sim)  # this body's world → the avatar's: near the identity
    tilt = math.degrees(math.acos(min(1.0, error.rotation[1, 1])))
    yaw = math.degrees(math.atan2(error.rotation[0, 2], error.rotation[2, 2]))
    # another body: the avatar is a little smaller (gender 0.5, weight 0.5), so a scale a few % off
    assert abs(error.scale - 1) < 0.06 and abs(yaw) < 5 and tilt < 2.5, (error.scale, yaw, tilt, report)
    assert abs(report["tilt_deg"] - 8) < 2.5  # what the ICP took off the ring's lean
