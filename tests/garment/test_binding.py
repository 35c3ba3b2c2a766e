
import pytest
import torch

from splatwear.errors import SplatwearError
from splatwear.garment import Binding, bind_gaussians
from splatwear.skin import GaussianSkinner
from splatwear.skin import reference
from splatwear.splat import GaussianSet

from _realdata import DATA

TSHIRT = DATA / "garments" / "diffavatar_tshirt.obj"


def tshirt():
    import trimesh

    mesh = trimesh.load(TSHIRT, process=False, force="mesh")
    vertices = torch.tensor(mesh.vertices, dtype=torch.float64) * 0.01  # the file is in centimetres
    return vertices.float(), torch.tensor(mesh.faces, dtype=torch.int64)


def splats_near(vertices, triangles, n: int, spread: float, seed: int = 0) -> GaussianSet:
    g = torch.Generator().manual_seed(seed)
    tri = torch.randint(0, triangles.shape[0], (n,), generator=g)
    w = torch.rand(n, 3, generator=g)
    w = w / w.sum(1, keepdim=True)
    means = (vertices[triangles[tri]] * w[:, :, None]).sum(1) + spread * torch.randn(n, 3, generator=g)
    quats = torch.nn.functional.normalize(torch.randn(n, 4, generator=g), dim=1)
    return GaussianSet(means, quats, torch.full((n, 3), -5.0), torch.zeros(n), torch.zeros(n, 1, 3))


def test_nearest_triangle_agrees_with_brute_force(device):
    import trimesh

    mesh = trimesh.creation.icosphere(subdivisions=2, radius=0.2)
    vertices, triangles = torch.tensor(mesh.vertices, dtype=torch.float32), torch.tensor(mesh.faces)
    gaussians = splats_near(vertices, triangles, 500, spread=0.01)
    binding = bind_gaussians(vertices.to(device), triangles.to(device), gaussians.to(device))
    assert binding.device.type == device
    binding = binding.to("cpu")
    distance, best = reference.closest_triangle(vertices, triangles, gaussians.means)
    nearest = distance.min(dim=1).values
    assert torch.allclose(distance.gather(1, binding.triangle[:, None])[:, 0], nearest, atol=1e-6)
    ordered = distance.topk(2, dim=1, largest=False).values
    unique = ordered[:, 1] - ordered[:, 0] > 1e-5
    assert unique.sum() > 250 and torch.equal(binding.triangle[unique], best[unique])
    assert torch.allclose(binding.distances(vertices, triangles, gaussians.means).double(), nearest, atol=1e-6)
    # anchors: the nearest corner of the bound triangle, offsets mean − anchor
    corners = triangles[binding.triangle]
    assert (corners == binding.anchor[:, None]).any(dim=1).all()
    gaps = torch.linalg.norm(vertices[corners] - gaussians.means[:, None], dim=2)
    assert torch.allclose(torch.linalg.norm(gaussians.means - vertices[binding.anchor], dim=1), gaps.min(dim=1).values)
    assert torch.equal(binding.offset, gaussians.means - vertices[binding.anchor])


def test_identity_skinning_reproduces_rest_means_on_a_real_garment(device):
    vertices, triangles = tshirt()
    gaussians = splats_near(vertices, triangles, 20_000, spread=0.003)
    binding = bind_gaussians(vertices, triangles, gaussians)
    assert binding.distances(vertices, triangles, gaussians.means).max() < 0.05
    assert (binding.rest_means(vertices) - gaussians.means).abs().max() < 1e-6
    means, _, _ = GaussianSkinner(vertices, triangles, binding, gaussians, device).deform(vertices.to(device))
    assert (means.cpu() - gaussians.means).abs().max() < 1e-6  # metres


def test_binding_container_and_validation():
    b = Binding(torch.tensor([0, 1, 1]), torch.tensor([0, 2, 3]), torch.zeros(3, 3, dtype=torch.float64))
    assert len(b) == 3 and b.offset.dtype == torch.float32 and b.triangle.dtype == torch.int64
    assert torch.equal(b[1:].anchor, torch.tensor([2, 3])) and len(b[torch.tensor([True, False, True])]) == 2
    assert torch.equal(b[-1].anchor, torch.tensor([3]))
    triangles = torch.tensor([[0, 1, 2], [1, 2, 3]])
    b.check(4, triangles)
    joined = Binding.cat([b, b], vertex_offsets=[0, 4], triangle_offsets=[0, 2])
    joined.check(8, torch.cat([triangles, triangles + 4]))
    with pytest.raises(SplatwearError, match="2 triangles"):
        Binding(torch.tensor([2]), torch.tensor([0]), torch.zeros(1, 3)).check(4, triangles)
    with pytest.raises(SplatwearError, match="4 vertices"):
        Binding(torch.tensor([1]), torch.tensor([4]), torch.zeros(1, 3)).check(4, triangles)
    with pytest.raises(SplatwearError, match="not vertices"):
        Binding(torch.tensor([0]), torch.tensor([3]), torch.zeros(1, 3)).check(4, triangles)
    with pytest.raises(SplatwearError, match="offset"):
        Binding(torch.tensor([0, 1]), torch.tensor([0, 1]), torch.zeros(2, 2))
    with pytest.raises(SplatwearError, match="integer"):
        Binding(torch.tensor([0.0]), torch.tensor([0]), torch.zeros(1, 3))
