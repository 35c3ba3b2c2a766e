"""Lower-body garments (issue 31): the kinds table, the procedural trousers, shorts and skirt."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from splatwear.config import GarmentConfig
from splatwear.garment import KINDS, WARDROBE, validate_garment
from splatwear.garment.geometry import boundary_loops, connected_components, unique_edges
from splatwear.garment.kinds import BottomCut, TopCut, garment_kind, held_by, kind_names
from splatwear.garment.procedural import KIND_SHAPES, BodySurface, dress_mesh, garment_mesh, looseness_for

CONFIG = GarmentConfig()
BOTTOMS = ("trousers", "shorts", "skirt")


@pytest.fixture(scope="module")
def surface():
    from splatwear.body import Body

    return BodySurface(Body())


@pytest.fixture(scope="module")
def meshes(surface):
    """{kind: (vertices, triangles, quality)} at the sample wardrobe's sizes."""
    sizes = {item.kind: item.vertices for item in WARDROBE}
    return {kind: garment_mesh(surface, kind, looseness_for(kind), CONFIG, sizes[kind]) for kind in BOTTOMS}


def test_kinds_table_is_consistent():
    assert kind_names("lower") == BOTTOMS
    for name, kind in KINDS.items():
        assert kind.name == name and kind.layer_hint in ("inner", "middle", "outer") and kind.looseness > 0
        assert set(kind.material()) == {"stretch_compliance", "bend_compliance", "mass_per_area", "friction"}
        if kind.region == "lower":
            assert isinstance(kind.cut, BottomCut) and kind.signature is not None and kind.held_by == "waist"
            # import would detect the kind's own procedural cut as that kind
            assert kind.signature.tubes == (2 if kind.cut.legs else 1)
            assert kind.signature.hem[0] <= kind.cut.hem < kind.signature.hem[1]
        else:
            assert kind.cut is None or isinstance(kind.cut, TopCut)
            assert kind.signature is None and kind.held_by == "shoulders"
    assert set(KIND_SHAPES) == {n for n, k in KINDS.items() if k.cut is not None}  # the generator makes every kind with a cut
    assert not {"dress", "coat"} & set(KIND_SHAPES)
    # import tells bottoms apart by tubes and hem: no two signatures claim one shape
    for tubes in (1, 2):
        ranges = sorted(k.signature.hem for k in KINDS.values() if k.signature and k.signature.tubes == tubes)
        assert all(a[1] <= b[0] for a, b in zip(ranges, ranges[1:])), ranges
    assert held_by("kilt") == "shoulders"  # unknown, legacy kinds hang from the shoulders
    with pytest.raises(Exception, match="unknown garment kind"):
        garment_kind("kilt")


def test_garment_held_by_reads_its_kind(meshes):
    v, f, _ = meshes["shorts"]
    garment = dress_mesh(v, f, "shorts", n_gaussians=300, config=CONFIG)
    assert garment.held_by == "waist"
    garment.kind = "tee"
    assert garment.held_by == "shoulders"


@pytest.mark.parametrize("kind", BOTTOMS)
def test_bottom_mesh_size_quality_and_openings(meshes, surface, kind):
    v, f, q = meshes[kind]
    assert 1000 <= q["vertices"] <= 2500 and 2000 <= q["triangles"] <= 5000, q
    assert q["min_angle_deg"] >= 10.0 and q["p01_angle_deg"] >= 20.0, q
    _, _, count = unique_edges(f)
    assert count.max() == 2 and (connected_components(len(v), f) == 0).all()  # manifold, one piece
    loops = boundary_loops(f)
    assert len(loops) == (1 if kind == "skirt" else 2) + 1  # the waistband and one hem per tube
    top = max(loops, key=lambda loop: v[loop, 1].mean())
    cut = KINDS[kind].cut
    # the waistband is the topmost opening, a ring round the waist at the cut's height (measured:
    # within 14 mm, the offset along the normal of the sloping belly and back moves it)
    assert np.abs(v[top, 1] - surface.height(cut.waist)).max() < 0.02
    assert v[top, 1].min() > max(v[loop, 1].max() for loop in loops if loop is not top)
    validate_garment(dress_mesh(v, f, kind, n_gaussians=500, config=CONFIG))


@pytest.mark.parametrize("kind", BOTTOMS)
def test_bottoms_sit_outside_the_body_and_do_not_cross_themselves(meshes, surface, kind):
    from splatwear.capture.cleanup import self_intersections

    v, f, _ = meshes[kind]
    d = surface.signed_distance(v)[0]
    # every vertex at least 80 % of the looseness off the skin (measured minima 8.8 of 10 mm
    # trousers, 11.5 of 12 shorts, 11.9 of 12 skirt)
    assert d.min() >= 0.8 * looseness_for(kind), (kind, d.min())
    assert self_intersections(v, f) == 0


@pytest.mark.parametrize("kind", ["trousers", "shorts"])
def test_leg_tubes_are_apart(meshes, surface, kind):
    """Below the crotch the two leg tubes are separate: each follows its own leg, and no left
    vertex comes near a right one (measured gaps 15 mm trousers, 11 mm shorts; the thighs
    38 mm apart there)."""
    from splatwear.body import PART_NAMES

    v, f, _ = meshes[kind]
    low = v[:, 1] < surface.crotch_y - 0.01
    left, right = low & (v[:, 0] > 0), low & (v[:, 0] < 0)
    part = np.asarray(PART_NAMES)[surface.signed_distance(v)[3]]
    assert set(part[left]) <= {"thigh_l", "shin_l"} and set(part[right]) <= {"thigh_r", "shin_r"}
    assert cKDTree(v[right]).query(v[left])[0].min() > 0.005
    # each hem closes round its own leg at the cut's leg coordinate
    loops = sorted(boundary_loops(f), key=lambda loop: v[loop, 1].mean())[:2]
    for loop in loops:
        side = "L" if v[loop, 0].mean() > 0 else "R"
        coordinate = surface.leg_coordinate(v[loop].mean(axis=0)[None], side)[0]
        assert abs(coordinate - KINDS[kind].cut.hem) < 0.1, (side, coordinate)


def test_skirt_hangs_round_both_legs(meshes, surface):
    """One tube that does not go between the legs: every horizontal section below the crotch is
    one ring round both thighs, and the hem is wider than the hips (A-line)."""
    v, f, _ = meshes["skirt"]
    hem = min(boundary_loops(f), key=lambda loop: v[loop, 1].mean())
    assert abs(v[hem, 1].mean() - np.mean([surface.leg_point(1.0, s)[1] for s in "LR"])) < 0.01  # at the knees
    centre = np.array([0.0, np.median(v[:, 2])])
    for y in np.linspace(surface.crotch_y - 0.02, v[hem, 1].mean() + 0.03, 5):
        band = v[np.abs(v[:, 1] - y) < 0.02]
        angle = np.sort(np.arctan2(band[:, 2] - centre[1], band[:, 0] - centre[0]))
        assert np.diff(np.r_[angle, angle[0] + 2 * np.pi]).max() < np.radians(30)  # goes all the way round
        # between the legs (the front and back midline) the skirt stays outside both thighs
        mid = np.abs(band[:, 0]) < 0.03
        body = surface.vertices[(np.abs(surface.vertices[:, 1] - y) < 0.02) & (np.abs(surface.vertices[:, 0]) < 0.2)]
        assert (band[mid & (band[:, 2] > centre[1]), 2] > body[:, 2].max()).all()
    waist = max(boundary_loops(f), key=lambda loop: v[loop, 1].mean())
    hip = v[np.abs(v[:, 1] - surface.crotch_y) < 0.02]
    assert np.ptp(v[hem, 0]) > np.ptp(hip[:, 0]) + 0.05 > np.ptp(v[waist, 0])


def _write_obj(path, v, f):
    lines = [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in v] + [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in f]
    path.write_text("\n".join(lines) + "\n")


@pytest.mark.parametrize("kind", BOTTOMS)
def test_import_detects_a_bottom_and_places_it_at_the_waist(tmp_path, meshes, surface, kind):
    """A bottom written in centimetres somewhere else in space (trousers and shorts facing −Z):
    read in cm, detected by its shape (two leg tubes by their hem's leg coordinate, one tube a
    skirt), turned to face +Z and put back with its waistband at the avatar's waist."""
    from splatwear.config import ImportConfig
    from splatwear.garment.importer import ImportReport, place_on_avatar
    from splatwear.garment.mesh_io import read_garment_mesh

    v, f, _ = meshes[kind]
    turned = kind != "skirt"  # written facing −Z (the skirt is as made): turned back by its fit at the hips
    made = v * np.array([-1.0, 1.0, -1.0]) if turned else v
    _write_obj(tmp_path / "bottom.obj", (made + np.array([0.4, 0.9, -0.3])) * 100.0, f)
    report = ImportReport()
    placed = place_on_avatar(read_garment_mesh(tmp_path / "bottom.obj")[0], surface, report=report)
    assert report.units == "cm" and placed.kind == kind, (placed.kind, placed.kind_reason)
    assert placed.openings.lower and len(placed.openings.legs) == (0 if kind == "skirt" else 2)
    waist = placed.vertices[placed.openings.waist]
    assert abs(waist[:, 1].mean() - surface.height(ImportConfig().waistband_height)) < 0.02
    # back where it was made: each placed vertex near the made mesh (the reader reorders vertices)
    assert cKDTree(v).query(placed.vertices)[0].mean() < 0.02
    assert report.girth_ratio and min(report.girth_ratio.values()) > 1.0  # measured at the hips
    assert any(n.startswith("the front was at −Z") for n in report.notes) == turned


def test_import_tells_tops_from_bottoms(tmp_path, surface):
    """A tee and a singlet stay tops (their neck and arm openings); a given bottom kind on a top's
    shape is refused before any simulation, a given top kind makes a tube a top (a strapless
    dress a skirt's shape would be taken for)."""
    from splatwear.body import Body
    from splatwear.errors import SplatwearError
    from splatwear.garment.importer import import_garment, place_on_avatar
    from splatwear.garment.mesh_io import read_garment_mesh

    for kind in ("tee", "singlet"):
        v, f, _ = garment_mesh(surface, kind, looseness_for(kind), CONFIG, 1000)
        _write_obj(tmp_path / f"{kind}.obj", v, f)
        placed = place_on_avatar(read_garment_mesh(tmp_path / f"{kind}.obj")[0], surface)
        assert placed.kind == kind and not placed.openings.lower
    with pytest.raises(SplatwearError, match="given a lower-body kind, but the shape is not a lower-body garment"):
        import_garment(tmp_path / "tee.obj", Body(), kind="trousers", surface=surface)
    v, f, _ = garment_mesh(surface, "skirt", looseness_for("skirt"), CONFIG, 1000)
    _write_obj(tmp_path / "tube.obj", v, f)
    assert place_on_avatar(read_garment_mesh(tmp_path / "tube.obj")[0], surface).kind == "skirt"
    placed = place_on_avatar(read_garment_mesh(tmp_path / "tube.obj")[0], surface, region="upper")
    assert not placed.openings.lower and placed.kind in ("tee", "singlet", "vest", "dress")


def test_imported_shorts_are_held_at_the_waist(tmp_path, meshes, surface):
    """A whole import of the shorts: relaxed with the waistband attached (no rollbacks), outside
    the skin by the kind's looseness, its waistband still at the waist."""
    from splatwear.body import Body
    from splatwear.garment.importer import import_garment

    v, f, _ = meshes["shorts"]
    _write_obj(tmp_path / "shorts.obj", v, f)
    garment, report = import_garment(tmp_path / "shorts.obj", Body(), n_gaussians=1000, target_vertices=1100, surface=surface)
    assert garment.kind == "shorts" and garment.held_by == "waist" and report.relax["rollbacks"] == 0
    g = garment.vertices.double().numpy()
    assert surface.signed_distance(g)[0].min() > 0.5 * looseness_for("shorts")
    top = max(boundary_loops(garment.triangles.numpy()), key=lambda loop: g[loop, 1].mean())
    assert abs(g[top, 1].mean() - v[max(boundary_loops(f), key=lambda loop: v[loop, 1].mean()), 1].mean()) < 0.02
    validate_garment(garment)
