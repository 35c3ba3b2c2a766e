"""The waist attachment (garments held by the waist) on a synthetic pelvis and two legs: trousers
through a fast squat, the waistband's slip against the body surface, the legs' collisions, the
launch modes, and the input checks."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from splatwear.config import SimConfig
from splatwear.errors import SplatwearError
from splatwear.sim import ClothSolver
from splatwear.sim.model import waistband
from cloth_scenes import LEG_JOINTS, CapsuleSet, cylinder, leg_capsules, squat_joints, trousers_mesh

wp = pytest.importorskip("warp")

REST = torch.tensor(LEG_JOINTS, dtype=torch.float32)


def _squat_run(solver, squats: int = 2, frames: int = 24):
    """20 frames standing, then ``squats`` squats of ``frames`` frames (24: 0.6 s, down 30 cm and
    up). Per frame after the settling: (max slip along the surface m, max lift off it m, band
    height above the pelvis joint m, tunnel fraction)."""
    for _ in range(20):
        solver.step(REST, REST)
    joints = squat_joints(frames)
    top = waistband(*solver.model.rest_meshes[0], "trousers")
    rows = []
    for _ in range(squats):
        for start, end in zip(joints[:-1], joints[1:]):
            solver.step(start, end)
            along, out = solver.waist_slip()
            band_y = float(solver.positions[top, 1].mean()) - float(end[0, 1])
            rows.append((float(along.max()), float(out.max()), band_y, solver.tunnel_fraction(end)))
    return np.array(rows)


def test_waist_holds_trousers_through_a_fast_squat():
    vertices, triangles = trousers_mesh()
    rest_band = float(vertices[waistband(vertices, triangles, "t"), 1].mean()) - LEG_JOINTS[0, 1]
    held = ClothSolver([(vertices, triangles, {"held_by": "waist"})], leg_capsules(), SimConfig(), "cpu", rest_joints=REST)
    assert len(held.model.waist_particles) == 32  # the waist ring, not a hem
    rows = _squat_run(held)
    assert held.rollbacks == 0
    cfg = held.config
    assert rows[:, 0].max() <= 0.03, f"waistband slipped {rows[:, 0].max() * 100:.1f} cm along the body"  # issue 31's target (1.5 cm measured)
    assert rows[:, 1].max() <= cfg.waist_gap + 1e-3  # never lifted off past its gap
    assert np.abs(rows[:, 2] - rest_band).max() <= 0.03  # the band rides with the pelvis (30 cm down and up)
    assert rows[:, 3].mean() <= 0.001  # legs and crotch: ≤ 0.1 % of the particles inside a capsule (0.01 % measured)
    assert rows[:, 3].max() <= 0.002  # at the deepest point 2 particles (0.2 %), pinched between thigh and shin behind the knees
    # The same trousers hung like a top (no waist attachment) slide off the legs.
    loose = ClothSolver([(vertices, triangles, {})], leg_capsules(), SimConfig(), "cpu", rest_joints=REST)
    assert len(loose.model.waist_particles) == 0
    for _ in range(20):
        loose.step(REST, REST)
    assert float(loose.positions[:, 1].max()) < LEG_JOINTS[0, 1] - 0.2


def _legs_together(frames: int, angle: float = 0.09, amplitude: float = 0.5) -> list[torch.Tensor]:
    """Both thighs swung in about the hips by ``angle`` rad (0.09: the knee capsules' surfaces
    3 mm apart, less than two layers of cloth with their collision thickness), the shins parallel below them, while the legs scissor ±``amplitude`` rad
    forward and back (passing each other at up to 5 m/s)."""
    out = []
    for k in range(frames + 1):
        j = LEG_JOINTS.copy()
        w = np.sin(2 * np.pi * k / frames)
        for side, (hip, knee, ankle) in ((1.0, (2, 4, 6)), (-1.0, (3, 5, 7))):
            swing, inward = side * amplitude * w, angle * min(1.0, 2.0 * k / frames)
            rx = np.array([[1, 0, 0], [0, np.cos(swing), -np.sin(swing)], [0, np.sin(swing), np.cos(swing)]])
            rz = np.array([[np.cos(inward), side * np.sin(inward), 0], [-side * np.sin(inward), np.cos(inward), 0], [0, 0, 1]])
            j[knee] = j[hip] + rz @ rx @ (LEG_JOINTS[knee] - LEG_JOINTS[hip])
            j[ankle] = j[knee] + rx @ (LEG_JOINTS[ankle] - LEG_JOINTS[knee])  # the shins stay as far apart as the knees
        out.append(torch.tensor(j, dtype=torch.float32))
    return out


def test_crotch_does_not_tunnel_with_the_legs_together():
    vertices, triangles = trousers_mesh()
    solver = ClothSolver([(vertices, triangles, {"held_by": "waist"})], leg_capsules(), SimConfig(), "cpu", rest_joints=REST)
    for _ in range(10):
        solver.step(REST, REST)
    joints = _legs_together(40)
    knees = joints[20][4, 0] - joints[20][5, 0]
    assert knees < 0.103  # the knees' axes 10.3 cm apart: their capsules' (5 cm radius) surfaces 3 mm
    tunnel = []
    for start, end in zip(joints[:-1], joints[1:]):
        solver.step(start, end)
        tunnel.append(solver.tunnel_fraction(end))
    assert solver.rollbacks == 0
    assert max(tunnel) <= 0.001, f"{max(tunnel):.2%} of the particles inside a capsule"


def test_skirt_swings_between_the_legs_without_catching():
    """A knee-length A-line tube held at the waist, legs scissoring: no particle inside a leg
    capsule, and the hem stays outside the legs (none caught in the gap between the thighs)."""
    cone, triangles = cylinder(0.16, 0.5, 48, 16, centre=(0.0, 0.77, 0.0))
    flare = 1.0 + 0.6 * (1.02 - cone[:, 1]) / 0.5
    cone[:, [0, 2]] *= flare[:, None]
    cone[:, 2] *= 0.85
    solver = ClothSolver([(cone, triangles, {"held_by": "waist"})], leg_capsules(), SimConfig(), "cpu", rest_joints=REST)
    assert np.isclose(cone[waistband(cone, triangles, "skirt"), 1], 1.02).all()
    joints = _legs_together(30, angle=0.0)
    for _ in range(2):
        for start, end in zip(joints[:-1], joints[1:]):
            solver.step(start, end)
            assert solver.tunnel_fraction(end) == 0.0
    assert solver.rollbacks == 0
    x = solver.positions.numpy()
    between = (np.abs(x[:, 0]) < 0.02) & (x[:, 1] < 0.8) & (np.abs(x[:, 2]) < 0.05)
    assert between.sum() == 0


def test_launch_modes_agree_with_two_waist_garments():
    """Leggings inside looser trousers, both held by the waist: one or two threads (the waist
    ranges cut between the shares), graphs or plain launches, give the same positions."""
    inner = trousers_mesh(ease=0.008)
    outer = trousers_mesh(ease=0.02)
    garments = [(*inner, {"held_by": "waist"}), (*outer, {"held_by": "waist"})]
    joints = squat_joints(8)
    results = []
    for overrides in ({}, {"cpu_threads": 1}, {"graph_capture": False}):
        solver = ClothSolver(garments, leg_capsules(), SimConfig(**overrides), "cpu", rest_joints=REST)
        assert len(solver.model.waist_particles) == 64
        for start, end in zip(joints[:-1], joints[1:]):
            solver.step(start, end)
        results.append((solver.positions.clone(), solver.thread_shares))
    assert results[0][1] is not None and results[1][1] is not None  # the outfit is split on two threads
    for positions, _ in results[1:]:
        assert torch.equal(positions, results[0][0])


def test_layer_springs_spare_the_outer_waistband():
    """The garment beneath does not push a bottom's waistband off its anchors: the band's own
    particles (``waist_spring_free`` 0), or those within a distance of it, get no layer spring;
    < 0 spares none. An inner garment's band has no spring anyway (garment 0)."""
    inner, outer = trousers_mesh(ease=0.008), trousers_mesh(ease=0.02)
    model = ClothSolver([(*inner, {"held_by": "waist"}), (*outer, {"held_by": "waist"})], leg_capsules(), SimConfig(), "cpu", rest_joints=REST).model
    radius, first = SimConfig().layer_search_radius, model.garment_slices[1].start
    band = model.waist_particles[model.waist_particles >= first] - first
    spared = model.layer_topology(radius, 0.0)["spared"]
    assert len(band) == 32 and np.flatnonzero(spared).tolist() == band.tolist()
    wider = model.layer_topology(radius, 0.04)["spared"]  # and the next ring (3.2 cm below)
    assert (wider >= spared).all() and wider.sum() == 2 * spared.sum()
    assert not model.layer_topology(radius, -1.0)["spared"].any()


def test_waist_input_checks():
    vertices, triangles = trousers_mesh()
    with pytest.raises(SplatwearError, match="held_by must be one of"):
        ClothSolver([(vertices, triangles, {"held_by": "hips"})], leg_capsules(), SimConfig(), "cpu", rest_joints=REST)
    for bad in ({"waist_slip": -0.01}, {"capsule_travel_holds": ("hips",)}):
        with pytest.raises(SplatwearError, match="waist_slip|capsule_travel_holds"):
            ClothSolver([(vertices, triangles, {"held_by": "waist"})], leg_capsules(), SimConfig(**bad), "cpu", rest_joints=REST)
    closed = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 1], [1, 3, 2]])
    with pytest.raises(SplatwearError, match="no boundary"):
        waistband(np.eye(4, 3), closed, "a ball")
    named_otherwise = CapsuleSet.of([(0, 1), (2, 4), (3, 5)], [(0.11, 0.10), (0.075, 0.05), (0.075, 0.05)])
    with pytest.raises(SplatwearError, match="waist capsules"):
        ClothSolver([(vertices, triangles, {"held_by": "waist"})], named_otherwise, SimConfig(), "cpu", rest_joints=REST)
