"""The layer stage's Warp kernels against splatwear.layers.reference: the k-layer rasterizer and
vertex projection, face normals, the level-set projection. (Algorithm 1 and the visibility
growth are compared with their references through LayerResolver in test_resolver.py and
test_extensions.py.)"""

import numpy as np
import pytest
import torch

from splatwear.core import Camera
from splatwear.core import triangle_normals
from splatwear.layers import KLayerRasterizer, LevelSetProjector, VirtualCameraRig, decode_keys
from splatwear.layers import reference
from splatwear.layers.synthetic import grid_sheet, nested_scene, tube


def _random_scene(seed: int, n_tris: int = 60):
    rng = np.random.default_rng(seed)
    centres = rng.uniform(-0.2, 0.2, (n_tris, 1, 3))
    verts = (centres + rng.normal(0.0, 0.12, (n_tris, 3, 3))).reshape(-1, 3).astype(np.float32)
    tris = np.arange(3 * n_tris).reshape(-1, 3)
    return verts, tris


def _views(device, res):
    rig = VirtualCameraRig("A", resolution=res, device=device)
    user = Camera.look_at((0.6, 0.3, 1.2), (0.0, 0.0, 0.0), 40, 30, 50.0)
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


@pytest.mark.parametrize("strategy", ["kbuffer", "peel"])
def test_masked_rasterizer_matches_brute_force(device, strategy):
    """Views before ``split`` draw only the triangles with bit 1 of ``active``, the others those
    with bit 2 (the rig's and the user view's masks): bit for bit the reference's."""
    res, k = 24, 3
    verts, tris = _random_scene(4)
    active = np.random.default_rng(4).integers(0, 4, len(tris)).astype(np.uint8)
    views = _views(device, res)
    split = views.count - 1  # the virtual views, then the user view
    keys = KLayerRasterizer(k, strategy, device=device).rasterize(
        torch.from_numpy(verts).to(device), torch.from_numpy(tris).to(device, torch.int32), views, torch.from_numpy(active).to(device), split
    )
    args = (verts, tris, views.viewmats.cpu().numpy(), views.proj.cpu().numpy(), views.ortho.cpu().numpy(), res, k)
    ref = reference.rasterize(*args, active=active, split=split)
    np.testing.assert_array_equal(keys.cpu().numpy(), ref)
    rig_only = reference.rasterize(verts, tris[active & 1 > 0], *args[2:])
    user_only = reference.rasterize(verts, tris[active & 2 > 0], *args[2:])
    ids = np.where(ref == -1, -1, ref & 0xFFFFFFFF)
    np.testing.assert_array_equal(ids[:split] == -1, rig_only[:split] == -1)
    np.testing.assert_array_equal(ids[split:] == -1, user_only[split:] == -1)
    assert (ref[:split] != -1).sum() > 100 and (ref[split:] != -1).sum() > 20


@pytest.mark.parametrize("strategy", ["kbuffer", "peel"])
def test_touched_tiles_and_their_clearing_match_reference(device, strategy):
    """The rasterizer flags exactly the (view, row, 16-pixel tile)s that hold a fragment, and
    ``clear_tiles_kernel`` empties the touched tiles of the listed views (``reference.clear_tiles``)."""
    import warp as wp

    from splatwear.layers import kernels

    res, k = 40, 3  # 40 = 2.5 tiles: a partial last tile
    verts, tris = _random_scene(6)
    views = _views(device, res)
    r = KLayerRasterizer(k, strategy, device=device)
    keys = r.rasterize(torch.from_numpy(verts).to(device), torch.from_numpy(tris).to(device, torch.int32), views).cpu().numpy()
    touched = wp.to_torch(r.touched_warp).cpu().numpy()
    np.testing.assert_array_equal(touched, reference.touched_tiles(keys))
    assert 0 < touched.sum() < touched.size
    listed = [0, views.count - 1]
    want_keys, want_touched = reference.clear_tiles(keys, touched, listed)
    ids = torch.tensor(listed, dtype=torch.int32, device=device)
    wp.launch(kernels.clear_tiles_kernel, dim=(len(listed), res), inputs=[r.keys_warp, r.touched_warp, wp.from_torch(ids)], device=str(r._wdev))
    wp.synchronize()
    np.testing.assert_array_equal(wp.to_torch(r.keys_warp).cpu().numpy().view(np.int64), want_keys)
    np.testing.assert_array_equal(wp.to_torch(r.touched_warp).cpu().numpy(), want_touched)
    assert (want_keys[listed] == -1).all() and (want_keys[1] != -1).any()


@pytest.mark.parametrize("threads", [1, 2])
def test_redraw_draws_the_listed_views_and_keeps_the_others(threads):
    """``redraw``: the listed views as a full draw of the new vertices would give them, every
    other view's keys exactly as the previous call left them."""
    res, k = 24, 3
    verts, tris = _random_scene(5)
    moved = verts + np.float32(0.03)
    views = _views("cpu", res)
    tris_t = torch.from_numpy(tris).to(torch.int32)
    r = KLayerRasterizer(k, threads=threads)
    before = r.rasterize(torch.from_numpy(verts), tris_t, views).clone()
    after = r.rasterize(torch.from_numpy(moved), tris_t, views, redraw=[1, 3, views.count - 1])
    full = KLayerRasterizer(k).rasterize(torch.from_numpy(moved), tris_t, views)
    for v in range(views.count):
        expected = full[v] if v in (1, 3, views.count - 1) else before[v]
        assert torch.equal(after[v], expected), v
    assert not torch.equal(before[1], full[1])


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
    f = res / (2.0 * half)  # pixels per metre
    K = torch.tensor([[f, 0.0, res / 2.0], [0.0, f, res / 2.0], [0.0, 0.0, 1.0]])
    user = Camera(torch.tensor([[1.0, 0, 0, 0], [0, -1.0, 0, 0], [0, 0, -1.0, 2.0], [0, 0, 0, 1.0]]), K, res, res, "orthographic")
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


def test_face_normals_kernel_matches_reference(device):
    import warp as wp

    from splatwear.layers import kernels

    verts, tris, _ = nested_scene(800, seed=1)
    out = torch.zeros((len(tris), 3), dtype=torch.float32, device=device)
    wp.launch(
        kernels.face_normals_kernel,
        dim=len(tris),
        inputs=[wp.from_torch(torch.from_numpy(verts).to(device), dtype=wp.vec3), wp.from_torch(torch.from_numpy(tris).to(device, torch.int32)),
                wp.zeros(0, dtype=wp.int32, device="cuda:0" if device == "cuda" else "cpu"), wp.from_torch(out, dtype=wp.vec3)],
        device="cuda:0" if device == "cuda" else "cpu",
    )
    np.testing.assert_allclose(out.cpu().numpy(), triangle_normals(verts.astype(np.float64), tris.astype(np.int64)), atol=2e-5)


def _body():
    """A closed, non-convex body: a capped tube with a wavy radius (0.12–0.18 m)."""
    return tube(lambda a, y: 0.15 + 0.03 * np.sin(3.0 * a) * np.cos(2.0 * y), (0.0, 0.6), n_around=40, n_up=12, caps=True)


def test_winding_number_reference_is_inside_outside():
    verts, tris = _body()
    w = reference.winding_number(verts, tris, np.array([[0.0, 0.3, 0.0], [0.0, 0.3, 0.5], [0.0, 1.0, 0.0]]))
    np.testing.assert_allclose(w, [1.0, 0.0, 0.0], atol=1e-9)


@pytest.mark.parametrize("mode", ["inside", "exact"])
def test_projection_matches_reference(device, mode):
    verts, tris = _body()
    rng = np.random.default_rng(3)
    # Two garments of 60 vertices each around the torso, 3 cm inside to 4 cm outside the body.
    n = 120
    angle = rng.uniform(0.0, 2.0 * np.pi, n)
    y = rng.uniform(0.1, 0.5, n)
    radius = 0.15 + 0.03 * np.sin(3.0 * angle) * np.cos(2.0 * y) + rng.uniform(-0.03, 0.04, n)
    points = np.stack([radius * np.sin(angle), y, radius * np.cos(angle)], 1).astype(np.float32)
    scene = torch.from_numpy(np.concatenate([verts, points])).to(device)
    offsets = (0.005, 0.02)
    proj = LevelSetProjector(torch.from_numpy(tris), [len(verts), 60, 60], offsets, mode, device)
    out = proj.project(scene).cpu().numpy()
    np.testing.assert_array_equal(out[: len(verts)], verts)  # the body is untouched
    level = np.repeat(offsets, 60)
    expected = reference.levelset_project(verts, tris, points, level, exact=mode == "exact")
    np.testing.assert_allclose(out[len(verts) :], expected, atol=2e-5)
    moved = np.linalg.norm(out[len(verts) :] - points, axis=1) > 1e-6
    if mode == "inside":  # some were inside their level set and moved, some were outside and stayed
        assert 10 < moved.sum() < n - 10
    else:
        assert moved.sum() > n - 3


def test_listed_triangles_and_vertices_match_reference(device):
    """``triangle_ids`` / ``vertex_ids``: only the listed triangles are drawn (the reference with
    the others masked out) and only the listed vertices projected; face normals of the listed
    triangles only, the other rows left as they were."""
    import warp as wp

    from splatwear.layers import kernels

    res, k = 24, 3
    verts, tris = _random_scene(7)
    listed = np.sort(np.random.default_rng(7).choice(len(tris), len(tris) // 2, replace=False))
    vertex_ids = np.unique(tris[listed])
    views = _views(device, res)
    r = KLayerRasterizer(k, device=device)
    keys = r.rasterize(torch.from_numpy(verts).to(device), torch.from_numpy(tris).to(device, torch.int32), views,
                       triangle_ids=torch.from_numpy(listed).to(device, torch.int32), vertex_ids=torch.from_numpy(vertex_ids).to(device, torch.int32))
    drawn = np.zeros(len(tris), dtype=np.uint8)
    drawn[listed] = 3
    args = (verts, tris, views.viewmats.cpu().numpy(), views.proj.cpu().numpy(), views.ortho.cpu().numpy(), res, k)
    np.testing.assert_array_equal(keys.cpu().numpy(), reference.rasterize(*args, active=drawn, split=views.count))
    sx = r._proj_buffers[0].cpu().numpy()
    rx, _, _ = reference.project_vertices(verts, views.viewmats[0].cpu().numpy(), views.proj[0].cpu().numpy(), bool(views.ortho[0]), 0.01)
    np.testing.assert_array_equal(sx[0, vertex_ids], rx[vertex_ids])
    wdev = "cuda:0" if device == "cuda" else "cpu"
    out = torch.full((len(tris), 3), 7.0, device=device)
    wp.launch(kernels.face_normals_kernel, dim=len(listed), device=wdev,
              inputs=[wp.from_torch(torch.from_numpy(verts).to(device), dtype=wp.vec3), wp.from_torch(torch.from_numpy(tris).to(device, torch.int32)),
                      wp.from_torch(torch.from_numpy(listed).to(device, torch.int32)), wp.from_torch(out, dtype=wp.vec3)])  # fmt: skip
    want = np.full((len(tris), 3), 7.0)
    want[listed] = triangle_normals(verts.astype(np.float64), tris.astype(np.int64))[listed]
    np.testing.assert_allclose(out.cpu().numpy(), want, atol=2e-5)
