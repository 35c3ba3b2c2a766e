"""Helpers of `splatwear bench fps`: SH padding keeps the picture, inflation makes a looser copy."""

from __future__ import annotations

import torch


def test_sh_padding_keeps_colours_and_inflation_moves_the_mesh_out(tiny_scene):
    from splatwear.bench.fps import _inflated, _pad_sh
    from splatwear.splat import eval_sh

    _, garments, _ = tiny_scene
    tee = garments["bad_books"]
    padded = _pad_sh(tee.gaussians, 3)
    assert padded.sh.shape[1] == 16 and padded.sh_degree == 3
    dirs = torch.randn(len(padded), 3)
    assert torch.allclose(eval_sh(padded.sh, dirs), eval_sh(tee.gaussians.sh, dirs), atol=1e-6)
    looser = _inflated(tee, 0.008)
    moved = (looser.vertices - tee.vertices).norm(dim=1)
    assert torch.allclose(moved, torch.full_like(moved, 0.008), atol=1e-6)
    # outwards: the inflated tee's vertices are farther from the body's vertical axis on average
    radial = lambda v: v[:, [0, 2]].norm(dim=1).mean()  # noqa: E731
    assert radial(looser.vertices) > radial(tee.vertices) + 0.004
    assert looser.triangles is tee.triangles and looser.binding is tee.binding
