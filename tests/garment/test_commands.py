"""The garment CLI end to end on a small garment, and the wardrobe cache."""

import json

import numpy as np
import pytest

from splatwear.cli import main


def test_make_show_export(tmp_path, capsys):
    out = tmp_path / "stripy.garment"
    args = ["garment", "make", "--device", "cpu", "--kind", "singlet", "--pattern", "stripes", "--color", "1,1,1", "--color", "0.8,0.1,0.1",
            "--gaussians", "1500", "--vertices", "1000", "--out", str(out)]  # fmt: skip
    assert main(args) == 0
    assert "wrote" in capsys.readouterr().out
    info = json.loads((out / "garment.json").read_text())
    assert info["kind"] == "singlet" and info["counts"]["gaussians"] == 1500 and info["meta"]["pattern"]["kind"] == "stripes"
    assert main(args) == 2  # exists: refuses without --overwrite
    assert "pass --overwrite" in capsys.readouterr().err
    png = tmp_path / "stripy.png"
    assert main(["garment", "show", str(out), "--no-body", "--views", "3", "--size", "96", "--out", str(png)]) == 0
    from PIL import Image

    image = np.asarray(Image.open(png))
    assert image.shape == (96, 288, 3)
    assert (image < 200).any(axis=2).mean() > 0.05  # the garment is drawn over the white background
    ply = tmp_path / "stripy.ply"
    assert main(["export", str(out), "--out", str(ply)]) == 0
    from splatwear.splat import read_ply

    assert len(read_ply(ply)) == 1500


def test_cli_errors_are_one_line(tmp_path, capsys):
    assert main(["garment", "show", str(tmp_path / "nothing.garment"), "--out", str(tmp_path / "x.png")]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert main(["export", "no_such_sample", "--out", str(tmp_path / "x.ply")]) == 2
    assert "neither a .garment directory nor a sample garment" in capsys.readouterr().err
    assert main(["garment", "make", "--kind", "tee", "--color", "1,2", "--out", str(tmp_path / "t")]) == 2
    assert "--color" in capsys.readouterr().err


def test_wardrobe_is_built_once_and_reused(tmp_path, monkeypatch):
    import splatwear.garment.wardrobe as wardrobe
    from splatwear.config import GarmentConfig

    monkeypatch.setenv("SPLATWEAR_CACHE", str(tmp_path))
    monkeypatch.setattr(wardrobe, "WARDROBE", wardrobe.WARDROBE[:1])  # the singlet: quick
    config = GarmentConfig(gaussians_per_garment_cpu=800)
    paths = wardrobe.sample_wardrobe("cpu", config, progress_bar=False)
    assert list(paths) == ["singlet"] and paths["singlet"].parent == tmp_path / "assets" / "wardrobe-cpu"
    stamp = (paths["singlet"] / "gaussians.ply").stat().st_mtime_ns
    again = wardrobe.sample_wardrobe("cpu", config, progress_bar=False)
    assert again == paths and (paths["singlet"] / "gaussians.ply").stat().st_mtime_ns == stamp
    from splatwear.garment import load_garment

    assert len(load_garment(paths["singlet"]).gaussians) == 800
    with pytest.raises(Exception, match="unknown wardrobe scale"):
        wardrobe.garment_count(wardrobe.WARDROBE[0], "huge", config)


def test_two_bodies_sample_wardrobes_coexist(tmp_path, monkeypatch):
    """The default body's and another body's sample wardrobes live in two folders: building
    one leaves the other's files (and key) alone, so neither is rebuilt when asked again."""
    import splatwear.garment.wardrobe as wardrobe
    from splatwear.config import BodyConfig, GarmentConfig
    from splatwear.garment import load_garment

    monkeypatch.setenv("SPLATWEAR_CACHE", str(tmp_path))
    monkeypatch.setattr(wardrobe, "WARDROBE", wardrobe.WARDROBE[:1])  # the singlet: quick
    config = GarmentConfig(gaussians_per_garment_cpu=600)
    heavy = BodyConfig(weight=0.9, muscle=0.3)
    default_paths = wardrobe.sample_wardrobe("cpu", config, progress_bar=False)
    heavy_paths = wardrobe.sample_wardrobe("cpu", config, heavy, progress_bar=False)
    assert default_paths["singlet"].parent == wardrobe.wardrobe_dir("cpu") == tmp_path / "assets" / "wardrobe-cpu"
    assert heavy_paths["singlet"].parent == wardrobe.wardrobe_dir("cpu", heavy) != wardrobe.wardrobe_dir("cpu")
    assert wardrobe.wardrobe_dir("cpu", BodyConfig(always_visible=False)) == wardrobe.wardrobe_dir("cpu")  # not a shape field
    stamps = {name: (p["singlet"] / "gaussians.ply").stat().st_mtime_ns for name, p in (("default", default_paths), ("heavy", heavy_paths))}
    assert wardrobe.sample_wardrobe("cpu", config, progress_bar=False) == default_paths  # after the heavy build: not rebuilt
    assert wardrobe.sample_wardrobe("cpu", config, heavy, progress_bar=False) == heavy_paths
    assert stamps == {name: (p["singlet"] / "gaussians.ply").stat().st_mtime_ns for name, p in (("default", default_paths), ("heavy", heavy_paths))}
    default_garment, heavy_garment = load_garment(default_paths["singlet"]), load_garment(heavy_paths["singlet"])
    assert heavy_garment.meta["body"]["weight"] == 0.9 and default_garment.meta["body"]["weight"] == BodyConfig().weight
    depth = lambda g: float(np.ptp(g.vertices.numpy()[:, 2]))  # noqa: E731 - front-to-back size, m
    assert depth(heavy_garment) > depth(default_garment) + 0.01  # made on the heavier body: a deeper singlet
