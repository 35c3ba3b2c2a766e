"""The level-set baselines (paper Fig. 8 A/B): offsets and input checks (the projection kernel vs
its reference: test_layers_kernels.py)."""

import pytest
import torch

from splatwear.errors import SplatwearError
from splatwear.layers import LevelSetProjector, layer_offsets


def test_offsets_continue_with_the_last_spacing():
    assert layer_offsets((0.004, 0.012), 4) == pytest.approx([0.004, 0.012, 0.020, 0.028])
    assert layer_offsets((0.01,), 3) == pytest.approx([0.01, 0.02, 0.03])
    with pytest.raises(SplatwearError):
        layer_offsets((0.02, 0.01), 2)
    with pytest.raises(SplatwearError):
        LevelSetProjector(torch.zeros((1, 3), dtype=torch.int64), [10, 5], (0.01,), "sideways")
