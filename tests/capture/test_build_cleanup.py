"""Cleanup of captured Gaussians and the self-intersection test."""

from __future__ import annotations

import numpy as np
import torch

from splatwear.capture.cleanup import clean_gaussians, mesh_checks, self_intersections
from splatwear.config import CaptureBuildConfig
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
