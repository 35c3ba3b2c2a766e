"""Behaviour of Gaussian skinning: identity, rigid motion, stretch, subsets, SH view rotation."""

import math

import pytest
import torch

from splatwear.errors import SplatwearError
from splatwear.garment import Binding, bind_gaussians
from splatwear.bench.skinning import time_skinning
from splatwear.skin import GaussianSkinner, deformation_gradients, skin_gaussians
from splatwear.splat import GaussianSet, eval_sh


def sheet(n: int = 6):
    """A slightly wavy n×n grid, 0.5 m wide: (V,3), (F,3)."""
    u = torch.linspace(0.0, 0.5, n)
    y, x = torch.meshgrid(u, u, indexing="ij")
    vertices = torch.stack([x, y, 0.02 * torch.sin(9 * x) * torch.cos(7 * y)], -1).reshape(-1, 3)
    i = torch.arange(n - 1)
    c = (i[:, None] * n + i[None, :]).reshape(-1)
    triangles = torch.cat([torch.stack([c, c + 1, c + n + 1], 1), torch.stack([c, c + n + 1, c + n], 1)])
    return vertices, triangles


def gaussians_near(vertices, triangles, n: int = 300, seed: int = 0) -> GaussianSet:
    g = torch.Generator().manual_seed(seed)
    tri = torch.randint(0, triangles.shape[0], (n,), generator=g)
    w = torch.rand(n, 3, generator=g)
    w = w / w.sum(1, keepdim=True)
    means = (vertices[triangles[tri]] * w[:, :, None]).sum(1) + 0.003 * torch.randn(n, 3, generator=g)
    return GaussianSet(means, torch.randn(n, 4, generator=g), torch.randn(n, 3, generator=g) - 5.0,
                       torch.randn(n, generator=g), torch.randn(n, 16, 3, generator=g))  # fmt: skip


def rotation(axis, angle: float) -> torch.Tensor:
    axis = torch.nn.functional.normalize(torch.tensor(axis, dtype=torch.float64), dim=0)
    k = torch.tensor([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]], dtype=torch.float64)
    return (torch.eye(3, dtype=torch.float64) + math.sin(angle) * k + (1 - math.cos(angle)) * k @ k).float()


@pytest.fixture
def scene():
    vertices, triangles = sheet()
    gaussians = gaussians_near(vertices, triangles)
    return vertices, triangles, gaussians, bind_gaussians(vertices, triangles, gaussians)


def test_identity_gives_the_rest_means_and_covariances(scene, device):
    vertices, triangles, gaussians, binding = scene
    skinner = GaussianSkinner(vertices, triangles, binding, gaussians, device)
    means, covars, rots = skinner.deform(vertices.to(device))
    assert (means.cpu() - gaussians.means).abs().max() < 1e-6  # metres
    rest = gaussians.covariances()
    assert ((covars.cpu() - rest).abs() / rest.abs().amax(dim=(1, 2), keepdim=True)).max() < 1e-5
    assert torch.allclose(rots.cpu(), torch.eye(3).expand(len(gaussians), 3, 3), atol=1e-6)


def test_rigid_motion_rotates_means_covariances_and_f(scene, device):
    vertices, triangles, gaussians, binding = scene
    q, t = rotation([0.3, 1.0, -0.5], 2.1), torch.tensor([0.4, -1.0, 2.0])
    moved = vertices @ q.T + t
    f, r = deformation_gradients(vertices.to(device), triangles.to(device), moved.to(device))
    assert torch.allclose(f.cpu(), q.expand_as(f.cpu()), atol=2e-5)
    assert torch.allclose(r.cpu(), q.expand_as(r.cpu()), atol=2e-5)
    means, covars, rots = GaussianSkinner(vertices, triangles, binding, gaussians, device).deform(moved.to(device))
    assert torch.allclose(means.cpu(), gaussians.means @ q.T + t, atol=3e-6)
    expected = q @ gaussians.covariances() @ q.T
    assert ((covars.cpu() - expected).abs() / expected.abs().amax(dim=(1, 2), keepdim=True)).max() < 1e-4


def test_uniform_stretch_of_a_triangle_stretches_its_gaussians(device):
    rest = torch.tensor([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.0, 0.1, 0.0]])
    triangles = torch.tensor([[0, 1, 2]])
    n = 4
    means = torch.tensor([[0.02, 0.03, 0.0], [0.05, 0.01, 0.001], [0.01, 0.01, -0.002], [0.03, 0.05, 0.0]])
    log_scales = torch.log(torch.tensor([[0.004, 0.002, 0.0005]])).expand(n, 3)
    quats = torch.tensor([[1.0, 0.0, 0.0, 0.0]]).expand(n, 4)  # axes along x, y, z
    gaussians = GaussianSet(means, quats, log_scales, torch.zeros(n), torch.zeros(n, 1, 3))
    binding = bind_gaussians(rest, triangles, gaussians)
    skinner = GaussianSkinner(rest, triangles, binding, gaussians, device)
    for k in (1.5, 0.7):
        # uniform scale by k: every length (edges and normal) grows by k
        means_k, covars_k, _ = skinner.deform((rest * k).to(device))
        assert torch.allclose(means_k.cpu(), means * k, atol=1e-7)
        assert torch.allclose(covars_k.cpu(), gaussians.covariances() * k * k, rtol=1e-5, atol=1e-14)
        # stretch along x by k: the x extent grows by k, y stays, the normal follows √(area ratio) = √k
        stretched = rest * torch.tensor([k, 1.0, 1.0])
        means_x, covars_x, rots = skinner.deform(stretched.to(device))
        sigma = torch.sqrt(torch.diagonal(covars_x.cpu(), dim1=1, dim2=2))
        assert torch.allclose(sigma, torch.tensor([0.004 * k, 0.002, 0.0005 * math.sqrt(k)]).expand(n, 3), rtol=1e-5)
        expected = means * torch.tensor([k, 1.0, math.sqrt(k)])
        assert torch.allclose(means_x.cpu(), expected, atol=1e-7)
        assert torch.allclose(rots.cpu(), torch.eye(3).expand(n, 3, 3), atol=1e-6)  # pure stretch: no rotation


def test_flipped_triangles_still_give_proper_rotations(scene, device):
    vertices, triangles, gaussians, binding = scene
    mirrored = vertices * torch.tensor([-1.0, 1.0, 1.0])
    f, r = deformation_gradients(vertices.to(device), triangles.to(device), mirrored.to(device))
    # the implicit tetrahedron keeps det F = (|n'|/|n|)^{3/2} > 0; R stays a rotation
    assert (torch.linalg.det(f.cpu()) > 0).all()
    assert torch.allclose(torch.linalg.det(r.cpu()), torch.ones(len(triangles)), atol=1e-5)
    assert torch.allclose(r.cpu().transpose(1, 2) @ r.cpu(), torch.eye(3).expand(len(triangles), 3, 3), atol=1e-5)


def test_subsets_touch_only_the_selected_gaussians_and_their_triangles(scene, device):
    vertices, triangles, gaussians, binding = scene
    g = torch.Generator().manual_seed(7)
    deformed = vertices + 0.01 * torch.randn(vertices.shape, generator=g)
    full = [x.clone() for x in GaussianSkinner(vertices, triangles, binding, gaussians, device).deform(deformed.to(device))]
    skinner = GaussianSkinner(vertices, triangles, binding, gaussians, device)
    mask = torch.rand(len(gaussians), generator=g) < 0.3
    for selection, ids in ((mask, torch.nonzero(mask)[:, 0]), (torch.tensor([5, 2, 2, 299]), torch.tensor([5, 2, 2, 299]))):
        out = skinner.deform(deformed.to(device), selection.to(device))
        assert out[0].shape == (len(ids), 3) and out[1].shape == (len(ids), 3, 3)
        assert torch.equal(skinner.selected.cpu(), ids)  # the rows' Gaussian ids
        for mine, ref in zip(out, full):
            assert torch.equal(mine.cpu(), ref.cpu()[ids])
    means, covars, none = skinner.deform(deformed.to(device), rotations=False)  # no SVDs: same means/covariances
    assert none is None and torch.equal(means.cpu(), full[0].cpu()) and torch.equal(covars.cpu(), full[1].cpu())
    # after the index-list call only the triangles of Gaussians 5, 2, 299 have gradients
    fresh = GaussianSkinner(vertices, triangles, binding, gaussians, device)
    fresh.deform(deformed.to(device), torch.tensor([5, 2, 299], device=device))
    touched = torch.zeros(len(triangles), dtype=torch.bool)
    touched[binding.triangle[[5, 2, 299]]] = True
    computed = fresh.gradients.f.cpu().abs().sum(dim=(1, 2)) > 0
    assert torch.equal(computed, touched)
    assert (fresh.means[3:] == 0).all()  # output rows past M untouched
    empty = fresh.deform(deformed.to(device), torch.zeros(len(gaussians), dtype=torch.bool, device=device))
    assert empty[0].shape == (0, 3)


def test_view_direction_rotation_keeps_colours_under_rigid_motion(scene, device):
    """Rotating garment and camera together must not change any Gaussian's SH colour."""
    vertices, triangles, gaussians, binding = scene
    skinner = GaussianSkinner(vertices, triangles, binding, gaussians, device)
    camera = torch.tensor([0.2, 0.3, 1.5])
    skinner.deform(vertices.to(device))
    rest_colour = eval_sh(gaussians.sh, gaussians.means - camera)
    assert torch.allclose(eval_sh(gaussians.sh, skinner.rest_view_dirs(camera).cpu()), rest_colour, atol=1e-5)
    q, t = rotation([1.0, 0.2, 0.1], 1.3), torch.tensor([0.0, 1.0, 0.5])
    means, _, rots = skinner.deform((vertices @ q.T + t).to(device))
    dirs = skinner.rest_view_dirs(q @ camera + t).cpu()
    assert torch.allclose(dirs, gaussians.means - camera, atol=2e-5)
    assert torch.allclose(dirs, (rots.cpu().transpose(1, 2) @ (means.cpu() - (q @ camera + t))[:, :, None])[:, :, 0])
    assert torch.allclose(eval_sh(gaussians.sh, dirs), rest_colour, atol=1e-4)
    # without the rotation the colours would change: the test can fail
    assert not torch.allclose(eval_sh(gaussians.sh, means.cpu() - (q @ camera + t)), rest_colour, atol=1e-2)
    skinner.deform(vertices.to(device), rotations=False)
    with pytest.raises(SplatwearError, match="rotations"):
        skinner.rest_view_dirs(camera)


def test_skin_gaussians_on_a_garment_like_object(scene):
    vertices, triangles, gaussians, binding = scene

    class Garmentish:
        pass

    garment = Garmentish()
    garment.vertices, garment.triangles, garment.gaussians, garment.binding = vertices, triangles, gaussians, binding
    means, _, _ = skin_gaussians(garment, vertices + 1.0, mask=torch.tensor([0, 1]))
    assert torch.allclose(means, gaussians.means[:2] + 1.0, atol=1e-6)
    skinner = GaussianSkinner.from_garment(garment)
    assert torch.equal(skinner.gaussians_on(torch.ones(len(triangles), dtype=torch.bool)), torch.arange(len(gaussians)))


def test_bad_inputs_raise_clear_errors(scene):
    vertices, triangles, gaussians, binding = scene
    with pytest.raises(SplatwearError, match="300 Gaussians"):
        GaussianSkinner(vertices, triangles, binding[:10], gaussians)
    wrong = Binding(binding.triangle, (binding.anchor + 1) % len(vertices), binding.offset)
    with pytest.raises(SplatwearError, match="not vertices of their triangle"):
        GaussianSkinner(vertices, triangles, wrong, gaussians)
    flat = vertices.clone()
    flat[triangles[binding.triangle[0]]] = flat[triangles[binding.triangle[0], 0]].clone()  # collapse one bound triangle
    with pytest.raises(SplatwearError, match="degenerate"):
        GaussianSkinner(flat, triangles, binding, gaussians)
    skinner = GaussianSkinner(vertices, triangles, binding, gaussians)
    with pytest.raises(SplatwearError, match="vertices"):
        skinner.deform(vertices[:-1])
    with pytest.raises(SplatwearError, match="mask"):
        skinner.deform(vertices, torch.ones(3, dtype=torch.bool))
    with pytest.raises(SplatwearError, match="indices"):
        skinner.deform(vertices, torch.tensor([300]))
    with pytest.raises(SplatwearError, match="triangle vertex indices"):
        deformation_gradients(vertices, triangles + 1000, vertices)


def test_time_skinning_reports_medians():
    result = time_skinning(num_gaussians=2000, num_triangles=200, repeats=2)
    assert result["gaussians"] == 2000 and 150 <= result["triangles"] <= 250
    assert result["all_ms"] > 0 and result["subset_ms"] > 0 and result["all_without_rotations_thread_cpu_ms"] > 0 and 0 < result["subset_gaussians"] < 2000


def test_deform_into_caller_buffers_with_view_dirs(scene, device):
    """``out`` rows and ``view_from`` give what the skinner's own buffers and rest_view_dirs give."""
    import pytest

    from splatwear.errors import SplatwearError

    vertices, triangles, gaussians, binding = scene
    g = torch.Generator().manual_seed(8)
    deformed = (vertices + 0.02 * torch.randn(vertices.shape, generator=g)).to(device)
    mask = (torch.rand(len(gaussians), generator=g) < 0.5).to(device)
    centre = [0.3, 1.2, 2.5]
    plain = GaussianSkinner(vertices, triangles, binding, gaussians, device)
    means_ref, covars_ref, _ = (x.clone() for x in plain.deform(deformed, mask))
    dirs_ref = plain.rest_view_dirs(centre).clone()
    m = means_ref.shape[0]
    big = len(gaussians) + 7
    out = (torch.full((big, 3), 9.0, device=device), torch.full((big, 3, 3), 9.0, device=device), torch.full((big, 3), 9.0, device=device))
    skinner = GaussianSkinner(vertices, triangles, binding, gaussians, device)
    means, covars, rots = skinner.deform(deformed, mask, out=(out[0][5:], out[1][5:], out[2][5:]), view_from=centre)
    assert means.data_ptr() == out[0][5:].data_ptr() and torch.equal(means, means_ref) and torch.equal(covars, covars_ref)
    assert torch.allclose(out[2][5 : 5 + m], dirs_ref, atol=1e-6)
    assert (out[0][:5] == 9.0).all() and (out[0][5 + m :] == 9.0).all()  # rows outside untouched
    assert (skinner.means == 0).all()  # its own buffers unused
    with pytest.raises(SplatwearError, match="view_from needs rotations"):
        skinner.deform(deformed, mask, rotations=False, view_from=centre)
    with pytest.raises(SplatwearError, match="out buffers"):
        skinner.deform(deformed, mask, out=(out[0][:2], out[1], out[2]))
