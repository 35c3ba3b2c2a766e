"""ClothSolver behaviour on synthetic scenes (no body needed): settling, determinism, rollback, layers."""

from __future__ import annotations

import threading

import numpy as np
import pytest
import torch

from splatwear.config import SimConfig
from splatwear.errors import SplatwearError
from splatwear.sim import ClothSolver, SimulationWarning
from cloth_scenes import cylinder, sleeve_scene, square_on_capsule_scene

wp = pytest.importorskip("warp")


def _run(solver, joints, frames):
    for _ in range(frames):
        solver.step(joints, joints)
    return solver.positions.clone()


def test_square_settles_on_capsule(device):
    garments, capsules, joints = square_on_capsule_scene(n=16)
    solver = ClothSolver(garments, capsules, SimConfig(), device, rest_joints=joints)
    _run(solver, joints, 60)  # 1.5 s
    depth = solver.capsule_depths(joints)
    assert solver.rollbacks == 0
    assert depth.min() >= 0.0, f"a particle is {-depth.min() * 1000:.1f} mm inside the capsule (deeper than the thickness)"
    assert depth.min() < 2 * solver.config.collision_thickness  # it rests on the capsule, not above it
    assert solver.tunnel_fraction(joints) == 0.0
    assert solver.stretch() <= 0.05
    y = solver.positions[:, 1].cpu().numpy()
    assert y.min() < 1.0  # the sides draped down past the capsule's axis (y = 1)


def test_particles_starting_inside_are_pushed_out_smoothly():
    # a sleeve of radius 6 cm on an arm tapering from 8 to 4 cm: a third of it starts up to 1.3 cm inside
    garments, capsules, joints = sleeve_scene(layers=1, around=24, rows=8, arm_radii=(0.08, 0.04))
    solver = ClothSolver(garments, capsules, SimConfig(), "cpu", rest_joints=joints)
    assert (solver.capsule_depths(joints) < -0.005).mean() > 0.2
    top_speed = 0.0
    for _ in range(40):
        solver.step(joints, joints)
        top_speed = max(top_speed, float(solver.speeds().max()))
    assert solver.rollbacks == 0
    limit = solver.config.max_depenetration * solver.config.substeps / solver.config.dt
    assert top_speed < 2 * limit, f"push-out exploded: {top_speed:.2f} m/s"
    assert solver.capsule_depths(joints).min() >= 0.0
    assert torch.isfinite(solver.positions).all()


def test_runs_are_deterministic_and_launch_modes_agree():
    garments, capsules, joints = sleeve_scene(layers=2, around=16, rows=6)
    moving = joints + torch.tensor([0.0, 0.03, 0.0])
    results = []
    for overrides in ({}, {}, {"graph_capture": False}, {"color_launches": "per_color"}, {"cpu_threads": 1}):
        solver = ClothSolver(garments, capsules, SimConfig(**overrides), "cpu", rest_joints=joints)
        for f in range(12):
            solver.step(joints if f % 2 else moving, moving if f % 2 else joints)
        results.append(solver.positions.clone())
    for other in results[1:]:
        assert torch.equal(results[0], other)


def _dense_inner_sleeves():
    """Three sleeves whose innermost one has as many particles as the other two together."""
    garments, capsules, joints = sleeve_scene(layers=3, around=16, rows=6)
    v, f = cylinder(0.06, 0.5, 44, 6)
    garments[0] = (np.stack([v[:, 1], -v[:, 0] + 1.0, v[:, 2]], axis=1), f, {})
    return garments, capsules, joints


@pytest.mark.parametrize("scene, shares", [
    (lambda: sleeve_scene(layers=3, around=16, rows=6), (["garment 0", "garment 1"], ["garment 2"])),  # 16 + 20 | 24 particles a ring
    (_dense_inner_sleeves, (["garment 0"], ["garment 1", "garment 2"])),  # the outer share's first garment reads the record, the next live
])
def test_two_thread_frames_equal_one_thread_frames(scene, shares):
    garments, capsules, joints = scene()
    moving = joints + torch.tensor([0.0, 0.03, 0.0])
    for springs in (True, False):
        results = []
        for threads in (2, 1, "switched"):  # "switched": 2 and 1 by turns, set between steps (as a session does)
            solver = ClothSolver(garments, capsules, SimConfig(layer_springs=springs, cpu_threads=1 if threads == 1 else 2), "cpu", rest_joints=joints)
            assert solver.thread_shares == shares
            for f in range(8):
                if threads == "switched":
                    solver.cpu_threads = 1 + f % 2
                solver.step(joints if f % 2 else moving, moving if f % 2 else joints)
            results.append(solver.positions.clone())
        assert torch.equal(results[0], results[1]) and torch.equal(results[0], results[2])
        assert (results[0] - torch.as_tensor(np.concatenate([g[0] for g in garments]), dtype=torch.float32)).abs().max() > 1e-3  # it moved


@pytest.mark.parametrize("split_balance", [0.65, 0.55])  # the outfit split in two shares, and kept on one thread (best cut 60 %)
def test_work_beside_the_substeps_runs_on_the_second_thread_and_changes_nothing(split_balance):
    garments, capsules, joints = sleeve_scene(layers=3, around=16, rows=6)
    moving = joints + torch.tensor([0.0, 0.03, 0.0])
    results, ran_on = [], []
    for threads in (2, 1):
        solver = ClothSolver(garments, capsules, SimConfig(cpu_threads=threads, split_balance=split_balance), "cpu", rest_joints=joints)
        assert (solver.thread_shares is None) == (split_balance == 0.55)
        for f in range(4):
            solver.step(joints if f % 2 else moving, moving if f % 2 else joints, beside=lambda: ran_on.append((threads, threading.current_thread().name)))
        results.append(solver.positions.clone())
    assert torch.equal(results[0], results[1])
    assert [t for t, _ in ran_on] == [2] * 4 + [1] * 4  # once a step, done when it returns
    assert all(name.startswith("splatwear-sim") for t, name in ran_on if t == 2)
    assert all(name == threading.current_thread().name for t, name in ran_on if t == 1)

    def fails():
        raise ValueError("beside failed")

    with pytest.raises(ValueError, match="beside failed"):  # its error reaches the caller
        solver.step(joints, joints, beside=fails)


def test_unbalanced_outfits_keep_the_substeps_on_one_thread_and_bad_joints_still_raise():
    garments, capsules, joints = sleeve_scene(layers=3, around=16, rows=6)
    assert ClothSolver(garments, capsules, SimConfig(split_balance=0.55), "cpu", rest_joints=joints).thread_shares is None  # best cut: 60 %
    assert ClothSolver(garments[:1], capsules, SimConfig(), "cpu", rest_joints=joints).thread_shares is None
    solver = ClothSolver(garments, capsules, SimConfig(), "cpu", rest_joints=joints)
    for _ in range(3):
        solver.step(joints, joints)
    assert any(t.name.startswith("splatwear-sim") for t in threading.enumerate())  # the second thread ran
    with pytest.raises(SplatwearError, match="joints must be"):  # raised while the layer query is in flight
        solver.step(joints, joints[:-1])
    reference = ClothSolver(garments, capsules, SimConfig(cpu_threads=1), "cpu", rest_joints=joints)
    for _ in range(4):
        reference.step(joints, joints)
    solver.step(joints, joints)
    assert torch.equal(solver.positions, reference.positions)
    with pytest.raises(SplatwearError, match="cpu_threads"):
        ClothSolver(garments, capsules, SimConfig(cpu_threads=3), "cpu", rest_joints=joints)
    with pytest.raises(SplatwearError, match="split_balance"):
        ClothSolver(garments, capsules, SimConfig(split_balance=0.4), "cpu", rest_joints=joints)


def test_reset_restores_rest_state():
    garments, capsules, joints = square_on_capsule_scene(n=8)
    solver = ClothSolver(garments, capsules, SimConfig(), "cpu", rest_joints=joints)
    rest = solver.positions.clone()
    first = _run(solver, joints, 5)
    solver.reset()
    assert torch.equal(solver.positions, rest) and solver.speeds().max() == 0.0
    assert torch.equal(_run(solver, joints, 5), first)


def test_positions_are_a_stable_view_in_vertex_order():
    garments, capsules, joints = sleeve_scene(layers=2, around=12, rows=4)
    solver = ClothSolver(garments, capsules, SimConfig(), "cpu", rest_joints=joints)
    rest = np.concatenate([g[0] for g in garments])
    np.testing.assert_allclose(solver.positions.numpy(), rest, atol=1e-6)  # garments' own vertex order
    out = solver.step(joints, joints)
    assert out is solver.positions and out.shape == (solver.num_particles, 3)
    assert out.data_ptr() == solver.step(joints, joints).data_ptr()
    assert [s.stop - s.start for s in solver.garment_slices] == [len(g[0]) for g in garments]


@pytest.mark.parametrize("corrupt", ["nan", "speed"])
def test_bad_frame_rolls_back(corrupt):
    garments, capsules, joints = square_on_capsule_scene(n=8)
    solver = ClothSolver(garments, capsules, SimConfig(), "cpu", rest_joints=joints)
    good = _run(solver, joints, 3)
    # white-box fault injection into the internal state
    if corrupt == "nan":
        wp.to_torch(solver._x)[4] = float("nan")
    else:
        wp.to_torch(solver._v)[:] = 100.0  # m/s, above max_speed
    with pytest.warns(SimulationWarning, match="rolled back"):
        solver.step(joints, joints)
    assert solver.rollbacks == 1
    assert torch.equal(solver.positions, good)
    _run(solver, joints, 2)  # recovers: no further rollback
    assert solver.rollbacks == 1 and torch.isfinite(solver.positions).all()


def test_second_runaway_in_a_row_keeps_the_cloth_moving():
    garments, capsules, joints = square_on_capsule_scene(n=8)
    solver = ClothSolver(garments, capsules, SimConfig(), "cpu", rest_joints=joints)
    good = _run(solver, joints, 3)
    for expected in (1, 2):
        wp.to_torch(solver._v)[:] = 100.0
        with pytest.warns(SimulationWarning):
            solver.step(joints, joints)
        assert solver.rollbacks == expected
    # the first runaway restored the last good frame; the second kept its (finite) positions
    assert not torch.equal(solver.positions, good) and torch.isfinite(solver.positions).all()
    assert solver.speeds().max() == 0.0
    _run(solver, joints, 2)
    assert solver.rollbacks == 2


def _layer_penetration(springs: bool) -> float:
    garments, capsules, joints = sleeve_scene(layers=2, around=24, rows=8)
    solver = ClothSolver(garments, capsules, SimConfig(layer_springs=springs), "cpu", rest_joints=joints)

    def at(frame):  # the arm bobs up and down ±10 cm at 1.5 Hz
        return joints + torch.tensor([0.0, 0.1 * np.sin(2 * np.pi * 1.5 * frame / 40.0), 0.0])

    samples = []
    for f in range(80):
        solver.step(at(f), at(f + 1))
        if f % 2:
            samples.append(solver.layer_penetration_fraction())
    assert solver.rollbacks == 0
    return float(np.mean(samples))


def test_layer_springs_keep_outer_layer_outside():
    off, on = _layer_penetration(False), _layer_penetration(True)
    assert off > 0.01, f"scenario too easy: only {off:.3%} penetration without springs"
    assert on * 10 <= off, f"layer springs: {on:.3%} vs {off:.3%} without"



def test_two_iterations_use_the_lambda_sweeps():
    """iterations = 2 runs solve_distance (λ accumulated over the sweeps) instead of the λ-free
    sweep: a draped square still settles on its capsule and ends up at least as stiff."""
    garments, capsules, joints = square_on_capsule_scene(n=10)
    stretch = []
    for iterations in (1, 2):
        solver = ClothSolver(garments, capsules, SimConfig(iterations=iterations), "cpu", rest_joints=joints)
        _run(solver, joints, 20)
        assert solver.rollbacks == 0 and torch.isfinite(solver.positions).all()
        stretch.append(solver.stretch())
    assert stretch[1] <= stretch[0] * 1.05


def test_positions_match_the_recorded_run_bit_for_bit():
    """The solver's CPU arithmetic is pinned: three sleeves on a bobbing tapered arm (contacts,
    starting penetration, two layers of springs), 16 frames, give exactly the positions recorded
    by the solver before the issue-17 speed-ups (``tests/data/sim/make_solver_golden.py``)."""
    import sys
    from pathlib import Path

    data = Path(__file__).resolve().parents[1] / "data" / "sim"
    sys.path.insert(0, str(data))
    from make_solver_golden import run

    golden = np.load(data / "solver_golden.npz")
    garments = [(golden[f"vertices{g}"], golden[f"triangles{g}"], {}) for g in range(3)]
    positions = run(garments, torch.from_numpy(golden["joints"]))
    rest = np.concatenate([g[0] for g in garments])
    assert np.abs(golden["positions"] - rest).max() > 0.01  # the run moved the cloth
    np.testing.assert_array_equal(positions, golden["positions"])
