"""``splatwear capture synth`` and ``splatwear fit``: user mistakes are one line, exit 2."""

from __future__ import annotations

from splatwear.cli import main


def test_fit_on_a_missing_dataset_is_one_line(capsys, tmp_path):
    assert main(["fit", str(tmp_path / "nothing"), "--out", str(tmp_path / "out"), "--device", "cpu"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "dataset path does not exist" in err[0]


def test_fit_with_a_bad_option_is_one_line(capsys, tmp_path):
    (tmp_path / "ds").mkdir()
    assert main(["fit", str(tmp_path / "ds"), "--out", str(tmp_path / "out"), "--device", "cpu", "--set", "fit.nope=1"]) == 2
    assert "unknown field fit.nope" in capsys.readouterr().err


def test_synth_of_an_unknown_garment_is_one_line(capsys, tmp_path):
    assert main(["capture", "synth", "--garment", "no_such", "--out", str(tmp_path / "cap"), "--device", "cpu"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no_such" in err[0]


def test_synth_mannequin_mistakes_are_one_line_before_anything_is_built(capsys, tmp_path):
    out = str(tmp_path / "cap")
    for option, value, says in (("--mannequin", "robot", "mannequin_form must be one of torso, head, dress_form"),
                                ("--mannequin-material", "shiny", "--mannequin-material must be one of matte"),
                                ("--mannequin-body", "wings=2", "mannequin_body 'wings=2'")):  # fmt: skip
        assert main(["capture", "synth", "--garment", "bad_books", "--out", out, "--device", "cpu", option, value]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and says in err[0], err
    assert not (tmp_path / "cap").exists()
