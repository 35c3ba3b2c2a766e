"""Size grading (splatwear.garment.grade) and the fit of graded sizes on one body."""

from __future__ import annotations

import numpy as np
import pytest

from tests.garment import _drape_scene as scene


def test_size_steps():
    from splatwear.errors import SplatwearError
    from splatwear.garment.grade import size_steps

    assert size_steps(["s", "M", "L", "XL"]) == {"S": -1, "M": 0, "L": 1, "XL": 2}
    assert size_steps(["M"], base="L") == {"M": -1}
    with pytest.raises(SplatwearError, match="unknown size"):
        size_steps(["M", "Q"])
    with pytest.raises(SplatwearError, match="distinct"):
        size_steps(["M", "M"])


def test_graded_sizes_follow_the_rule():
    from splatwear.garment import validate_garment
    from splatwear.body import landmarks
    from splatwear.garment.fitmap import section_girth
    from splatwear.garment.grade import grade_garment
    from splatwear.garment.procedural import BodySurface

    config, g, b = scene.config(), scene.tee(0.012), scene.body(0)
    sizes = grade_garment(g, ["S", "M", "L"], b, config)
    surface = BodySurface(b)
    chest_y = landmarks(b)["chest"]
    girth = {s: section_girth(x.vertices.numpy().astype(np.float64), x.triangles.numpy(), chest_y, surface) * 100 for s, x in sizes.items()}
    assert girth["L"] - girth["M"] == pytest.approx(config.drape.grade_girth_step_cm, abs=0.5)
    assert girth["M"] - girth["S"] == pytest.approx(config.drape.grade_girth_step_cm, abs=0.5)
    length = {s: float(x.vertices[:, 1].max() - x.vertices[:, 1].min()) * 100 for s, x in sizes.items()}
    assert length["L"] - length["M"] == pytest.approx(config.drape.grade_length_step_cm, abs=1e-3)
    assert np.allclose(sizes["M"].vertices.numpy(), g.vertices.numpy(), atol=1e-6)  # the base size is the garment
    for x in sizes.values():
        validate_garment(x)  # Gaussians bound to the graded mesh
        assert x.meta["body"] == g.meta["body"] and x.meta["size"] in ("S", "M", "L")
    big = sizes["L"].gaussians.scales.prod(dim=1).mean() / g.gaussians.scales.prod(dim=1).mean()
    assert float(big) == pytest.approx(sizes["L"].meta["grade"]["girth_factor"] ** 2 * sizes["L"].meta["grade"]["length_factor"], rel=1e-3)


def test_graded_sizes_on_one_body_stretch_less_as_they_grow():
    from splatwear.garment.drape import drape_garment
    from splatwear.garment.fitmap import fit_map, recommend_size
    from splatwear.garment.grade import grade_garment

    config, g = scene.config(), scene.tee()
    sizes = grade_garment(g, ["S", "M", "L"], scene.body(0), config)
    target = scene.body(2)
    fits = {}
    for size, x in sizes.items():
        draped, result = drape_garment(x, target, config, source=scene.body(0))
        assert result.rollbacks == 0
        fits[size] = fit_map(x, draped.vertices.numpy(), target, config)
    chest = [fits[s].regions["chest"].stretch_mean for s in ("S", "M", "L")]
    assert chest[0] > chest[1] > chest[2], chest
    intended = fit_map(sizes["M"], sizes["M"].vertices.numpy(), scene.body(0), config)
    best, _ = recommend_size(fits, intended)
    assert best == "L"  # the body is larger than the one the M was made for


def test_grade_and_fit_commands_recommend_the_larger_size(tmp_path, monkeypatch, capsys):
    import json

    from splatwear.cli import main
    from splatwear.garment import load_garment, save_garment

    monkeypatch.setenv("SPLATWEAR_CACHE", str(tmp_path / "cache"))
    tee = save_garment(scene.tee(), tmp_path / "tee.garment")
    out = tmp_path / "sizes"
    assert main(["garment", "grade", str(tee), "--sizes", "S,M,L", "--out", str(out)]) == 0
    paths = [out / f"tee-{s}.garment" for s in ("S", "M", "L")]
    assert all(p.is_dir() for p in paths) and load_garment(paths[2]).meta["grade"]["step"] == 1
    assert main(["garment", "grade", str(tee), "--sizes", "S", "--out", str(out)]) == 2  # exists: needs --overwrite
    assert "--overwrite" in capsys.readouterr().err
    report = tmp_path / "fit.json"
    weight, muscle = scene.BODIES[2]
    args = ["garment", "fit", *map(str, paths), "--set", f"body.weight={weight}", "--set", f"body.muscle={muscle}", "--json", str(report)]
    assert main(args) == 0
    printed = capsys.readouterr().out
    result = json.loads(report.read_text())
    assert result["recommended"]["size"] == "L" and "recommended: L" in printed
    chest = [result["garments"][f"tee-{s}"]["regions"]["chest"]["stretch_mean"] for s in ("S", "M", "L")]
    assert chest[0] > chest[1] > chest[2]
    assert all(result["garments"][f"tee-{s}"]["rollbacks"] == 0 for s in ("S", "M", "L"))
