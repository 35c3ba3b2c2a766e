"""The extensions of method ``ours`` over ``ours_paper`` (LayerConfig.fall_through_bad,
history_drops_bad, bad_hold, grow_visible, flood_rings, bad_ring): kernels vs references and their effect over frames."""

import numpy as np
import pytest
import torch

from splatwear.config import LayerConfig
from splatwear.core import Camera
from splatwear.layers import LayerResolver, edge_neighbours, triangle_layers
from splatwear.layers import reference
from splatwear.layers.synthetic import concat_meshes, grid_sheet, tube

RES = 64
OFF = {"fall_through_bad": False, "history_drops_bad": False, "bad_hold": 0, "grow_visible": 0, "flood_rings": 0, "bad_ring": 0, "rig_proximity": 0.0, "rig_refresh": 1}


def _user(eye=(0.0, 0.0, 1.5)):
    return Camera.look_at(eye, (0.0, 0.0, 0.0), RES, RES, 30.0)


def _resolver(tris, layer, method="ours", device="cpu", **cfg):
    config = LayerConfig(**{**OFF, "history": 1, **cfg})
    return LayerResolver(tris, layer, config=config, device=device, method=method, resolution=RES)


def test_edge_neighbours_match_brute_force():
    _, tris = grid_sheet(5, 4)
    nb = edge_neighbours(torch.from_numpy(tris)).numpy()
    for t, (a, b, c) in enumerate(tris):
        for j, edge in enumerate(((a, b), (b, c), (c, a))):
            others = [n for n, tri in enumerate(tris) if n != t and set(edge) <= set(tri)]
            assert (nb[t, j] == -1) if not others else (nb[t, j] in others)


def _banded_tubes(device):
    """Body tube (capped), a shirt tube with one bump pushing a narrow band through the jacket
    tube: (vertices, triangles, per-layer counts) as numpy, then vertices, layers, triangles as torch."""
    def shirt(a, y):
        return 0.17 + 0.05 * np.exp(-((np.angle(np.exp(1j * (a - 0.3))) / 0.4) ** 2) - ((y - 0.2) / 0.08) ** 2)

    verts_np, tris_np, counts = concat_meshes([tube(0.15, (0.0, 0.4), 40, 12, caps=True), tube(shirt, (0.05, 0.35), 40, 12), tube(0.19, (0.03, 0.37), 40, 12)])
    return verts_np, tris_np, counts, torch.from_numpy(verts_np).to(device), triangle_layers(counts), torch.from_numpy(tris_np)


@pytest.mark.parametrize("rings", [1, 2])
def test_grow_kernel_matches_reference(device, rings):
    """A narrow shirt band seen through sparse pixels: grown visibility = the reference rings."""
    verts_np, tris_np, counts, verts, layer, tris = _banded_tubes(device)
    user = Camera.look_at((0.4, 0.4, 1.2), (0.0, 0.2, 0.0), 24, 24, 35.0)  # coarse: gaps
    plain = _resolver(tris, layer, device=device, views="A", fall_through_bad=True)
    grown = _resolver(tris, layer, device=device, views="A", fall_through_bad=True, grow_visible=rings)
    base = plain.resolve(verts, user).cpu().numpy()
    out = grown.resolve(verts, user).cpu().numpy()
    bad = set(np.nonzero(grown.bad_triangles().cpu().numpy())[0].tolist())
    assert bad and bad == set(np.nonzero(plain.bad_triangles().cpu().numpy())[0].tolist())
    np.testing.assert_array_equal(out, reference.grow(base, tris_np, layer.numpy(), bad, rings))
    assert out.sum() > base.sum()
    assert not out[sorted(bad)].any()


def _bulge_scene(device):
    """A body sheet with a 3.5 cm bulge (layer 0) and a shirt sheet (layer 1) that is either 2 cm
    in front (the bulge penetrates it) or 1 m behind (nothing penetrates)."""
    body = grid_sheet(16, 16, z=lambda x, y: 0.035 * np.exp(-(x**2 + y**2) / 0.06**2))
    shirt = grid_sheet(16, 16, z=0.02)
    verts, tris, counts = concat_meshes([body, shirt])
    layer = triangle_layers(counts)
    front = torch.from_numpy(verts).to(device)
    behind = front.clone()
    behind[len(body[0]) :, 2] = -1.0
    poking = torch.zeros(len(tris), dtype=torch.bool)
    poking[: counts[0]] = torch.from_numpy(verts[tris[: counts[0]]][..., 2].min(1) > 0.021)
    return torch.from_numpy(tris), layer, front, behind, poking


def test_history_drops_bad_hides_a_newly_bad_triangle_at_once(device):
    tris, layer, front, behind, poking = _bulge_scene(device)
    paper = _resolver(tris, layer, "ours_paper", device, history=3, history_drops_bad=True)  # ours_paper ignores it
    ours = _resolver(tris, layer, "ours", device, history=3, history_drops_bad=True)
    for r in (paper, ours):
        assert r.resolve(behind, _user())[poking].all()  # nothing penetrates: the bulge is seen
    assert paper.resolve(front, _user())[poking].all()  # bad now, but kept by the 3-frame history
    assert not ours.resolve(front, _user())[poking].any()


def test_bad_hold_keeps_a_triangle_bad_for_some_frames(device):
    tris, layer, front, behind, poking = _bulge_scene(device)
    held = _resolver(tris, layer, "ours", device, fall_through_bad=True, bad_hold=2)
    plain = _resolver(tris, layer, "ours", device, fall_through_bad=True)
    for r in (held, plain):
        assert not r.resolve(front, _user())[poking].any()
    assert plain.resolve(behind, _user())[poking].all()  # no longer penetrating: shown again at once
    seen = [bool(held.resolve(behind, _user())[poking].any()) for _ in range(3)]
    assert seen == [False, False, True]  # held for two frames after the last detection
    assert not held.bad_triangles().any()
    held.reset()
    held.resolve(front, _user())
    held.reset()
    assert held.resolve(behind, _user())[poking].all()  # reset forgets the hold


def _nested(device, seed=0):
    from splatwear.layers.synthetic import nested_layered_scene

    scene = nested_layered_scene(4000, seed=seed, device=device)
    return scene, scene.vertices.to(device)


def test_rig_proximity_marks_the_triangles_near_another_layer():
    """The virtual views' triangle mask: every garment triangle; a body triangle when one of its
    vertices lies within one grid cell (rig_proximity) of a garment vertex — never one whose
    vertices are all farther than the 27-neighbourhood reaches (2√3 cells)."""
    scene, verts = _nested("cpu")
    cell = 0.05
    r = _resolver(scene.triangles, scene.triangle_layer, views="A", rig_proximity=cell)
    lo = verts.min(dim=0).values
    r._mark_rig_triangles(verts, lo)
    bits = r._active.numpy()
    assert (bits & 2).all()
    active = (bits & 1) > 0
    grid = reference.mark_cells(verts.numpy(), np.unique(scene.triangles.numpy()[scene.triangle_layer.numpy() > 0]), lo.numpy(), cell, 64)
    np.testing.assert_array_equal(r._grid.numpy(), grid)  # the kernels = their references
    np.testing.assert_array_equal(bits, reference.rig_triangles(verts.numpy(), scene.triangles.numpy(), scene.triangle_layer.numpy(), lo.numpy(), cell, grid))
    layer = scene.triangle_layer.numpy()
    tris = scene.triangles.numpy()
    v = verts.numpy().astype(np.float64)
    garment_vertices = np.unique(tris[layer > 0])
    nearest = np.sqrt(((v[:, None, :] - v[None, garment_vertices, :]) ** 2).sum(-1)).min(axis=1)  # (V,) m
    body = layer == 0
    near = nearest[tris].min(axis=1)
    assert active[~body].all()
    assert active[body & (near < cell)].all()
    assert not active[body & (near >= 2.0 * np.sqrt(3.0) * cell)].any()
    assert 0 < active[body].sum() < body.sum()  # the legs and head are left out


def test_rig_proximity_keeps_the_penetrations_of_the_nested_scene(device):
    """Dropping the body triangles far from any garment from the virtual views keeps every
    triangle of the full rig's bad set on the stand-in avatar, and adds a few that the arms
    hid from some views (nothing dropped can itself be bad: it has no other layer within ε_d)."""
    scene, verts = _nested(device)
    user = Camera.look_at((0.8, 1.3, 2.0), (0.0, 1.2, 0.0), RES, RES, 40.0)
    full = _resolver(scene.triangles, scene.triangle_layer, device=device, fall_through_bad=True)
    near = _resolver(scene.triangles, scene.triangle_layer, device=device, fall_through_bad=True, rig_proximity=0.08)
    a, b = full.resolve(verts, user).clone(), near.resolve(verts, user)
    bad_full, bad_near = full.bad_triangles(), near.bad_triangles()
    assert bad_full.sum() > 20
    assert bad_near[bad_full].all() and bad_near.sum() <= 1.2 * bad_full.sum()
    assert (a != b).sum() <= 0.01 * a.numel()


def test_rig_refresh_redraws_the_views_in_turn(device):
    """rig_refresh = 3: after reset() every view is drawn; then each frame one third of the
    virtual views (v ≡ frame mod 3) and the user view, the others keep their raw keys; on a
    still scene the result is that of drawing every view every frame."""
    scene, verts = _nested(device)
    user = Camera.look_at((0.8, 1.3, 2.0), (0.0, 1.2, 0.0), RES, RES, 40.0)
    every = _resolver(scene.triangles, scene.triangle_layer, device=device, fall_through_bad=True, bad_hold=2, history=3)
    turns = _resolver(scene.triangles, scene.triangle_layer, device=device, fall_through_bad=True, bad_hold=2, history=3, rig_refresh=3)
    for _ in range(4):
        assert torch.equal(every.resolve(verts, user), turns.resolve(verts, user))
        assert torch.equal(every.bad_triangles(), turns.bad_triangles())
        assert torch.equal(every.keys[:, 1:], turns.keys[:, 1:])
    n = turns.rig.num_virtual
    moved = verts.clone()
    jacket = scene.vertex_slices[-1]
    moved[jacket, 0] *= 1.05  # the jacket widens
    moved[jacket, 2] *= 1.05
    every.resolve(moved, user)
    keys_moved = every.keys[:, 1:].clone()
    every.resolve(verts, user)
    keys_still = every.keys[:, 1:].clone()
    turns.reset()
    turns.resolve(moved, user)  # after reset: every view drawn anew
    assert torch.equal(turns.keys[:, 1:], keys_moved)
    turns.resolve(verts, user)  # frame 1: views 1, 4, 7, … and the user view drawn, the others kept
    kept = [v for v in range(n) if v % 3 != 1]
    assert sum(not torch.equal(keys_moved[v], keys_still[v]) for v in kept) > len(kept) // 2
    for v in range(n + 1):
        assert torch.equal(turns.keys[v, 1:], keys_moved[v] if v in kept else keys_still[v]), v


def test_skip_always_visible_matches_the_reference_pipeline(device):
    """``skip_always_visible``: no view draws the always-visible triangles; the visibility is the
    reference pipeline's on the other triangles (rasterize, Algorithm 1, fall-through), the
    always-visible ones counting as seen before the growth ring, and shown."""
    from splatwear.layers import KLayerRasterizer

    verts_np, tris_np, counts, verts, layer, tris = _banded_tubes(device)
    always = np.zeros(len(tris_np), dtype=bool)
    always[: counts[0]] = verts_np[tris_np[: counts[0]]][..., 1].min(axis=1) > 0.3  # the body's top (its head)
    user = Camera.look_at((0.4, 0.5, 1.2), (0.0, 0.25, 0.0), 48, 48, 35.0)
    config = LayerConfig(**{**OFF, "history": 1, "views": "A", "fall_through_bad": True, "grow_visible": 1, "skip_always_visible": True})
    r = LayerResolver(tris, layer, torch.from_numpy(always), config=config, device=device, resolution=48)
    visible = r.resolve(verts, user).cpu().numpy()
    ids = np.where(r.keys.cpu().numpy() == -1, -1, r.keys.cpu().numpy() & 0xFFFFFFFF)
    assert not np.isin(ids, np.nonzero(always)[0]).any()
    views = r.views
    drawn = np.where(always, 0, 3).astype(np.uint8)
    raw = KLayerRasterizer(config.layers, device=device).rasterize(verts, tris.to(device, torch.int32), views, torch.from_numpy(drawn).to(device), views.count)
    plain = KLayerRasterizer(config.layers, device=device).rasterize(verts, tris.to(device, torch.int32), views).cpu().numpy()
    assert np.isin(np.where(plain == -1, -1, plain & 0xFFFFFFFF), np.nonzero(always)[0]).any()  # the head is in view
    raw = raw.cpu().numpy()
    vm, pj, orth = (t.cpu().numpy() for t in (views.viewmats, views.proj, views.ortho))
    top, bad = reference.algorithm1(raw, verts_np, tris_np, layer.numpy(), vm, pj, orth, config.depth_tolerance, config.normal_cos)
    assert bad and set(np.nonzero(r.bad_triangles().cpu().numpy())[0].tolist()) == bad
    u = views.user_index
    seen = reference.mark_visible(top[u], len(tris_np), raw[u], bad) | always
    np.testing.assert_array_equal(visible, reference.grow(seen, tris_np, layer.numpy(), bad, 1) | always)


def test_ours_and_ours_paper_rigs_by_default():
    """ours draws layout views_ours ("B": 9 virtual views), ours_paper the paper's 17 (views)."""
    _, tris = grid_sheet(3, 3)
    layer = torch.zeros(len(tris), dtype=torch.int32)
    assert LayerResolver(torch.from_numpy(tris), layer, config=LayerConfig(), method="ours").rig.num_virtual == 9
    assert LayerResolver(torch.from_numpy(tris), layer, config=LayerConfig(), method="ours_paper").rig.num_virtual == 17


def _tall_bump_tubes(device, height: float = 0.14, jacket_from: float = 0.03):
    """Body tube (capped), a shirt tube (y 0.05–0.35) with one bump ``height`` m high at y = 0.2
    standing out through the jacket tube (r = 0.19, y from ``jacket_from`` to 0.37) towards +Z,
    its top farther than ε_d (5 cm) in front of the jacket."""
    def shirt(a, y):
        return 0.17 + height * np.exp(-((np.angle(np.exp(1j * a)) / 0.35) ** 2) - ((y - 0.2) / 0.07) ** 2)

    verts_np, tris_np, counts = concat_meshes([tube(0.15, (0.0, 0.4), 48, 16, caps=True), tube(shirt, (0.05, 0.35), 48, 16), tube(0.19, (jacket_from, 0.37), 48, 16)])
    return verts_np, tris_np, counts, torch.from_numpy(verts_np).to(device), triangle_layers(counts), torch.from_numpy(tris_np)


def _shirt_outside(verts_np, tris_np, counts, beyond: float):
    """(F,) bool: the shirt triangles whose centroid lies more than ``beyond`` m outside the jacket (r = 0.19)."""
    centroid = verts_np[tris_np].mean(axis=1)
    shirt = np.zeros(len(tris_np), dtype=bool)
    shirt[counts[0] : counts[0] + counts[1]] = True
    return shirt & (np.hypot(centroid[:, 0], centroid[:, 2]) > 0.19 + beyond)


def test_flood_hides_a_protrusion_standing_out_farther_than_the_depth_tolerance(device):
    """A bump 12 cm out of the jacket, seen head-on: Algorithm 1 marks its flanks (within ε_d of
    the jacket) but not its top, which the fall-through then leaves visible; the flood spreads
    ``bad`` from the flanks over the top (in front of the jacket, within flood_reach)."""
    verts_np, tris_np, counts, verts, layer, tris = _tall_bump_tubes(device)
    user = Camera.look_at((0.0, 0.2, 1.5), (0.0, 0.2, 0.0), RES, RES, 30.0)
    far = _shirt_outside(verts_np, tris_np, counts, 0.06)
    assert far.sum() >= 4
    shown = {}
    for rings in (0, 4):
        r = _resolver(tris, layer, device=device, views="A", fall_through_bad=True, flood_rings=rings, flood_reach=0.2)
        shown[rings] = r.resolve(verts, user).cpu().numpy()
    assert shown[0][far].any()  # without the flood the top of the bump shows
    assert not shown[4][far].any()
    assert shown[4][counts[0] + counts[1] :].sum() >= shown[0][counts[0] + counts[1] :].sum()  # the jacket behind it is shown instead


@pytest.mark.parametrize("rings,bad_ring", [(1, 0), (3, 0), (3, 1)])
def test_in_front_and_flood_kernels_match_references(device, rings, bad_ring):
    """The tall bump: the user view's in-front flags = reference.in_front on its processed keys;
    the visibility = the reference pipeline (Algorithm 1, the flood of its bad set, ``bad_ring``
    rings of every neighbour, the fall-through and one ring of growth with that set)."""
    from splatwear.layers import KLayerRasterizer

    verts_np, tris_np, counts, verts, layer, tris = _tall_bump_tubes(device)
    user = Camera.look_at((0.3, 0.3, 1.4), (0.0, 0.2, 0.0), 40, 40, 35.0)
    config = LayerConfig(**{**OFF, "history": 1, "views": "A", "fall_through_bad": True, "grow_visible": 1, "flood_rings": rings, "flood_reach": 0.15, "bad_ring": bad_ring})
    r = LayerResolver(tris, layer, config=config, device=device, resolution=40)
    visible = r.resolve(verts, user).cpu().numpy()
    views = r.views
    u = views.user_index
    vm, pj, orth = (t.cpu().numpy() for t in (views.viewmats, views.proj, views.ortho))
    raw = KLayerRasterizer(config.layers, device=device).rasterize(verts, tris.to(device, torch.int32), views).cpu().numpy()
    top, bad = reference.algorithm1(raw, verts_np, tris_np, layer.numpy(), vm, pj, orth, config.depth_tolerance, config.normal_cos)
    processed = r.keys[u].cpu().numpy()
    np.testing.assert_array_equal(np.where(processed[0] == -1, -1, processed[0] & 0xFFFFFFFF), top[u])
    front = reference.in_front(processed, verts_np, tris_np, layer.numpy(), vm[u], pj[u], bool(orth[u]), config.flood_reach, config.normal_cos)
    np.testing.assert_array_equal(r._front.cpu().numpy() != 0, front)
    k = config.layers
    bad_iter = np.full(len(tris_np), k)
    bad_iter[sorted(bad)] = 1
    flooded_iter = reference.flood(bad_iter, tris_np, layer.numpy(), front, k, rings)
    flooded_iter = reference.flood(flooded_iter, tris_np, layer.numpy(), np.ones(len(tris_np), dtype=bool), k, bad_ring)
    flooded = set(np.nonzero(flooded_iter < k)[0].tolist())
    assert flooded > bad  # the flood reaches past Algorithm 1's marks
    seen = reference.mark_visible(top[u], len(tris_np), raw[u], flooded)
    np.testing.assert_array_equal(visible, reference.grow(seen, tris_np, layer.numpy(), flooded, 1))


def test_bad_ring_hides_the_drawn_neighbours_of_bad_triangles(device):
    """``bad_ring = 1``: no triangle sharing an edge with a flooded bad one of its layer is drawn
    (it counts as bad itself) — with 0 some are (their Gaussians would reach over the hidden one).
    The jacket ends at y = 0.17, so the shirt below its hem is drawn next to the bump's flanks."""
    verts_np, tris_np, counts, verts, layer, tris = _tall_bump_tubes(device, jacket_from=0.17)
    user = Camera.look_at((0.3, 0.3, 1.4), (0.0, 0.2, 0.0), RES, RES, 35.0)
    nb = edge_neighbours(tris).numpy()
    lay = layer.numpy()
    shown = {}
    for ring in (0, 1):
        r = _resolver(tris, layer, device=device, views="A", fall_through_bad=True, flood_rings=4, flood_reach=0.15, bad_ring=ring)
        shown[ring] = (r.resolve(verts, user).cpu().numpy(), r.shown_bad().cpu().numpy())
    flooded = shown[0][1]
    next_to = np.array([any(n >= 0 and flooded[n] and lay[n] == lay[t] for n in nb[t]) for t in range(len(tris_np))]) & ~flooded
    assert np.array_equal(shown[1][1], flooded | next_to)
    assert (shown[0][0] & next_to).any()
    assert not (shown[1][0] & next_to).any()
