"""Each cloth kernel against its numpy twin in splatwear.sim.reference, on small random inputs."""

from __future__ import annotations

import numpy as np
import pytest

from splatwear.sim import reference as ref
from splatwear.sim.colouring import colour_pairs
from splatwear.sim.prepare import capsule_distances, mesh_constraints, pack_distance_constraints, spatial_order
from cloth_scenes import cloth_square, cylinder

wp = pytest.importorskip("warp")
from splatwear.sim import kernels as K  # noqa: E402

ATOL = 2e-5


def _arr(a, dtype, device):
    return wp.array(np.asarray(a), dtype=dtype, device=device)


def _f32(a, device):
    return wp.array(np.asarray(a, dtype=np.float32), dtype=float, device=device)


def _v3(a, device):
    return wp.array(np.asarray(a, dtype=np.float32), dtype=wp.vec3, device=device)


def _i32(a, device):
    return wp.array(np.asarray(a, dtype=np.int32), dtype=int, device=device)


def _capsule_case(rng):
    """Two tapered capsules (C,2,3 ends at the frame's start and end) and particles around them."""
    ends0 = np.array([[[0.0, 1.0, 0.0], [0.3, 1.0, 0.0]], [[0.0, 1.0, 0.0], [0.0, 0.6, 0.0]]])
    ends1 = ends0 + rng.normal(0, 0.01, ends0.shape)
    radius_a, radius_b = np.array([0.05, 0.09]), np.array([0.04, 0.07])
    x = np.concatenate([rng.uniform([-0.1, 0.5, -0.15], [0.4, 1.15, 0.15], (60, 3)), ends0[0, :1] + [0.001, 0.0, 0.0]])
    return ends0, ends1, radius_a, radius_b, x


def _ends(e, device):
    return _v3(e.reshape(-1, 3), device)


def _axes(e0, e1, substeps, device):
    """The capsules' axes (substeps + 1, C) at every substep boundary (interpolate_capsule_axes)."""
    out = wp.zeros((substeps + 1, len(e0)), dtype=K.CapsuleAxis, device=device)
    wp.launch(K.interpolate_capsule_axes, dim=out.shape, inputs=[_ends(e0, device), _ends(e1, device)], outputs=[out], device=device)
    return out


def test_colouring_is_proper_and_deterministic():
    v, f = cloth_square(7, 0.3)
    edges, bend = mesh_constraints(v, f)
    pairs = np.concatenate([edges, bend])
    colours = colour_pairs(pairs, len(v))
    assert np.array_equal(colours, colour_pairs(pairs, len(v)))
    for c in np.unique(colours):
        members = pairs[colours == c].ravel()
        assert len(members) == len(np.unique(members)), f"colour {c} has two constraints on one particle"


def test_mesh_constraints_square():
    v, f = cloth_square(3, 1.0)  # 9 vertices, 8 triangles
    edges, bend = mesh_constraints(v, f)
    assert len(edges) == 16  # 12 grid edges + 4 diagonals
    assert len(bend) == 8  # one pair per interior edge (8 interior edges), none duplicates an edge
    assert not ({tuple(e) for e in edges.tolist()} & {tuple(b) for b in bend.tolist()})


def test_predict_matches_reference(device):
    rng = np.random.default_rng(0)
    n = 50
    x, v = rng.normal(size=(n, 3)), rng.normal(size=(n, 3))
    inv_mass = rng.uniform(0.5, 2.0, n)
    inv_mass[3] = 0.0
    damp = rng.uniform(0.9, 1.0, n)
    h, g = 1.0 / 1200, (0.0, -9.81, 0.0)
    xw, xpw, vw = _v3(x, device), _v3(np.zeros((n, 3)), device), _v3(v, device)
    wp.launch(K.predict, dim=n, inputs=[xw, xpw, vw, _f32(inv_mass, device), _f32(damp, device), wp.vec3(*g), h, 0], device=device)
    x_ref, xp_ref = ref.predict(x, v, inv_mass, damp, g, h)
    np.testing.assert_allclose(xw.numpy(), x_ref, atol=ATOL)
    np.testing.assert_allclose(xpw.numpy(), xp_ref, atol=ATOL)
    # A launch over particles [20, 35) only (offset 20): those predicted, the others untouched.
    xw, xpw = _v3(x, device), _v3(np.zeros((n, 3)), device)
    wp.launch(K.predict, dim=15, inputs=[xw, xpw, vw, _f32(inv_mass, device), _f32(damp, device), wp.vec3(*g), h, 20], device=device)
    inside = np.zeros(n, dtype=bool)
    inside[20:35] = True
    np.testing.assert_allclose(xw.numpy()[inside], x_ref[inside], atol=ATOL)
    np.testing.assert_array_equal(xw.numpy()[~inside], x[~inside].astype(np.float32))
    np.testing.assert_array_equal(xpw.numpy()[~inside], 0.0)


@pytest.mark.parametrize("per_color", [True, False])
def test_distance_matches_reference(device, per_color):
    rng = np.random.default_rng(1)
    v, f = cloth_square(6, 0.3)
    edges, bend = mesh_constraints(v, f)
    pairs = np.concatenate([edges, bend])
    rest = np.linalg.norm(v[pairs[:, 0]] - v[pairs[:, 1]], axis=1)
    colours = colour_pairs(pairs, len(v))
    order = np.argsort(colours, kind="stable")
    pairs, rest, colours = pairs[order], rest[order], colours[order]
    alpha = rng.uniform(0.0, 0.5, len(pairs))
    inv_mass = rng.uniform(0.5, 2.0, len(v))
    inv_mass[0] = 0.0
    x = v + rng.normal(0, 0.01, v.shape)
    xw, lw = _v3(x, device), _f32(np.zeros(len(pairs)), device)
    packed = pack_distance_constraints(pairs, rest, alpha, inv_mass, device)
    bounds = np.searchsorted(colours, np.arange(colours.max() + 2))
    ranges = list(zip(bounds[:-1], bounds[1:])) if per_color else [(0, len(pairs))]
    x_ref, lam_ref = x, np.zeros(len(pairs))
    for first in (1, 0):  # second sweep accumulates λ
        for start, stop in ranges:
            wp.launch(K.solve_distance, dim=int(stop - start), inputs=[xw, packed, lw, first, int(start)], device=device)
        x_ref, lam_ref = ref.solve_distance(x_ref, inv_mass, pairs, rest, alpha, lam_ref, first)
    np.testing.assert_allclose(xw.numpy(), x_ref, atol=ATOL)
    np.testing.assert_allclose(lw.numpy(), lam_ref, atol=1e-4, rtol=1e-3)
    assert np.abs(x_ref - x).max() > 1e-3  # the projection did something
    # One sweep without λ (solve_distance_sweep) moves the particles as the first λ sweep does, bit for bit.
    xs, xl = _v3(x, device), _v3(x, device)
    for start, stop in ranges:
        wp.launch(K.solve_distance_sweep, dim=int(stop - start), inputs=[xs, packed, int(start)], device=device)
        wp.launch(K.solve_distance, dim=int(stop - start), inputs=[xl, packed, _f32(np.full(len(pairs), 7.0), device), 1, int(start)], device=device)
    np.testing.assert_allclose(xs.numpy(), ref.solve_distance(x, inv_mass, pairs, rest, alpha, np.zeros(len(pairs)), 1)[0], atol=ATOL)
    np.testing.assert_array_equal(xs.numpy(), xl.numpy())


def test_waist_matches_reference(device):
    """Waistband particles around moving anchors: inside the slip allowance (untouched), sliding
    past it, lifted past the gap, pressed inward (free), pinned; two λ sweeps over a range."""
    rng = np.random.default_rng(12)
    n, w_count = 30, 12
    x = rng.normal(0, 0.2, (n, 3))
    inv_mass = rng.uniform(500.0, 2000.0, n)
    particles = rng.choice(n, w_count, replace=False)
    inv_mass[particles[0]] = 0.0
    anchors0 = x[particles] + rng.normal(0, 0.01, (w_count, 3))
    anchors1 = anchors0 + rng.normal(0, 0.01, (w_count, 3))
    normals0 = rng.normal(size=(w_count, 3))
    normals0 /= np.linalg.norm(normals0, axis=1, keepdims=True)
    normals1 = normals0 + rng.normal(0, 0.1, (w_count, 3))
    f, slip, gap, alpha = 0.4, 0.01, 0.005, 2.0
    x[particles[1]] = anchors0[1] * 0.6 + anchors1[1] * 0.4  # at its anchor: nothing to do
    anchor2 = anchors0[2] * 0.6 + anchors1[2] * 0.4
    n2 = normals0[2] * 0.6 + normals1[2] * 0.4
    x[particles[2]] = anchor2 - 0.03 * n2 / np.linalg.norm(n2)  # pressed 3 cm inward: free
    x_ref, lam_ref = x, np.zeros(w_count)
    xw, lw = _v3(x, device), _f32(np.zeros(w_count), device)
    inputs = [_i32(particles, device), _v3(anchors0, device), _v3(anchors1, device), _v3(normals0, device), _v3(normals1, device), f, slip, gap, alpha]
    for first in (1, 0):
        wp.launch(K.solve_waist, dim=w_count - 3, inputs=[xw, _f32(inv_mass, device), *inputs, lw, first, 3], device=device)
        wp.launch(K.solve_waist, dim=3, inputs=[xw, _f32(inv_mass, device), *inputs, lw, first, 0], device=device)
        x_ref, lam_ref = ref.solve_waist(x_ref, inv_mass, particles, anchors0, anchors1, normals0, normals1, f, slip, gap, alpha, lam_ref, first)
    np.testing.assert_allclose(xw.numpy(), x_ref, atol=ATOL)
    np.testing.assert_allclose(lw.numpy(), lam_ref, atol=1e-4, rtol=1e-3)
    moved = np.linalg.norm(x_ref - x, axis=1)
    assert moved[particles[:3]].max() == 0.0  # pinned, at its anchor, pressed inward
    assert (moved[particles[3:]] > 1e-3).sum() >= 6  # most were pulled back
    others = np.setdiff1d(np.arange(n), particles)
    np.testing.assert_array_equal(xw.numpy()[others], x[others].astype(np.float32))


def _candidates(x, e0, e1, ra, rb, margin, kmax, block_size, device, block_order=None, v=None, travel_dt=None):
    """capsule_bounds → block_capsule_candidates → find_capsule_candidates: (mid, slack, bounds,
    block lists, per-particle candidate lists) as numpy / lists; ``v`` the particles' velocities
    and ``travel_dt`` their travel times (default 0)."""
    n, num_blocks = len(x), -(-len(x) // block_size)
    vw = _v3(np.zeros((n, 3)) if v is None else v, device)
    dt = _f32(np.zeros(n) if travel_dt is None else travel_dt, device)
    order = _i32(np.arange(n) if block_order is None else block_order, device)
    cand, cdist, count = wp.zeros(n * kmax, dtype=int, device=device), wp.zeros(n * kmax, dtype=float, device=device), wp.zeros(n, dtype=int, device=device)
    radii = [_f32(ra, device), _f32(rb, device)]
    bounds = wp.zeros(len(ra), dtype=wp.vec4, device=device)
    mid, slack = wp.zeros(2 * len(ra), dtype=wp.vec3, device=device), wp.zeros(len(ra), dtype=float, device=device)
    block_caps, block_count = wp.zeros(num_blocks * len(ra), dtype=int, device=device), wp.zeros(num_blocks, dtype=int, device=device)
    xw = _v3(x, device)
    wp.launch(K.capsule_bounds, dim=len(ra), inputs=[_ends(e0, device), _ends(e1, device), *radii], outputs=[mid, slack, bounds], device=device)
    wp.launch(K.block_capsule_candidates, dim=num_blocks, inputs=[xw, order, block_size, mid, slack, bounds, *radii, margin, vw, dt], outputs=[block_caps, block_count], device=device)
    wp.launch(K.find_capsule_candidates, dim=n, inputs=[xw, mid, slack, *radii, margin, vw, dt, order, block_size, block_caps, block_count, kmax],
              outputs=[cand, cdist, count], device=device)
    blocks = [list(row[:c]) for row, c in zip(block_caps.numpy().reshape(num_blocks, len(ra)), block_count.numpy())]
    got = [list(row[:c]) for row, c in zip(cand.numpy().reshape(n, kmax), count.numpy())]
    return mid.numpy(), slack.numpy(), bounds.numpy(), blocks, got


def test_capsule_candidates_and_depths_match_reference(device):
    rng = np.random.default_rng(2)
    e0, e1, ra, rb, x = _capsule_case(rng)
    n, kmax = len(x), 1
    mid, slack, b, blocks, got = _candidates(x, e0, e1, ra, rb, 0.05, kmax, 8, device)
    np.testing.assert_allclose(mid.reshape(-1, 2, 3), 0.5 * (e0 + e1), atol=ATOL)
    np.testing.assert_allclose(slack, 0.5 * np.linalg.norm(e1 - e0, axis=2).max(axis=1), atol=ATOL)
    for c in range(len(ra)):  # each bounding sphere holds its mid-frame capsule
        assert np.linalg.norm(0.5 * (e0[c] + e1[c]) - b[c, :3], axis=1).max() + max(ra[c], rb[c]) <= b[c, 3] + 1e-6
    assert blocks == ref.block_capsule_candidates(x, np.arange(n), e0, e1, ra, rb, 0.05, 8)
    expected = ref.find_capsule_candidates(x, e0, e1, ra, rb, 0.05, kmax)
    assert got == expected
    assert any(len(e) == 0 for e in expected) and any(len(e) == 1 for e in expected)
    depth = wp.zeros(n, dtype=float, device=device)
    wp.launch(K.capsule_depths, dim=n, inputs=[_v3(x, device), _ends(e0, device), _f32(ra, device), _f32(rb, device)], outputs=[depth], device=device)
    np.testing.assert_allclose(depth.numpy(), capsule_distances(x, e0[:, 0], e0[:, 1], ra, rb), atol=ATOL)


@pytest.mark.parametrize("moving", [False, True])
@pytest.mark.parametrize("block_size", [1, 16, 1000])
def test_block_preselection_keeps_every_candidate(device, block_size, moving):
    """Along a chain of 12 tapered capsules, blocks of particles in spatial order drop most
    capsules, and the candidates are exactly those of a search over all capsules — also with
    the particles moving (up to 3 m/s: each one's margin widened by its travel |v| travel_dt)."""
    rng = np.random.default_rng(11)
    knots = np.stack([np.linspace(0.0, 1.2, 13), 0.05 * np.sin(np.arange(13.0)), np.zeros(13)], axis=1)
    e0 = np.stack([knots[:-1], knots[1:]], axis=1)
    e1 = e0 + rng.normal(0, 0.005, e0.shape)
    ra, rb = rng.uniform(0.03, 0.06, 12), rng.uniform(0.03, 0.06, 12)
    x = rng.uniform([-0.05, -0.12, -0.12], [1.25, 0.12, 0.12], (400, 3))
    order = spatial_order(x)
    assert sorted(order.tolist()) == list(range(len(x)))
    v = rng.uniform(-1.7, 1.7, x.shape) * moving
    travel_dt = np.where(np.arange(len(x)) % 3 == 0, 0.0, 0.025)  # a third of them pinned to the fixed margin
    travel = np.linalg.norm(v, axis=1) * travel_dt
    *_, blocks, got = _candidates(x, e0, e1, ra, rb, 0.02, 4, block_size, device, block_order=order, v=v, travel_dt=travel_dt)
    assert blocks == ref.block_capsule_candidates(x, order, e0, e1, ra, rb, 0.02, block_size, travel)
    assert got == ref.find_capsule_candidates(x, e0, e1, ra, rb, 0.02, 4, travel)
    if moving:  # the moving particles find more capsules than resting ones would
        assert sum(map(len, got)) > sum(map(len, ref.find_capsule_candidates(x, e0, e1, ra, rb, 0.02, 4)))
    if block_size == 16 and not moving:
        assert np.mean([len(b) for b in blocks]) < 5  # most of the 12 capsules ruled out per block
    for start, members in zip(range(0, len(x), block_size), blocks):  # every particle's candidates are in its block's list
        assert all(set(got[i]) <= set(members) for i in order[start : start + block_size])
    assert sum(len(c) for c in got) > len(x) // 4  # many particles have candidates


@pytest.mark.parametrize("predict_next", [0, 1])
def test_collide_matches_reference(device, predict_next):
    rng = np.random.default_rng(3)
    e0, e1, ra, rb, x = _capsule_case(rng)
    x_prev = x + rng.normal(0, 0.002, x.shape)
    # one particle that crossed capsule 0's axis (y = 1) during the substep: it must leave upward
    x = np.concatenate([x, [[0.15, 0.99, 0.0]]])
    x_prev = np.concatenate([x_prev, [[0.15, 1.06, 0.0]]])
    n = len(x)
    inv_mass = np.ones(n)
    inv_mass[5] = 0.0
    damp = np.full(n, 0.999)
    mu_s, mu_k = rng.uniform(0.1, 0.6, n), rng.uniform(0.05, 0.3, n)
    kmax = 2
    cands = ref.find_capsule_candidates(x, e0, e1, ra, rb, 0.05, kmax)
    cand = np.zeros((n, kmax), dtype=np.int32)
    count = np.array([len(c) for c in cands], dtype=np.int32)
    for i, c in enumerate(cands):
        cand[i, : len(c)] = c
    h, th, max_dep, max_travel, g = 1 / 1200, 0.005, 0.002, 1e-3, (0.0, -9.81, 0.0)
    x_good = x + rng.normal(0, 2e-4, x.shape)  # the frame's start: within max_travel of x, so only pushed particles travel farther
    a, ab, _ = ref.interpolate_capsule_axes(e0.reshape(-1, 3), e1.reshape(-1, 3), 10)
    ends_prev, ends_now = (np.stack([a[s], a[s] + ab[s]], axis=1) for s in (4, 5))  # substep 4 → 5 of 10
    axes = _axes(e0, e1, 10, device)
    xw, xpw, vw, bad = _v3(x, device), _v3(x_prev, device), _v3(np.full((n, 3), 7.0), device), wp.zeros(1, dtype=int, device=device)
    contact = wp.zeros(n, dtype=int, device=device)
    wp.launch(
        K.collide_capsules, dim=n,
        inputs=[xw, xpw, vw, _f32(inv_mass, device), _f32(damp, device), axes[4], axes[5], _f32(ra, device), _f32(rb, device), _arr(cand.ravel(), int, device), kmax, _i32(count, device), _f32(mu_s, device), _f32(mu_k, device),
                th, max_dep, h, max_travel, wp.vec3(*g), predict_next, _v3(x_good, device), contact, bad, 0],
        device=device,
    )
    x_ref, xp_ref, v_ref, contact_ref, bad_ref = ref.collide_capsules(x, x_prev, inv_mass, damp, ends_prev, ends_now, ra, rb, cand, count,
                                                                      mu_s, mu_k, th, max_dep, h, max_travel, g, predict_next, x_good)
    np.testing.assert_allclose(xw.numpy(), x_ref, atol=ATOL)
    np.testing.assert_allclose(xpw.numpy(), xp_ref, atol=ATOL)
    expected_v = v_ref if not predict_next else np.full((n, 3), 7.0)  # v is stored at the frame's last substep only
    np.testing.assert_allclose(vw.numpy(), expected_v, atol=0.05)  # velocity = Δx / h amplifies float32 rounding by 1200
    assert int(bad.numpy()[0]) == bad_ref == (0 if predict_next else 1)  # the travel is checked at the frame's last substep
    assert np.array_equal(contact.numpy(), contact_ref) and 0 < contact_ref.sum() < n
    assert np.abs(x_ref - x).max() > 1e-3  # some particles were pushed out
    resolved = (xpw if predict_next else xw).numpy()  # predict_next: x_prev holds the resolved position
    assert resolved[-1, 1] > 1.0 + 0.035  # the crossing particle left on its own side, not through the capsule


def _layer_case(rng):
    vi, fi = cylinder(0.1, 0.2, 12, 5)
    vo, fo = cylinder(0.103, 0.2, 14, 5, twist=0.3)
    vo = vo + rng.normal(0, 0.004, vo.shape)  # some outer particles inside the inner tube
    x = np.concatenate([vi, vo])
    return x, fi, len(vi)


def test_layer_query_matches_brute_force(device):
    rng = np.random.default_rng(4)
    x, fi, n_inner = _layer_case(rng)
    xw = _v3(x, device)
    mesh = wp.Mesh(points=xw[:n_inner], indices=_i32(fi.ravel(), device))
    outer = np.arange(n_inner, len(x))
    spared = np.arange(len(outer)) % 7 == 3  # these get no triangle (a bottom's waistband)
    tri = wp.zeros(len(outer), dtype=wp.vec3i, device=device)
    bary = wp.zeros(len(outer), dtype=wp.vec2, device=device)
    wp.launch(
        K.query_layer_triangles, dim=len(outer),
        inputs=[xw, _i32(outer, device), _i32(np.zeros(len(outer)), device), _i32(spared, device), _arr(np.array([mesh.id], dtype=np.uint64), wp.uint64, device),
                _arr(fi.astype(np.int32), wp.vec3i, device), _i32([0], device), 0.05, 0],
        outputs=[tri, bary], device=device,
    )
    t, b = tri.numpy().copy(), bary.numpy().copy()
    dist_ref, _ = ref.query_layer_triangles(x[outer], x[:n_inner], fi, 0.05, spared)
    np.testing.assert_array_equal(t[spared], -1)
    np.testing.assert_array_equal(np.isinf(dist_ref), spared)
    kept = ~spared
    q = b[:, :1] * x[t[:, 0]] + b[:, 1:] * x[t[:, 1]] + (1 - b.sum(1, keepdims=True)) * x[t[:, 2]]
    np.testing.assert_allclose(np.linalg.norm(x[outer] - q, axis=1)[kept], dist_ref[kept], atol=ATOL)
    # Next frame: the answer above bounds the search; moved particles get the same triangles as
    # a fresh unbounded search.
    x2 = x + rng.normal(0, 0.003, x.shape)
    xw.assign(wp.array(x2.astype(np.float32), dtype=wp.vec3, device=device))
    mesh.refit()
    fresh_tri = wp.full(len(outer), wp.vec3i(-1, -1, -1), dtype=wp.vec3i, device=device)
    fresh_bary = wp.zeros(len(outer), dtype=wp.vec2, device=device)
    for out_tri, out_bary in ((tri, bary), (fresh_tri, fresh_bary)):
        wp.launch(
            K.query_layer_triangles, dim=len(outer),
            inputs=[xw, _i32(outer, device), _i32(np.zeros(len(outer)), device), _i32(spared, device), _arr(np.array([mesh.id], dtype=np.uint64), wp.uint64, device),
                    _arr(fi.astype(np.int32), wp.vec3i, device), _i32([0], device), 0.05, 0],
            outputs=[out_tri, out_bary], device=device,
        )
    np.testing.assert_array_equal(tri.numpy(), fresh_tri.numpy())
    np.testing.assert_array_equal(bary.numpy(), fresh_bary.numpy())
    assert (t != tri.numpy()).any()  # some particles changed triangle
    # Two launches over ranges (the solver's two threads share the query) = one over all.
    split_tri = wp.full(len(outer), wp.vec3i(-1, -1, -1), dtype=wp.vec3i, device=device)
    split_bary = wp.zeros(len(outer), dtype=wp.vec2, device=device)
    cut = len(outer) // 3
    for start, stop in ((cut, len(outer)), (0, cut)):
        wp.launch(
            K.query_layer_triangles, dim=stop - start,
            inputs=[xw, _i32(outer, device), _i32(np.zeros(len(outer)), device), _i32(spared, device), _arr(np.array([mesh.id], dtype=np.uint64), wp.uint64, device),
                    _arr(fi.astype(np.int32), wp.vec3i, device), _i32([0], device), 0.05, start],
            outputs=[split_tri, split_bary], device=device,
        )
    np.testing.assert_array_equal(split_tri.numpy(), fresh_tri.numpy())
    np.testing.assert_array_equal(split_bary.numpy(), fresh_bary.numpy())


def test_layer_projection_matches_reference(device):
    rng = np.random.default_rng(5)
    x, fi, n_inner = _layer_case(rng)
    outer = np.arange(n_inner, len(x))
    tri = fi[rng.integers(0, len(fi), len(outer))]
    tri[2] = -1  # a particle without an inner triangle
    bary = rng.dirichlet([2, 2, 2], len(outer))[:, :2]
    x_prev = x + rng.normal(0, 0.001, x.shape)
    inv_mass = rng.uniform(0.5, 2.0, len(x))
    mu_s, mu_k = np.full(len(x), 0.4), np.full(len(x), 0.2)
    contact = (rng.random(len(x)) < 0.2).astype(np.int32)  # some particles touched a capsule
    xw, xpw, lw = _v3(x, device), _v3(x_prev, device), _f32(np.zeros(len(outer)), device)
    args = [_f32(inv_mass, device), _i32(outer, device), _arr(tri.astype(np.int32), wp.vec3i, device),
            _arr(bary.astype(np.float32), wp.vec2, device), _i32(contact, device), _f32(mu_s, device), _f32(mu_k, device), 0.004, 0.002, 0.3]
    x_ref, lam_ref = x, np.zeros(len(outer))
    for first in (1, 0):  # the triangles read from x and x_prev themselves
        wp.launch(K.solve_layer, dim=len(outer), inputs=[xw, xpw, xw, xpw, *args, lw, first, 0], device=device)
        x_ref, lam_ref = ref.solve_layer(x_ref, x_prev, inv_mass, outer, tri, bary, contact, mu_s, mu_k, 0.004, 0.002, 0.3, lam_ref, first)
    np.testing.assert_allclose(xw.numpy(), x_ref, atol=ATOL)
    np.testing.assert_allclose(lw.numpy(), lam_ref, atol=1e-4, rtol=1e-3)
    assert np.abs(x_ref - x).max() > 1e-3
    # One sweep without λ (solve_layer_sweep) moves the particles as the first λ sweep does, bit for bit.
    xs, xl = _v3(x, device), _v3(x, device)
    wp.launch(K.solve_layer_sweep, dim=len(outer), inputs=[xs, xpw, xs, xpw, *args, 0], device=device)
    wp.launch(K.solve_layer, dim=len(outer), inputs=[xl, xpw, xl, xpw, *args, _f32(np.full(len(outer), 7.0), device), 1, 0], device=device)
    np.testing.assert_array_equal(xs.numpy(), xl.numpy())
    x_one, _ = ref.solve_layer(x, x_prev, inv_mass, outer, tri, bary, contact, mu_s, mu_k, 0.004, 0.002, 0.3, np.zeros(len(outer)), 1)
    np.testing.assert_allclose(xs.numpy(), x_one, atol=ATOL)
    # The triangles read from recorded inner positions (the two-thread frame), springs [10, 40) only.
    inner_now, inner_start = x + rng.normal(0, 0.002, x.shape), x_prev + rng.normal(0, 0.002, x.shape)
    xr = _v3(x, device)
    wp.launch(K.solve_layer_sweep, dim=30, inputs=[xr, xpw, _v3(inner_now, device), _v3(inner_start, device), *args, 10], device=device)
    sub = slice(10, 40)
    x_rec, _ = ref.solve_layer(x, x_prev, inv_mass, outer[sub], tri[sub], bary[sub], contact, mu_s, mu_k, 0.004, 0.002, 0.3, np.zeros(30), 1,
                               inner_x=inner_now, inner_x_prev=inner_start)
    np.testing.assert_allclose(xr.numpy(), x_rec, atol=ATOL)
    assert np.abs(x_rec - x_one).max() > 1e-4  # the recorded positions were used
    untouched = np.setdiff1d(np.arange(len(x)), outer[sub])
    np.testing.assert_array_equal(xr.numpy()[untouched], x[untouched].astype(np.float32))
    assert (np.abs(x_one - x).max(axis=1) > 0).sum() >= 5  # several springs pushed


def test_layer_signed_distance_matches_brute_force(device):
    rng = np.random.default_rng(6)
    vi, fi = cylinder(0.1, 0.3, 16, 6)
    angle, y = rng.uniform(0, 2 * np.pi, 40), rng.uniform(-0.1, 0.1, 40)
    radius = np.where(np.arange(40) % 2 == 0, 0.09, 0.11)  # alternately inside / outside the tube
    points = np.stack([radius * np.cos(angle), y, radius * np.sin(angle)], axis=1)
    x = np.concatenate([vi, points])
    xw = _v3(x, device)
    mesh = wp.Mesh(points=xw[: len(vi)], indices=_i32(fi.ravel(), device))
    out = wp.zeros(len(points), dtype=float, device=device)
    wp.launch(
        K.layer_signed_distances, dim=len(points),
        inputs=[xw, _i32(np.arange(len(vi), len(x)), device), _i32(np.zeros(len(points)), device),
                _arr(np.array([mesh.id], dtype=np.uint64), wp.uint64, device), 0.05],
        outputs=[out], device=device,
    )
    dist_ref, _ = ref.query_layer_triangles(points, vi, fi, 0.05)
    expected = np.where(radius < 0.1, -1.0, 1.0) * dist_ref
    np.testing.assert_allclose(out.numpy(), expected, atol=ATOL)


def test_gather_matches_reference(device):
    rng = np.random.default_rng(7)
    x = rng.normal(size=(30, 3))
    perm = rng.permutation(30)
    out = wp.zeros(30, dtype=wp.vec3, device=device)
    wp.launch(K.gather_positions, dim=30, inputs=[_v3(x, device), _i32(perm, device)], outputs=[out], device=device)
    np.testing.assert_allclose(out.numpy(), ref.gather_positions(x, perm), atol=1e-7)


def test_locality_order_is_a_permutation():
    from splatwear.sim.prepare import locality_order

    v, f = cylinder(0.1, 0.2, 12, 5)
    rng = np.random.default_rng(8)
    shuffle = rng.permutation(len(v))
    inverse = np.argsort(shuffle)
    order = locality_order(len(v), inverse[f])
    assert sorted(order.tolist()) == list(range(len(v)))
    edges = mesh_constraints(v[shuffle], inverse[f])[0]
    rank = np.argsort(order)
    assert np.abs(rank[edges[:, 0]] - rank[edges[:, 1]]).max() < np.abs(edges[:, 0] - edges[:, 1]).max()  # neighbours closer


@pytest.mark.parametrize("predict_next", [1, 0])
def test_collide_flags_non_finite(device, predict_next):
    """A NaN is flagged at the frame's last substep (predict_next = 0); earlier substeps carry
    it along (still NaN) without the check."""
    x = np.array([[0.0, 2.0, 0.0], [np.nan, 2.0, 0.0]])
    xw, xpw, vw = _v3(x, device), _v3(x, device), _v3(np.zeros((2, 3)), device)
    bad, contact = wp.zeros(1, dtype=int, device=device), wp.zeros(2, dtype=int, device=device)
    ends = np.array([[[0.0, 0.0, 0.0], [0.1, 0.0, 0.0]]])
    axes = _axes(ends, ends, 1, device)
    wp.launch(
        K.collide_capsules, dim=2,
        inputs=[xw, xpw, vw, _f32([1.0, 1.0], device), _f32([1.0, 1.0], device), axes[0], axes[1], _f32([0.05], device), _f32([0.05], device),
                wp.zeros(2, dtype=int, device=device), 1, _i32([0, 0], device), _f32([0.3, 0.3], device), _f32([0.2, 0.2], device),
                0.005, 0.001, 1 / 1200, 0.5, wp.vec3(0.0, -9.81, 0.0), predict_next, _v3(x, device), contact, bad, 0],
        device=device,
    )
    assert int(bad.numpy()[0]) == (0 if predict_next else 2)
    assert np.isnan(xw.numpy()[1]).any() and np.isfinite(xw.numpy()[0]).all()  # the NaN is carried to the check


@pytest.mark.parametrize("frame_start_offset, flagged", [(0.0, 0), (0.6, 1)])
def test_collide_flags_a_runaway_by_its_travel_over_the_frame(device, frame_start_offset, flagged):
    """The last substep's velocity alone (3 cm in 1/1200 s = 36 m/s: pinched cloth snapping back)
    is no runaway; a particle 0.6 m from where the frame started (24 m/s over 1/40 s) is."""
    x = np.array([[0.0, 2.0, 0.0], [0.3, 2.0, 0.0]])
    x_prev = x + np.array([[0.0, 0.03, 0.0], [0.0, 0.0, 0.0]])
    x_good = x + np.array([[frame_start_offset, 0.0, 0.0], [0.0, 0.0, 0.0]])
    xw, xpw, vw = _v3(x, device), _v3(x_prev, device), _v3(np.zeros((2, 3)), device)
    bad, contact = wp.zeros(1, dtype=int, device=device), wp.zeros(2, dtype=int, device=device)
    ends = np.array([[[0.0, 0.0, 0.0], [0.1, 0.0, 0.0]]])
    axes = _axes(ends, ends, 1, device)
    args = [_f32([1.0, 1.0], device), _f32([1.0, 1.0], device), axes[0], axes[1], _f32([0.05], device), _f32([0.05], device),
            wp.zeros(2, dtype=int, device=device), 1, _i32([0, 0], device), _f32([0.3, 0.3], device), _f32([0.2, 0.2], device),
            0.005, 0.001, 1 / 1200, 20.0 / 40.0, wp.vec3(0.0, -9.81, 0.0), 0, _v3(x_good, device), contact, bad, 0]  # fmt: skip
    wp.launch(K.collide_capsules, dim=2, inputs=[xw, xpw, vw, *args], device=device)
    assert int(bad.numpy()[0]) == flagged
    assert np.linalg.norm(vw.numpy()[0]) > 30.0  # the substep's velocity was that fast either way
    _, _, _, _, bad_ref = ref.collide_capsules(x, x_prev, [1.0, 1.0], [1.0, 1.0], ends, ends, [0.05], [0.05], np.zeros((2, 1), int),
                                               [0, 0], [0.3, 0.3], [0.2, 0.2], 0.005, 0.001, 1 / 1200, 0.5, (0.0, -9.81, 0.0), 0, x_good)  # fmt: skip
    assert bad_ref == flagged


def test_interpolate_capsule_axes_matches_reference(device):
    rng = np.random.default_rng(9)
    e0, e1 = rng.normal(size=(3, 2, 3)), rng.normal(size=(3, 2, 3))
    got = _axes(e0, e1, 30, device).numpy()
    a, ab, den = ref.interpolate_capsule_axes(e0.reshape(-1, 3), e1.reshape(-1, 3), 30)
    np.testing.assert_allclose(got["a"], a, atol=1e-6)
    np.testing.assert_allclose(got["ab"], ab, atol=1e-6)
    np.testing.assert_allclose(got["den"], den, atol=1e-5)


@pytest.mark.parametrize("flag", [0, 1, 2])
@pytest.mark.parametrize("rolled_back", [0, 1])
def test_health_matches_reference(device, flag, rolled_back):
    rng = np.random.default_rng(10)
    x, x_good, v = rng.normal(size=(3, 7, 3))
    bad, rb, report = _i32([0, flag][:: 1 if flag % 2 else -1], device), _i32([rolled_back], device), _i32([9, 9], device)  # the flag in either slot
    xw, gw, vw = _v3(x, device), _v3(x_good, device), _v3(v, device)
    wp.launch(K.apply_health, dim=7, inputs=[bad, rb, xw, gw, vw], device=device)
    wp.launch(K.close_health, dim=1, inputs=[bad, rb, report], device=device)
    x_ref, good_ref, v_ref, report_ref, rb_ref = ref.apply_health(flag, rolled_back, x, x_good, v)
    for got, want in ((xw, x_ref), (gw, good_ref), (vw, v_ref)):
        np.testing.assert_allclose(got.numpy(), want, atol=ATOL)
    assert tuple(report.numpy()) == report_ref and int(rb.numpy()[0]) == rb_ref and not bad.numpy().any()


def test_kernels_compile_for_cuda(tmp_path):
    """The CUDA path of the one kernel source compiles (ahead of time, sm_90 PTX via Warp's NVRTC),
    so machines without a GPU still check it."""
    artifacts = wp.compile_aot_module(K, arch=90, module_dir=tmp_path, use_ptx=True)
    assert artifacts and all(p.is_file() and p.stat().st_size > 0 for p in artifacts)
