import json
import shutil

import numpy as np
import pytest
import torch

from splatwear.errors import InputError, SplatwearError
from splatwear.garment import Binding, Garment, bind_gaussians, load_garment, save_garment, validate_garment
from splatwear.splat import GaussianSet

from _realdata import DATA


def _sheet(n=8):
    """A gently curved (n+1)² grid sheet, 0.4 m wide: a valid open simulation mesh."""
    xs, ys = np.meshgrid(np.linspace(-0.2, 0.2, n + 1), np.linspace(0.8, 1.2, n + 1))
    z = 0.05 * np.cos(xs * 4)
    v = np.stack([xs, ys, z], -1).reshape(-1, 3)
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel()
    f = np.concatenate([np.stack([a, b, d], 1), np.stack([a, d, c], 1)])
    return v.astype(np.float32), f.astype(np.int64)


def _garment(sh_degree=1) -> Garment:
    v, f = _sheet()
    rng = np.random.default_rng(0)
    centroids = v[f].mean(1)
    means = torch.from_numpy(centroids + rng.normal(scale=0.002, size=centroids.shape)).float()
    n = len(means)
    quats = torch.nn.functional.normalize(torch.from_numpy(rng.normal(size=(n, 4))).float(), dim=1)
    g = GaussianSet(means, quats, torch.full((n, 3), -5.0), torch.zeros(n), torch.from_numpy(rng.normal(size=(n, (sh_degree + 1) ** 2, 3))).float())
    binding = bind_gaussians(torch.from_numpy(v), torch.from_numpy(f), g)
    material = {"stretch_compliance": 1e-8, "bend_compliance": 1e-5, "mass_per_area": 0.15, "friction": 0.3}
    return Garment("sheet", "tee", "middle", torch.from_numpy(v), torch.from_numpy(f), g, binding, material, "procedural", {"note": "test"})


def test_round_trip_is_exact(tmp_path):
    g = _garment(sh_degree=3)
    path = save_garment(g, tmp_path / "sheet")
    assert path.name == "sheet.garment" and path.is_dir()
    assert sorted(p.name for p in path.iterdir()) == [".splatwear-output.json", "binding.npz", "garment.json", "gaussians.ply", "mesh.ply"]
    assert [p.name for p in tmp_path.iterdir()] == ["sheet.garment"]  # no temporary left behind
    info = json.loads((path / "garment.json").read_text())
    assert info["units"] == "m" and info["format_version"] == 1 and info["counts"]["gaussians"] == len(g.gaussians)
    h = load_garment(path)
    assert h.gaussians.equal(g.gaussians)
    assert torch.equal(h.vertices, g.vertices) and torch.equal(h.triangles, g.triangles)
    for name in ("triangle", "anchor", "offset"):
        assert torch.equal(getattr(h.binding, name), getattr(g.binding, name))
    assert (h.name, h.kind, h.layer_hint, h.source, h.material, h.meta) == (g.name, g.kind, g.layer_hint, g.source, g.material, g.meta)


def test_save_never_clobbers(tmp_path):
    g = _garment()
    path = save_garment(g, tmp_path / "a.garment")
    with pytest.raises(SplatwearError, match="exists and is not empty: pass --overwrite"):
        save_garment(g, path)
    g.name = "renamed"
    save_garment(g, path, overwrite=True)
    assert load_garment(path).name == "renamed"
    user = tmp_path / "photos.garment"
    user.mkdir()
    (user / "holiday.jpg").write_bytes(b"x")
    with pytest.raises(SplatwearError, match="not made by splatwear"):
        save_garment(g, user, overwrite=True)
    assert (user / "holiday.jpg").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.garment", "photos.garment"]


def test_failed_save_leaves_nothing(tmp_path):
    g = _garment()
    g.binding = Binding(g.binding.triangle + 10_000, g.binding.anchor, g.binding.offset)
    with pytest.raises(InputError):
        save_garment(g, tmp_path / "bad")
    assert list(tmp_path.iterdir()) == []


def _set_binding(g, triangle=None, anchor=None, offset=None):
    b = g.binding
    g.binding = Binding(b.triangle if triangle is None else triangle, b.anchor if anchor is None else anchor, b.offset if offset is None else offset)


def _far(g):
    g.gaussians.means[0] += torch.tensor([0.0, 0.0, 0.2])
    _set_binding(g, offset=g.binding.offset.clone().index_put_((torch.tensor([0]),), g.binding.offset[0] + torch.tensor([0.0, 0.0, 0.2])))


def _anchor_elsewhere(g):
    anchor = g.binding.anchor.clone()
    corners = g.triangles[g.binding.triangle[0]]
    anchor[0] = next(i for i in range(len(g.vertices)) if i not in corners.tolist())
    offset = g.binding.offset.clone()
    offset[0] = g.gaussians.means[0] - g.vertices[anchor[0]]
    _set_binding(g, anchor=anchor, offset=offset)


def _degenerate(g):
    f = g.triangles.clone()
    g.vertices = g.vertices.clone()
    a, b, c = f[0].tolist()
    g.vertices[c] = 0.5 * (g.vertices[a] + g.vertices[b])  # triangle 0 becomes flat


def _isolated(g):
    g.vertices = torch.cat([g.vertices, torch.tensor([[0.0, 1.0, 0.3]])])


def _non_manifold(g):
    """A fin: a third triangle on an interior edge."""
    from splatwear.garment.geometry import unique_edges

    edges, _, count = unique_edges(g.triangles.numpy())
    a, b = edges[np.flatnonzero(count == 2)[0]].tolist()
    g.vertices = torch.cat([g.vertices, torch.tensor([[0.0, 1.0, 0.2]])])
    g.triangles = torch.cat([g.triangles, torch.tensor([[a, b, len(g.vertices) - 1]])])


def _flipped(g):
    f = g.triangles.clone()
    f[3] = f[3].flip(0)
    g.triangles = f


BROKEN = {
    "binding triangle out of range": (lambda g: _set_binding(g, triangle=g.binding.triangle + len(g.triangles)), "binding triangle indices"),
    "binding anchor out of range": (lambda g: _set_binding(g, anchor=g.binding.anchor + 10_000), "binding anchor indices"),
    "anchor not on its triangle": (_anchor_elsewhere, "not vertices of their triangle"),
    "binding shorter than gaussians": (lambda g: setattr(g, "binding", g.binding[:-1]), "binding has"),
    "offset does not give the mean": (lambda g: _set_binding(g, offset=g.binding.offset + 0.01), "do not reproduce"),
    "gaussian far from triangle": (_far, "farther than max_binding_distance"),
    "degenerate triangle": (_degenerate, "degenerate triangles"),
    "repeated vertex": (lambda g: g.triangles.__setitem__((0, 2), g.triangles[0, 0]), "repeat a vertex"),
    "isolated vertex": (_isolated, "isolated vertices"),
    "non-manifold edge": (_non_manifold, "non-manifold edges"),
    "inconsistent winding": (_flipped, "winding is inconsistent"),
    "triangle index out of range": (lambda g: g.triangles.__setitem__((0, 0), 10_000), "triangle indices span"),
    "nan vertex": (lambda g: g.vertices.__setitem__((0, 0), float("nan")), "NaN"),
    "unknown layer hint": (lambda g: setattr(g, "layer_hint", "sideways"), "layer_hint"),
    "bad material": (lambda g: g.material.__setitem__("mass_per_area", -1.0), "material.mass_per_area"),
}


@pytest.mark.parametrize("case", sorted(BROKEN))
def test_validate_rejects_each_broken_kind(case):
    g = _garment()
    validate_garment(g)  # valid before
    breaker, message = BROKEN[case]
    breaker(g)
    with pytest.raises(InputError, match=message):
        validate_garment(g)


@pytest.mark.filterwarnings("ignore::splatwear.splat.PlyQuaternionWarning")
@pytest.mark.parametrize(
    "damage, message",
    [
        (lambda p: (p / "mesh.ply").unlink(), "missing mesh.ply"),
        (lambda p: (p / "garment.json").write_text("{nope"), "not valid JSON"),
        (lambda p: (p / "garment.json").write_text(json.dumps({**json.loads((p / "garment.json").read_text()), "format_version": 99})), "format_version 99"),
        (lambda p: (p / "garment.json").write_text(json.dumps({**json.loads((p / "garment.json").read_text()), "units": "cm"})), "units must be 'm'"),
        (lambda p: np.savez(p / "binding.npz", triangle=np.zeros(3, np.int64)), "missing array"),
        (lambda p: shutil.copy(DATA / "splats" / "metalsplatter_3-points-from-train.ply", p / "gaussians.ply"), "garment.json says"),
    ],
    ids=["missing-file", "bad-json", "version", "units", "binding-arrays", "count-mismatch"],
)
def test_load_reports_damaged_assets(tmp_path, damage, message):
    path = save_garment(_garment(), tmp_path / "x")
    damage(path)
    with pytest.raises(InputError, match=message) as exc:
        load_garment(path)
    assert str(path) in str(exc.value)


def test_load_missing_and_not_a_directory(tmp_path):
    with pytest.raises(InputError, match="does not exist"):
        load_garment(tmp_path / "none.garment")
    (tmp_path / "file.garment").write_text("x")
    with pytest.raises(InputError, match="is a directory"):
        load_garment(tmp_path / "file.garment")


def test_a_real_garment_mesh_validates():
    """DiffAvatar's T-shirt template (a real garment mesh, third-party) passes the mesh checks."""
    import trimesh

    mesh = trimesh.load(DATA / "garments" / "diffavatar_tshirt.obj", process=False, force="mesh")
    mesh.merge_vertices(merge_tex=True, merge_norm=True)
    v = torch.from_numpy(np.asarray(mesh.vertices)).float()
    f = torch.from_numpy(np.asarray(mesh.faces)).long()
    means = v[f].mean(1)
    g = GaussianSet(means, torch.tensor([[1.0, 0, 0, 0]]).repeat(len(means), 1), torch.full((len(means), 3), -5.0), torch.zeros(len(means)), torch.zeros(len(means), 1, 3))
    garment = Garment("tshirt", "tee", "middle", v, f, g, bind_gaussians(v, f, g), {"stretch_compliance": 0, "bend_compliance": 0, "mass_per_area": 0.15, "friction": 0.3}, "captured")
    validate_garment(garment)
