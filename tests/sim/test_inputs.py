"""Bad garments and layer orders are refused with a SplatwearError before simulating."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from splatwear.config import SimConfig
from splatwear.errors import SplatwearError
from splatwear.sim import ClothSolver
from cloth_scenes import cloth_square, sleeve_scene, square_on_capsule_scene


def _solver(garments, capsules, joints, **kw):
    return ClothSolver(garments, capsules, SimConfig(), "cpu", rest_joints=joints, **kw)


def test_non_manifold_edge():
    garments, capsules, joints = square_on_capsule_scene(n=6)
    v, f, m = garments[0]
    v = np.concatenate([v, [[0.0, 1.2, 0.05]]])
    f = np.concatenate([f, [[f[0, 1], f[0, 2], len(v) - 1]]])  # a third triangle on the quad diagonal f[0,1]–f[0,2]
    with pytest.raises(SplatwearError, match="non-manifold"):
        _solver([(v, f, m)], capsules, joints)


def test_zero_area_triangle():
    garments, capsules, joints = square_on_capsule_scene(n=6)
    v, f, m = garments[0]
    v = v.copy()
    v[f[3, 2]] = 0.5 * (v[f[3, 0]] + v[f[3, 1]])  # collinear
    with pytest.raises(SplatwearError, match="zero-area"):
        _solver([(v, f, m)], capsules, joints)


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda v, f: (np.where(np.arange(len(v))[:, None] == 2, np.nan, v), f), "NaN"),
        (lambda v, f: (v, np.where(f == 0, len(v), f)), "indices"),
        (lambda v, f: (v[:, :2], f), r"\(V,3\)"),
        (lambda v, f: (np.concatenate([v, [[0.0, 1.2, 0.0]]]), f), "belong to no triangle"),
    ],
)
def test_malformed_mesh(edit, message):
    garments, capsules, joints = square_on_capsule_scene(n=6)
    v, f = edit(*garments[0][:2])
    with pytest.raises(SplatwearError, match=message):
        _solver([(v, f, {})], capsules, joints)


def test_repeated_garment():
    garments, capsules, joints = sleeve_scene(layers=2, around=12, rows=4)
    with pytest.raises(SplatwearError, match="repeat a garment"):
        _solver([garments[0], garments[1], garments[0]], capsules, joints)


def test_repeated_garment_by_name():
    class Named:
        def __init__(self, name, mesh):
            self.name, (self.vertices, self.triangles, self.material) = name, mesh

    garments, capsules, joints = sleeve_scene(layers=2, around=12, rows=4)
    with pytest.raises(SplatwearError, match="'tee' appears twice"):
        _solver([Named("tee", garments[0]), Named("tee", garments[1])], capsules, joints)


def test_garment_far_from_body():
    garments, capsules, joints = square_on_capsule_scene(n=6)
    v, f, m = garments[0]
    with pytest.raises(SplatwearError, match="from the skin"):
        _solver([(v + [0.0, 0.5, 0.0], f, m)], capsules, joints)


def test_garment_inside_body():
    _, capsules, joints = square_on_capsule_scene(n=6)
    v, f = cloth_square(6, 0.1, centre=(0.0, 1.0, 0.0))
    with pytest.raises(SplatwearError, match="inside the body"):
        _solver([(v, f, {})], capsules, joints)


def test_inward_winding():
    garments, capsules, joints = sleeve_scene(layers=1, around=12, rows=4)
    v, f, m = garments[0]
    with pytest.raises(SplatwearError, match="faces the body"):
        _solver([(v, f[:, ::-1].copy(), m)], capsules, joints)


def test_fit_checked_at_first_step_without_rest_joints():
    garments, capsules, joints = square_on_capsule_scene(n=6)
    v, f, m = garments[0]
    solver = ClothSolver([(v + [0.0, 0.5, 0.0], f, m)], capsules, SimConfig(), "cpu")
    with pytest.raises(SplatwearError, match="from the skin"):
        solver.step(joints, joints)


@pytest.mark.parametrize("material, message", [({"damping": 1.5}, "damping"), ({"mass_per_area": 0.0}, "mass_per_area"), ({"friction": "x"}, "number")])
def test_bad_material(material, message):
    garments, capsules, joints = square_on_capsule_scene(n=6)
    v, f, _ = garments[0]
    with pytest.raises(SplatwearError, match=message):
        _solver([(v, f, material)], capsules, joints)


def test_wrong_joint_shape():
    garments, capsules, joints = square_on_capsule_scene(n=6)
    solver = _solver(garments, capsules, joints)
    with pytest.raises(SplatwearError, match="joints must be"):
        solver.step(torch.zeros(3, 3), torch.zeros(3, 3))


def test_non_finite_joints():
    garments, capsules, joints = square_on_capsule_scene(n=6)
    solver = _solver(garments, capsules, joints)
    bad = joints.clone()
    bad[1, 0] = float("nan")
    with pytest.raises(SplatwearError, match="NaN"):
        solver.step(joints, bad)


def test_bad_capsule_block_size():
    garments, capsules, joints = square_on_capsule_scene(n=6)
    with pytest.raises(SplatwearError, match="capsule_block_size"):
        ClothSolver(garments, capsules, SimConfig(capsule_block_size=0), "cpu", rest_joints=joints)
