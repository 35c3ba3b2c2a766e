"""The template fit on a point cloud sampled from a known surface, its losses and the Chamfer metric."""

from __future__ import annotations

import math

import numpy as np
import torch

from splatwear.capture.template import chamfer_mm, fit_template, mesh_losses, visible_depth
from splatwear.config import CaptureBuildConfig
from splatwear.garment.geometry import unique_edges


def _tube(radius_x: float, radius_z: float, rings: int = 14, around: int = 28) -> tuple[np.ndarray, np.ndarray]:
    """An open elliptic tube (height 0.5 m) with two boundary loops, outward winding."""
    a = np.linspace(0, 2 * np.pi, around, endpoint=False)
    y = np.linspace(0.0, 0.5, rings)
    v = np.array([[radius_x * np.sin(t + 0.5 * (i % 2) * 2 * np.pi / around), h, radius_z * np.cos(t + 0.5 * (i % 2) * 2 * np.pi / around)]
                  for i, h in enumerate(y) for t in a])  # fmt: skip
    f = []
    for i in range(rings - 1):
        for j in range(around):
            p, q = i * around + j, i * around + (j + 1) % around
            r, s = p + around, q + around
            f += [[p, q, r], [q, s, r]] if i % 2 == 0 else [[p, q, s], [p, s, r]]
    return v, np.array(f)


def test_losses_vanish_on_equilateral_triangles():
    x = torch.tensor([[0, 0, 0], [1, 0, 0], [0.5, math.sqrt(3) / 2, 0], [1.5, math.sqrt(3) / 2, 0]], dtype=torch.float64)
    f = torch.tensor([[0, 1, 2], [1, 3, 2]])
    edges = torch.from_numpy(unique_edges(f.numpy())[0])
    terms = mesh_losses(x, f, edges, torch.tensor([[0, 1]]))
    assert all(float(v) < 1e-12 for v in terms.values()), terms


def test_visible_depth_of_a_gaussian():
    cov = torch.diag(torch.tensor([4e-6, 9e-6, 1e-6], dtype=torch.float64))[None].expand(3, 3, 3)
    n = torch.eye(3, dtype=torch.float64)
    depth = visible_depth(cov, torch.tensor([1.0, 0.5, 0.9], dtype=torch.float64), n)
    assert math.isclose(float(depth[0]), 2e-3 * math.sqrt(2 * math.log(2)), rel_tol=1e-9)
    assert float(depth[1]) == 0.0
    assert math.isclose(float(depth[2]), 1e-3 * math.sqrt(2 * math.log(1.8)), rel_tol=1e-9)


def test_template_moves_onto_a_sampled_surface_and_stays_open():
    from splatwear.garment.sampling import uniform_surface_sample

    v0, f0 = _tube(0.15, 0.12)
    target_v, target_f = _tube(0.18, 0.13, rings=20, around=40)
    points = uniform_surface_sample(target_v, target_f, 3000, np.random.default_rng(0))[0]
    before = chamfer_mm(v0, f0, target_v, target_f, samples=4000)["chamfer_mm"]
    config = CaptureBuildConfig(template_iterations=50, template_samples=1000, template_lr=4e-3)
    v, f, report = fit_template(v0, f0, points, None, config, show_progress=False)
    after = chamfer_mm(v, f, target_v, target_f, samples=4000)["chamfer_mm"]
    assert before > 15.0 and after < 2.5, (before, after, report["final"])
    from splatwear.garment.geometry import boundary_edges

    assert len(boundary_edges(f)) == len(boundary_edges(f0))  # both openings kept
    assert report["quality"]["min_angle_deg"] > 15.0


def test_chamfer_of_a_shifted_copy_is_the_shift():
    v, f = _tube(0.15, 0.15)
    assert chamfer_mm(v, f, v, f, samples=2000)["chamfer_mm"] < 0.05
    shifted = chamfer_mm(v, f, v * np.array([1.02, 1.0, 1.02]), f, samples=4000)["chamfer_mm"]
    assert 2.0 < shifted < 3.5  # radius 150 mm scaled by 2 % ≈ 3 mm, less at the flat facets


def test_trim_openings_peels_a_cut_longer_than_the_points():
    from splatwear.capture.template import trim_openings
    from splatwear.garment.geometry import boundary_edges
    from splatwear.garment.sampling import uniform_surface_sample

    v, f = _tube(0.15, 0.15, rings=14)  # 0.5 m high, rings 38 mm apart
    points = uniform_surface_sample(v, f, 6000, np.random.default_rng(0))[0]
    points = points[points[:, 1] < 0.3]  # the garment ends at 0.3 m
    tv, tf, removed = trim_openings(v, f, points, 0.012)
    top = tv[:, 1].max()
    assert removed > 0 and 0.3 <= top < 0.3 + 0.012 + 0.08, top  # peeled to within a ring of the end
    assert tv[:, 1].min() == 0.0  # the supported opening stays
    assert np.bincount(boundary_edges(tf).ravel()).max() == 2  # still two clean loops
    assert len(np.unique(tf)) == len(tv)


def test_trim_openings_never_cuts_a_strap_the_points_miss():
    from splatwear.capture.template import trim_openings
    from splatwear.garment.geometry import connected_components

    xs, ys = np.meshgrid(np.linspace(0, 1, 21), np.linspace(0, 0.1, 3))  # a 1 m × 0.1 m strip
    v = np.stack([xs.ravel(), ys.ravel(), np.zeros(xs.size)], 1)
    f = []
    for r in range(2):
        for c in range(20):
            p = r * 21 + c
            f += [[p, p + 1, p + 22], [p, p + 22, p + 21]]
    f = np.array(f)
    points = v[(v[:, 0] < 0.2) | (v[:, 0] > 0.8)]  # its middle unseen
    tv, tf, removed = trim_openings(v, f, points, 0.012)
    assert removed == 0 and connected_components(len(tv), tf).max() + 1 == 1 and len(tf) == len(f)


def test_a_needle_left_by_the_sim_ready_pass_never_reaches_the_garment(monkeypatch):
    """The last push of the sim-ready pass can leave a triangle the asset checks call degenerate
    (the build once refused its own template for 7 of them): the guard drops it."""
    from splatwear.capture import template as template_module
    from splatwear.config import GarmentConfig
    from splatwear.garment.geometry import triangle_angles
    from splatwear.garment.sampling import uniform_surface_sample

    def needle_left(v, f, surface, config, min_angle):
        v = v.copy()
        a, b, c = f[0]
        v[c] = v[a] + (v[b] - v[a]) * 0.5 + 1e-7  # corner c onto the edge ab: angles ~0°, ~0°, ~180°
        return v, f, {"pushed_out": 0}

    monkeypatch.setattr(template_module, "make_sim_ready", needle_left)
    v0, f0 = _tube(0.15, 0.12)
    points = uniform_surface_sample(v0, f0, 1000, np.random.default_rng(0))[0]
    config = CaptureBuildConfig(template_iterations=2, template_samples=500, weight_outside=0.0)  # the body is only for the pass
    v, f, report = fit_template(v0, f0, points, None, config, surface=object(), show_progress=False)
    assert report["dropped_degenerate"] >= 1
    assert triangle_angles(v, f).min() >= GarmentConfig().min_triangle_angle_deg
