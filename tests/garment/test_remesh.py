import numpy as np
import trimesh

from splatwear.garment.geometry import boundary_edges, compact, mesh_quality, unique_edges
from splatwear.garment.procedural import cut_mesh
from splatwear.garment.remesh import isotropic_remesh, target_edge_length

from _meshes import tube


def _band():
    """An open band of a sphere (two boundary circles at |y| = 0.12), irregular triangles."""
    m = trimesh.creation.uv_sphere(radius=0.2, count=[48, 48])
    v, f = np.asarray(m.vertices), np.asarray(m.faces)
    v, f, _ = cut_mesh(v, f, v[:, 1] - 0.12)
    v, f, _ = cut_mesh(v, f, -0.12 - v[:, 1])
    return v, f


def test_cut_mesh_is_exact_on_the_level():
    v, f = _band()
    assert v[:, 1].max() <= 0.12 + 1e-12 and v[:, 1].min() >= -0.12 - 1e-12
    rim = np.unique(boundary_edges(f))
    assert np.allclose(np.abs(v[rim, 1]), 0.12, atol=1e-9)


def test_isotropic_remesh_quality_and_topology():
    v, f = _band()
    before = mesh_quality(v, f)
    edge = target_edge_length(before["area_m2"], 600)
    v2, f2 = isotropic_remesh(v, f, edge)
    q = mesh_quality(v2, f2)
    assert 450 <= q["vertices"] <= 750
    assert q["min_angle_deg"] > 20 and q["area_max_over_min"] < 6
    assert before["min_angle_deg"] < 10  # the input had slivers at the cuts
    _, _, count = unique_edges(f2)
    assert count.max() == 2  # manifold
    assert trimesh.Trimesh(v2, f2, process=False).is_winding_consistent
    # the boundary stays on the two cut circles and the surface on the sphere
    rim = np.unique(boundary_edges(f2))
    assert np.allclose(np.abs(v2[rim, 1]), 0.12, atol=1e-6)
    r = np.linalg.norm(v2, axis=1)
    assert np.abs(r - 0.2).max() < 0.002  # chords of the input's facets
    assert abs(q["area_m2"] - before["area_m2"]) / before["area_m2"] < 0.02


def test_compact_drops_unused_vertices():
    v = np.random.default_rng(0).random((5, 3))
    f = np.array([[0, 1, 2], [2, 3, 4]])
    v2, f2, used = compact(v, f, np.array([True, False]))
    assert len(v2) == 3 and (v2 == v[:3]).all() and (f2 == [[0, 1, 2]]).all()


def _grid(n: int = 12):
    """A flat n×n grid of right triangles in the xz-plane (1 m square), diagonals alternating
    like a checkerboard (so no corner is an ear)."""
    x, z = np.meshgrid(np.linspace(0, 1, n + 1), np.linspace(0, 1, n + 1), indexing="ij")
    v = np.stack([x.ravel(), np.zeros(x.size), z.ravel()], 1)
    r, c = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    i = (r * (n + 1) + c).ravel()
    even = ((r + c) % 2 == 0).ravel()
    a, b, d, e = i, i + 1, i + n + 2, i + n + 1  # the cell's corners (r,c) (r,c+1) (r+1,c+1) (r+1,c)
    f = np.concatenate([
        np.stack([a, b, d], 1)[even], np.stack([a, d, e], 1)[even],
        np.stack([a, b, e], 1)[~even], np.stack([b, d, e], 1)[~even],
    ])  # fmt: skip
    return v, f


def _flat(points, on_boundary):
    out = points.copy()
    out[:, 1] = 0.0
    return out


def test_improve_slivers_removes_needles_and_caps_and_terminates():
    from splatwear.garment.geometry import triangle_angles
    from splatwear.garment.remesh import improve_slivers

    v, f = _grid()
    h = 1.0 / 12
    v[5 * 13 + 5, [0, 2]] += [0.97 * h, 0.97 * h]  # a vertex pushed almost onto a neighbour: needles
    v[8 * 13 + 5, [0, 2]] += [0.47 * h, -0.47 * h]  # a vertex pushed almost onto a diagonal: a cap
    angles = triangle_angles(v, f)
    before = angles.min(axis=1)
    assert before.min() < 3.0 and (before < 15.0).sum() >= 3 and angles.max() > 170.0
    v2, f2 = improve_slivers(v, f, _flat, min_angle_deg=15.0)
    after = triangle_angles(v2, f2).min(axis=1)
    assert after.min() >= 15.0
    assert len(f2) >= len(f) - 8  # local repairs only
    _, _, count = unique_edges(f2)
    assert count.max() == 2 and trimesh.Trimesh(v2, f2, process=False).is_winding_consistent
    assert np.unique(boundary_edges(f2)).size == np.unique(boundary_edges(f)).size  # boundary kept
    assert abs(mesh_quality(v2, f2)["area_m2"] - 1.0) < 1e-9  # still the unit square
    # A mesh it cannot improve (a lone sliver triangle: no edge can collapse) comes back as is.
    lone_v = np.array([[0.0, 0, 0], [1, 0, 0], [0.5, 0, 0.01]])
    lone_f = np.array([[0, 2, 1]])
    v3, f3 = improve_slivers(lone_v, lone_f, _flat, min_angle_deg=15.0)
    assert np.array_equal(f3, lone_f) and np.array_equal(v3, lone_v)


# --------------------------------------------------------------------------- the sliver guard (issue 28)
def _insert(v, f, tris, weights):
    """Split triangles ``tris`` into three at the point with barycentric ``weights`` (T, 3)."""
    k = len(v) + np.arange(len(tris))
    v = np.concatenate([v, np.einsum("tk,tkd->td", weights, v[f[tris]])])
    a, b, c = f[tris].T
    rest = np.delete(f, tris, axis=0)
    return v, np.concatenate([rest, np.stack([a, b, k], 1), np.stack([b, c, k], 1), np.stack([c, a, k], 1)])


def _hostile_meshes():
    """Meshes built to defeat a remesher: slivers (points 1e-4 of a triangle off an edge), needles
    (three rounds of centroid splits), near-duplicate vertices (points 1e-9 m from a corner, joined
    into the mesh) and 1e-6 m features (points 1e-6 m inside a corner, a boundary notch 1e-6 m deep)."""
    rng = np.random.default_rng(0)
    v, f = tube(40, 16)
    tris = rng.choice(len(f), 200, replace=False)
    yield "slivers", _insert(v, f, tris, np.tile([0.5 - 5e-5, 0.5 - 5e-5, 1e-4], (200, 1)))
    nv, nf = v, f
    for _ in range(3):
        nv, nf = _insert(nv, nf, np.arange(len(nf)), np.full((len(nf), 3), 1 / 3))
    yield "needles", (nv, nf)
    edge = np.linalg.norm(v[f[0, 0]] - v[f[0, 1]])
    yield "near-duplicates", _insert(v, f, tris, np.tile([1 - 2e-9 / edge, 1e-9 / edge, 1e-9 / edge], (200, 1)))
    mv, mf = _insert(v, f, tris, np.tile([1 - 2e-6 / edge, 1e-6 / edge, 1e-6 / edge], (200, 1)))
    rim = np.flatnonzero(np.abs(mv[:, 1]) < 1e-12)[::3]
    mv = mv.copy()
    mv[rim, 1] += 1e-6  # a notch 1e-6 m deep at every third hem vertex
    yield "1e-6 m features", (mv, mf)


def test_remesher_output_passes_the_asset_checks_on_hostile_meshes():
    """Whatever the input, the remesher then its guard (:func:`drop_slivers`) give a mesh with every
    angle ≥ 10° that :func:`validate_garment`'s mesh checks accept; the guard drops at most 1 % of
    the triangles (the remesher itself does nearly all the work)."""
    from splatwear.config import GarmentConfig
    from splatwear.garment.asset import _check_mesh
    from splatwear.garment.geometry import triangle_angles
    from splatwear.garment.remesh import drop_slivers

    def fail(problem):
        raise AssertionError(problem)

    for name, (v, f) in _hostile_meshes():
        assert triangle_angles(v, f).min() < 2.0, name  # hostile indeed (the needles: 1.97°)
        sv, sf = isotropic_remesh(v, f, target_edge_length(mesh_quality(v, f)["area_m2"], 600))
        gv, gf, dropped = drop_slivers(sv, sf, 10.0)
        assert triangle_angles(gv, gf).min() >= 10.0, name
        _check_mesh(gv, gf, GarmentConfig(), fail)
        assert dropped <= 0.01 * len(sf) and 400 <= len(gv) <= 800, (name, dropped, len(gv))


def test_drop_slivers_drops_what_is_under_the_angle_and_zero_length_edges():
    from splatwear.garment.remesh import drop_slivers

    v, f = _grid(4)
    v = np.concatenate([v, [[0.5, 0.0, 1.0 + 1e-3]], [[0.0, 0.0, 0.0]]])  # a sliver on the far edge; a copy of vertex 0
    f = np.concatenate([f, [[4, len(v) - 2, 24]], [[0, 1, len(v) - 1]]])  # fmt: skip
    gv, gf, dropped = drop_slivers(v, f, 10.0)
    assert dropped == 2 and len(gf) == len(f) - 2 and len(gv) == len(v) - 2
    with np.testing.assert_raises(ValueError):
        drop_slivers(v, f[-2:], 10.0)
