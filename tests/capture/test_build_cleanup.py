"""Cleanup of captured Gaussians, the self-intersection test and the sim-ready pass."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from splatwear.capture.cleanup import clean_gaussians, make_sim_ready, mesh_checks, self_intersections
from splatwear.config import CaptureBuildConfig
from splatwear.garment.geometry import triangle_angles
from splatwear.garment.procedural import BodySurface
from splatwear.splat import GaussianSet
from splatwear.splat.sh import rgb_to_sh0


def _grid(n: int = 6, z: float = 0.0, size: float = 1.0):
    xs = np.linspace(0, size, n)
    v = np.array([[x, y, z] for y in xs for x in xs])
    f = []
    for i in range(n - 1):
        for j in range(n - 1):
            p = i * n + j
            f += [[p, p + 1, p + n], [p + 1, p + n + 1, p + n]]
    return v, np.array(f)


def test_cleanup_drops_backdrop_floaters_and_transparent():
    v, f = _grid()
    means = torch.tensor([[0.5, 0.5, 0.001], [0.5, 0.5, 0.0], [0.5, 0.5, 0.3], [0.2, 0.2, 0.0]], dtype=torch.float32)
    rgb = torch.tensor([[0.6, 0.2, 0.2], [0.01, 0.01, 0.02], [0.6, 0.2, 0.2], [0.6, 0.2, 0.2]])
    opacity = torch.tensor([0.9, 0.9, 0.9, 0.01])
    g = GaussianSet(means, torch.tensor([[1.0, 0, 0, 0]]).repeat(4, 1), torch.full((4, 3), -5.0),
                    torch.logit(opacity), rgb_to_sh0(rgb)[:, None, :])  # fmt: skip
    kept, counts = clean_gaussians(g, v, f, CaptureBuildConfig())
    assert len(kept) == 1 and torch.allclose(kept.means[0], means[0])
    assert counts == {"input": 4, "backdrop": 1, "floaters": 1, "transparent": 1, "kept": 1}


def test_self_intersections():
    v, f = _grid()
    assert self_intersections(v, f) == 0
    # a second sheet standing through the first
    w, g = _grid(4, size=0.6)
    w = w[:, [0, 2, 1]] + np.array([0.2, 0.25, -0.3])
    both_v = np.concatenate([v, w])
    both_f = np.concatenate([f, g + len(v)])
    assert self_intersections(both_v, both_f) > 0
    checks = mesh_checks(both_v, both_f)
    assert checks["self_intersections"] > 0 and checks["vertices"] == len(both_v) and 40 < checks["min_angle_deg"] <= 45 + 1e-6


class _Floor:
    """A stand-in body: everything below z = 0 (signed distance z, normal +z)."""

    push_out = BodySurface.push_out

    def signed_distance(self, points):
        q = points.copy()
        q[:, 2] = 0.0
        return points[:, 2].copy(), q, np.tile([0.0, 0.0, 1.0], (len(points), 1)), np.zeros(len(points), int)


def test_sim_ready_relaxes_a_fold_locally():
    """Two tents of a sheet leaning into each other (a fold through itself): relaxed until
    nothing crosses, angles kept, the sheet away from them unmoved."""
    n = 12
    v, f = _grid(n)
    v[:, 2] += 0.1
    tents = [5 * n + 4, 5 * n + 7]
    v[tents[0]] += [0.3, 0.02, 0.15]
    v[tents[1]] += [-0.3, -0.03, 0.15]
    assert self_intersections(v, f) > 0
    out, g, report = make_sim_ready(v, f, _Floor(), CaptureBuildConfig())
    assert report["before"] == {"self_intersections": self_intersections(v, f), "vertices_inside_body": 0}
    assert report["self_intersections"] == 0 == self_intersections(out, g) and report["relaxations"] >= 1
    assert np.array_equal(g, f) and triangle_angles(out, g).min() >= 15.0
    rest = _grid(n)[0]
    far = np.linalg.norm(rest[:, :2] - rest[tents].mean(0)[:2], axis=1) > 0.4
    assert far.sum() > 60 and np.array_equal(out[far], v[far])


def test_sim_ready_pushes_a_vertex_out_of_the_body():
    v, f = _grid()
    v[:, 2] = 0.05
    v[14, 2] = -0.01  # an interior vertex 1 cm inside
    config = CaptureBuildConfig()
    out, g, report = make_sim_ready(v, f, _Floor(), config)
    assert report["before"] == {"self_intersections": 0, "vertices_inside_body": 1} and report["vertices_inside_body"] == 0
    assert out[14, 2] == pytest.approx(config.outside_clearance) and np.allclose(out[14, :2], v[14, :2])
    others = np.arange(len(v)) != 14
    assert np.array_equal(out[others], v[others]) and np.array_equal(g, f)
