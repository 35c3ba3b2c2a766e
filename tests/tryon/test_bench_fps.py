"""Helpers of `splatwear bench fps`: SH padding keeps the picture."""

from __future__ import annotations

import torch


def test_sh_padding_keeps_colours(tiny_scene):
    from splatwear.bench.fps import _pad_sh
    from splatwear.splat import eval_sh

    _, garments, _ = tiny_scene
    tee = garments["bad_books"]
    padded = _pad_sh(tee.gaussians, 3)
    assert padded.sh.shape[1] == 16 and padded.sh_degree == 3
    dirs = torch.randn(len(padded), 3)
    assert torch.allclose(eval_sh(padded.sh, dirs), eval_sh(tee.gaussians.sh, dirs), atol=1e-6)
