"""splatwear garment import: meshes written here (cm, mm, Z-up, UV texture or not, OBJ+MTL, GLB,
PLY) and the real DiffAvatar T-shirt, onto the anny avatar."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from splatwear.config import Config, GarmentConfig, ImportConfig
from splatwear.errors import InputError, SplatwearError
from splatwear.garment import KIND_SHAPES
from splatwear.garment.importer import ImportReport, boundary_loops, detect_units, detect_up, import_garment, place_on_avatar
from splatwear.garment.mesh_io import read_garment_mesh
from splatwear.splat import sh0_to_rgb

TSHIRT = Path(__file__).resolve().parents[1] / "data" / "garments" / "diffavatar_tshirt.obj"
FEW = 1500  # Gaussians per imported test garment
SIM_VERTICES = 1100  # the remesher lands a few % below its target: aim inside 1000–2500 at once
RED, BLUE = (0.9, 0.1, 0.1), (0.1, 0.2, 0.9)


@pytest.fixture(scope="module")
def avatar():
    from splatwear.body import Body
    from splatwear.garment.procedural import BodySurface

    body = Body()
    return body, BodySurface(body)


@pytest.fixture(scope="module")
def tee(avatar):
    """A tee-shaped mesh (metres, our world) with UVs: u from −x to +x (the avatar's right to
    left), v up; it is what a design tool would export, placed anywhere the tests like."""
    from splatwear.garment.procedural import garment_mesh

    _, surface = avatar
    v, f, _ = garment_mesh(surface, "tee", 0.015, GarmentConfig(), target_vertices=700)
    uv = np.stack([0.5 + 0.5 * v[:, 0] / np.abs(v[:, 0]).max(), (v[:, 1] - v[:, 1].min()) / np.ptp(v[:, 1])], axis=1)
    return v, f, uv


def _write_obj(path: Path, v, f, uv=None, mtl: str | None = None, texture: str | None = None, objects=None):
    """A Wavefront OBJ (1-based, v/vt corners), optionally with an MTL naming ``texture``."""
    lines = [f"mtllib {mtl}"] if mtl else []
    for name, (vo, fo, uvo) in (objects or {"garment": (v, f, uv)}).items():
        lines.append(f"o {name}")
        base = sum(1 for line in lines if line.startswith("v "))
        lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in vo]
        if uvo is not None:
            tbase = sum(1 for line in lines if line.startswith("vt "))
            lines += [f"vt {a:.6f} {b:.6f}" for a, b in uvo]
            lines.append("usemtl cloth")
            lines += [f"f {a + base + 1}/{a + tbase + 1} {b + base + 1}/{b + tbase + 1} {c + base + 1}/{c + tbase + 1}" for a, b, c in fo]
        else:
            lines += [f"f {a + base + 1} {b + base + 1} {c + base + 1}" for a, b, c in fo]
    path.write_text("\n".join(lines) + "\n")
    if mtl and texture is not None:
        (path.parent / mtl).write_text(f"newmtl cloth\nKd 1 1 1\nmap_Kd {texture}\n")


def _half_texture(path: Path | None = None):
    """8×8 image: left half (u < 0.5) red, right half blue."""
    from PIL import Image

    image = np.zeros((8, 8, 3), dtype=np.uint8)
    image[:, :4] = np.array(RED) * 255
    image[:, 4:] = np.array(BLUE) * 255
    pil = Image.fromarray(image)
    if path is not None:
        pil.save(path)
    return pil


def _skin_distances(surface, garment):
    d, _, _, _ = surface.signed_distance(garment.vertices.double().numpy())
    return d


def _mean_distance_to(points, v, f):
    from splatwear.garment.geometry import SurfaceProjector

    q, _, _ = SurfaceProjector(v, f).project(points)
    return float(np.linalg.norm(points - q, axis=1).mean())


def _colours(garment):
    return sh0_to_rgb(garment.gaussians.sh[:, 0]).numpy()


def _check_sides(garment):
    """Gaussians on the avatar's left (+x) are blue, on its right red: the texture stayed in place."""
    rgb, x = _colours(garment), garment.gaussians.means[:, 0].numpy()
    left, right = x > 0.12, x < -0.12
    assert left.sum() > 50 and right.sum() > 50
    assert np.mean(rgb[left, 2] > rgb[left, 0]) > 0.95
    assert np.mean(rgb[right, 0] > rgb[right, 2]) > 0.95


# --------------------------------------------------------------------------- detection (pure functions)
def test_units_and_up_are_detected_from_the_size_and_shape(tee):
    v, f, _ = tee
    config = Config().importer
    centred = v - v.mean(axis=0)
    for unit, factor in (("m", 1.0), ("cm", 100.0), ("mm", 1000.0), ("in", 1 / 0.0254)):
        assert detect_units(centred * factor, config) == unit
    assert detect_up(v) == "y"
    assert detect_up(np.stack([v[:, 0], -v[:, 2], v[:, 1]], axis=1)) == "z"  # Z-up, front −Y
    loops = boundary_loops(f)
    assert len(loops) == 4  # neck, hem, two sleeves


@pytest.mark.parametrize("kind, looseness, vertices, expected", [("singlet", 0.004, 900, "singlet"), ("longsleeve", 0.02, 1500, "longsleeve"), ("vest", 0.06, 900, "vest")])
def test_kind_from_the_shape(tmp_path, avatar, kind, looseness, vertices, expected):
    """Procedural cuts written as OBJ and read back: sleeveless close-fitting → singlet, long
    sleeves → longsleeve, sleeveless and loose → vest. (The procedural longsleeve's cuffs below
    ~1200 vertices are 3-vertex holes of coincident vertices, which the weld closes.)"""
    from splatwear.garment.procedural import garment_mesh

    _, surface = avatar
    v, f, _ = garment_mesh(surface, kind, looseness, GarmentConfig(), target_vertices=vertices)
    _write_obj(tmp_path / "g.obj", v * 100.0, f)
    placed = place_on_avatar(read_garment_mesh(tmp_path / "g.obj")[0], surface)
    assert placed.kind == expected, placed.kind_reason
    assert set(placed.openings.arms) == {"L", "R"}


# --------------------------------------------------------------------------- imports
def _raise_sleeves(surface, v, degrees: float):
    """The tee as draped on an avatar with its arms raised ``degrees`` further (towards a T-pose):
    the sleeve vertices turned about the shoulder joints."""
    from splatwear.body import PART_NAMES
    from splatwear.core import axis_angle

    _, _, _, part = surface.signed_distance(v)
    out = v.copy()
    for side, sign in (("L", 1.0), ("R", -1.0)):
        arm = np.isin(part, [PART_NAMES.index(f"{p}_{side.lower()}") for p in ("upperarm", "forearm")]) & (surface.arm_coordinate(v, side) > 0.15)
        out[arm] = (v[arm] - surface.shoulder[side]) @ axis_angle([0.0, 0.0, 1.0], sign * np.radians(degrees)).T + surface.shoulder[side]
    return out


def test_obj_mtl_texture_in_centimetres(tmp_path, avatar, tee):
    """OBJ + MTL + PNG in cm, shifted away from the avatar, sleeves raised 35° (another avatar's
    pose): detected, placed where the tee belongs with the sleeves on the arms, outside the skin,
    the texture on the right side."""
    body, surface = avatar
    v, f, uv = tee
    _half_texture(tmp_path / "cloth.png")
    _write_obj(tmp_path / "tee.obj", (_raise_sleeves(surface, v, 35.0) + [0.3, 0.5, -0.2]) * 100.0, f, uv, mtl="tee.mtl", texture="cloth.png")
    garment, report = import_garment(tmp_path / "tee.obj", body, n_gaussians=FEW, target_vertices=SIM_VERTICES, surface=surface)
    assert (report.units, report.up, report.kind) == ("cm", "y", "tee")
    assert report.units_detected and report.up_detected
    assert report.texture.startswith("texture")
    assert all(15.0 < a < 45.0 for a in report.arm_angles_deg.values()) and len(report.arm_angles_deg) == 2
    assert 1000 <= len(garment.vertices) <= 2500
    assert report.quality["min_angle_deg"] >= 10.0
    assert _skin_distances(surface, garment).min() > 0.0  # no vertex inside the body
    assert _mean_distance_to(garment.vertices.double().numpy(), v, f) < 0.03  # back where the tee was made
    assert report.relax["rollbacks"] == 0
    assert 1.02 < min(report.girth_ratio.values()) < 1.3
    _check_sides(garment)


def test_glb_in_millimetres_z_up_with_texture(tmp_path, avatar, tee):
    """A GLB (embedded texture) in mm, Z-up (front −Y), its front turned away (−Z in our world)."""
    import trimesh

    body, surface = avatar
    v, f, uv = tee
    turned = v * np.array([-1.0, 1.0, -1.0])  # half a turn: the front now faces −Z
    zup = np.stack([turned[:, 0], -turned[:, 2], turned[:, 1]], axis=1) * 1000.0
    mesh = trimesh.Trimesh(zup, f, visual=trimesh.visual.TextureVisuals(uv=uv, image=_half_texture()), process=False)
    mesh.export(tmp_path / "tee.glb")
    garment, report = import_garment(tmp_path / "tee.glb", body, n_gaussians=FEW, target_vertices=SIM_VERTICES, surface=surface)
    assert (report.units, report.up, report.kind) == ("mm", "z", "tee")
    assert any("half a turn" in n for n in report.notes)
    assert _skin_distances(surface, garment).min() > 0.0
    assert _mean_distance_to(garment.vertices.double().numpy(), v, f) < 0.03
    _check_sides(garment)  # turned back with the cloth, the texture is where it was made


def test_ply_vertex_colours_and_untextured_obj(tmp_path, avatar, tee):
    """Vertex colours (PLY) are interpolated onto the Gaussians; an OBJ without UVs or colours gets
    the default colour; a missing texture named by the MTL is a note, not an error."""
    import trimesh

    body, surface = avatar
    v, f, uv = tee
    colours = np.where(v[:, :1] > 0, np.array([BLUE]), np.array([RED]))
    trimesh.Trimesh(v, f, vertex_colors=(colours * 255).astype(np.uint8), process=False).export(tmp_path / "tee.ply")
    garment, report = import_garment(tmp_path / "tee.ply", body, n_gaussians=FEW, target_vertices=SIM_VERTICES, surface=surface)
    assert report.units == "m" and report.texture == "vertex colours"
    assert not any("plain material" in n for n in report.notes)
    _check_sides(garment)

    _write_obj(tmp_path / "plain.obj", v, f, uv, mtl="plain.mtl", texture="gone.png")
    garment, report = import_garment(tmp_path / "plain.obj", body, kind="longsleeve", n_gaussians=FEW, target_vertices=SIM_VERTICES, colour=(0.2, 0.6, 0.3), surface=surface)
    assert any("gone.png" in n and "missing" in n for n in report.notes)
    assert garment.kind == "longsleeve" and "the shape says tee" in report.kind_reason  # --kind overrides, the report tells
    assert garment.material == KIND_SHAPES["longsleeve"].material()
    assert report.texture.startswith("default pattern")
    assert any(n == "no texture or vertex colours: a plain material (--color) is used" for n in report.notes)  # the warning
    assert np.abs(np.median(_colours(garment), axis=0) - [0.2, 0.6, 0.3]).max() < 0.05


def test_garment_for_a_smaller_body_is_draped_and_one_that_would_tear_is_refused(tmp_path, avatar, tee):
    """At 0.75 of its size the tee is a garment made for a smaller body: the body it was made for
    is estimated from its girths (smaller than the avatar where the tee is tight), the tee is
    placed and relaxed on that body (meta.body), and it is draped onto the avatar (no uniform
    scale): outside the avatar's skin, 0 rollbacks. At 0.5 it would tear: refused, naming the
    girth region. Too large stays an error unless --fit-scale, which scales it uniformly."""
    from splatwear.body import Body, measure_body
    from splatwear.garment.drape import garment_body_config, same_body, wear_on
    from splatwear.garment.procedural import BodySurface

    body, surface = avatar
    v, f, _ = tee
    top = v[np.argmax(v[:, 1])]
    _write_obj(tmp_path / "small.obj", (top + 0.75 * (v - top)) * 100.0, f)
    garment, report = import_garment(tmp_path / "small.obj", body, n_gaussians=FEW, target_vertices=SIM_VERTICES, units="cm", surface=surface)
    assert min(report.avatar_girth_ratio.values()) < Config().importer.fit_min_ratio  # too small for the avatar as it is
    assert report.body_scale == 1.0 and report.fit_scale == 1.0  # no uniform scale
    wearer = Body(garment_body_config(garment))
    assert not same_body(wearer.config, body.config)
    own, theirs = measure_body(wearer), measure_body(body)
    assert own["chest_cm"] < theirs["chest_cm"] - 5.0 and abs(own["height_cm"] - theirs["height_cm"]) < 1.0
    assert min(report.girth_ratio.values()) >= Config().importer.fit_min_ratio  # it fits the body it was made for
    assert _skin_distances(BodySurface(wearer), garment).min() > 0.0
    assert any(line.startswith("made for a smaller body: estimated from its girths") for line in report.lines())
    assert report.drape["rollbacks"] == 0
    worn = wear_on(garment, body)
    assert same_body(garment_body_config(worn), body.config)
    assert _skin_distances(surface, worn).min() >= 0.0
    _write_obj(tmp_path / "tight.obj", (top + 0.65 * (v - top)) * 100.0, f)
    with pytest.raises(SplatwearError, match=r"tight.obj: far too small for this body: the (hips|waist|chest) girth is too small \(stretched by \d+ %"):
        import_garment(tmp_path / "tight.obj", body, n_gaussians=FEW, target_vertices=SIM_VERTICES, units="cm", surface=surface)
    _write_obj(tmp_path / "child.obj", (top + 0.5 * (v - top)) * 100.0, f)  # beyond importer.max_fit_stretch: refused before any fit
    with pytest.raises(SplatwearError, match=r"too small for the avatar: at the (hips|waist|chest) its girth is 0\.\d\d× the avatar's, and it would have to be scaled 1\.\d\d×"):
        import_garment(tmp_path / "child.obj", body, n_gaussians=FEW, target_vertices=SIM_VERTICES, units="cm", surface=surface)
    _write_obj(tmp_path / "tent.obj", (top + 2.0 * (v - top)) * 100.0, f)
    with pytest.raises(SplatwearError, match="too large for the avatar"):
        import_garment(tmp_path / "tent.obj", body, n_gaussians=FEW, target_vertices=SIM_VERTICES, units="cm", surface=surface)
    with pytest.raises(SplatwearError, match=r"read in metres \(given\), the garment is .* m across, not a garment.s size.*give --units"):
        import_garment(tmp_path / "small.obj", body, n_gaussians=FEW, units="m", surface=surface)  # cm read as metres
    garment, report = import_garment(tmp_path / "tent.obj", body, n_gaussians=FEW, target_vertices=SIM_VERTICES, units="cm", fit_scale=True, surface=surface)
    assert 0.4 < report.fit_scale < 0.8 and report.body_scale == 1.0
    assert abs(min(report.girth_ratio.values()) - Config().importer.fit_scale_ease) < 0.03


# --------------------------------------------------------------------------- reading and its errors
def test_read_errors_are_one_line(tmp_path, tee):
    v, f, _ = tee
    with pytest.raises(InputError, match="does not exist"):
        read_garment_mesh(tmp_path / "none.obj")
    (tmp_path / "coat.fbx").write_text("x")
    with pytest.raises(InputError, match="unsupported mesh format '.fbx'"):
        read_garment_mesh(tmp_path / "coat.fbx")
    (tmp_path / "scan.ply").write_text("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n1 0 0\n0 1 0\n")
    with pytest.raises(InputError, match="no faces .a point cloud of 3 points"):
        read_garment_mesh(tmp_path / "scan.ply")
    (tmp_path / "broken.glb").write_bytes(b"glTF\x02\x00\x00\x00garbage")
    with pytest.raises(InputError, match="cannot read the mesh"):
        read_garment_mesh(tmp_path / "broken.glb")
    _write_obj(tmp_path / "plain.obj", v, f)
    with pytest.raises(InputError, match="no UV coordinates"):
        read_garment_mesh(tmp_path / "plain.obj", texture=_half_texture(tmp_path / "t.png") and tmp_path / "t.png")
    with pytest.raises(InputError, match="texture image does not exist"):
        read_garment_mesh(tmp_path / "plain.obj", texture=tmp_path / "none.png")


def test_missing_mtl_several_objects_and_repairs(tmp_path, tee):
    v, f, uv = tee
    label_v = v[:3] + [0.0, 0.0, 0.5]  # a tiny separate "label" object
    _write_obj(tmp_path / "two.obj", v, f, mtl="absent.mtl", objects={"shirt": (v, f, None), "label": (label_v, np.array([[0, 1, 2]]), None)})
    mesh, repairs = read_garment_mesh(tmp_path / "two.obj")
    assert any("absent.mtl" in n and "missing" in n for n in mesh.notes)
    assert any("2 objects" in n and "--object" in n for n in mesh.notes)
    assert repairs.small_pieces == 1 and "dropped 1 small loose piece" in repairs.line()  # the label, merged, is dropped as a loose piece
    assert len(mesh.triangles) == len(f)
    only, _ = read_garment_mesh(tmp_path / "two.obj", object_name="label", config=ImportConfig(min_piece_fraction=0.0))
    assert len(only.triangles) == 1 and only.objects == ["label"]
    with pytest.raises(InputError, match="has no object 'sleeve' .objects: .*shirt"):
        read_garment_mesh(tmp_path / "two.obj", object_name="sleeve")
    # degenerate, duplicate and flipped triangles are repaired, in the summary line (more in test_repair.py)
    bad = np.concatenate([f, f[:1], [[f[0, 0], f[0, 0], f[0, 1]]]])
    bad[5] = bad[5][::-1]
    _write_obj(tmp_path / "bad.obj", v, bad)
    mesh, repairs = read_garment_mesh(tmp_path / "bad.obj")
    assert repairs.line() == "repairs: dropped 1 zero-area triangle, dropped 1 duplicate triangle, made the winding consistent (1 triangle flipped)"
    assert len(mesh.triangles) == len(f)


def test_pinched_hem_imports_with_its_bow_tie_vertex_split(tmp_path, capsys, tee):
    """Two hem vertices made one (a bow-tie vertex: the hem's fans meet at a point) import, the
    vertex split and noted; unsplit, the import failed at its end ('mesh has 1 degenerate triangles')."""
    from splatwear.cli import main

    v, f, _ = tee
    hem = min(boundary_loops(f), key=lambda loop: v[loop, 1].mean())
    keep, gone = hem[0], hem[4]
    v = v.copy()
    v[keep] = 0.5 * (v[keep] + v[gone])
    _write_obj(tmp_path / "pinched.obj", v, np.where(f == gone, keep, f))  # v[gone] is left unused
    code = main(["garment", "import", str(tmp_path / "pinched.obj"), "--out", str(tmp_path / "pinched.garment"), "--gaussians", str(FEW)])
    out = capsys.readouterr().out
    assert code == 0
    assert "split 1 bow-tie vertex" in out.splitlines()[0]  # the first line: what was read and repaired


def test_gltf_with_external_buffers_reads_uvs_and_texture(tmp_path, tee):
    import trimesh

    v, f, uv = tee
    material = trimesh.visual.material.PBRMaterial(baseColorTexture=_half_texture(), baseColorFactor=[255, 255, 255, 255])
    trimesh.Trimesh(v, f, visual=trimesh.visual.TextureVisuals(uv=uv, material=material), process=False).export(tmp_path / "tee.gltf")
    mesh, _ = read_garment_mesh(tmp_path / "tee.gltf")
    assert mesh.corner_uv is not None and mesh.corner_uv.shape == (len(f), 3, 2)
    assert np.allclose(mesh.texture[0, 0], RED, atol=0.01) and np.allclose(mesh.texture[0, -1], BLUE, atol=0.01)
    assert len(mesh.vertices) == len(v) and not mesh.notes


def test_cli_errors_are_one_line(tmp_path, capsys):
    import argparse

    from splatwear.cli import build_parser, main
    from splatwear.garment.importer import IMPORT_KINDS

    def sub(parser, name):
        return next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices[name]

    kind = next(a for a in sub(sub(build_parser(), "garment"), "import")._actions if a.dest == "kind")
    assert tuple(kind.choices) == ("auto", *IMPORT_KINDS)  # the CLI lists the importer's kinds

    assert main(["garment", "import", str(tmp_path / "none.obj"), "--out", str(tmp_path / "x.garment")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "does not exist" in err[0]


# --------------------------------------------------------------------------- the real T-shirt, a long garment
def _walk_joints(body, seconds: float):
    from splatwear.motion.procedural import walk
    from splatwear.motion.skeleton import Skeleton

    sk = Skeleton.from_rest(body.bone_names, body.bone_parents, body.rest_joints.numpy(), body.rest_vertices.numpy())
    clip = walk(sk).with_blend_in(0.5)
    frames = int(round(seconds * 40))
    index = [clip.frame_index(k) for k in range(frames)]
    return body.pose_joints(clip.rotations[index], clip.root_translation[index])


def _simulate(garment, body, joints):
    from splatwear.sim import ClothSolver

    solver = ClothSolver([garment], body.capsules, Config().sim, "cpu", rest_joints=body.rest_joints)
    previous = body.rest_joints
    worst_tunnel = 0.0
    for k in range(len(joints)):
        solver.step(previous, joints[k])
        previous = joints[k]
        if k % 40 == 39:
            assert torch.isfinite(solver.positions).all()
            worst_tunnel = max(worst_tunnel, solver.tunnel_fraction(joints[k]))
    return solver, worst_tunnel


def test_diffavatar_tshirt_imports_nests_and_walks_10_s(tmp_path, avatar):
    """The real CLO-made T-shirt (cm, Y-up, UVs, its MTL absent), through the CLI: a tee outside the
    skin, a valid asset, 10 s of the walk without a rollback."""
    from splatwear.cli import main
    from splatwear.garment import load_garment

    body, surface = avatar
    out = tmp_path / "tshirt.garment"
    assert main(["garment", "import", str(TSHIRT), "--out", str(out), "--gaussians", "3000"]) == 0
    garment = load_garment(out)
    info = garment.meta["import"]
    assert (info["units"], info["up"], garment.kind, garment.source) == ("cm", "y", "tee", "imported")
    assert 1000 <= len(garment.vertices) <= 2500 and garment.meta["mesh_quality"]["min_angle_deg"] >= 10.0
    assert _skin_distances(surface, garment).min() > 0.0
    solver, tunnel = _simulate(garment, body, _walk_joints(body, 10.0))
    assert solver.rollbacks == 0
    assert tunnel < 0.01
    assert solver.stretch() < 0.05


def _dress_mesh(surface):
    """A sleeveless A-line dress (metres): the procedural singlet with a flared skirt stitched to its
    hem, down to the knees."""
    from splatwear.garment.procedural import garment_mesh

    v, f, _ = garment_mesh(surface, "singlet", 0.01, GarmentConfig(), target_vertices=500)
    hem = min(boundary_loops(f), key=lambda loop: v[loop, 1].mean())
    axis = v[hem][:, [0, 2]].mean(axis=0)
    top = v[hem, 1].mean()
    rings = np.linspace(0.0, 1.0, 17)[1:]
    out_v, out_f = [v], [f]
    prev = hem
    count = len(v)
    for t in rings:
        ring = v[hem].copy()
        ring[:, 1] = top + t * (0.48 - top)  # down to the knees
        ring[:, [0, 2]] = axis + (v[hem][:, [0, 2]] - axis) * (1.0 + 0.45 * t)
        index = np.arange(count, count + len(hem))
        count += len(hem)
        nxt = np.roll(np.arange(len(hem)), -1)
        # boundary edges run prev[i] → prev[i+1]; the strip below traverses them the other way
        out_f.append(np.stack([prev[nxt], prev, index], axis=1))
        out_f.append(np.stack([prev[nxt], index, index[nxt]], axis=1))
        out_v.append(ring)
        prev = index
    return np.concatenate(out_v), np.concatenate(out_f)


def test_long_dress_imports_and_walks_with_the_legs(tmp_path, avatar):
    """A dress (hem at the knees) is recognised, nests, and walks 10 s with the leg capsules: no NaN,
    no tunnelling."""
    body, surface = avatar
    v, f = _dress_mesh(surface)
    _write_obj(tmp_path / "dress.obj", np.stack([v[:, 0], -v[:, 2], v[:, 1]], axis=1) * 100.0, f)  # cm, Z-up
    garment, report = import_garment(tmp_path / "dress.obj", body, n_gaussians=FEW, target_vertices=1200, surface=surface)
    assert report.kind == "dress" and report.up == "z" and report.units == "cm"
    assert garment.vertices[:, 1].min() < 0.55
    assert _skin_distances(surface, garment).min() > 0.0
    solver, tunnel = _simulate(garment, body, _walk_joints(body, 10.0))
    assert tunnel < 0.01
    assert torch.isfinite(solver.positions).all()


def test_makehuman_shirt_in_decimetres_imports_and_its_trousers_are_trousers(avatar):
    """MakeHuman's CC0 casual suit (tests/data: cut into shirt and trousers; decimetres, panels
    meeting at coincident unwelded vertices): the shirt's panels are welded into one tee, read in
    dm (detected); the trousers are detected as trousers and placed at the avatar's waist."""
    body, surface = avatar
    folder = TSHIRT.parent
    garment, report = import_garment(folder / "makehuman_casualsuit04_shirt.obj", body, n_gaussians=FEW, target_vertices=SIM_VERTICES, surface=surface)
    assert report.units == "dm" and report.units_detected and garment.kind == "tee"
    assert report.repairs.merged_vertices > 0 and report.relax["rollbacks"] == 0 and report.quality["min_angle_deg"] >= 10.0
    report = ImportReport()
    placed = place_on_avatar(read_garment_mesh(folder / "makehuman_casualsuit04_trousers.obj")[0], surface, report=report)
    assert report.units == "dm" and placed.kind == "trousers" and placed.openings.lower and len(placed.openings.legs) == 2
    waist = placed.vertices[placed.openings.waist, 1].mean()
    assert abs(waist - surface.height(ImportConfig().waistband_height)) < 0.03  # (measured: at it, 0 cm moved up)


def test_units_nearest_by_size_that_do_not_fit_give_way_to_ones_that_do(tmp_path, avatar):
    """A crop top 40 cm tall written in centimetres is nearest 0.8 m read in inches (1 m tall,
    covering no torso height): the next units by size, centimetres, fit, and are taken with a note."""
    from splatwear.garment.procedural import cut_mesh, garment_mesh

    _, surface = avatar
    v, f, _ = garment_mesh(surface, "singlet", 0.02, GarmentConfig(), target_vertices=700)
    v, f, _ = cut_mesh(v, f, v[:, 1].max() - 0.40 - v[:, 1])  # keep the top 40 cm
    assert np.ptp(v, axis=0).max() < 0.45 and detect_units(v * 100.0, Config().importer) == "in"
    _write_obj(tmp_path / "crop.obj", v * 100.0, f)
    report = ImportReport()
    place_on_avatar(read_garment_mesh(tmp_path / "crop.obj")[0], surface, report=report)
    assert report.units == "cm" and report.units_detected and report.girth_ratio
    assert report.lines()[1].startswith("units: cm (detected from the size and the fit)")
    assert "read in centimetres: in inches, the unit nearest by size, it did not fit the avatar" in report.notes


def test_template_in_units_of_its_own_is_scaled_by_its_own_girth(avatar):
    """DiffAvatar's long-sleeve shirt template (tests/data) is 21 units across in units of its own
    (~5 cm): read in inches, the unit nearest by size, it is a 37 cm shirt whose torso no height of
    the avatar's crosses, and in the other units it is no garment's size. It is scaled by its own
    girth instead and measured: the fit is known, both cuffs are the arm openings (not the small
    hole beside one), the sleeves are long, it is a shirt's height (0.6–0.9 m), and its standing
    collar (11 cm above the neck joint) is not taken for a hood."""
    _, surface = avatar
    report = ImportReport()
    placed = place_on_avatar(read_garment_mesh(TSHIRT.parent / "diffavatar_longsleeve.obj")[0], surface, report=report)
    assert report.units == "in" and report.girth_ratio and any("by its own girth" in note for note in report.notes), report.notes
    assert set(placed.openings.arms) == {"L", "R"} and min(placed.sleeves.values()) > Config().importer.long_sleeve_coordinate
    assert 0.6 < np.ptp(placed.vertices[:, 1]) < 0.9 and placed.kind == "longsleeve", placed.kind_reason


def test_newton_shirt_is_a_tee_in_centimetres(avatar):
    """Newton's unisex shirt (tests/data, Apache-2.0; no repair needed): centimetres and Y-up
    detected, both sleeves found, short sleeves (a tee), its fit measured without a misfit."""
    _, surface = avatar
    report = ImportReport()
    placed = place_on_avatar(read_garment_mesh(TSHIRT.parent / "newton_unisex_shirt.obj")[0], surface, report=report)
    assert (report.units, report.up, placed.kind) == ("cm", "y", "tee") and set(placed.openings.arms) == {"L", "R"}
    assert Config().importer.fit_min_ratio <= min(report.girth_ratio.values()) <= Config().importer.fit_max_ratio
