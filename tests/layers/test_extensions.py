"""The extensions of method ``ours`` over ``ours_paper`` (LayerConfig.fall_through_bad,
history_drops_bad, bad_hold, grow_visible): kernels vs references and their effect over frames."""

import numpy as np
import pytest
import torch

from splatwear.config import LayerConfig
from splatwear.core import Camera
from splatwear.layers import LayerResolver, edge_neighbours, triangle_layers
from splatwear.layers import reference
from splatwear.layers.synthetic import concat_meshes, grid_sheet, tube

RES = 64
OFF = {"fall_through_bad": False, "history_drops_bad": False, "bad_hold": 0, "grow_visible": 0}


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


@pytest.mark.parametrize("rings", [1, 2])
def test_grow_kernel_matches_reference(device, rings):
    """A narrow shirt band seen through sparse pixels: grown visibility = the reference rings."""
    def shirt(a, y):
        return 0.17 + 0.05 * np.exp(-((np.angle(np.exp(1j * (a - 0.3))) / 0.4) ** 2) - ((y - 0.2) / 0.08) ** 2)

    verts_np, tris_np, counts = concat_meshes([tube(0.15, (0.0, 0.4), 40, 12, caps=True), tube(shirt, (0.05, 0.35), 40, 12), tube(0.19, (0.03, 0.37), 40, 12)])
    verts = torch.from_numpy(verts_np).to(device)
    layer = triangle_layers(counts)
    tris = torch.from_numpy(tris_np)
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
