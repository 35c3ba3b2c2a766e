"""Warp kernels against the torch float64 references (small random inputs)."""

import torch
import warp as wp

from splatwear.garment import Binding
from splatwear.skin import GaussianSkinner, TriangleGradients, closest_triangles
from splatwear.skin import reference
from splatwear.skin.kernels import polar_rotation, polar_rotation_svd
from splatwear.splat import GaussianSet


def bumpy_sphere(subdivisions: int = 2, seed: int = 0):
    import trimesh

    mesh = trimesh.creation.icosphere(subdivisions=subdivisions, radius=0.3)
    g = torch.Generator().manual_seed(seed)
    vertices = torch.tensor(mesh.vertices, dtype=torch.float32)
    vertices *= 1.0 + 0.1 * torch.rand(len(vertices), 1, generator=g)
    return vertices, torch.tensor(mesh.faces, dtype=torch.int64)


def random_deformation(vertices: torch.Tensor, seed: int = 1) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    a = torch.eye(3) + 0.3 * torch.randn(3, 3, generator=g)
    return vertices @ a.T + 0.01 * torch.randn(vertices.shape, generator=g) + torch.tensor([0.1, 1.0, -0.2])


def random_gaussians_on(vertices, triangles, n: int, seed: int = 2):
    g = torch.Generator().manual_seed(seed)
    tri = torch.randint(0, triangles.shape[0], (n,), generator=g)
    corner = torch.randint(0, 3, (n,), generator=g)
    anchor = triangles[tri, corner]
    offset = 0.01 * torch.randn(n, 3, generator=g)
    gaussians = GaussianSet(
        vertices[anchor] + offset,
        torch.randn(n, 4, generator=g),
        torch.randn(n, 3, generator=g) - 5.0,
        torch.randn(n, generator=g),
        torch.randn(n, 16, 3, generator=g),
    )
    return gaussians, Binding(tri, anchor, offset)


def test_triangle_gradients_match_reference(device):
    rest, tris = bumpy_sphere()
    deformed = random_deformation(rest)
    f, r = TriangleGradients(rest, tris, device).compute(deformed.to(device))
    f_ref, r_ref = reference.triangle_gradients(rest, tris, deformed)
    assert torch.allclose(f.cpu().double(), f_ref, atol=2e-5)
    assert torch.allclose(r.cpu().double(), r_ref, atol=1e-4)
    assert torch.allclose(torch.linalg.det(r.cpu().double()), torch.ones(len(tris), dtype=torch.float64), atol=1e-5)


def test_skin_kernel_matches_reference(device):
    rest, tris = bumpy_sphere()
    gaussians, binding = random_gaussians_on(rest, tris, 500)
    deformed = random_deformation(rest)
    means, covars, rots = GaussianSkinner(rest, tris, binding, gaussians, device).deform(deformed.to(device))
    m_ref, c_ref, r_ref = reference.skin_gaussians(rest, tris, deformed, binding.triangle, binding.anchor, binding.offset,
                                             gaussians.quats, gaussians.log_scales)  # fmt: skip
    assert torch.allclose(means.cpu().double(), m_ref, atol=2e-6)
    scale = c_ref.abs().amax(dim=(1, 2), keepdim=True)
    assert ((covars.cpu().double() - c_ref).abs() / scale).max() < 1e-4
    assert torch.allclose(rots.cpu().double(), r_ref, atol=1e-4)


@wp.kernel
def _polar_kernel(a: wp.array(dtype=wp.mat33), out: wp.array(dtype=wp.mat33)):
    i = wp.tid()
    out[i] = polar_rotation(a[i])


def test_polar_rotation_is_proper_even_for_reflections(device):
    g = torch.Generator().manual_seed(3)
    a = torch.randn(64, 3, 3, generator=g)
    a[:32, :, 0] *= -1.0  # half of them mirrored
    a[0] = torch.diag(torch.tensor([-1.0, 1.0, 1.0]))  # a pure reflection
    a[1] = torch.diag(torch.tensor([2.0, 0.5, -0.1]))
    det_sign = torch.sign(torch.linalg.det(a))
    assert (det_sign < 0).sum() > 20
    wp.init()
    a_dev = a.to(device).contiguous()
    out = torch.zeros_like(a_dev)
    wp.launch(_polar_kernel, dim=64, inputs=[wp.from_torch(a_dev, dtype=wp.mat33)], outputs=[wp.from_torch(out, dtype=wp.mat33)],
              device="cpu" if device == "cpu" else "cuda:0")  # fmt: skip
    wp.synchronize()
    r = out.cpu().double()
    assert torch.allclose(torch.linalg.det(r), torch.ones(64, dtype=torch.float64), atol=1e-5)
    assert torch.allclose(r.transpose(1, 2) @ r, torch.eye(3, dtype=torch.float64).expand(64, 3, 3), atol=1e-5)
    u, _, vh = torch.linalg.svd(a.double())
    fix = torch.ones(64, 3, dtype=torch.float64)
    fix[:, 2] = torch.sign(torch.linalg.det(u @ vh))
    # the pure reflection (row 0) has three equal singular values: its nearest rotation is not unique
    assert torch.allclose(r[1:], (u @ torch.diag_embed(fix) @ vh)[1:], atol=1e-4)


@wp.kernel
def _polar_both_kernel(a: wp.array(dtype=wp.mat33), newton: wp.array(dtype=wp.mat33), svd: wp.array(dtype=wp.mat33)):
    i = wp.tid()
    newton[i] = polar_rotation(a[i])
    svd[i] = polar_rotation_svd(a[i])


def test_polar_rotation_newton_matches_svd(device):
    """det F > 0 takes the Newton path: the same rotation as the SVD (and the float64 reference)
    for cloth-like F (rotation × mild stretch and shear), random F and badly conditioned F."""
    g = torch.Generator().manual_seed(5)
    n = 300
    rot = torch.linalg.qr(torch.randn(n, 3, 3, generator=g, dtype=torch.float64))[0]
    rot = rot * torch.sign(torch.linalg.det(rot))[:, None, None]
    stretch = torch.eye(3, dtype=torch.float64) + 0.2 * torch.randn(n, 3, 3, generator=g, dtype=torch.float64)
    a = rot @ stretch
    a[100:200] = torch.randn(100, 3, 3, generator=g, dtype=torch.float64)
    a[200:] = rot[200:] @ torch.diag_embed(10.0 ** (-3.0 * torch.rand(100, 3, generator=g, dtype=torch.float64)))  # σ from 1e-3 to 1
    a = a * torch.sign(torch.linalg.det(a))[:, None, None]  # det > 0 (flipping all 9 entries flips the sign)
    a32 = a.float().to(device).contiguous()
    newton, svd = torch.zeros_like(a32), torch.zeros_like(a32)
    wp.launch(_polar_both_kernel, dim=n, inputs=[wp.from_torch(a32, dtype=wp.mat33)],
              outputs=[wp.from_torch(newton, dtype=wp.mat33), wp.from_torch(svd, dtype=wp.mat33)],
              device="cpu" if device == "cpu" else "cuda:0")  # fmt: skip
    wp.synchronize()
    u, _, vh = torch.linalg.svd(a)
    exact = u @ vh
    assert torch.allclose(torch.linalg.det(exact), torch.ones(n, dtype=torch.float64))
    assert (newton.cpu().double() - exact).abs().max() < 2e-5
    assert (newton.cpu().double() - svd.cpu().double()).abs().max() < 2e-5


def test_closest_triangles_match_brute_force(device):
    rest, tris = bumpy_sphere(subdivisions=1)
    g = torch.Generator().manual_seed(4)
    points = 0.35 * torch.randn(400, 3, generator=g)
    face, closest = closest_triangles(rest.to(device), tris.to(device), points.to(device))
    distance, best = reference.closest_triangle(rest, tris, points)
    mine = distance.gather(1, face.cpu()[:, None])[:, 0]
    assert torch.allclose(mine, distance.min(dim=1).values, atol=1e-6)
    assert torch.allclose(torch.linalg.norm(closest.cpu().double() - points.double(), dim=1), mine, atol=1e-6)
    second = distance.topk(2, dim=1, largest=False).values[:, 1]
    unique = second - distance.min(dim=1).values > 1e-5  # no tie between two triangles
    assert unique.sum() > 100 and torch.equal(face.cpu()[unique], best[unique])



def test_skin_kernels_compile_for_cuda(tmp_path):
    """The CUDA build of the same kernels (sm_90, ahead of time; no GPU needed)."""
    import splatwear.skin.kernels as kernels

    artifacts = wp.compile_aot_module(kernels, arch=90, module_dir=tmp_path)
    assert artifacts and all(p.exists() and p.stat().st_size > 0 for p in artifacts)
