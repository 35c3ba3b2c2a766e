import numpy as np
import pytest
import trimesh
from scipy.spatial import cKDTree

from splatwear.errors import SplatwearError
from splatwear.garment.geometry import closest_points_on_triangles
from splatwear.garment.sampling import poisson_disc_sample, uniform_surface_sample


@pytest.fixture(scope="module")
def sphere():
    m = trimesh.creation.icosphere(3, radius=0.2)
    return np.asarray(m.vertices), np.asarray(m.faces)


def test_poisson_disc_minimum_distance_and_maximality(sphere):
    v, f = sphere
    s = poisson_disc_sample(v, f, radius=0.02, seed=3)
    d, _ = cKDTree(s.points).query(s.points, k=2)
    assert d[:, 1].min() >= 0.02 * (1 - 1e-9)  # Bridson's guarantee
    # maximal: no surface point is farther than ~2r from a sample (a new disc would fit there)
    probes, _ = uniform_surface_sample(v, f, 20000, np.random.default_rng(0))
    gap, _ = cKDTree(s.points).query(probes)
    assert gap.max() < 2 * 0.02
    # every sample lies on its triangle
    tri = f[s.triangles]
    q, _ = closest_points_on_triangles(s.points, v[tri[:, 0]], v[tri[:, 1]], v[tri[:, 2]])
    assert np.abs(q - s.points).max() < 1e-9


def test_poisson_disc_exact_count_keeps_distance(sphere):
    v, f = sphere
    s = poisson_disc_sample(v, f, count=1500, seed=1)
    assert len(s) == 1500
    d, _ = cKDTree(s.points).query(s.points, k=2)
    assert d[:, 1].min() >= s.radius * (1 - 1e-9)


def test_poisson_disc_arguments(sphere):
    v, f = sphere
    with pytest.raises(SplatwearError):
        poisson_disc_sample(v, f)
    with pytest.raises(SplatwearError):
        poisson_disc_sample(v, f, radius=0.01, count=10)


def test_closest_point_on_triangle_against_dense_sampling():
    rng = np.random.default_rng(0)
    a, b, c = rng.normal(size=(3, 50, 3))
    p = rng.normal(size=(50, 3)) * 2
    q, bary = closest_points_on_triangles(p, a, b, c)
    assert np.allclose(bary.sum(1), 1) and (bary >= -1e-12).all()
    uv = rng.random((4000, 2))
    uv[uv.sum(1) > 1] = 1 - uv[uv.sum(1) > 1]
    for i in range(50):
        pts = a[i] + uv[:, :1] * (b[i] - a[i]) + uv[:, 1:] * (c[i] - a[i])
        brute = np.linalg.norm(pts - p[i], axis=1).min()
        assert np.linalg.norm(q[i] - p[i]) <= brute + 1e-12
        assert np.linalg.norm(q[i] - p[i]) >= brute - 0.02 * np.linalg.norm(b[i] - a[i])
