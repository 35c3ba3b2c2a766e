"""The try-on session at tiny scale: frames, methods, leak on a controlled penetration, outfits."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from splatwear.errors import SplatwearError


def _session(tiny_scene, config, names=("singlet", "bad_books"), device="cpu", size=96, mode="orbit"):
    from splatwear.tryon import OrbitController, Session

    body, garments, body_gs = tiny_scene
    camera = OrbitController(width=size, height=size, mode=mode, degrees_per_second=30.0)
    return Session(body, [garments[n] for n in names], None, config, device, orbit=camera, body_gaussians=body_gs)


def test_session_runs_frames_with_two_garments(tiny_scene, tiny_config, device):
    from splatwear.tryon import STAGES

    session = _session(tiny_scene, tiny_config, device=device)
    assert session.garment_names == ["singlet", "bad_books"]
    azimuth = session.orbit.azimuth_deg
    for _ in range(3):
        frame = session.step()
    assert frame.step == 2
    assert session.orbit.azimuth_deg == pytest.approx(azimuth + 3 * 30.0 * tiny_config.sim.dt)
    image = frame.image_uint8()
    assert image.shape == (96, 96, 3) and image.dtype == np.uint8
    covered = float((frame.alpha >= 0.5).float().mean())
    assert 0.05 < covered < 0.9, covered  # the avatar fills part of the view, the white background the rest
    assert image.std() > 10
    assert set(frame.timings) == set(STAGES)
    assert all(v >= 0.0 for v in frame.timings.values())
    assert frame.timings["total"] >= frame.timings["sim"] + frame.timings["layers"] + frame.timings["splat"] - 1e-6
    assert 0 < frame.drawn < frame.total == session.num_gaussians  # ours culls hidden Gaussians
    session.method = "naive"
    naive = session.step()
    assert naive.drawn == naive.total
    assert not session.step(render=False).image


def test_all_methods_and_sh_switch_live(tiny_scene, tiny_config):
    from splatwear.layers import DRAW_ALL_METHODS, METHODS

    session = _session(tiny_scene, tiny_config)
    session.step()
    drawn, culled = {}, {}
    for method in METHODS:
        session.method = method
        drawn[method] = session.step().drawn
        culled[method] = session.triangles_culled()
    for m in DRAW_ALL_METHODS:  # naive and the level-set baselines draw everything
        assert drawn[m] == session.num_gaussians and culled[m] == 0, m
    culling = [m for m in METHODS if m not in DRAW_ALL_METHODS]
    assert all(0 < culled[m] < session.num_triangles for m in culling)
    assert all(drawn[m] < drawn["naive"] for m in culling)
    session.sh = False
    assert session.sh_degree == 0 and session.step().drawn > 0
    with pytest.raises(SplatwearError, match="method must be one of"):
        session.method = "magic"


def _pushed_scene(session, garment_index: int, seed: int = 0, radius: float = 0.06, push: float = 0.04):
    """The rest scene with garment ``garment_index`` (1 = innermost) pushed ``push`` m outwards
    along its vertex normals in smooth bumps around 6 random front vertices."""
    v = session.scene_vertices.clone()
    sl = session.vertex_slices[garment_index]
    garment = session.garments[garment_index - 1]
    verts, tris = garment.vertices.double(), garment.triangles
    face = torch.linalg.cross(verts[tris[:, 1]] - verts[tris[:, 0]], verts[tris[:, 2]] - verts[tris[:, 0]])
    normal = torch.zeros_like(verts).index_add_(0, tris.reshape(-1), face.repeat_interleave(3, 0))
    normal = normal / normal.norm(dim=1, keepdim=True).clamp(min=1e-12)
    rng = np.random.default_rng(seed)
    front = torch.nonzero((normal[:, 2] > 0.7) & (verts[:, 1] > 1.05) & (verts[:, 1] < 1.35))[:, 0].numpy()
    weight = torch.zeros(len(verts), dtype=torch.float64)
    for centre in verts[rng.choice(front, size=6, replace=False)]:
        weight += torch.exp(-((verts - centre) ** 2).sum(1) / radius**2)
    v[sl] = (verts + push * weight.clamp(max=1.0)[:, None] * normal).float().to(v.device)
    return v


def test_ours_leaks_less_than_naive_on_a_controlled_penetration(tiny_scene, tiny_config):
    """The singlet pushed 4 cm out through the tee in six chest bumps, seen head-on: the share
    of the tee's correct pixels that show the singlet or the body instead."""
    session = _session(tiny_scene, tiny_config, size=128, mode="fixed")
    session.orbit.elevation_deg = 0.0
    correct_frame = session.render(method="naive")  # at rest the tee covers the singlet
    correct = session.dominant_layer(correct_frame).clone()
    tee = correct == 2
    assert int(tee.sum()) > 500
    pushed = _pushed_scene(session, 1)
    leak = {}
    for method in ("naive", "ours"):
        session.restart()
        frame = session.render(vertices=pushed, method=method)
        shown = session.dominant_layer(frame)
        leak[method] = float(((shown >= 0) & (shown < 2) & tee).sum()) / float(tee.sum())
    assert leak["naive"] > 0.03, leak  # the bumps do poke through in the naive render
    assert leak["ours"] < 0.25 * leak["naive"], leak


def test_reordering_garments_reuses_what_was_loaded_and_changes_the_layers(tiny_scene, tiny_config):
    session = _session(tiny_scene, tiny_config, size=96, mode="fixed")
    session.orbit.elevation_deg = 0.0
    session.step()
    body, garments, _ = tiny_scene
    parts = {p.name: p for p in session._parts[1:]}
    skinners = {name: p.skinner for name, p in parts.items()}
    session.set_garments([garments["bad_books"], garments["singlet"]])
    assert session.garment_names == ["bad_books", "singlet"]
    # A new order is quick because nothing is loaded or built again: the same parts and skinners.
    assert [p is parts[p.name] and p.skinner is skinners[p.name] for p in session._parts[1:]] == [True, True]
    frame = session.step()
    layer = session.dominant_layer(frame)
    assert frame.step == 0  # the motion restarted
    # the singlet is now the outer layer (2): its stripes cover the chest
    ids = session.drawn_ids[frame.dominant_id.clamp(min=0)]
    chest = layer[30:50, 40:56]
    assert float((chest == 2).float().mean()) > 0.5
    assert int(session.scene.gaussian_layer[ids[40, 48]]) == int(layer[40, 48])
    session.set_garments([])  # the bare avatar
    assert session.solver is None and session.step().drawn > 0


def test_bad_outfits_give_clear_errors(tiny_scene, tiny_config):
    session = _session(tiny_scene, tiny_config)
    _, garments, _ = tiny_scene
    with pytest.raises(SplatwearError, match="'singlet' appears twice"):
        session.set_garments([garments["singlet"], garments["bad_books"], garments["singlet"]])
    with pytest.raises(SplatwearError, match=r"neither a \.garment directory nor a sample garment \(singlet, bad_books"):
        session.set_garments(["tuxedo"])
    with pytest.raises(SplatwearError, match="must be a list"):
        session.set_garments("singlet")
    with pytest.raises(SplatwearError, match="expected sample names"):
        session.set_garments([3])
    assert session.garment_names == ["singlet", "bad_books"]  # a failed change keeps the outfit
    assert session.step().drawn > 0


def test_set_clip_restarts_on_the_new_motion(tiny_scene, tiny_config):
    from splatwear.tryon import session_clip

    session = _session(tiny_scene, tiny_config, names=("singlet",))
    for _ in range(3):
        session.step(render=False)
    session.set_clip("arm_raise")
    clip = session_clip("arm_raise", session.body, tiny_config.motion, 1.0 / tiny_config.sim.dt, tiny_config.session.transition_seconds)
    assert session.clip.name == clip.name and session.clip.num_frames == clip.num_frames
    assert session.step(render=False).step == 0  # restarted
    body = session.body.pose(clip.rotations[0], clip.root_translation[0]).vertices[0]
    assert torch.allclose(session.scene_vertices[session.vertex_slices[0]], body.to(session.scene_vertices))  # the new clip's first frame
    with pytest.raises(SplatwearError, match="resample"):
        session.set_clip(clip.resample(fps=30.0))
    assert session.clip.name == clip.name  # a refused clip changes nothing


def test_clip_frames_posed_in_batches_are_the_frames_posed_one_by_one(tiny_scene, tiny_config):
    """The session poses the clip's forward kinematics session.pose_batch_frames frames at a time;
    every step's body (across batch boundaries) is body.pose of its frame, bit for bit."""
    import dataclasses

    config = dataclasses.replace(tiny_config, session=dataclasses.replace(tiny_config.session, pose_batch_frames=3))
    session = _session(tiny_scene, config, names=("singlet",))
    clip = session.clip
    for _ in range(8):
        step = session.step(render=False).step
        k = clip.frame_index(step)
        expected = session.body.pose(clip.rotations[k], clip.root_translation[k]).vertices[0]
        assert torch.equal(session.scene_vertices[session.vertex_slices[0]], expected.to(session.scene_vertices)), step


def test_culling_by_opacity_draws_what_gathering_draws(tiny_scene, tiny_config, device):
    """render.cull = opacity (CUDA's default: every Gaussian skinned, the hidden ones made
    transparent, so no nonzero() and no size read back) gives gather's images and layers."""
    import dataclasses

    sessions = {}
    for cull in ("gather", "opacity"):
        cfg = dataclasses.replace(tiny_config, render=dataclasses.replace(tiny_config.render, cull=cull))
        sessions[cull] = _session(tiny_scene, cfg, device=device)
    assert sessions["opacity"]._cull_by_opacity and not sessions["gather"]._cull_by_opacity
    for k, method in enumerate(["ours", "ours", "single_view_processed", "naive", "ours"]):
        frames = {}
        for cull, session in sessions.items():
            session.method = method
            session.sh = k != 1
            frames[cull] = session.step()
        a, b = frames["gather"], frames["opacity"]
        torch.testing.assert_close(a.image, b.image, rtol=0.0, atol=1e-6)
        assert torch.equal(sessions["gather"].dominant_layer(a), sessions["opacity"].dominant_layer(b))
        assert a.drawn == b.drawn and (method == "naive" or a.drawn < a.total)
        assert isinstance(b.drawn_count, torch.Tensor) == (method != "naive")
    cfg = dataclasses.replace(tiny_config, render=dataclasses.replace(tiny_config.render, cull="sometimes"))
    with pytest.raises(SplatwearError, match="render.cull"):
        _session(tiny_scene, cfg, device=device)
