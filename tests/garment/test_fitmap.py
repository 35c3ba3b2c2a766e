"""The fit map (splatwear.garment.fitmap): principal strains, regions, monotonicity, verdicts."""

from __future__ import annotations

import numpy as np
import pytest

from tests.garment import _drape_scene as scene


def _triangle_mesh(rng, n=40):
    v = rng.normal(size=(3 * n, 3))
    f = np.arange(3 * n).reshape(n, 3)
    return v, f


def test_principal_strains_match_singular_values_of_the_deformation():
    from splatwear.garment.fitmap import principal_strains

    rng = np.random.default_rng(0)
    rest, f = _triangle_mesh(rng)
    a = rng.normal(size=(3, 3)) * 0.3 + np.eye(3)
    rotation = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    moved = rest @ (rotation @ a).T + 0.5
    got = principal_strains(rest, moved, f)
    for k, tri in enumerate(f):  # reference: singular values of the map restricted to the triangle's plane
        e = np.stack([rest[tri[1]] - rest[tri[0]], rest[tri[2]] - rest[tri[0]]], 1)
        basis = np.linalg.qr(e)[0]  # (3,2) orthonormal basis of the plane
        s = np.linalg.svd(rotation @ a @ basis, compute_uv=False)
        assert np.allclose(got[k], s - 1.0, atol=1e-9)
    assert np.allclose(principal_strains(rest, rest @ rotation.T, f), 0.0, atol=1e-9)  # a rigid motion: no strain
    assert np.allclose(principal_strains(rest, 1.1 * rest, f), 0.1, atol=1e-9)


def test_mean_chest_stretch_grows_with_the_chest_girth():
    from splatwear.garment.drape import drape_garment
    from splatwear.garment.fitmap import fit_map

    config, g = scene.config(), scene.tee()
    chest, girth = [], []
    for k in range(len(scene.BODIES)):
        draped, result = drape_garment(g, scene.body(k), config, source=scene.body(0))
        assert result.rollbacks == 0
        fm = fit_map(g, draped.vertices.numpy(), scene.body(k), config, rollbacks=result.rollbacks)
        chest.append(fm.regions["chest"].stretch_mean)
        girth.append(fm.regions["chest"].body_girth_cm)
        assert fm.gap.min() >= 0.0
    assert all(a < b for a, b in zip(girth, girth[1:])), girth  # the bodies' chests do grow
    assert all(a < b for a, b in zip(chest, chest[1:])), chest  # … and so does the chest stretch
    assert chest[0] < 0.02 < chest[-1]


def test_verdicts_json_and_the_too_small_message():
    from splatwear.garment.drape import drape_garment
    from splatwear.garment.fitmap import REGIONS, fit_map, too_small

    config, g = scene.config(), scene.tee()
    own = fit_map(g, g.vertices.numpy(), scene.body(0), config)  # on its own body, undraped: no strain
    assert too_small(own, config) is None
    assert set(own.regions) <= set(REGIONS) and {"chest", "sleeves"} <= set(own.regions)
    assert abs(own.regions["chest"].stretch_mean) < 1e-9 and own.regions["chest"].verdict.startswith(("close fit", "loose by"))
    assert 0.0 < own.regions["chest"].ease_cm < 5.0  # 3 mm off the skin: a couple of cm of girth
    draped, result = drape_garment(g, scene.body(3), config, source=scene.body(0))
    fm = fit_map(g, draped.vertices.numpy(), scene.body(3), config, rollbacks=result.rollbacks)
    assert fm.regions["chest"].verdict.startswith("tight by")
    assert "chest girth is too small" in too_small(fm, config)
    out = fm.to_dict()
    assert out["rollbacks"] == 0 and out["regions"]["chest"]["stretch_mean"] > config.drape.too_small_strain
    assert fm.pressure.max() > 0 and own.pressure.max() == 0.0  # a stretched garment presses, an unstrained one does not


def test_recommend_size_picks_the_closest_ease():
    from splatwear.garment.fitmap import FitMap, RegionFit, recommend_size

    def fm(ease, stretch=0.0):
        r = RegionFit(stretch, stretch, ease, "girth", 0.0, 10, "")
        return FitMap(np.zeros(1), np.zeros(1), np.zeros(1), np.zeros(1), np.array([""]), {"chest": r, "waist": r})

    best, scores = recommend_size({"S": fm(1.0, 0.05), "M": fm(7.0), "L": fm(13.0)}, fm(8.0))
    assert best == "M" and scores["S"] > scores["L"] > scores["M"]
    with pytest.raises(ValueError):
        recommend_size({"S": FitMap(*[np.zeros(1)] * 4, np.array([""]), {})}, fm(8.0))
