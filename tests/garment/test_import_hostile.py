"""``splatwear garment import`` on hostile meshes (issues 32, 28): a fin and a bow-tie are split, a
closed box and a mesh over the size limit are answered early — one line and exit 2 —
and a cloth runaway is reported once, not once a frame. The meshes are written here (cm)."""

from __future__ import annotations

import logging
import warnings
from pathlib import Path

import numpy as np
import pytest
import torch

from splatwear.cli import main
from splatwear.config import ImportConfig
from splatwear.errors import InputError
from splatwear.garment.geometry import connected_components
from splatwear.garment.mesh_io import read_garment_mesh


def _grid(n: int, spacing: float, origin=(0.0, 0.0)) -> tuple[np.ndarray, np.ndarray]:
    """An n × n vertex grid in the z = 0 plane (triangles wound towards +z)."""
    x, y = np.meshgrid(np.arange(n) * spacing + origin[0], np.arange(n) * spacing + origin[1], indexing="ij")
    v = np.stack([x.ravel(), y.ravel(), np.zeros(n * n)], axis=1)
    i = np.arange(n * n).reshape(n, n)
    a, b, c, d = i[:-1, :-1].ravel(), i[1:, :-1].ravel(), i[1:, 1:].ravel(), i[:-1, 1:].ravel()
    return v, np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])


def _write_obj(path: Path, v: np.ndarray, faces) -> Path:
    """OBJ with 1-based faces of any size (triangles, quads)."""
    lines = [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in v] + ["f " + " ".join(str(k + 1) for k in face) for face in faces]
    path.write_text("\n".join(lines) + "\n")
    return path


def _cli_import(mesh: Path, capsys, *extra: str) -> tuple[int, list[str]]:
    code = main(["garment", "import", str(mesh), "--out", str(mesh.with_suffix(".garment")), *extra])
    return code, capsys.readouterr().err.strip().splitlines()


def test_fin_triangle_is_cut_loose_and_dropped(tmp_path):
    """A third triangle on an edge (a fin) is split off the sheet (the flat pair stays joined) and,
    a loose crumb then, dropped: one summary line with where it was (was: refused, issue 32)."""
    v, f = _grid(7, 10.0)  # 60 cm square
    a, b = 3 * 7 + 3, 3 * 7 + 4  # the interior edge (30, 30, 0)–(30, 40, 0)
    fin_tip = [[30.0, 35.0, 10.0]]
    mesh, repairs = read_garment_mesh(_write_obj(tmp_path / "fin.obj", np.vstack([v, fin_tip]), [*f, [a, b, len(v)]]), config=ImportConfig(min_piece_fraction=0.02))
    assert repairs.non_manifold_edges == 1 and repairs.small_pieces == 1 and len(mesh.triangles) == len(f)
    assert "split 1 non-manifold edge (3+ triangles; the first at (30, 35, 0) in the file's units)" in repairs.line()


def test_bow_tie_vertex_is_split_into_one_vertex_per_fan(tmp_path):
    """Two squares touching at one corner: the shared vertex is split (one per fan) and noted."""
    v1, f1 = _grid(2, 30.0)
    v2, f2 = _grid(2, 30.0, origin=(30.0, 30.0))
    v = np.vstack([v1, v2[1:]])  # v2[0] is v1[3], the corner (30, 30, 0)
    remap = np.r_[3, np.arange(4, 7)]
    mesh, repairs = read_garment_mesh(_write_obj(tmp_path / "bowtie.obj", v, [*f1, *remap[f2]]))
    assert len(mesh.vertices) == 8 and len(mesh.triangles) == 4
    assert len(np.unique(connected_components(len(mesh.vertices), mesh.triangles))) == 2  # no longer joined at a point
    assert repairs.split_vertices == 1 and "split 1 bow-tie vertex (the first at (30, 30, 0) in the file's units)" in repairs.line()


def test_near_coincident_vertices_are_welded_across_a_rounding_border(tmp_path):
    """Two copies of a vertex 2e-9 m apart (under the weld tolerance) that round into neighbouring
    cells are one vertex: the two triangles share their edge."""
    corners = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.5 + 0.49e-7, 1.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.5 + 0.51e-7, 1.0, 0.0]]
    lines = [f"v {x!r} {y!r} {z!r}" for x, y, z in corners] + ["f 1 2 3", "f 4 5 6"]
    (tmp_path / "near.obj").write_text("\n".join(lines) + "\n")
    mesh, _ = read_garment_mesh(tmp_path / "near.obj")
    assert len(mesh.vertices) == 4 and len(np.unique(connected_components(4, mesh.triangles))) == 1


def test_closed_mesh_is_refused_early(tmp_path, capsys, monkeypatch):
    """A closed box (no neck, hem or sleeve opening) cannot be put on: one line, not cloth runaways
    and a late binding error — and before the avatar is built (the mesh is read and repaired first)."""
    import trimesh

    def no_avatar(*args, **kwargs):
        raise AssertionError("the avatar was built before the mesh was read")

    monkeypatch.setattr("splatwear.body.Body", no_avatar)

    box = trimesh.creation.box(extents=(40.0, 60.0, 25.0)).subdivide()  # cm
    code, err = _cli_import(_write_obj(tmp_path / "box.obj", box.vertices, box.faces), capsys)
    assert code == 2 and len(err) == 1, err
    assert "is closed (no boundary edge" in err[0] and "cannot be put on" in err[0]


@pytest.mark.parametrize("suffix, read_before_refusing", [(".obj", False), (".ply", False), (".glb", True)])
def test_mesh_over_the_triangle_limit_is_refused(tmp_path, capsys, monkeypatch, suffix, read_before_refusing):
    """800 triangles against a limit of 799: refused with the count, the limit and what to do; OBJ
    (quads here, counted as two triangles each) and PLY before trimesh reads them."""
    import trimesh

    v, f = _grid(21, 3.0)  # 400 quads
    path = tmp_path / f"big{suffix}"
    if suffix == ".obj":
        quads = np.concatenate([f[:400], f[400:, 2:]], axis=1)  # (a, b, c) + (d): the quad a b c d
        _write_obj(path, v, quads)
    else:
        trimesh.Trimesh(v, f, process=False).export(path)
    if not read_before_refusing:
        def no_load(*args, **kwargs):
            raise AssertionError("the mesh was read before its size was checked")

        monkeypatch.setattr(trimesh, "load_scene", no_load)
    code, err = _cli_import(path, capsys, "--set", "importer.max_source_triangles=799")
    assert code == 2 and len(err) == 1, err
    what = "faces" if suffix == ".ply" else "triangles"
    assert f"has 800 {what}: garment import takes at most 799 triangles (importer.max_source_triangles)" in err[0]
    assert "decimate it" in err[0]


def test_mesh_at_the_triangle_limit_is_read(tmp_path):
    v, f = _grid(21, 3.0)
    path = _write_obj(tmp_path / "limit.obj", v, f)
    assert len(read_garment_mesh(path, config=ImportConfig(max_source_triangles=800))[0].triangles) == 800
    with pytest.raises(InputError, match="has 800 triangles"):
        read_garment_mesh(path, config=ImportConfig(max_source_triangles=799))


class _Capsule:
    """One capsule between joints 0 and 1 (the fields the cloth solver reads)."""

    radius_a = radius_b = torch.tensor([0.08])

    def endpoints(self, joints):
        return joints[..., None, :2, :]


def test_cloth_runaways_are_logged_once_then_counted(caplog):
    """Six runaway frames: one warning line with the first frame, the rest at debug level, all
    counted in ``rollbacks``; the Python warning shows once per cause and action, not once a frame."""
    from splatwear.sim import ClothSolver, SimulationWarning

    wp = pytest.importorskip("warp")
    v, f = _grid(6, 0.06)
    v = v[:, [0, 2, 1]] + [-0.15, 1.2, -0.15]  # horizontal, above the capsule at y = 1
    joints = torch.tensor([[-0.4, 1.0, 0.0], [0.4, 1.0, 0.0]])
    solver = ClothSolver([(v, f[:, ::-1].copy(), {})], _Capsule(), device="cpu", rest_joints=joints)
    caplog.set_level(logging.DEBUG, logger="splatwear.sim.solver")
    with warnings.catch_warnings(record=True) as shown:
        warnings.simplefilter("default", SimulationWarning)  # Python's default: each text once per place
        for _ in range(6):
            wp.to_torch(solver._v)[:] = 100.0  # white-box: a runaway speed (m/s) every frame
            solver.step(joints, joints)
    assert solver.rollbacks == 6
    records = [r for r in caplog.records if r.name == "splatwear.sim.solver"]
    assert [r.levelno for r in records] == [logging.WARNING] + [logging.DEBUG] * 5
    assert "cloth frame 0:" in records[0].getMessage() and "later ones are counted" in records[0].getMessage()
    assert len(shown) == 2  # rolled back (the first), kept (the second and later ones in a row)


def test_fit_scale_that_loses_the_torso_is_one_line(tmp_path, capsys, monkeypatch):
    """A garment that, once scaled by --fit-scale, covers no girth of the torso any more is a user
    error naming the option, not an internal ValueError from an empty fit."""
    from splatwear.garment import importer

    fits = iter([{1.2: 0.8}])  # the first placement measures a girth, the scaled one none
    monkeypatch.setattr(importer, "_fit", lambda v, f, surface: next(fits, {}))
    tee = Path(__file__).resolve().parents[1] / "data" / "garments" / "diffavatar_tshirt.obj"
    code = main(["garment", "import", str(tee), "--out", str(tmp_path / "tee.garment"), "--fit-scale"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "--fit-scale" in err[0] and "no longer covers the avatar's torso" in err[0], err
