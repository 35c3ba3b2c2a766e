"""Algorithm 1 cases (docs/design.md's reading) on small synthetic scenes, and the kernels vs references."""

import math

import numpy as np
import pytest
import torch

from splatwear.config import LayerConfig
from splatwear.errors import SplatwearError
from splatwear.core import Camera
from splatwear.layers import KLayerRasterizer, LayerResolver, decode_keys, gaussian_triangle_index, triangle_layers
from splatwear.layers.synthetic import box, concat_meshes, grid_sheet, nested_scene, tube
from splatwear.layers import reference

RES = 64


def _camera(eye, target=(0.0, 0.0, 0.0), size=RES):
    return Camera.look_at(eye, target, size, size, 30.0)


HEAD_ON = (0.0, 0.0, 1.5)


def _scene(parts, layers, device):
    verts, tris, counts = concat_meshes(parts)
    layer = torch.repeat_interleave(torch.tensor(layers, dtype=torch.int32), torch.tensor(counts))
    return torch.from_numpy(verts).to(device), torch.from_numpy(tris), layer, counts


EXTENSIONS_OFF = {"fall_through_bad": False, "history_drops_bad": False, "bad_hold": 0, "grow_visible": 0, "flood_rings": 0, "bad_ring": 0}


def _resolver(tris, layer, method, device, **cfg):
    """A resolver with history 1 and, unless given, method ours' extensions off."""
    config = LayerConfig(history=cfg.pop("history", 1), **{**EXTENSIONS_OFF, **cfg})
    return LayerResolver(tris, layer, config=config, device=device, method=method, resolution=RES)


def _centroids(verts, tris):
    return verts.cpu()[tris].mean(1)


def _bump(height, z0, radius=0.06):
    return lambda x, y: z0 + height * np.exp(-(x**2 + y**2) / radius**2)


def test_front_penetration_is_caught(device):
    """The body bulges 1.5 cm through a shirt right in front of the user: culled by Algorithm 1."""
    body = grid_sheet(16, 16, z=_bump(0.035, 0.0))
    shirt = grid_sheet(16, 16, z=0.02)
    verts, tris, layer, counts = _scene([body, shirt], [0, 1], device)
    poking = torch.zeros(len(tris), dtype=torch.bool)
    poking[: counts[0]] = verts.cpu()[tris[: counts[0]]][..., 2].min(1).values > 0.021
    assert poking.sum() > 4
    user = _camera(HEAD_ON)
    seen = {m: _resolver(tris, layer, m, device).resolve(verts, user).cpu() for m in ("single_view_visible", "single_view_processed", "ours_paper")}
    assert seen["single_view_visible"][poking].any()  # the raw top ids show the bulge
    for method in ("single_view_processed", "ours_paper"):
        assert not seen[method][poking].any(), method
        # The shirt over the bulge is shown instead.
        over = (layer == 1) & (_centroids(verts, tris)[:, :2].norm(dim=1) < 0.03)
        assert seen[method][over].all(), method


def test_sideways_penetration_needs_the_rig(device):
    """A grazing user view (80° off the outer garment's normal) sees an inner bump poking 1 cm
    through the outer garment, but the outer triangle behind it fails the 70° normal test there;
    the rig's head-on camera catches it, and the inter-view pass removes it from the user view."""
    inner = grid_sheet(16, 16, z=_bump(0.025, -0.015, radius=0.07))
    outer = grid_sheet(16, 16, z=0.0)
    verts, tris, layer, counts = _scene([inner, outer], [1, 2], device)
    poking = torch.zeros(len(tris), dtype=torch.bool)
    poking[: counts[0]] = verts.cpu()[tris[: counts[0]]][..., 2].min(1).values > 0.002
    assert poking.sum() > 4
    angle = math.radians(80.0)
    user = _camera((1.5 * math.sin(angle), 0.0, 1.5 * math.cos(angle)))
    single = _resolver(tris, layer, "single_view_processed", device)
    ours = _resolver(tris, layer, "ours_paper", device)
    seen_single = single.resolve(verts, user).cpu()
    seen_ours = ours.resolve(verts, user).cpu()
    assert seen_single[poking].any()
    assert not single.bad_triangles().cpu()[poking].any()
    assert ours.bad_triangles().cpu()[poking].all()
    assert not seen_ours[poking].any()


@pytest.mark.parametrize("fall_through", [False, True])
def test_protrusion_outside_the_outer_silhouette(device, fall_through):
    """An inner bump poking through the outer garment, seen by the user edge-on from the side
    with the body behind it: the rig's head-on camera marks it bad, but docs/design.md's reading can
    only replace it with a higher layer behind it, and there is none, so it stays visible; the
    opt-in fall-through shows the first non-bad triangle behind it (the body) instead."""
    inner = grid_sheet(16, 16, z=_bump(0.025, -0.005, radius=0.06))
    outer = grid_sheet(16, 16, z=0.0)
    body = box((-0.5, -0.3, -0.3), (-0.3, 0.3, 0.3), 8)
    verts, tris, layer, counts = _scene([body, inner, outer], [0, 1, 2], device)
    poking = torch.zeros(len(tris), dtype=torch.bool)
    first = counts[0]
    poking[first : first + counts[1]] = verts.cpu()[tris[first : first + counts[1]]][..., 2].min(1).values > 0.004
    assert poking.sum() > 4
    ours = _resolver(tris, layer, "ours", device, fall_through_bad=fall_through)
    seen = ours.resolve(verts, _camera((1.5, 0.0, 0.0))).cpu()
    assert ours.bad_triangles().cpu()[poking].all()
    assert bool(seen[poking].any()) == (not fall_through)
    body_face = torch.zeros(len(tris), dtype=torch.bool)
    body_face[:first] = _centroids(verts, tris)[:first, 0] > -0.31  # the box face towards the user
    behind = body_face & ~seen if not fall_through else body_face & seen
    assert behind.any()


def test_same_garment_fold_is_not_culled(device):
    """A Z-fold of one garment (three plies 5 mm apart, the middle one reversed) over a closed
    body: same-layer pairs never penetrate, so the top ply stays and nothing joins `bad`."""
    body = box((-0.3, -0.3, -0.3), (0.3, 0.3, 0.0), 12)
    top = grid_sheet(8, 8, (-0.1, 0.1), (-0.1, 0.1), z=0.03)
    middle = grid_sheet(8, 8, (-0.1, 0.1), (-0.1, 0.1), z=0.025, flip=True)
    bottom = grid_sheet(8, 8, (-0.1, 0.1), (-0.1, 0.1), z=0.02)
    verts, tris, layer, counts = _scene([body, top, middle, bottom], [0, 1, 1, 1], device)
    ours = _resolver(tris, layer, "ours_paper", device)
    seen = ours.resolve(verts, _camera(HEAD_ON)).cpu()
    first, plies = counts[0], counts[1]
    assert not ours.bad_triangles().any()
    assert seen[first : first + plies].all()
    assert not seen[first + plies :].any()


@pytest.mark.parametrize("normal_angle, culled", [(70.0, False), (180.0, True)])
def test_outer_back_faces_are_not_penetrations(device, normal_angle, culled):
    """The body seen through an opening of a garment whose far panel (facing away, 2 cm behind)
    is of a higher layer: not a penetration thanks to the normal test (without it, culled)."""
    body = grid_sheet(12, 12, z=0.0)
    back_panel = grid_sheet(12, 12, z=-0.02, flip=True)
    verts, tris, layer, counts = _scene([body, back_panel], [0, 1], device)
    ours = _resolver(tris, layer, "ours_paper", device, normal_angle_deg=normal_angle)
    seen = ours.resolve(verts, _camera(HEAD_ON)).cpu()
    assert bool(ours.bad_triangles()[: counts[0]].any()) == culled
    assert bool(seen[: counts[0]].all()) == (not culled)


def test_history_filter_and_always_visible(device):
    sheet = grid_sheet(6, 6, z=0.0)
    verts, tris, layer, counts = _scene([sheet], [1], device)
    always = torch.zeros(counts[0], dtype=torch.bool)
    always[:3] = True
    r = LayerResolver(tris, layer, always_visible=always[:5], config=LayerConfig(history=3), device=device, method="single_view_visible", resolution=32)
    looking = _camera(HEAD_ON, size=32)
    away = _camera(HEAD_ON, target=(0.0, 0.0, 3.0), size=32)  # looks away from the sheet
    first = r.resolve(verts, looking).clone()
    assert first.sum() > 20
    for _ in range(2):  # still shown during the next m − 1 = 2 frames
        assert torch.equal(r.resolve(verts, away), first)
    gone = r.resolve(verts, away).cpu()
    assert torch.equal(gone, always)
    r.resolve(verts, looking)
    r.reset()
    assert torch.equal(r.resolve(verts, away).cpu(), always)


def test_naive_and_gaussian_mask(device):
    body = grid_sheet(4, 4, z=0.0)
    shirt = grid_sheet(4, 4, z=0.02)
    verts, tris, layer, counts = _scene([body, shirt], [0, 1], device)
    index = gaussian_triangle_index([torch.tensor([0, 5, 31]), torch.tensor([0, 1, 31])], counts)
    assert index.tolist() == [0, 5, 31, 32, 33, 63]
    naive = LayerResolver(tris, layer, gaussian_triangle=index, device=device, method="naive")
    assert naive.resolve(verts).all() and naive.gaussian_mask().all()
    ours = LayerResolver(tris, layer, gaussian_triangle=index, config=LayerConfig(history=1), device=device, resolution=RES)
    vis = ours.resolve(verts, _camera(HEAD_ON)).clone()
    assert vis[counts[0] :].all() and not vis[: counts[0]].any()
    assert ours.gaussian_mask().cpu().tolist() == [False, False, False, True, True, True]
    with pytest.raises(SplatwearError, match="user's camera"):
        ours.resolve(verts)
    with pytest.raises(SplatwearError, match="method"):
        LayerResolver(tris, layer, method="magic")
    with pytest.raises(SplatwearError, match="gaussian_triangle"):
        LayerResolver(tris, layer, gaussian_triangle=torch.tensor([64]))


def test_triangle_layers():
    assert triangle_layers([2, 1, 3]).tolist() == [0, 0, 1, 2, 2, 2]


@pytest.mark.parametrize("method, fall_through", [("ours_paper", False), ("ours", True), ("single_view_processed", False), ("single_view_visible", False)])
def test_resolver_kernels_match_reference(device, method, fall_through):
    """Algorithm-1 kernels and visibility vs the plain numpy reference on a bumpy nested scene."""
    def shirt(a, y):  # three bumps pushing the shirt up to 3 cm through the jacket
        r = np.full_like(a, 0.17)
        for ca in (0.3, 1.4, 3.5):
            r += 0.05 * np.exp(-((np.angle(np.exp(1j * (a - ca))) / 0.4) ** 2) - ((y - 0.2) / 0.08) ** 2)
        return r

    verts_np, tris_np, counts = concat_meshes([tube(0.15, (0.0, 0.4), 40, 12, caps=True), tube(shirt, (0.05, 0.35), 40, 12), tube(0.19, (0.03, 0.37), 40, 12)])
    verts = torch.from_numpy(verts_np).to(device)
    layer = triangle_layers(counts)
    cfg = LayerConfig(history=1, views="A", **{**EXTENSIONS_OFF, "fall_through_bad": fall_through})
    r = LayerResolver(torch.from_numpy(tris_np), layer, config=cfg, device=device, method=method, resolution=48)
    eye = (-1.04, 0.4, 0.6) if fall_through else (0.4, 0.4, 1.2)  # the first sees bumps at its silhouette
    user = Camera.look_at(eye, (0.0, 0.2, 0.0), 64, 48, 35.0)
    visible = r.resolve(verts, user).cpu().numpy()
    views = r.views
    raw = KLayerRasterizer(cfg.layers, device=device).rasterize(verts, torch.from_numpy(tris_np).to(device, torch.int32), views).cpu().numpy()
    vm, pj, orth = (t.cpu().numpy() for t in (views.viewmats, views.proj, views.ortho))
    bad = None
    if method == "single_view_visible":
        top = np.where(raw[:, 0] == -1, -1, raw[:, 0] & 0xFFFFFFFF)
    else:
        top, bad = reference.algorithm1(raw, verts_np, tris_np, layer.numpy(), vm, pj, orth, cfg.depth_tolerance, cfg.normal_cos)
        assert len(bad) > 0
        assert set(np.nonzero(r.bad_triangles().cpu().numpy())[0].tolist()) == bad
        np.testing.assert_array_equal(decode_keys(r.keys.cpu())[0][:, 0].numpy(), top)
    u = views.user_index
    expected = reference.mark_visible(top[u], len(tris_np), raw[u], bad if fall_through else None)
    np.testing.assert_array_equal(visible, expected)
    if fall_through:  # the fall-through changed something on this scene
        assert not np.array_equal(expected, reference.mark_visible(top[u], len(tris_np)))


def test_maps_expose_id_depth_normal():
    body = grid_sheet(4, 4, z=0.0)
    verts, tris, layer, _ = _scene([body], [0], "cpu")
    r = _resolver(tris, layer, "single_view_processed", "cpu")
    r.resolve(verts, _camera(HEAD_ON))
    maps = r.maps()
    hit = maps["id"][0, 0] >= 0
    assert hit.sum() > 50 and (maps["id"][0, 1] == -1).all()
    assert torch.allclose(maps["depth"][0, 0][hit], torch.full((int(hit.sum()),), 1.5), atol=1e-5)
    assert torch.allclose(maps["normal"][0, 0][hit], torch.tensor([0.0, 0.0, 1.0]).expand(int(hit.sum()), 3))
