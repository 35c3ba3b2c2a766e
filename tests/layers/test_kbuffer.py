import numpy as np
import pytest
import torch

from splatwear.layers import KLayerRasterizer, UserCamera, VirtualCameraRig, decode_keys
from splatwear.layers import reference
from splatwear.layers.synthetic import grid_sheet
from splatwear.splat.camera import intrinsics_from_fov, look_at


def _random_scene(seed: int, n_tris: int = 60):
    rng = np.random.default_rng(seed)
    centres = rng.uniform(-0.2, 0.2, (n_tris, 1, 3))
    verts = (centres + rng.normal(0.0, 0.12, (n_tris, 3, 3))).reshape(-1, 3).astype(np.float32)
    tris = np.arange(3 * n_tris).reshape(-1, 3)
    return verts, tris


def _views(device, res):
    rig = VirtualCameraRig("A", resolution=res, device=device)
    user = UserCamera(look_at((0.6, 0.3, 1.2), (0.0, 0.0, 0.0)), 40, 30, K=intrinsics_from_fov(40, 30, 50.0))
    return rig.views(torch.zeros(3, device=device), torch.tensor(0.55, device=device), user)


@pytest.mark.parametrize("strategy", ["kbuffer", "peel"])
def test_rasterizer_matches_brute_force(device, strategy):
    res, k = 24, 4
    verts, tris = _random_scene(0)
    views = _views(device, res)
    keys = KLayerRasterizer(k, strategy, device=device).rasterize(
        torch.from_numpy(verts).to(device), torch.from_numpy(tris).to(device, torch.int32), views
    )
    ref = reference.rasterize(verts, tris, views.viewmats.cpu().numpy(), views.proj.cpu().numpy(), views.ortho.cpu().numpy(), res, k)
    assert (ref != -1).sum() > 500  # plenty of fragments, several layers deep
    assert (ref[:, k - 1] != -1).sum() > 10
    np.testing.assert_array_equal(keys.cpu().numpy(), ref)


def test_projection_kernel_matches_reference(device):
    verts, _ = _random_scene(1)
    views = _views(device, 32)
    r = KLayerRasterizer(2, device=device)
    sx, sy, sz = (t.cpu().numpy() for t in r.project(torch.from_numpy(verts).to(device), views))
    for v in range(views.count):
        rx, ry, rz = reference.project_vertices(verts, views.viewmats[v].cpu().numpy(), views.proj[v].cpu().numpy(), bool(views.ortho[v]), 0.01)
        np.testing.assert_array_equal(sx[v], rx)
        np.testing.assert_array_equal(sy[v], ry)
        np.testing.assert_array_equal(sz[v], rz)


def test_watertight_sheet_covers_every_pixel_once(device):
    """A sheet whose vertices sit exactly on pixel centres (ties on every edge and vertex)."""
    res = 16
    # Orthographic head-on view of [-1, 1]²: pixel centre x = -1 + (i + 0.5)/8.
    half = 1.0
    lo = -1.0 + 1 / 16 - 0.25  # a pixel centre; the spacing 0.25 m is 2 px, so every vertex is one
    verts, tris = grid_sheet(12, 12, (lo, lo + 3.0), (lo, lo + 3.0), z=0.0)
    verts[:, 2] += 0.25 * verts[:, 0] + 0.1 * verts[:, 1]  # a tilted plane: depth varies
    user = UserCamera(torch.tensor([[1.0, 0, 0, 0], [0, -1.0, 0, 0], [0, 0, -1.0, 2.0], [0, 0, 0, 1.0]]), res, res, camera="orthographic", ortho_extent=(half, half))
    views = VirtualCameraRig(None, res, device=device).views(torch.zeros(3, device=device), torch.tensor(1.0, device=device), user)
    keys = KLayerRasterizer(2, device=device).rasterize(torch.from_numpy(verts).to(device), torch.from_numpy(tris).to(device, torch.int32), views)
    ids, depth = decode_keys(keys.cpu())
    assert (ids[0, 0] >= 0).all() and (ids[0, 1] == -1).all()
    # Depth = 2 − z(x, y) of the plane at each pixel centre, to the 2⁻²⁰ m quantum.
    c = (np.arange(res) + 0.5) / res * 2.0 - 1.0
    x, y = np.meshgrid(c, -c, indexing="xy")
    np.testing.assert_allclose(depth[0, 0].numpy(), 2.0 - (0.25 * x + 0.1 * y), atol=2e-6)


def test_buffers_are_reused_and_cleared(device):
    verts, tris = _random_scene(2, 10)
    views = _views(device, 16)
    r = KLayerRasterizer(3, device=device)
    v = torch.from_numpy(verts).to(device)
    first = r.rasterize(v, torch.from_numpy(tris).to(device, torch.int32), views)
    ptr = first.data_ptr()
    again = r.rasterize(v, torch.from_numpy(tris[:0]).to(device, torch.int32), views)
    assert again.data_ptr() == ptr and (again == -1).all()


def test_threaded_cpu_rasterization_is_identical():
    verts, tris = _random_scene(3)
    views = _views("cpu", 24)
    args = (torch.from_numpy(verts), torch.from_numpy(tris).to(torch.int32), views)
    one = KLayerRasterizer(4).rasterize(*args).clone()
    two = KLayerRasterizer(4, threads=2).rasterize(*args)
    assert (one != -1).sum() > 500
    assert torch.equal(one, two)


def test_key_constants_are_the_intended_unsigned_sentinels():
    """Kernels compare keys against unsigned 64-bit constants (a plain Python int would be an
    int32 constant in Warp, where 2⁶⁴−1 and 2³²−1 both become −1)."""
    import warp as wp

    from splatwear.layers.kernels import EMPTY_KEY, EMPTY_KEY_U64, ID_MASK, ID_MASK_U64

    assert type(EMPTY_KEY_U64) is wp.uint64 and int(EMPTY_KEY_U64) == EMPTY_KEY == 2**64 - 1
    assert type(ID_MASK_U64) is wp.uint64 and int(ID_MASK_U64) == ID_MASK == 2**32 - 1
