"""The level-set baselines (paper Fig. 8 A/B): the Warp projection vs a brute-force reference."""

import numpy as np
import pytest
import torch

from splatwear.errors import SplatwearError
from splatwear.layers import LevelSetProjector, layer_offsets
from splatwear.layers import reference
from splatwear.layers.synthetic import tube


def _body():
    """A closed, non-convex body: a capped tube with a wavy radius (0.12–0.18 m)."""
    return tube(lambda a, y: 0.15 + 0.03 * np.sin(3.0 * a) * np.cos(2.0 * y), (0.0, 0.6), n_around=40, n_up=12, caps=True)


def test_winding_number_reference_is_inside_outside():
    verts, tris = _body()
    w = reference.winding_number(verts, tris, np.array([[0.0, 0.3, 0.0], [0.0, 0.3, 0.5], [0.0, 1.0, 0.0]]))
    np.testing.assert_allclose(w, [1.0, 0.0, 0.0], atol=1e-9)


@pytest.mark.parametrize("mode", ["inside", "exact"])
def test_projection_matches_reference(device, mode):
    verts, tris = _body()
    rng = np.random.default_rng(3)
    # Two garments of 60 vertices each around the torso, 3 cm inside to 4 cm outside the body.
    n = 120
    angle = rng.uniform(0.0, 2.0 * np.pi, n)
    y = rng.uniform(0.1, 0.5, n)
    radius = 0.15 + 0.03 * np.sin(3.0 * angle) * np.cos(2.0 * y) + rng.uniform(-0.03, 0.04, n)
    points = np.stack([radius * np.sin(angle), y, radius * np.cos(angle)], 1).astype(np.float32)
    scene = torch.from_numpy(np.concatenate([verts, points])).to(device)
    offsets = (0.005, 0.02)
    proj = LevelSetProjector(torch.from_numpy(tris), [len(verts), 60, 60], offsets, mode, device)
    out = proj.project(scene).cpu().numpy()
    np.testing.assert_array_equal(out[: len(verts)], verts)  # the body is untouched
    level = np.repeat(offsets, 60)
    expected = reference.levelset_project(verts, tris, points, level, exact=mode == "exact")
    np.testing.assert_allclose(out[len(verts) :], expected, atol=2e-5)
    moved = np.linalg.norm(out[len(verts) :] - points, axis=1) > 1e-6
    if mode == "inside":  # some were inside their level set and moved, some were outside and stayed
        assert 10 < moved.sum() < n - 10
    else:
        assert moved.sum() > n - 3


def test_offsets_continue_with_the_last_spacing():
    assert layer_offsets((0.004, 0.012), 4) == pytest.approx([0.004, 0.012, 0.020, 0.028])
    assert layer_offsets((0.01,), 3) == pytest.approx([0.01, 0.02, 0.03])
    with pytest.raises(SplatwearError):
        layer_offsets((0.02, 0.01), 2)
    with pytest.raises(SplatwearError):
        LevelSetProjector(torch.zeros((1, 3), dtype=torch.int64), [10, 5], (0.01,), "sideways")
