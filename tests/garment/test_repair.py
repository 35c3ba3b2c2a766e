"""Mesh repair before the import (issue 28): CAD exports (per-face vertices, slivers, zero-area and
duplicate triangles, flipped triangles, a fin on a seam), scans (a stray piece, a second wall, a
small hole, millions of triangles). The meshes are made here, small, so each test takes a second."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from splatwear.config import ImportConfig
from splatwear.core import triangle_areas
from splatwear.errors import InputError
from splatwear.garment.geometry import boundary_loops, connected_components, unique_edges
from splatwear.garment.mesh_io import read_garment_mesh
from splatwear.garment.repair import cluster_decimate

from _meshes import tube


def _write_obj(path: Path, v: np.ndarray, f: np.ndarray, colours: np.ndarray | None = None) -> Path:
    rows = [f"v {float(x)!r} {float(y)!r} {float(z)!r}" + ("" if colours is None else " " + " ".join(f"{c:.4f}" for c in colours[k])) for k, (x, y, z) in enumerate(v)]
    path.write_text("\n".join(rows + [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in f]) + "\n")
    return path


def _is_clean(f: np.ndarray) -> bool:
    """Manifold edges, consistent winding, no repeated corner."""
    _, _, count = unique_edges(f)
    directed = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    return bool((count <= 2).all() and len(np.unique(directed, axis=0)) == len(directed) and (np.diff(np.sort(f, axis=1), axis=1) > 0).all())


def test_cad_export_is_repaired_in_one_summary_line(tmp_path):
    """Per-face vertices (each triangle its own three), a zero-area triangle, a duplicate, ten
    flipped triangles and a fin on an interior edge: welded, dropped, flipped back and split; the
    surface is one clean piece with the tube's two openings."""
    v, f = tube()
    v = v * 100.0  # cm
    n = len(f)
    soup = v[f].reshape(-1, 3)  # per-face vertices
    tris = np.arange(3 * n).reshape(n, 3)
    tris[:10] = tris[:10, ::-1]  # ten flipped
    a, b = f[40, 0], f[40, 1]
    extra_v = np.array([v[a], v[b], 0.5 * (v[a] + v[b]), v[a], v[b], 0.5 * (v[a] + v[b]) + [0.0, 0.0, 8.0]])
    soup = np.vstack([soup, extra_v])
    m = 3 * n
    extra = np.array([[m, m + 1, m + 2], [m + 3, m + 4, m + 5]])  # zero area (collinear), a fin on edge a–b
    tris = np.vstack([tris, extra, tris[20:21]])  # … and a duplicate of triangle 20
    mesh, repairs = read_garment_mesh(_write_obj(tmp_path / "cad.obj", soup, tris))
    assert repairs.zero_area == 1 and repairs.duplicates == 1 and repairs.flipped == 10
    assert repairs.non_manifold_edges == 1 and repairs.merged_vertices == len(soup) - len(v) - 2  # the midpoint and the fin's tip are new
    line = repairs.line()
    assert line.startswith("repairs: merged") and "1 zero-area triangle" in line and "1 non-manifold edge" in line and "(10 triangles flipped)" in line
    assert repairs.small_pieces == 1  # the fin, cut loose, is under 1 % of the area
    assert len(mesh.triangles) == n and _is_clean(mesh.triangles)
    assert len(np.unique(connected_components(len(mesh.vertices), mesh.triangles))) == 1 and len(boundary_loops(mesh.triangles)) == 2


def test_three_panels_on_one_seam_keep_the_smooth_pair_joined(tmp_path):
    """Two halves of a flat sheet and a third panel standing up on their shared seam: the two flat
    halves stay joined (the smoothest continuation), the upright panel gets its own seam vertices."""
    x, z = np.meshgrid(np.linspace(-0.3, 0.3, 7), np.linspace(0.0, 0.3, 4), indexing="ij")
    sheet = np.stack([x.ravel(), np.zeros(x.size), z.ravel()], axis=1)  # y = 0, the seam at x = 0 (row 3)
    i = np.arange(x.size).reshape(7, 4)
    quads = lambda g: np.concatenate([np.stack([g[:-1, :-1].ravel(), g[:-1, 1:].ravel(), g[1:, 1:].ravel()], 1),
                                      np.stack([g[:-1, :-1].ravel(), g[1:, 1:].ravel(), g[1:, :-1].ravel()], 1)])  # fmt: skip
    f_sheet = quads(i)
    up_y, up_z = np.meshgrid(np.linspace(0.0, 0.3, 4)[1:], np.linspace(0.0, 0.3, 4), indexing="ij")
    upright = np.stack([np.zeros(up_y.size), up_y.ravel(), up_z.ravel()], axis=1)
    j = np.vstack([i[3], len(sheet) + np.arange(up_y.size).reshape(3, 4)])  # its first row is the seam
    v, f = np.vstack([sheet, upright]), np.vstack([f_sheet, quads(j)])
    mesh, repairs = read_garment_mesh(_write_obj(tmp_path / "seam.obj", v, f), config=ImportConfig(min_piece_fraction=0.0), units="m")
    assert repairs.non_manifold_edges == 3 and _is_clean(mesh.triangles)
    labels = connected_components(len(mesh.vertices), mesh.triangles)
    assert len(np.unique(labels)) == 2
    flat = np.abs(mesh.vertices[mesh.triangles].mean(axis=1)[:, 1]) < 1e-9
    assert len(np.unique(labels[flat])) == 1 and set(labels[flat]).isdisjoint(labels[~flat])  # the flat halves are one piece


def test_scan_loses_its_stray_piece_and_inner_wall_and_its_hole_is_closed(tmp_path):
    """A scanned tube with a pinhole (two triangles missing), a crumb far away and an inner wall
    (a patch 4 mm inside): the crumb and the wall are dropped, the hole closed, the openings kept."""
    v, f = tube(around=48, along=21)  # 2.0 × 2.5 cm quads
    hole = [300, 300 + len(f) // 2]  # the two halves of one quad: 9 cm round
    keep = np.ones(len(f), dtype=bool)
    keep[hole] = False
    f = f[keep]
    crumb = np.array([[1.0, 1.0, 1.0], [1.01, 1.0, 1.0], [1.0, 1.01, 1.0]])
    inside = (v[:, 1] > 0.1) & (v[:, 1] < 0.3) & (v[:, 0] > 0.05)  # a patch of the wall …
    patch_f = f[inside[f].all(axis=1)]
    inner = v.copy()
    inner[:, [0, 2]] *= (0.15 - 0.004) / 0.15  # … 4 mm inside
    n = len(v)
    v_all = np.vstack([v, inner, crumb])
    f_all = np.vstack([f, patch_f + n, [[2 * n, 2 * n + 1, 2 * n + 2]]])
    mesh, repairs = read_garment_mesh(_write_obj(tmp_path / "scan.obj", v_all, f_all), units="m")
    assert repairs.small_pieces == 1 and repairs.inner_shells == 1 and repairs.inner_shell_triangles == len(patch_f)
    assert repairs.closed_holes == 1
    assert len(boundary_loops(mesh.triangles)) == 2 and _is_clean(mesh.triangles)
    assert np.isclose(triangle_areas(mesh.vertices, mesh.triangles).sum(), triangle_areas(*tube(around=48, along=21)).sum(), rtol=0.01)


def test_openings_are_not_holes(tmp_path):
    """A tube's two openings (94 cm round) are never closed, even with a hole limit above them:
    only loops shorter than half the longest are holes."""
    v, f = tube()
    _, repairs = read_garment_mesh(_write_obj(tmp_path / "tube.obj", v, f), config=ImportConfig(max_hole_perimeter=5.0), units="m")
    assert repairs.closed_holes == 0 and repairs.line() == "repairs: none needed"


def test_dense_scan_is_decimated_to_the_working_size_keeping_shape_and_colour(tmp_path):
    """A 15,000-triangle coloured tube with a working size of 2,000: about 2,000 clean triangles
    (at most 1.25×), the same area within 3 %, colours averaged (inside the input's range)."""
    v, f = tube(around=150, along=51)
    colours = np.clip(0.5 + 0.3 * v[:, [0]] / 0.15 + np.zeros((1, 3)), 0, 1)
    config = ImportConfig(working_triangles=2_000)
    mesh, repairs = read_garment_mesh(_write_obj(tmp_path / "dense.obj", v, f, colours), config=config, units="m")
    assert repairs.decimated_from == len(f) and 1_000 <= len(mesh.triangles) <= 2_500 and repairs.decimated_to >= len(mesh.triangles) - 50
    assert _is_clean(mesh.triangles) and len(boundary_loops(mesh.triangles)) == 2
    assert np.isclose(triangle_areas(mesh.vertices, mesh.triangles).sum(), triangle_areas(v, f).sum(), rtol=0.03)
    assert mesh.vertex_colours is not None and mesh.vertex_colours.min() >= colours.min() - 1e-6 and mesh.vertex_colours.max() <= colours.max() + 1e-6


def test_cluster_decimate_keeps_corner_uvs_with_their_triangles():
    v, f = tube(around=60, along=21)
    uv = np.random.default_rng(0).random((len(f), 3, 2))
    dv, df, duv, _ = cluster_decimate(v, f, uv, None, 500)
    assert 300 <= len(df) <= 625 and duv.shape == (len(df), 3, 2)
    _, _, count = unique_edges(df)
    directed = np.concatenate([df[:, [0, 1]], df[:, [1, 2]], df[:, [2, 0]]])
    assert (count <= 2).all() and len(np.unique(directed, axis=0)) == len(directed)  # no overlapping cluster triangles
    assert set(map(tuple, duv.reshape(-1, 2))) <= set(map(tuple, uv.reshape(-1, 2)))


def test_decimation_keeps_two_sheets_apart_and_leaves_no_crack():
    """A tube flattened to 3 mm between its front and back, decimated with patches ~2 cm apart:
    patches grown along the surface never join the two sheets (a cubic grid of that size merges
    them), and the result has no crack: one piece, the tube's two openings only, every edge of at
    most two triangles, the area within 5 % (the two sharp folds are cut across)."""
    v, f = tube(around=240, along=51)
    v[:, 2] *= 0.01
    dv, df, _, _ = cluster_decimate(v, f, None, None, 1_500)
    _, _, count = unique_edges(df)
    loops = boundary_loops(df)
    perimeters = sorted(float(np.linalg.norm(dv[l] - dv[np.roll(l, -1)], axis=1).sum()) for l in loops)
    assert 900 <= len(df) <= 1_875 and (count <= 2).all() and len(np.unique(connected_components(len(dv), df))) == 1
    assert len(loops) == 2 and perimeters[0] > 0.55  # the openings (0.60 m round), nothing else open
    assert np.isclose(triangle_areas(dv, df).sum(), triangle_areas(v, f).sum(), rtol=0.05)


def test_nothing_usable_is_refused_with_the_reason(tmp_path):
    v = np.array([[0.0, 0.0, 0.0], [0.5, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.5, 0.0]])
    with pytest.raises(InputError, match="no usable triangles: all 2 are degenerate"):
        read_garment_mesh(_write_obj(tmp_path / "flat.obj", v, np.array([[0, 1, 2], [3, 3, 1]])))


def test_read_errors_come_before_the_repair_limits(tmp_path):
    """A file over importer.max_source_triangles is still refused before it is read."""
    v, f = tube()
    config = dataclasses.replace(ImportConfig(), max_source_triangles=len(f) - 1)
    with pytest.raises(InputError, match=f"has {len(f)} triangles"):
        read_garment_mesh(_write_obj(tmp_path / "tube.obj", v, f), config=config)


def test_the_benchmarks_hostile_meshes_are_hostile_and_repaired(tmp_path):
    """``bench garment-import --hostile`` makes a CAD export and a scan from the T-shirt; reading them
    finds (and repairs) what was put in: slivers at T-junctions, near-duplicates, zero-area and
    duplicate triangles, flips and a fin; zero-area faces, holes, a crumb, an inner wall, colours."""
    from splatwear.bench.garment_import import write_hostile_meshes

    tee = Path(__file__).resolve().parents[1] / "data" / "garments" / "diffavatar_tshirt.obj"
    cad, scan, small = write_hostile_meshes(tee, tmp_path)
    mesh, r = read_garment_mesh(cad)
    assert r.zero_area >= 50 and r.duplicates == 50 and r.t_junctions >= 380 and r.flipped >= 100 and r.non_manifold_edges == 1
    assert r.merged_vertices >= 600 and _is_clean(mesh.triangles)
    mesh, r = read_garment_mesh(scan)
    assert mesh.input_triangles >= 50_000 and r.zero_area >= 300 and r.closed_holes >= 3 and r.inner_shells == 1 and r.small_pieces == 1
    assert mesh.vertex_colours is not None and _is_clean(mesh.triangles) and len(boundary_loops(mesh.triangles)) == 4  # neck, hem, sleeves
    mesh, r = read_garment_mesh(small)
    assert np.ptp(mesh.vertices, axis=0).max() == pytest.approx(0.8 * np.ptp(read_garment_mesh(tee)[0].vertices, axis=0).max())


def test_sqrt3_subdivision_of_the_dense_scan_is_uniform_and_clean():
    """The benchmark's dense scan is refined with √3 steps: three times the triangles, still closed,
    manifold and consistently wound, no needles (the centroid split alone makes 1°–3° ones)."""
    import trimesh

    from splatwear.bench.garment_import import _sqrt3_subdivide
    from splatwear.garment.geometry import triangle_angles

    sphere = trimesh.creation.icosphere(2)
    v, f = _sqrt3_subdivide(np.asarray(sphere.vertices), np.asarray(sphere.faces))
    assert len(f) == 3 * len(sphere.faces) and _is_clean(f)
    _, _, count = unique_edges(f)
    assert (count == 2).all() and triangle_angles(v, f).min() > 45.0
    tube_v, tube_f = tube()
    v, f = _sqrt3_subdivide(tube_v, tube_f)  # with a boundary: its edges keep their triangle
    assert len(f) == 3 * len(tube_f) and _is_clean(f) and len(boundary_loops(f)) == 2
