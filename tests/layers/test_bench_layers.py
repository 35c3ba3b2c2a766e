"""`splatwear bench layers` end to end on a tiny scene (the real numbers come from the command)."""

import pytest

from splatwear.bench import layers as bench
from splatwear.config import Config


def test_bench_layers_runs_and_reports(tmp_path):
    options = bench.LayersBenchOptions(
        device="cpu", part="all", seeds=1, cameras=2, triangles=3000, frames=1, resolutions=(32,), strategies=("kbuffer", "peel"),
        threads=None, layer_resolution=48, eval_resolution=64, gaussians=8000, scene="synthetic", png=str(tmp_path / "png"),
        sequence_frames=2, sequence_warmup=0,
    )
    result = bench.run(options, Config())
    assert set(result["methods"]) == set(bench.REPORTED)
    assert set(result["candidates"]) == set(bench.CANDIDATES)
    assert set(result["layouts"]) == {"A", "B", "C", "D", "E", "17"}
    for scores in list(result["methods"].values()) + list(result["candidates"].values()):
        assert 0.0 <= scores["leak"] <= 100.0 and 0.0 <= scores["hole"] <= 100.0 and 0.0 <= scores["spill"] <= 100.0
        assert "flicker" not in scores  # the synthetic set has no sequence
    assert result["methods"]["naive"]["hole"] == 0.0 and result["methods"]["naive"]["leak"] > 0.0
    assert result["methods"]["ours"]["leak"] < result["methods"]["naive"]["leak"]
    assert result["tuning"]["chosen"] in bench.CANDIDATES
    assert set(result["tuning"]["levelset_offsets"]) == set(bench.LEVELSETS)
    assert len(result["scenes"]) == 1 and set(result["scenes"][0]["methods"]) >= set(bench.REPORTED)
    assert set(result["ms"]) == {"rasterize", "resolve", "total"} and result["views"] == 18
    assert [row["strategy"] for row in result["cost"]] == ["kbuffer", "peel"]
    assert result["cost"][0]["bad_triangles"] == result["cost"][1]["bad_triangles"]
    assert result["extension_cost"]["ratio"] > 0.0
    assert len(result["pngs"]) == len(bench.REPORTED) + 1 and all((tmp_path / "png" / p.split("/")[-1]).is_file() for p in result["pngs"])
    text = bench.to_markdown(result)
    assert "| ours |" in text and "| kbuffer | 32² |" in text and "Triangle scoring" in text and "Held-out set" in text
    assert "flicker: not measured" in text
    assert set(result["mesh_scoring"]["methods"]) == set(result["methods"]) | set(result["candidates"]) | set(result["rig_variants"])
    assert set(result["rig_variants"]) == set(bench.RIG_VARIANTS) and "rig_cost" in result


def test_flicker_on_a_hand_made_sequence():
    """docs/design.md's flicker: % of pixels whose label changes between consecutive frames, minus the
    correct sequence's, in percentage points; a cut starts a new sequence."""
    import torch

    still = torch.zeros((4, 5), dtype=torch.int64)
    one = still.clone()
    one[0, 0] = 1  # 1 of 20 pixels
    three = still.clone()
    three[1, :3] = 2  # 3 of 20 pixels
    correct = [still, one, one]  # changes: 1/20, 0 → mean 2.5 %
    shown = [still, three, still]  # changes: 3/20, 3/20 → mean 15 %
    assert bench.flicker(shown, correct) == 12.5
    assert bench.flicker(correct, correct) == 0.0
    assert bench.flicker(correct, shown) == -12.5
    meter = bench.ChangeRate()
    meter.add(still)
    meter.add(three)
    meter.cut()
    meter.add(one)  # no pair across the cut
    assert meter.pairs == 1 and meter.rate == pytest.approx(0.15)


def test_bench_layers_options_from_the_command_line():
    import argparse

    from splatwear.errors import SplatwearError

    parser = argparse.ArgumentParser()
    bench.add_arguments(parser)
    options = bench.options_from_args(parser.parse_args(["--resolutions", "64,128", "--strategies", "peel", "--scene", "synthetic"]))
    assert options.resolutions == (64, 128) and options.strategies == ("peel",) and options.scene == "synthetic"
    assert bench.options_from_args(parser.parse_args([])) == bench.LayersBenchOptions()  # one set of defaults
    with pytest.raises(SplatwearError, match="--resolutions"):
        bench.options_from_args(parser.parse_args(["--resolutions", "64,x"]))


def test_bench_layers_sequence_part_takes_garment_files(tmp_path):
    """``--part sequence`` on an outfit given partly as a ``.garment`` path (as a captured or
    imported garment is): every ablation method and ours scored, the report names the file."""
    import argparse
    import dataclasses
    import os

    from splatwear.errors import SplatwearError
    from splatwear.garment import resolve_garment

    config = Config()
    path = str(resolve_garment("pigeons", "cpu", config.garment, config.body))
    parser = argparse.ArgumentParser()
    bench.add_arguments(parser)
    args = parser.parse_args(["--part", "sequence", "--sequence-garments", f"singlet,{path}", "--sequence-frames", "2", "--sequence-warmup", "0",
                              "--layer-resolution", "32", "--eval-resolution", "48", "--png", str(tmp_path)])
    options = bench.options_from_args(args)
    assert options.sequence_garments == ("singlet", path) and options.part == "sequence"
    result = bench.run(dataclasses.replace(options, device="cpu"), config)
    seq = result["sequence"]
    assert seq["garments"] == ["singlet", path] and seq["frames"] == 2 and len(seq["triangles"]) == 3
    assert set(seq["methods"]) == {"naive", "single_view_visible", "single_view_processed", "ours_paper", "ours"}
    for scores in seq["methods"].values():
        assert 0.0 <= scores["leak"] <= 100.0 and 0.0 <= scores["hole"] <= 100.0 and "flicker" in scores
    assert len(seq["pngs"]) == 6 and all(os.path.isfile(p) for p in seq["pngs"])
    text = bench.to_markdown(result)
    assert "singlet < pigeons.garment" in text and "| ours |" in text
    with pytest.raises(SplatwearError, match="--sequence-garments"):
        bench.run(bench.LayersBenchOptions(device="cpu", part="sequence", sequence_garments=("singlet",)), config)
