"""Capture frame → avatar world: similarities, up from the cameras, alignment to the mannequin."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from splatwear.capture.world import Similarity, rotation_onto_y, up_from_cameras
from splatwear.core import Camera
from splatwear.errors import SplatwearError


def _random_similarity(seed: int) -> Similarity:
    from splatwear.capture.synth import random_similarity

    return Similarity(*random_similarity(np.random.default_rng(seed)))


def test_similarity_matrix_inverse_and_composition():
    a, b = _random_similarity(1), _random_similarity(2)
    x = np.random.default_rng(0).normal(size=(20, 3))
    assert np.allclose(Similarity.from_matrix(a.matrix()).points(x), a.points(x))
    assert np.allclose(a.inverse().points(a.points(x)), x)
    assert np.allclose(a.then(b).points(x), b.points(a.points(x)))
    assert np.allclose(Similarity.from_dict(a.to_dict()).matrix(), a.matrix())
    shear = np.eye(4)
    shear[0, 1] = 0.5
    with pytest.raises(SplatwearError):
        Similarity.from_matrix(shear)
    with pytest.raises(SplatwearError):
        Similarity.from_matrix(np.diag([1.0, 1.0, -1.0, 1.0]))


def test_cameras_follow_the_similarity():
    sim = _random_similarity(3)
    cam = Camera.look_at((0.4, 0.3, 1.5), (0, 0, 0), 40, 30, fov_y_deg=50.0)
    x = torch.randn(30, 3, dtype=torch.float64) * 0.2
    uv, z = cam.project(x.float())
    uv2, z2 = sim.camera(cam).project(torch.from_numpy(sim.points(x.numpy())).float())
    assert torch.allclose(uv, uv2, atol=1e-3) and torch.allclose(z * sim.scale, z2, rtol=1e-4)


def test_up_from_an_orbit_in_any_frame():
    from splatwear.capture.synth import orbit_cameras
    from splatwear.config import SynthCaptureConfig

    cams = orbit_cameras(torch.zeros(3), SynthCaptureConfig(views_per_ring=8), np.random.default_rng(0))
    sim = _random_similarity(4)
    moved = [sim.camera(c) for c in cams]
    up = up_from_cameras(moved)
    assert math.degrees(math.acos(min(1.0, up @ sim.rotation[:, 1]))) < 2.0
    assert np.allclose(rotation_onto_y(up) @ up, [0, 1, 0])


@pytest.mark.parametrize("garment_only", [False, True])
def test_mannequin_points_align_back_onto_the_avatar(garment_only):
    from splatwear.body import Body
    from splatwear.capture.synth import orbit_cameras
    from splatwear.capture.world import align_to_avatar, mannequin_surface
    from splatwear.config import CaptureBuildConfig, SynthCaptureConfig
    from splatwear.garment.procedural import BodySurface
    from splatwear.garment.sampling import uniform_surface_sample

    surface = BodySurface(Body())
    mv, mf = mannequin_surface(surface)
    rng = np.random.default_rng(0)
    points, tri = uniform_surface_sample(mv, mf, 500, rng)
    points = points + rng.normal(0, 0.002, (500, 3))
    on_garment, gap = None, 0.0
    if garment_only:  # a garment 1 cm off the whole mannequin hides it
        from splatwear.garment.geometry import triangle_normals

        gap = 0.01
        points = points + gap * triangle_normals(mv, mf)[tri]
        on_garment = np.ones(len(points), dtype=bool)
    true = _random_similarity(5)
    centre = torch.from_numpy(mv[np.unique(mf)].mean(0)).float()
    cams = [true.camera(c) for c in orbit_cameras(centre, SynthCaptureConfig(views_per_ring=8), rng)]
    sim, report = align_to_avatar(true.points(points), cams, surface, CaptureBuildConfig(), on_garment=on_garment, garment_gap=gap)
    err = np.linalg.norm(true.then(sim).points(mv[np.unique(mf)]) - mv[np.unique(mf)], axis=1)
    assert err.mean() < (0.010 if garment_only else 0.005), (err.mean(), report)  # garment mode measured 7 mm here
    assert abs(report["scale"] * true.scale - 1) < 0.02


def test_few_mannequin_points_among_many_garment_points_do_not_set_the_scale():
    """A video capture of a tee (SfM: 1758 points in the garment masks, 345 outside them, most of
    those stray points off the textureless mannequin) came out at half size inside the body: the
    345 were aligned alone, by an ICP that fits the scale and shrinks onto the surface. Now a
    handful of mannequin points does not outvote the garment's (``world_min_mannequin_fraction``),
    and the scale is chosen by the residual relative to itself."""
    from splatwear.body import Body
    from splatwear.body.parts import part_index
    from splatwear.capture.synth import orbit_cameras
    from splatwear.capture.world import align_to_avatar, mannequin_surface
    from splatwear.config import CaptureBuildConfig, SynthCaptureConfig
    from splatwear.garment.geometry import triangle_normals
    from splatwear.garment.procedural import BodySurface
    from splatwear.garment.sampling import uniform_surface_sample

    surface = BodySurface(Body())
    mv, mf = mannequin_surface(surface)
    parts = surface.outer_triangle_part[np.isin(surface.outer_triangle_part, [part_index(p) for p in ("torso", "neck", "upperarm_l", "upperarm_r")])]
    torso = mf[parts == part_index("torso")]
    rng = np.random.default_rng(1)
    garment, tri = uniform_surface_sample(mv, torso, 1500, rng)
    garment = garment + 0.012 * triangle_normals(mv, torso)[tri] + rng.normal(0, 0.003, (1500, 3))
    neck_arms = uniform_surface_sample(mv, mf[parts != part_index("torso")], 100, rng)[0]
    centre = mv[np.unique(mf)].mean(0)
    strays = centre + rng.uniform(-0.4, 0.4, (245, 3))  # off the mannequin: what SfM made of its plain surface
    points = np.concatenate([garment, neck_arms, strays])
    on_garment = np.r_[np.ones(1500, bool), np.zeros(345, bool)]
    true = _random_similarity(7)
    cams = [true.camera(c) for c in orbit_cameras(torch.from_numpy(centre).float(), SynthCaptureConfig(views_per_ring=8), rng)]
    sim, report = align_to_avatar(true.points(points), cams, surface, CaptureBuildConfig(), on_garment=on_garment, garment_gap=0.012)
    assert abs(report["scale"] * true.scale - 1) < 0.05, report
    err = np.linalg.norm(true.then(sim).points(mv[np.unique(mf)]) - mv[np.unique(mf)], axis=1)
    assert err.mean() < 0.02, (err.mean(), report)
    old_rule = CaptureBuildConfig(world_min_mannequin_fraction=0.0)  # the 345 alone, as before
    _, before = align_to_avatar(true.points(points), cams, surface, old_rule, on_garment=on_garment, garment_gap=0.012)
    assert abs(before["scale"] * true.scale - 1) > abs(report["scale"] * true.scale - 1)


def test_a_rooms_points_are_left_out_of_the_alignment():
    """A video's SfM points lie on the room as well (walls, floor: the geometry masks' object
    leaves them out); the world stage aligned them to the mannequin too, and a room clip's
    cameras came out 8 cm from the axis instead of 0.9 m. The build now aligns only the points
    on what the cameras orbit (``build._orbited_points``, the masks' object rule)."""
    from types import SimpleNamespace

    from scipy.spatial import cKDTree

    from splatwear.body import Body
    from splatwear.capture.build import _orbited_points
    from splatwear.capture.synth import orbit_cameras
    from splatwear.capture.world import align_to_avatar, mannequin_surface
    from splatwear.config import CaptureBuildConfig, Config, SynthCaptureConfig
    from splatwear.garment.geometry import triangle_normals
    from splatwear.garment.procedural import BodySurface
    from splatwear.garment.sampling import uniform_surface_sample

    surface = BodySurface(Body())
    mv, mf = mannequin_surface(surface)
    rng = np.random.default_rng(2)
    body, tri = uniform_surface_sample(mv, mf, 400, rng)
    garment = np.arange(400) < 250  # the first 250: a garment 12 mm off the mannequin
    body[garment] += 0.012 * triangle_normals(mv, mf)[tri[garment]]
    body += rng.normal(0, 0.002, body.shape)
    centre = mv[np.unique(mf)].mean(0)
    walls = np.c_[rng.choice([-1.6, 1.6], 450), rng.uniform(0, 2.5, 450), rng.uniform(-1.6, 1.6, 450)]
    walls[::2, [0, 2]] = walls[::2, [2, 0]]  # half on the other pair of walls
    floor = np.c_[rng.uniform(-1.6, 1.6, 200), np.zeros(200), rng.uniform(-1.6, 1.6, 200)]
    points = np.concatenate([body, walls, floor])
    true = _random_similarity(8)
    cams = [true.camera(c) for c in orbit_cameras(torch.from_numpy(centre).float(), SynthCaptureConfig(views_per_ring=8), rng)]
    dataset = SimpleNamespace(views=[SimpleNamespace(camera=c) for c in cams], points=torch.from_numpy(true.points(points)).float(),
                              point_track_lengths=None)  # fmt: skip
    kept = _orbited_points(dataset, Config()).double().numpy()
    index = cKDTree(true.points(points)).query(kept)[1]
    assert set(index) <= set(range(400)) and len(index) > 0.95 * 400  # the garment and mannequin, no wall or floor
    on_garment = garment[index]
    sim, report = align_to_avatar(kept, cams, surface, CaptureBuildConfig(), on_garment=on_garment, garment_gap=0.012)
    assert abs(report["scale"] * true.scale - 1) < 0.03, report
    _, everything = align_to_avatar(true.points(points), cams, surface, CaptureBuildConfig(), on_garment=np.r_[garment, np.zeros(650, bool)],
                                    garment_gap=0.012)  # fmt: skip
    assert abs(everything["scale"] * true.scale - 1) > 0.2  # the room pulled in: what the build did before
