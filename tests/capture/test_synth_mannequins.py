"""capture synth's mannequins (another anny body, a head, an armless dress form, a stand pole,
white / black / glossy finishes) and the rolling shutter. Toy scenes (spheres for the garment
and the body parts) keep it fast; one test drapes a small garment onto a real other body."""

from __future__ import annotations

import dataclasses
import json
from types import SimpleNamespace

import numpy as np
import pytest
import torch

from splatwear.body.parts import part_index
from splatwear.capture import synth
from splatwear.config import SynthCaptureConfig
from splatwear.core import Camera
from splatwear.errors import SplatwearError

from tests.capture.test_prepare_synth_video import _sphere

CAMERA = Camera.look_at((0.0, 1.2, 1.6), (0.0, 1.1, 0.0), 45, 80, fov_y_deg=60.0)


def _toy_body():
    """A head, a torso and two upper arms (spheres), with feet at y = 0.2 (the floor)."""
    parts = (("head", 0.09, (0.0, 1.62, 0.0)), ("torso", 0.2, (0.0, 1.25, 0.0)),
             ("upperarm_l", 0.06, (0.27, 1.35, 0.0)), ("upperarm_r", 0.06, (-0.27, 1.35, 0.0)))  # fmt: skip
    verts, tris, labels = [], [], []
    for name, radius, centre in parts:
        v, f = _sphere(radius, centre, 8, 12)
        tris.append(f + sum(len(x) for x in verts))
        verts.append(v)
        labels.append(torch.full((len(f),), part_index(name)))
    verts.append(torch.tensor([[0.0, 0.2, 0.0]]))  # a foot: where the floor lies
    return SimpleNamespace(rest_vertices=torch.cat(verts), triangles=torch.cat(tris), triangle_part=torch.cat(labels))


GARMENT = SimpleNamespace(name="ball", vertices=_sphere(0.1, (0.0, 1.15, 0.21))[0], triangles=_sphere(0.1, (0.0, 1.15, 0.21))[1],
                          meta={"pattern": {"kind": "solid", "colors": [[0.8, 0.2, 0.1]]}})  # fmt: skip


def _scene(**options):
    return synth.SceneMeshes(GARMENT, _toy_body(), SynthCaptureConfig(backdrop="plain", **options))


def _kept_parts(scene) -> set[str]:
    """The body parts of the scene's mannequin triangles (each toy part is its own sphere)."""
    from splatwear.body import PART_NAMES

    body = _toy_body()
    vertex_part = torch.full((len(body.rest_vertices),), -1, dtype=torch.int64)
    vertex_part[body.triangles[:, 0]] = body.triangle_part
    kept = scene.triangles[scene.part == 1][:, 0] - len(GARMENT.vertices)
    return {PART_NAMES[int(k)] for k in vertex_part[kept].unique()}


def test_mannequin_forms_keep_their_parts():
    assert _kept_parts(_scene()) == {"torso", "upperarm_l", "upperarm_r"}  # the toy has no neck
    assert _kept_parts(_scene(mannequin_form="head")) == {"head", "torso", "upperarm_l", "upperarm_r"}
    assert _kept_parts(_scene(mannequin_form="dress_form")) == {"torso"}
    with pytest.raises(SplatwearError, match="mannequin_form must be one of"):
        _scene(mannequin_form="robot")


def test_the_stand_pole_reaches_from_the_floor_to_the_torso_and_is_drawn():
    plain, stand = _scene(), _scene(mannequin_pole=True)
    assert not (plain.part == synth.STAND).any()
    pole = stand.vertices[stand.triangles[stand.part == synth.STAND].unique()]
    assert float(pole[:, 1].min()) == pytest.approx(0.2) and 1.05 - 0.01 < float(pole[:, 1].max()) < 1.05 + 0.03  # torso bottom + 2 cm
    assert float(pole[:, [0, 2]].abs().max()) == pytest.approx(0.2, abs=1e-6)  # the base's radius
    tri = stand.triangles[stand.part == synth.STAND]
    v = stand.vertices
    n = torch.linalg.cross(v[tri[:, 1]] - v[tri[:, 0]], v[tri[:, 2]] - v[tri[:, 0]])
    side = n[:, 1].abs() < 1e-9
    assert side.sum() == 4 * 16 and (n[side][:, [0, 2]] * v[tri[side]].mean(1)[:, [0, 2]]).sum(1).gt(0).all()  # sides wound outward (axis x = z = 0)
    caps = ~side  # each cylinder's bottom cap faces down, its top cap up
    radius = v[tri[caps]][:, :, [0, 2]].norm(dim=2).max(1).values
    middle = torch.where(radius > 0.1, 0.21, (0.22 + float(pole[:, 1].max())) / 2)  # the base (0.2 m) or the pole
    assert (torch.sign(n[caps][:, 1]) == torch.sign(v[tri[caps]].mean(1)[:, 1] - middle)).all()
    config = SynthCaptureConfig(backdrop="plain", supersample=1)
    low = Camera.look_at((0.0, 0.7, 1.6), (0.0, 0.6, 0.0), 45, 80, fov_y_deg=60.0)  # looking at the pole below the torso
    with_pole, _ = synth.render_view(stand, low, config)
    without, _ = synth.render_view(plain, low, config)
    column = (with_pole - without).abs().sum(2)[:, 20:25]  # the image's middle columns
    assert column.max() > 0.1 and (with_pole - without).abs().sum(2)[:, :8].max() < 1e-6  # the pole is there, the sides unchanged


def test_white_black_and_glossy_finishes():
    shots = {}
    for name, (colour, gloss) in synth.MANNEQUIN_MATERIALS.items():
        scene = _scene(mannequin_colour=colour, mannequin_gloss=gloss)
        image, mask = synth.render_view(scene, CAMERA, SynthCaptureConfig(backdrop="plain", supersample=1, mannequin_colour=colour))
        ids = synth.rasterize_triangles(scene.vertices, scene.triangles, CAMERA)
        body = (ids >= 0) & (scene.part[ids.clamp(min=0)] == 1)
        shots[name] = image[body].mean(1)  # grey level of each mannequin pixel
    assert shots["white"].mean() > 3 * shots["black"].mean() and shots["matte"].mean() < shots["white"].mean()
    assert shots["glossy-white"].max() > shots["white"].max() + 0.2  # a highlight
    assert shots["glossy-black"].max() > shots["black"].max() + 0.2
    assert torch.quantile(shots["glossy-black"], 0.5) < 0.1  # … on a black body


def test_mannequin_body_spec():
    from splatwear.config import BodyConfig

    body = synth.mannequin_body_config(SynthCaptureConfig(mannequin_body="weight=0.8, gender = 0.2"))
    assert (body.weight, body.gender, body.height) == (0.8, 0.2, BodyConfig().height)
    assert synth.mannequin_body_config(SynthCaptureConfig()) == BodyConfig()
    for bad in ("wings=1", "weight", "weight=heavy", "always_visible=1"):
        with pytest.raises(SplatwearError, match="mannequin_body"):
            synth.mannequin_body_config(SynthCaptureConfig(mannequin_body=bad))


def test_rolling_shutter_stretches_or_squeezes_a_sideways_pan():
    """A still camera gives the sharp render whatever the readout; a camera moving sideways
    during the readout (left columns read first) squeezes the object when it moves the way the
    readout sweeps (the object moves against it) and stretches it the other way; rows keep their height."""
    gv, gf = _sphere(0.15, (0.0, 1.3, 0.0))
    floor_only = SimpleNamespace(rest_vertices=torch.tensor([[0.0, 0.2, 0.0]]), triangles=torch.zeros((0, 3), dtype=torch.int64),
                                 triangle_part=torch.zeros(0, dtype=torch.int64))  # no mannequin: the ball alone  # fmt: skip
    scene = synth.SceneMeshes(SimpleNamespace(name="ball", vertices=gv, triangles=gf, meta={}), floor_only)
    config = SynthCaptureConfig(backdrop="plain", supersample=1)
    at = lambda x: Camera.look_at((x, 1.3, 0.9), (x, 1.3, 0.0), 36, 64, fov_y_deg=50.0)  # noqa: E731
    sharp, sharp_mask = synth.render_view(scene, at(0.0), config)
    still, still_mask = synth.render_blurred_view(scene, [[at(0.0)] * 3], config)
    assert torch.allclose(still, sharp, atol=1e-5) and torch.allclose(still_mask, sharp_mask, atol=1e-5)

    def extent(mask, axis):
        return float((mask > 0.5).any(axis).sum())

    swept, squeezed = synth.render_blurred_view(scene, [[at(-0.04), at(0.0), at(0.04)]], config)
    _, stretched = synth.render_blurred_view(scene, [[at(0.04), at(0.0), at(-0.04)]], config)
    width = extent(sharp_mask, 0)
    assert extent(squeezed, 0) <= width - 2 and extent(stretched, 0) >= width + 2, (extent(squeezed, 0), width, extent(stretched, 0))
    assert abs(extent(squeezed, 1) - extent(sharp_mask, 1)) <= 1 and abs(extent(stretched, 1) - extent(sharp_mask, 1)) <= 1
    assert swept.shape == sharp.shape


def test_a_clip_records_the_mannequin_and_the_rolling_shutter(tmp_path, monkeypatch):
    import imageio.v3 as iio

    scene = _scene(mannequin_pole=True, mannequin_form="head")
    monkeypatch.setattr(synth, "build_scene", lambda name, config=None: scene)
    config = SynthCaptureConfig(long_side=48, supersample=1, views_per_ring=1, rings=(0.3,), video_render_long_side=48, video_long_side=48,
                                backdrop="plain", seed=1, video_frames=3, video_fps=12, video_rolling_shutter=0.03,
                                mannequin_form="head", mannequin_pole=True, mannequin_body="weight=0.7")  # fmt: skip
    folder = synth.synth_capture("ball", tmp_path / "cap", config, video=True, show_progress=False)
    truth = json.loads((folder / "truth.json").read_text())
    assert truth["video"]["phone"]["rolling_shutter_s"] == 0.03 and iio.imread(folder / "orbit.mp4").shape[0] == 3
    m = truth["mannequin"]
    assert (m["form"], m["pole"], m["body"]["weight"]) == ("head", True, 0.7) and m["height_m"] == pytest.approx(1.62 + 0.09 - 0.2, abs=0.01)
    with pytest.raises(SplatwearError, match="video_rolling_shutter"):
        synth.synth_capture("ball", tmp_path / "bad", dataclasses.replace(config, video_rolling_shutter=0.5), video=True, show_progress=False)


def test_a_garment_made_on_the_avatar_is_draped_onto_another_mannequin(tmp_path, monkeypatch):
    from splatwear.body import Body
    from splatwear.config import BodyConfig
    from splatwear.garment import make_garment, save_garment

    monkeypatch.setenv("SPLATWEAR_CACHE", str(tmp_path / "cache"))
    tee = make_garment(Body(), "tee", looseness=0.004, n_gaussians=500, target_vertices=400, name="tiny_tee")
    save_garment(tee, tmp_path / "tee.garment")
    config = SynthCaptureConfig(mannequin_body="weight=1.0", mannequin_form="dress_form")
    scene = synth.build_scene(str(tmp_path / "tee.garment"), config)
    heavy = Body(BodyConfig(weight=1.0))
    assert scene.body_height == pytest.approx(float(heavy.rest_vertices[:, 1].max() - heavy.rest_vertices[:, 1].min()), abs=1e-4)
    worn = scene.garment_vertices.numpy()
    assert not np.allclose(worn, tee.vertices.numpy(), atol=1e-3)  # draped onto the heavier body
    from splatwear.garment.procedural import BodySurface

    surface = BodySurface(heavy)
    assert surface.signed_distance(tee.vertices.numpy().astype(np.float64))[0].min() < -0.003  # as made, it would cut into this mannequin
    assert surface.signed_distance(worn.astype(np.float64))[0].min() >= 0.0  # draped: outside its skin


def test_cluttered_room_draws_furniture_only_around_the_mannequin():
    """The cluttered backdrop: the room with furniture boxes; the garment, mannequin and mask are
    the room's, the furniture covers part of what was wall and floor, textured."""
    scene = synth.SceneMeshes(GARMENT, _toy_body(), SynthCaptureConfig())
    eye = scene.centre.double().numpy() + np.array([-0.6, 0.1, -0.9])  # on the camera ring, looking past the toy towards the sideboard
    camera = Camera.look_at(eye, scene.centre.double().numpy(), 90, 160, fov_y_deg=70.0)
    room = synth.render_view(scene, camera, SynthCaptureConfig(backdrop="room", supersample=1, noise=0.0))
    cluttered = synth.render_view(scene, camera, SynthCaptureConfig(backdrop="cluttered", supersample=1, noise=0.0))
    assert torch.equal(room[1], cluttered[1]) and room[1].sum() > 20  # the same garment mask
    changed = (room[0] - cluttered[0]).abs().amax(-1) > 0.02
    assert 0.05 < changed.float().mean() < 0.6  # furniture in view, but not everywhere
    assert not changed[room[1] > 0].any()  # never over the garment
    assert cluttered[0][changed].std(0).mean() > 0.03  # textured, not one flat colour
    inside = synth._box_hits(torch.zeros(3, dtype=torch.float64), torch.tensor([[1.0, 0.0, 0.0]], dtype=torch.float64),
                             torch.tensor([[0.5, -1.0, -1.0]], dtype=torch.float64), torch.tensor([[1.5, 1.0, 1.0]], dtype=torch.float64))
    assert float(inside[0][0]) == pytest.approx(0.5) and inside[2][0].tolist() == [-1.0, 0.0, 0.0]  # entered at x = 0.5 through its −x face
    with pytest.raises(SplatwearError, match="backdrop must be one of room, plain, cluttered"):
        synth.render_view(scene, camera, SynthCaptureConfig(backdrop="attic"))
