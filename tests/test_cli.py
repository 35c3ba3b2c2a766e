import json

import pytest

from splatwear.cli import main
from splatwear.config import Config, load_config
from splatwear.errors import SplatwearError


def test_help_for_every_subcommand(capsys):
    from splatwear.cli import build_parser

    parser = build_parser()
    subparsers = next(a for a in parser._actions if a.dest == "command")
    assert {"demo", "setup", "bench"} <= set(subparsers.choices)
    for name in subparsers.choices:
        with pytest.raises(SystemExit) as exc:
            main([name, "--help"])
        assert exc.value.code == 0
    assert "usage" in capsys.readouterr().out


def test_bad_override_is_one_line_exit_2(capsys):
    assert main(["demo", "--device", "cpu", "--set", "sim.nope=3"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "unknown field sim.nope" in err[0]


def test_missing_config_file(capsys, tmp_path):
    assert main(["demo", "--device", "cpu", "--config", str(tmp_path / "none.toml")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_config_defaults_are_the_paper():
    c = Config()
    assert c.sim.dt == pytest.approx(1 / 40) and c.sim.substeps == 30
    assert c.layers.layers == 5 and c.layers.depth_tolerance == pytest.approx(0.05)
    assert c.layers.normal_cos == pytest.approx(0.3420201)
    assert c.layers.history == 3


def test_config_from_toml_json_and_set(tmp_path):
    toml = tmp_path / "c.toml"
    toml.write_text("[sim]\nsubsteps = 12\n[render]\nwidth = 320\nbackground = [0, 0, 0]\n")
    c = load_config(toml, ["layers.method=naive", "sim.layer_springs=false"])
    assert c.sim.substeps == 12 and c.render.width == 320 and c.render.background == (0.0, 0.0, 0.0)
    assert c.layers.method == "naive" and c.sim.layer_springs is False
    js = tmp_path / "c.json"
    js.write_text(json.dumps({"layers": {"layers": 4}}))
    assert load_config(js).layers.layers == 4


@pytest.mark.parametrize(
    "text, message",
    [("[nosuch]\na = 1\n", "unknown section"), ("[sim]\nsubsteps = 'many'\n", "expects int"), ("[sim\n", "cannot parse"),
     # the frame rate lives in one place (sim.dt); an old config's motion.fps says so
     ("[motion]\nfps = 30\n", r"motion.fps was removed: .*sim.dt = 1 / fps")],
)
def test_config_errors(tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(SplatwearError, match=message):
        load_config(path)


def test_cuda_request_without_cuda(capsys):
    import torch

    if torch.cuda.is_available():
        pytest.skip("CUDA present")
    assert main(["demo", "--device", "cuda"]) == 2
    assert "CUDA is not available" in capsys.readouterr().err


def test_only_the_cli_imports_the_cli():
    """The command imports the library (benchmarks included), never the other way round
    (``python -m splatwear``, ``__main__``, is the command)."""
    import ast
    from pathlib import Path

    import splatwear

    package = Path(splatwear.__file__).parent
    offenders = []
    for path in package.rglob("*.py"):
        if path.is_relative_to(package / "cli") or path.name == "__main__.py":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else [node.module or ""] if isinstance(node, ast.ImportFrom) else []
            offenders += [f"{path.relative_to(package)}: {n}" for n in names if n == "splatwear.cli" or n.startswith("splatwear.cli.")]
    assert offenders == []
