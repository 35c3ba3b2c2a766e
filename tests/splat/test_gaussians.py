import math

import numpy as np
import pytest
import torch

from splatwear.errors import SplatwearError
from splatwear.core import quat_to_matrix
from splatwear.splat import GaussianSet, covariances_from


def random_set(n: int, degree: int = 3, seed: int = 0, device="cpu") -> GaussianSet:
    g = torch.Generator().manual_seed(seed)
    quats = torch.nn.functional.normalize(torch.randn(n, 4, generator=g), dim=-1)
    return GaussianSet(
        torch.randn(n, 3, generator=g),
        quats,
        torch.randn(n, 3, generator=g) - 4.0,
        torch.randn(n, generator=g),
        torch.randn(n, (degree + 1) ** 2, 3, generator=g),
        device=device,
    )


def test_properties_and_shapes(device):
    gs = random_set(10, degree=2, device=device)
    assert len(gs) == 10 and gs.sh_degree == 2 and gs.device.type == device
    assert torch.allclose(gs.scales, torch.exp(gs.log_scales))
    assert torch.allclose(gs.opacities, 1.0 / (1.0 + torch.exp(-gs.logit_opacities)))
    assert ((gs.opacities > 0) & (gs.opacities < 1)).all()


@pytest.mark.parametrize(
    "field, bad",
    [
        ("means", torch.zeros(5, 2)),
        ("quats", torch.zeros(5, 3)),
        ("log_scales", torch.zeros(4, 3)),
        ("logit_opacities", torch.zeros(5, 1)),
        ("sh", torch.zeros(5, 5, 3)),
        ("sh", torch.zeros(5, 4, 1)),
        ("means", torch.zeros(5, 3, dtype=torch.int64)),
    ],
)
def test_construction_validates_shapes(field, bad):
    fields = dict(
        means=torch.zeros(5, 3), quats=torch.zeros(5, 4), log_scales=torch.zeros(5, 3),
        logit_opacities=torch.zeros(5), sh=torch.zeros(5, 1, 3),
    )  # fmt: skip
    fields[field] = bad
    with pytest.raises(SplatwearError, match=field):
        GaussianSet(**fields)


def test_numpy_inputs_become_float32_tensors():
    gs = GaussianSet(np.zeros((2, 3)), np.tile([1.0, 0, 0, 0], (2, 1)), np.zeros((2, 3)), np.zeros(2), np.zeros((2, 16, 3)))
    assert gs.means.dtype == torch.float32 and isinstance(gs.sh, torch.Tensor) and gs.sh_degree == 3


def test_indexing_by_int_slice_list_and_mask():
    gs = random_set(8)
    one = gs[3]
    assert len(one) == 1 and torch.equal(one.means[0], gs.means[3])
    assert torch.equal(gs[-1].means[0], gs.means[7])
    with pytest.raises(IndexError):
        gs[8]
    part = gs[2:5]
    assert len(part) == 3 and torch.equal(part.sh, gs.sh[2:5])
    picked = gs[[6, 1, 1]]
    assert torch.equal(picked.quats, gs.quats[[6, 1, 1]])
    mask = torch.zeros(8, dtype=torch.bool)
    mask[[0, 5]] = True
    masked = gs[mask]
    assert len(masked) == 2 and torch.equal(masked.logit_opacities, gs.logit_opacities[[0, 5]])
    with pytest.raises(SplatwearError, match="mask"):
        gs[torch.ones(3, dtype=torch.bool)]


def test_cat_pads_sh_to_the_highest_degree():
    a, b = random_set(3, degree=0, seed=1), random_set(4, degree=3, seed=2)
    both = GaussianSet.cat([a, b])
    assert len(both) == 7 and both.sh_degree == 3
    assert torch.equal(both.sh[:3, :1], a.sh) and (both.sh[:3, 1:] == 0).all()
    assert torch.equal(both.means[3:], b.means)
    with pytest.raises(SplatwearError):
        GaussianSet.cat([])


def test_to_device_and_clone(device):
    gs = random_set(5)
    moved = gs.to(device)
    assert moved.means.device.type == device and moved.to("cpu").equal(gs)
    copy = gs.clone()
    copy.means += 1.0
    assert not copy.equal(gs)


def test_rotations_match_axis_angle_and_covariance():
    # 90° about +Y: (w, x, y, z) = (cos 45°, 0, sin 45°, 0) maps +X to −Z.
    q = torch.tensor([[math.cos(math.pi / 4), 0.0, math.sin(math.pi / 4), 0.0]]) * 3.0  # unnormalised on purpose
    r = quat_to_matrix(q)[0]
    assert torch.allclose(r @ torch.tensor([1.0, 0.0, 0.0]), torch.tensor([0.0, 0.0, -1.0]), atol=1e-6)
    cov = covariances_from(q, torch.log(torch.tensor([[0.1, 0.2, 0.3]])))[0]
    # the X axis (σ 0.1) now lies along Z, Y stays, Z (σ 0.3) along X
    assert torch.allclose(torch.diagonal(cov), torch.tensor([0.09, 0.04, 0.01]), atol=1e-7)
    gs = random_set(50)
    rots = gs.rotations()
    assert torch.allclose(rots @ rots.transpose(1, 2), torch.eye(3).expand(50, 3, 3), atol=1e-5)
    assert torch.allclose(torch.linalg.det(rots), torch.ones(50), atol=1e-5)
    expected = rots @ torch.diag_embed(gs.scales**2) @ rots.transpose(1, 2)
    assert torch.allclose(gs.covariances(), expected, rtol=1e-5, atol=1e-12)


def test_read_only_numpy_inputs_are_copied():
    frozen = np.zeros((2, 3), dtype=np.float32)
    frozen.flags.writeable = False  # like a view of a file's bytes
    gs = GaussianSet(frozen, np.tile([1.0, 0, 0, 0], (2, 1)), np.zeros((2, 3)), np.zeros(2), np.zeros((2, 1, 3)))
    gs.means += 1.0
    assert (frozen == 0).all() and (gs.means == 1).all()
