import math

import numpy as np
import pytest
import torch

from splatwear.splat import eval_sh, num_sh_coeffs, rgb_to_sh0, sh0_to_rgb, sh_basis, sh_degree_of
from splatwear.splat.sh import SH_C0, SH_C1, SH_C2, SH_C3

PI = math.pi


def test_constants_are_the_real_sh_normalisations():
    assert SH_C0 == pytest.approx(1 / (2 * math.sqrt(PI)), abs=1e-15)
    assert SH_C1 == pytest.approx(math.sqrt(3 / (4 * PI)), abs=1e-15)
    c2 = (math.sqrt(15 / PI) / 2, -math.sqrt(15 / PI) / 2, math.sqrt(5 / PI) / 4, -math.sqrt(15 / PI) / 2, math.sqrt(15 / PI) / 4)
    assert SH_C2 == pytest.approx(c2, abs=1e-15)
    a, b, c, d = math.sqrt(35 / (2 * PI)) / 4, math.sqrt(105 / PI) / 2, math.sqrt(21 / (2 * PI)) / 4, math.sqrt(7 / PI) / 4
    assert SH_C3 == pytest.approx((-a, b, -c, d, -c, b / 2, -a), abs=1e-15)


def test_basis_at_hand_computed_directions():
    up = sh_basis(torch.tensor([[0.0, 0.0, 1.0]], dtype=torch.float64), 3)[0]
    expected = torch.zeros(16, dtype=torch.float64)
    expected[0] = 0.28209479177387814  # 1/(2√π)
    expected[2] = 0.4886025119029199  # √(3/4π)·z
    expected[6] = 0.6307831305050401  # √(5/π)/4 · (2z² − x² − y²) = 2·0.3153915652525200
    expected[12] = 0.7463526651802308  # √(7/π)/4 · z(2z² − 3x² − 3y²) = 2·0.3731763325901154
    assert torch.allclose(up, expected, atol=1e-12)
    # d = (1, 2, 2)/3: x = 1/3, y = 2/3, z = 2/3
    d = sh_basis(torch.tensor([[1.0, 2.0, 2.0]], dtype=torch.float64) / 3.0, 3)[0]
    hand = {
        1: -0.4886025119029199 * 2 / 3,  # −C1 y
        3: -0.4886025119029199 / 3,  # −C1 x
        4: 1.0925484305920792 * 2 / 9,  # C2 xy
        6: 0.31539156525252005 * (8 / 9 - 1 / 9 - 4 / 9),  # C2 (2z² − x² − y²) = C2·3/9
        8: 0.5462742152960396 * (1 / 9 - 4 / 9),  # C2 (x² − y²)
        9: -0.5900435899266435 * (2 / 3) * (3 / 9 - 4 / 9),  # C3 y(3x² − y²)
        10: 2.890611442640554 * (1 / 3) * (2 / 3) * (2 / 3),  # C3 xyz
        15: -0.5900435899266435 * (1 / 3) * (1 / 9 - 12 / 9),  # C3 x(x² − 3y²)
    }
    for k, value in hand.items():
        assert d[k].item() == pytest.approx(value, abs=1e-12), k


def test_basis_is_orthonormal_on_the_sphere():
    # Gauss–Legendre in cos θ × uniform φ integrates these degree ≤ 6 products exactly.
    t, w = np.polynomial.legendre.leggauss(8)
    phi = torch.arange(16, dtype=torch.float64) * (2 * PI / 16)
    ct = torch.from_numpy(t)
    st = torch.sqrt(1 - ct**2)
    dirs = torch.stack(
        [st[:, None] * torch.cos(phi), st[:, None] * torch.sin(phi), ct[:, None].expand(8, 16)], dim=-1
    ).reshape(-1, 3)
    weights = (torch.from_numpy(w)[:, None] * (2 * PI / 16)).expand(8, 16).reshape(-1)
    basis = sh_basis(dirs, 3)
    gram = basis.T @ (basis * weights[:, None])
    assert torch.allclose(gram, torch.eye(16, dtype=torch.float64), atol=1e-12)


def test_eval_sh_colour_clamp_and_degree():
    sh = torch.zeros(2, 16, 3)
    sh[:, 0] = torch.tensor([1.0, 0.0, -3.0])
    sh[:, 2, 0] = 1.0  # red gets +C1·z
    sh[:, 12, 1] = 1.0  # green gets the degree-3 term
    dirs = torch.tensor([[0.0, 0.0, 5.0], [0.0, 0.0, -1.0]])  # unnormalised on purpose
    rgb = eval_sh(sh, dirs)
    c3 = 0.7463526651802308
    assert torch.allclose(rgb[0], torch.tensor([SH_C0 + SH_C1 + 0.5, 0.5 + c3, 0.0]), atol=1e-6)
    assert torch.allclose(rgb[1], torch.tensor([SH_C0 - SH_C1 + 0.5, 0.0, 0.0]), atol=1e-6)  # 0.5 − c3 < 0 clamps
    assert torch.allclose(eval_sh(sh, dirs, degree=1)[:, 1], torch.full((2,), 0.5))
    assert torch.allclose(eval_sh(sh, dirs, degree=0)[:, 0], torch.full((2,), SH_C0 + 0.5))
    with pytest.raises(ValueError):
        eval_sh(sh[:, :4], dirs, degree=2)


def test_helpers():
    assert [num_sh_coeffs(d) for d in range(4)] == [1, 4, 9, 16]
    assert [sh_degree_of(k) for k in (1, 4, 9, 16)] == [0, 1, 2, 3]
    with pytest.raises(ValueError):
        sh_degree_of(5)
    rgb = torch.tensor([0.2, 0.5, 0.9])
    assert torch.allclose(sh0_to_rgb(rgb_to_sh0(rgb)), rgb)
