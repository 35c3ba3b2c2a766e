"""``splatwear view``'s argument parsing and wardrobe folders (no server started)."""

from __future__ import annotations

import argparse

import pytest

from splatwear.errors import SplatwearError


def test_view_parser_defaults_to_localhost():
    from splatwear.cli.view import register

    parser = argparse.ArgumentParser()
    register(parser.add_subparsers(dest="command"), argparse.ArgumentParser(add_help=False))
    args = parser.parse_args(["view"])
    assert (args.host, args.port, args.paused, args.wardrobe) == ("127.0.0.1", 8080, False, [])
    args = parser.parse_args(["view", "--host", "0.0.0.0", "--port", "9000", "--wardrobe", "a", "--wardrobe", "b", "--paused"])
    assert (args.host, args.port, args.wardrobe, args.paused) == ("0.0.0.0", 9000, ["a", "b"], True)


def test_wardrobe_folders_add_their_garments(tmp_path):
    from splatwear.cli.view import wardrobe_items
    from splatwear.garment import WARDROBE

    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "coat.garment").mkdir()
    (tmp_path / "mine" / "singlet.garment").mkdir()  # clashes with a sample name
    (tmp_path / "mine" / "notes.txt").write_text("not a garment")
    items = wardrobe_items("cpu", [tmp_path / "mine"])
    assert list(items)[: len(WARDROBE)] == [w.name for w in WARDROBE]
    assert items["coat"] == str(tmp_path / "mine" / "coat.garment")
    assert items["mine/singlet"] == str(tmp_path / "mine" / "singlet.garment") and items["singlet"] == "singlet"
    (tmp_path / "empty").mkdir()
    with pytest.raises(SplatwearError, match="no \\*.garment directories"):
        wardrobe_items("cpu", [tmp_path / "empty"])
    with pytest.raises(SplatwearError, match="not a folder"):
        wardrobe_items("cpu", [tmp_path / "missing"])
