"""Procedural garments on the real anny body: mesh statistics, nesting at rest, cover, fur."""

import numpy as np
import pytest

from splatwear.config import GarmentConfig
from splatwear.errors import SplatwearError
from splatwear.garment import WARDROBE, validate_garment
from splatwear.garment.geometry import boundary_edges, connected_components, unique_edges
from splatwear.garment.layering import nesting_report
from splatwear.garment.procedural import BodySurface, dress_mesh, garment_mesh, looseness_for
from splatwear.garment.seeding import coverage_transmittance

CONFIG = GarmentConfig()


@pytest.fixture(scope="module")
def body():
    from splatwear.body import Body

    return Body()


@pytest.fixture(scope="module")
def surface(body):
    return BodySurface(body)


@pytest.fixture(scope="module")
def meshes(surface):
    """The sample wardrobe's simulation meshes, one per (kind, size), keyed by kind."""
    out = {}
    for item in WARDROBE:
        if item.kind not in out:
            out[item.kind] = garment_mesh(surface, item.kind, looseness_for(item.kind), CONFIG, item.vertices)
    return out


@pytest.mark.parametrize("kind,seed", [("hoodie", 0), ("hoodie", 1), ("hoodie", 2), ("vest", 2), ("longsleeve", 0)])
def test_no_slivers_under_rounding_level_perturbation(surface, kind, seed):
    """The remesher's output depends on rounding (a 1e-9 m jitter of the body changes the mesh):
    whatever it comes out as, the sliver guard holds."""
    import copy

    jittered = copy.copy(surface)
    jittered._projector = None
    jittered.vertices = surface.vertices + np.random.default_rng(seed).normal(scale=1e-9, size=surface.vertices.shape)
    item = next(w for w in WARDROBE if w.kind == kind)
    _, _, q = garment_mesh(jittered, kind, looseness_for(kind), CONFIG, item.vertices)
    assert 1000 <= q["vertices"] <= 2500, q
    assert q["min_angle_deg"] >= 10.0 and q["p01_angle_deg"] >= 20.0, q


def _boundary_loops(f):
    """Number of boundary loops (connected chains of boundary edges)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components as cc

    e = boundary_edges(f)
    nodes, inv = np.unique(e, return_inverse=True)
    inv = inv.reshape(e.shape)
    m = coo_matrix((np.ones(len(e)), (inv[:, 0], inv[:, 1])), shape=(len(nodes), len(nodes)))
    return cc(m, directed=False)[0]


def _max_dihedral_deg(v, f):
    from splatwear.core import triangle_normals

    n = triangle_normals(v, f)
    _, face_edge, count = unique_edges(f)
    keys = face_edge.T.ravel()
    order = np.argsort(keys, kind="stable")
    faces = np.tile(np.arange(len(f)), 3)[order]
    pairs = faces[count[keys[order]] == 2].reshape(-1, 2)
    return float(np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", n[pairs[:, 0]], n[pairs[:, 1]]), -1, 1))).max())


EXPECTED_OPENINGS = {"singlet": 4, "tee": 4, "longsleeve": 4, "hoodie": 4, "vest": 4}  # neck, hem, two arm openings


@pytest.mark.parametrize("kind", sorted(EXPECTED_OPENINGS))
def test_mesh_sizes_quality_and_topology(meshes, kind):
    v, f, q = meshes[kind]
    # the paper's simulation-mesh sizes
    assert 1000 <= q["vertices"] <= 2500 and 2000 <= q["triangles"] <= 5000, q
    # near-equilateral: the remesher's final pass leaves no angle under 15° (measured minimum
    # angles 16.6–27°, 1st percentiles 24–38°); the promise to users is ≥ 10° and ≥ 20°
    assert q["min_angle_deg"] >= 10.0 and q["p01_angle_deg"] >= 20.0 and q["mean_min_angle_deg"] > 44.0, q
    # no folds at rest: measured largest dihedral angles 31–89° (the armpit creases)
    assert _max_dihedral_deg(v, f) < 100.0
    _, _, count = unique_edges(f)
    assert count.max() == 2  # manifold with boundary
    assert (connected_components(len(v), f) == 0).all()  # one piece
    assert _boundary_loops(f) == EXPECTED_OPENINGS[kind]
    validate_garment(dress_mesh(v, f, kind, n_gaussians=500, config=CONFIG))


def test_garments_sit_outside_the_body(meshes, surface):
    from splatwear.garment.geometry import SurfaceProjector

    proj = SurfaceProjector(surface.vertices, surface.outer_triangles, k=10)
    for kind, (v, f, _) in meshes.items():
        q, tri, _ = proj.project(v)
        signed = np.einsum("ij,ij->i", v - q, proj.normals[tri])
        assert np.percentile(signed, 1) > 0.5 * looseness_for(kind), kind


NESTED = [("singlet", "tee"), ("singlet", "longsleeve"), ("singlet", "hoodie"), ("singlet", "vest"), ("tee", "longsleeve"),
          ("tee", "hoodie"), ("tee", "vest"), ("longsleeve", "hoodie"), ("longsleeve", "vest")]  # fmt: skip


@pytest.mark.parametrize("inner, outer", NESTED)
def test_usual_orders_nest_at_rest(meshes, surface, inner, outer):
    report = nesting_report(meshes[inner][0], meshes[outer][0], meshes[outer][1], surface.vertices, surface.outer_triangles)
    assert report["covered"] > 0.6 * len(meshes[inner][0]) or outer == "vest"
    assert report["covered"] > 0.3 * len(meshes[inner][0])
    assert report["penetrating"] == 0, report


def test_nesting_check_sees_a_wrong_order(meshes, surface):
    report = nesting_report(meshes["hoodie"][0], meshes["tee"][0], meshes["tee"][1], surface.vertices, surface.outer_triangles)
    assert report["penetrating"] > 0.5 * report["covered"]


def test_gaussians_cover_every_triangle(meshes):
    v, f, _ = meshes["tee"]
    g = dress_mesh(v, f, "tee", n_gaussians=4000, config=CONFIG)
    t = coverage_transmittance(g.gaussians, v, f, probes=3000)
    assert t.max() < 0.02  # no background through the garment at rest (measured 0.007)
    # flat discs oriented to the surface: the short axis is the normal of the triangle seeded on
    from splatwear.garment.seeding import surface_gaussians

    gaussians, samples = surface_gaussians(v, f, 2000, lambda p, n: np.full((len(p), 3), 0.5), CONFIG)
    axis = gaussians.rotations()[:, :, 2].double().numpy()
    assert np.einsum("ij,ij->i", axis, samples.normals).min() > 0.999
    scales = gaussians.scales
    assert (scales[:, 2] < 0.2 * scales[:, 0]).all()


def test_fur_spreads_off_the_surface(meshes):
    from splatwear.garment.geometry import SurfaceProjector

    v, f, _ = meshes["vest"]
    flat = dress_mesh(v, f, "vest", n_gaussians=3000, config=CONFIG)
    fur = dress_mesh(v, f, "vest", n_gaussians=3000, fur=True, config=CONFIG)
    proj = SurfaceProjector(v, f)
    d_flat = np.linalg.norm(proj.project(flat.gaussians.means.double().numpy())[0] - flat.gaussians.means.double().numpy(), axis=1)
    d_fur = np.linalg.norm(proj.project(fur.gaussians.means.double().numpy())[0] - fur.gaussians.means.double().numpy(), axis=1)
    assert d_flat.max() < 1e-5
    assert 0.3 * CONFIG.fur_length < d_fur.mean() < 0.7 * CONFIG.fur_length and d_fur.max() <= CONFIG.fur_length + 1e-6
    validate_garment(fur)
    # strands: the long axis is along the (tilted) normal
    scales = fur.gaussians.scales
    assert (scales[:, 2] > scales[:, 0]).float().mean() > 0.5


def test_wardrobe_textures_are_distinct(meshes):
    """Every sample garment gets its own look: mean colours differ pairwise."""
    means = {}
    for item in WARDROBE:
        v, f, _ = meshes[item.kind]
        g = dress_mesh(v, f, item.kind, item.pattern, n_gaussians=1500, fur=item.fur, seed=item.seed, config=CONFIG)
        rgb = g.gaussians.sh[:, 0].numpy() * 0.28209479177387814 + 0.5
        means[item.name] = np.concatenate([rgb.mean(0), rgb.std(0)])
    names = sorted(means)
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            assert np.abs(means[a] - means[b]).max() > 0.05, (a, b)


def test_unknown_kind_and_bad_counts(meshes):
    v, f, _ = meshes["tee"]
    with pytest.raises(SplatwearError, match="unknown garment kind"):
        dress_mesh(v, f, "kilt")
    with pytest.raises(SplatwearError, match="n_gaussians"):
        dress_mesh(v, f, "tee", n_gaussians=0)


def test_body_gaussians(body, surface):
    from splatwear.garment.body_gaussians import HAIR_COLOUR, make_body_gaussians

    g, binding = make_body_gaussians(body, 6000, CONFIG, surface=surface)
    assert len(g) == len(binding) == 6000
    tri = body.triangles.numpy()[binding.triangle.numpy()]
    assert body.skin.numpy()[tri].all()  # nothing inside the eye/mouth cavities
    d = binding.distances(body.rest_vertices, body.triangles, g.means)
    assert float(d.max()) < 1e-5  # seeded on the skin
    rgb = g.sh[:, 0].numpy() * 0.28209479177387814 + 0.5
    y = g.means[:, 1].numpy()
    top = y > y.max() - 0.03  # the crown of the head: hair
    chest = (np.abs(y - 1.2) < 0.03) & (g.means[:, 2].numpy() > 0.05)
    assert np.abs(rgb[top].mean(0) - HAIR_COLOUR).max() < 0.1
    assert rgb[chest].mean() > 0.5 and rgb[chest, 0].mean() > rgb[chest, 2].mean() + 0.15  # warm skin tone


def test_paper_scale_counts_are_table_2():
    from splatwear.garment.wardrobe import garment_count

    counts = {item.name: garment_count(item, "paper", CONFIG) for item in WARDROBE}
    table_2 = {"singlet": 200_000, "bad_books": 250_000, "pigeons": 500_000, "longsleeve": 250_000, "hoodie": 400_000, "fur_vest": 400_000}
    assert counts == {**table_2, "jeans": 400_000, "shorts": 200_000, "skirt": 300_000}  # the bottoms are beyond the paper
    assert all(garment_count(item, "cpu", CONFIG) == CONFIG.gaussians_per_garment_cpu for item in WARDROBE)
    assert CONFIG.body_gaussians_paper == 1_200_000
