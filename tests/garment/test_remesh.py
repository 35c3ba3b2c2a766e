import numpy as np
import trimesh

from splatwear.garment.geometry import boundary_edges, compact, mesh_quality, unique_edges
from splatwear.garment.procedural import cut_mesh
from splatwear.garment.remesh import isotropic_remesh, target_edge_length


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
