"""Tape measurements (splatwear.body.measure) and the body fitted to measurements (splatwear.body.fit)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from splatwear.body.measure import girth, hull_perimeter
from splatwear.config import BodyConfig, BodyFitConfig
from splatwear.errors import InputError, SplatwearError

BODIES = Path(__file__).resolve().parents[1] / "data" / "bodies"


# -- girth definitions on shapes of known perimeter -------------------------------------------


def test_hull_perimeter_of_known_shapes():
    angles = np.linspace(0.0, 2.0 * np.pi, 720, endpoint=False)
    circle = 0.3 * np.stack([np.cos(angles), np.sin(angles)], axis=1)
    assert hull_perimeter(circle) == pytest.approx(2.0 * np.pi * 0.3, rel=1e-4)
    rng = np.random.default_rng(0)
    square = np.concatenate([[[0, 0], [2, 0], [2, 2], [0, 2]], rng.uniform(0.1, 1.9, (200, 2))])
    assert hull_perimeter(square) == pytest.approx(8.0)
    # a five-pointed star: the tape bridges its hollows, so it reads the outer pentagon
    outer = np.stack([np.cos(angles[::144] + np.pi / 2), np.sin(angles[::144] + np.pi / 2)], axis=1)
    inner = 0.4 * np.stack([np.cos(angles[72::144] + np.pi / 2), np.sin(angles[72::144] + np.pi / 2)], axis=1)
    pentagon = 5 * 2 * np.sin(np.pi / 5)
    assert hull_perimeter(np.concatenate([outer, inner])) == pytest.approx(pentagon)
    assert hull_perimeter(np.array([[0.0, 0.0], [1.0, 1.0]])) == 0.0


def _tube(radius: float, centre_x: float, segments: int = 64, rings: int = 5, height: float = 1.0):
    """A closed-side cylinder mesh (vertices (V,3), triangles (F,3)) along y, centred at x."""
    a = np.linspace(0.0, 2.0 * np.pi, segments, endpoint=False)
    ys = np.linspace(0.0, height, rings)
    v = np.array([[centre_x + radius * np.cos(t), y, radius * np.sin(t)] for y in ys for t in a])
    tris = []
    for r in range(rings - 1):
        for s in range(segments):
            i, j = r * segments + s, r * segments + (s + 1) % segments
            tris += [[i, j, i + segments], [j, j + segments, i + segments]]
    return v, np.array(tris)


def _edges(triangles):
    e = np.concatenate([triangles[:, [0, 1]], triangles[:, [1, 2]], triangles[:, [2, 0]]])
    return np.unique(np.sort(e, axis=1), axis=0)


def test_girth_of_a_cylinder_and_of_two_legs():
    n = 64
    v, t = _tube(0.15, 0.0, n)
    polygon = 2 * n * 0.15 * np.sin(np.pi / n)  # the inscribed 64-gon the mesh is
    assert girth(v, _edges(t), 0.37) == pytest.approx(polygon, rel=1e-9)
    assert girth(v, _edges(t), 1.5) == 0.0  # above the mesh: nothing cut
    # two "legs" of radius r, centres d apart: one tape round both reads 2πr + 2d
    left, tl = _tube(0.08, -0.1, n)
    right, tr = _tube(0.08, 0.1, n)
    both = np.concatenate([left, right])
    tris = np.concatenate([tl, tr + len(left)])
    expected = 2 * n * 0.08 * np.sin(np.pi / n) + 2 * 0.2
    assert girth(both, _edges(tris), 0.4) == pytest.approx(expected, rel=2e-3)


# -- measurements of anny's default body ------------------------------------------------------


def test_default_body_measurements_agree_with_anny(body, anny_model):
    """Height, waist and mass against anny.Anthropometry (its own code: a polyline through fixed
    waist vertices, the volume of its rest mesh); landmarks ordered as on a person."""
    import anny
    import torch

    from splatwear.body import landmarks, measure_body

    m = measure_body(body)
    with torch.no_grad():
        rest = anny_model(pose_parameters=torch.eye(4, dtype=anny_model.dtype).expand(1, body.num_bones, 4, 4))["rest_vertices"]
    theirs = anny.Anthropometry(anny_model)(rest)
    assert m["height_cm"] == pytest.approx(100 * float(theirs["height"]), abs=0.3)
    assert m["waist_cm"] == pytest.approx(100 * float(theirs["waist_circumference"]), abs=1.5)
    assert m["waist_cm"] <= 100 * float(theirs["waist_circumference"]) + 0.05  # a hull is never longer than a loop round it
    assert m["weight_kg"] == pytest.approx(float(theirs["mass"]), rel=0.01)
    marks = landmarks(body)
    assert 0 < marks["crotch"] <= marks["hips"] < marks["waist"] < marks["chest"] < marks["shoulder"] < marks["height"]
    assert m["chest_cm"] > m["waist_cm"] and m["hips_cm"] > m["waist_cm"]
    assert 0.4 < m["inseam_cm"] / m["height_cm"] < 0.5 and 0.3 < m["arm_cm"] / m["height_cm"] < 0.37


def test_local_changes_move_their_girth(anny_model):
    """Each of the three local changes moves its own girth by centimetres and the others barely."""
    from splatwear.body.fit import LOCAL, SHAPE, _shaper

    x = np.tile([0.5] * 6 + [0.0] * 3, (4, 1))
    for row, field in enumerate(LOCAL, start=1):
        x[row, SHAPE.index(field)] = 0.5
    base, *changed = _shaper().measure(x)
    for field, name, m in zip(LOCAL, ("chest_cm", "waist_cm", "hips_cm"), changed):
        moved = {k: m[k] - base[k] for k in ("chest_cm", "waist_cm", "hips_cm")}
        assert moved[name] > 2.0, (field, moved)
        assert all(abs(v) < 0.5 * moved[name] for k, v in moved.items() if k != name), (field, moved)


def test_body_refuses_local_changes_out_of_range(anny_model):
    from splatwear.body import Body

    with pytest.raises(SplatwearError, match=r"body.hips_change must be a number in \[-1, 1\]"):
        Body(BodyConfig(hips_change=1.5))


def test_reach_lies_inside_anny_corners(anny_model):
    """REACH (the refused-beyond range) lies inside what the adult phenotype corners measure."""
    import itertools

    from splatwear.body.fit import REACH, _shaper

    settings = BodyFitConfig()
    corners = []
    for c in itertools.product((0.0, 1.0), repeat=6):
        x = list(c)
        x[1] = settings.age_range[int(c[1])]
        corners.append(x + [0.0, 0.0, 0.0])
    rows = _shaper().measure(np.array(corners))
    for name, (low, high) in REACH.items():
        values = [row[name] for row in rows]
        assert min(values) <= low and max(values) >= high, (name, min(values), max(values))


# -- requests that are refused ----------------------------------------------------------------


def _write(tmp_path, text: str) -> Path:
    path = tmp_path / "me.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    "text, message",
    [
        ("[measurements]\nheight_cm = 170\nchest_cm = 90\nwaist_cm = 70\n", r"missing hips_cm \(required: height_cm, chest_cm, waist_cm, hips_cm\)"),
        ("[measurements]\nheight_cm = 17\nchest_cm = 90\nwaist_cm = 70\nhips_cm = 95\n", r"height_cm = 17 is outside what anny's adult bodies reach \(105–244 cm\)"),
        ("[measurements]\nheight_cm = 170\nchest_cm = 90\nwaist_cm = 700\nhips_cm = 95\n", r"waist_cm = 700 is outside .*\(39–157 cm\)"),
        ("[measurements]\nheight_cm = 170\nchest_cm = 90\nwaist_cm = 70\nhips_cm = 95\nweight_kg = 400\n", r"weight_kg = 400 .*\(12–239 kg\)"),
        ("[measurements]\nheight_cm = 170\nchest_cm = '90'\nwaist_cm = 70\nhips_cm = 95\n", r"chest_cm must be a number"),
        ("[measurements]\nheight_cm = 170\nchest_cm = 90\nwaist_cm = 70\nhips_cm = 95\ngender = 'robot'\n", r"gender must be 'female', 'male'"),
        ("[measurements]\nheight_cm = 170\nchest_cm = 90\nwaist_cm = 70\nhips_cm = 95\nneck_cm = 38\n", r"unknown measurement\(s\) neck_cm"),
        ("[body]\nheight_cm = 170\n", r"no \[measurements\] table"),
        ("[measurements\nheight_cm = 170\n", r"cannot parse TOML"),
    ],
)
def test_bad_measurement_files_name_the_field(tmp_path, text, message):
    from splatwear.body.fit import read_measurements

    path = _write(tmp_path, text)
    with pytest.raises(InputError, match=message) as info:
        read_measurements(path)
    assert str(path) in str(info.value) and "\n" not in str(info.value)


def test_missing_file_and_gender_words(tmp_path):
    from splatwear.body.fit import check_measurements, read_measurements

    with pytest.raises(InputError, match="does not exist"):
        read_measurements(tmp_path / "none.toml")
    base = dict(height_cm=170, chest_cm=90, waist_cm=70, hips_cm=95)
    assert check_measurements({**base, "gender": "Female"})[1] == 1.0  # anny: 0 male … 1 female
    assert check_measurements({**base, "gender": "male"})[1] == 0.0
    assert check_measurements(base)[1] is None


def test_cli_bad_file_is_one_line_exit_2(tmp_path, capsys):
    from splatwear.cli import main

    path = _write(tmp_path, "[measurements]\nheight_cm = 170\n")
    assert main(["body", "fit", str(path), "--json", str(tmp_path / "b.json")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "missing chest_cm, waist_cm, hips_cm" in err[0]
    assert not (tmp_path / "b.json").exists()


# -- fitting ----------------------------------------------------------------------------------


def test_cli_fit_writes_json_and_caches(tmp_path, capsys, monkeypatch, anny_model):
    """body fit --json: the requested and fitted numbers, the phenotype; a second run uses the cache."""
    from splatwear.cli import main

    monkeypatch.setenv("SPLATWEAR_CACHE", str(tmp_path / "cache"))  # fit and Body caches only (anny's is set)
    path = _write(tmp_path, "[measurements]\nheight_cm = 175\nchest_cm = 95\nwaist_cm = 80\nhips_cm = 97\ngender = 'male'\n")
    out = tmp_path / "body.json"
    assert main(["body", "fit", str(path), "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert set(data) >= {"requested", "fitted", "phenotype", "seconds"}
    assert data["requested"]["chest_cm"] == 95 and data["requested"]["gender"] == 0.0
    assert data["phenotype"]["gender"] == 0.0
    for name in ("chest_cm", "waist_cm", "hips_cm"):
        assert abs(data["fitted"][name] - data["requested"][name]) <= 1.5
    assert abs(data["fitted"]["height_cm"] - 175) <= 0.5
    assert len(list((tmp_path / "cache" / "bodies").glob("fit-*.json"))) == 1
    capsys.readouterr()
    assert main(["body", "fit", str(path), "--json", str(out)]) == 2  # exists, no --overwrite
    assert "--overwrite" in capsys.readouterr().err
    assert main(["body", "fit", str(path), "--json", str(out), "--overwrite"]) == 0
    assert json.loads(out.read_text())["phenotype"] == data["phenotype"]  # from the cache


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(p.stem for p in BODIES.glob("*.toml")))
def test_five_bodies_fit_their_measurements(name, anny_model):
    """Every requested girth within 1.5 cm and the height within 0.5 cm. ``fit.fitted`` is measured
    on the Body built from the fitted config (anny's skinning path, not the optimiser's forward
    pass); the test checks that against the file it reads itself."""
    from splatwear.body.fit import fit_body_file, read_measurements

    requested, gender = read_measurements(BODIES / f"{name}.toml")
    fit = fit_body_file(BODIES / f"{name}.toml", settings=BodyFitConfig(cache=False))
    measured = fit.fitted
    assert abs(measured["height_cm"] - requested["height_cm"]) <= 0.5, (name, measured, requested)
    for girth_name in ("chest_cm", "waist_cm", "hips_cm"):
        assert abs(measured[girth_name] - requested[girth_name]) <= 1.5, (name, girth_name, measured, requested)
    if gender is not None:
        assert fit.config.gender == gender
    assert fit.seconds < 120.0, (name, fit.seconds)


def test_body_option_and_config_section_resolve(monkeypatch, tmp_path):
    """--body wins over [body] measurements; either replaces the shape and clears the path; neither: unchanged."""
    import dataclasses

    from splatwear.body import fit as fit_module
    from splatwear.config import load_config

    seen = []

    def fake_fit(path, base, settings, progress=None):
        seen.append(str(path))
        shape = dataclasses.replace(base, measurements="", gender=1.0, hips_change=0.25)
        return fit_module.BodyFit(shape, {}, {}, 0.0)

    monkeypatch.setattr(fit_module, "fit_body_file", fake_fit)
    config_file = tmp_path / "c.toml"
    config_file.write_text('[body]\nmeasurements = "from_config.toml"\nweight = 0.7\n')
    config = load_config(config_file)
    resolved = fit_module.resolve_body_config(config)
    assert seen == ["from_config.toml"] and resolved.measurements == ""
    assert resolved.gender == 1.0 and resolved.hips_change == 0.25 and resolved.weight == 0.7
    fit_module.resolve_body_config(config, "from_cli.toml")
    assert seen[-1] == "from_cli.toml"
    plain = load_config(None)
    assert fit_module.resolve_body_config(plain) is plain.body and len(seen) == 2


def test_body_option_warns_when_a_girth_is_out_of_reach(monkeypatch):
    """An unreachable combination is fitted as closely as it goes and said (a note), not hidden."""
    from splatwear.body import fit as fit_module
    from splatwear.config import Config

    requested = dict(height_cm=170.0, chest_cm=90.0, waist_cm=70.0, hips_cm=95.0)
    fitted = {**requested, "waist_cm": 73.2}
    monkeypatch.setattr(fit_module, "fit_body_file", lambda path, base, settings, progress=None: fit_module.BodyFit(base, requested, fitted, 0.0))
    with pytest.warns(UserWarning, match=r"me.toml: anny's body does not reach waist_cm \+3.2 cm"):
        fit_module.resolve_body_config(Config(), "me.toml")


def test_cli_checks_outputs_before_fitting(tmp_path, capsys, monkeypatch):
    """An existing --preview (no --overwrite), a wrong suffix or one file for both: one line, exit 2, no fit."""
    from splatwear.body import fit as fit_module
    from splatwear.cli import main

    monkeypatch.setattr(fit_module, "fit_body", lambda *a, **k: pytest.fail("fitted before the outputs were checked"))
    path = _write(tmp_path, "[measurements]\nheight_cm = 170\nchest_cm = 90\nwaist_cm = 70\nhips_cm = 95\n")
    existing = tmp_path / "old.png"
    existing.write_bytes(b"mine")
    for argv, message in (
        (["--preview", str(existing)], "exists: pass --overwrite"),
        (["--json", str(tmp_path / "b.txt")], "expected a .json file"),
        (["--json", str(tmp_path / "x.json"), "--preview", str(tmp_path / "x.json")], "expected a .png file"),
    ):
        assert main(["body", "fit", str(path), *argv]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and message in err[0], err
    assert existing.read_bytes() == b"mine"
