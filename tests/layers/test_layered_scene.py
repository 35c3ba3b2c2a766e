"""LayeredScene: concatenation order, offsets, layer ids, Gaussian indices, SH padding, slices."""

from __future__ import annotations

import pytest
import torch

from splatwear.errors import SplatwearError
from splatwear.layers import LayeredScene, ScenePart
from splatwear.layers.synthetic import concat_meshes, nested_layered_scene, nested_scene, tube


def _part(name, nv, nf, ng, coeffs, shift):
    g = torch.Generator().manual_seed(nv + nf)
    return ScenePart(
        name,
        torch.rand(nv, 3, generator=g) + shift,
        torch.randint(0, nv, (nf, 3), generator=g),
        torch.randint(0, nf, (ng,), generator=g),
        torch.rand(ng, generator=g),
        torch.rand(ng, coeffs, 3, generator=g),
    )


def test_parts_are_concatenated_inner_to_outer():
    parts = [_part("body", 10, 6, 5, 1, 0.0), _part("shirt", 7, 4, 3, 4, 1.0), _part("jacket", 5, 3, 2, 1, 2.0)]
    scene = LayeredScene(parts, always_visible=torch.tensor([True, False, True]))
    assert scene.names == ["body", "shirt", "jacket"]
    assert scene.vertex_counts == [10, 7, 5] and scene.triangle_counts == [6, 4, 3] and scene.num_gaussians == 10
    assert scene.vertex_slices == [slice(0, 10), slice(10, 17), slice(17, 22)]
    assert scene.gaussian_slices == [slice(0, 5), slice(5, 8), slice(8, 10)]
    for part, vs, ts, gs in zip(parts, scene.vertex_slices, scene.triangle_slices, scene.gaussian_slices):
        assert torch.equal(scene.vertices[vs], part.vertices)
        assert torch.equal(scene.triangles[ts] - vs.start, part.triangles)  # offset into the scene's vertices
        assert torch.equal(scene.gaussian_triangle[gs] - ts.start, part.gaussian_triangle)
        assert torch.equal(scene.opacities[gs], part.opacities)
        coeffs = part.sh.shape[1]
        assert torch.equal(scene.sh[gs, :coeffs], part.sh) and not scene.sh[gs, coeffs:].any()  # zero-padded
    assert scene.sh_degree == 1 and scene.sh.shape == (10, 4, 3)
    assert scene.triangle_layer.tolist() == [0] * 6 + [1] * 4 + [2] * 3
    assert scene.gaussian_layer.tolist() == [0] * 5 + [1] * 3 + [2] * 2
    assert scene.always_visible.tolist() == [True, False, True] + [False] * 10  # the body's prefix, padded


def test_geometry_only_scenes_and_bad_parts():
    scene = LayeredScene([ScenePart("a", torch.zeros(3, 3), torch.tensor([[0, 1, 2]]))])
    assert scene.num_gaussians == 0 and scene.gaussian_triangle is None and scene.always_visible is None
    with pytest.raises(SplatwearError, match="every part"):
        LayeredScene([_part("body", 4, 2, 2, 1, 0.0), ScenePart("mesh", torch.zeros(3, 3), torch.tensor([[0, 1, 2]]))])
    with pytest.raises(SplatwearError, match="at least one part"):
        LayeredScene([])
    with pytest.raises(SplatwearError, match="always_visible"):
        LayeredScene([ScenePart("a", torch.zeros(3, 3), torch.tensor([[0, 1, 2]]))], always_visible=torch.ones(2, dtype=torch.bool))


def test_synthetic_scenes_are_layered_scenes():
    meshes = [tube(0.1, (0.0, 0.2), 8, 2), tube(0.2, (0.0, 0.2), 8, 2)]
    verts, tris, counts = concat_meshes(meshes)
    assert counts == [32, 32] and verts.shape == (2 * 24, 3) and tris[32:].min() == 24
    scene = nested_layered_scene(800, seed=1)
    assert scene.names == ["body", "shirt", "jacket"]
    v, t, c = nested_scene(800, seed=1)
    assert c == scene.triangle_counts and (v == scene.vertices.numpy()).all() and (t == scene.triangles.numpy()).all()
    body_tris = scene.triangles[scene.triangle_slices[0]]
    height = scene.vertices[body_tris][:, :, 1].mean(1)
    assert torch.equal(scene.always_visible[: len(height)], (height < 0.85) | (height > 1.55))  # legs and head
    assert not scene.always_visible[len(height) :].any()
