"""The level-set baselines through the session: render only, every Gaussian drawn."""

from __future__ import annotations

import torch


def test_level_set_methods_move_vertices_for_rendering_only(tiny_scene, tiny_config):
    from splatwear.tryon import OrbitController, Session

    body, garments, body_gs = tiny_scene
    camera = OrbitController(width=128, height=128, mode="fixed")
    camera.elevation_deg = 0.0
    session = Session(body, [garments["singlet"], garments["bad_books"]], None, tiny_config, "cpu", orbit=camera, body_gaussians=body_gs)
    # One level set per layer for both rules (the tuned defaults differ: A's tee level is 12 mm,
    # within which this tiny singlet pokes out in places), so that A and B differ only in which
    # vertices they move.
    session.config.layers.levelset_offsets = session.config.layers.levelset_offsets_exact = (0.004, 0.020)
    session.step(render=False)
    before = session.scene_vertices.clone()
    # The tee pulled 2.5 cm inwards (the singlet shows through it): both level-set methods put
    # the tee back outside its level set (A: it is inside it; B: every vertex).
    pushed = before.clone()
    tee = session.vertex_slices[2]
    centre = before[session.vertex_slices[0]].mean(0)
    out = pushed[tee] - centre
    out[:, 1] = 0.0
    pushed[tee] -= 0.025 * torch.nn.functional.normalize(out, dim=1)
    shown = {}
    for method in ("naive", "levelset_inside", "levelset_exact"):
        frame = session.render(vertices=pushed, method=method)
        assert frame.drawn == frame.total  # nothing culled
        assert torch.equal(session.scene_vertices, pushed)  # the simulation state is untouched
        shown[method] = session.dominant_layer(frame).clone()
    singlet_naive = int((shown["naive"] == 1).sum())
    assert singlet_naive > 100
    for method in ("levelset_inside", "levelset_exact"):
        assert int((shown[method] == 1).sum()) < 0.2 * singlet_naive, method  # the tee is back on top
    session.method = "levelset_exact"
    assert session.step().drawn == session.num_gaussians
