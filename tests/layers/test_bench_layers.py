"""`splatwear bench layers` end to end on a tiny scene (the real numbers come from the command)."""

import argparse

from splatwear.bench import layers as bench
from splatwear.config import Config


def test_bench_layers_runs_and_reports(tmp_path):
    args = argparse.Namespace(
        device="cpu", part="all", seeds=1, cameras=2, triangles=3000, frames=1, resolutions="32", strategies="kbuffer,peel",
        threads=None, layer_resolution=48, eval_resolution=64, gaussians=8000, scene="synthetic", garments="", png=str(tmp_path / "png"),
    )
    result = bench.run(args, Config())
    assert set(result["methods"]) == {"naive", "single_view_visible", "single_view_processed", "ours", "ours_fall_through"}
    assert set(result["layouts"]) == {"A", "B", "C", "D", "E", "17"}
    for scores in result["methods"].values():
        assert 0.0 <= scores["leak"] <= 100.0 and 0.0 <= scores["hole"] <= 100.0
    assert result["methods"]["naive"]["hole"] == 0.0 and result["methods"]["naive"]["leak"] > 0.0
    assert result["methods"]["ours"]["leak"] < result["methods"]["naive"]["leak"]
    assert set(result["ms"]) == {"rasterize", "resolve", "total"} and result["views"] == 18
    assert [row["strategy"] for row in result["cost"]] == ["kbuffer", "peel"]
    assert result["cost"][0]["bad_triangles"] == result["cost"][1]["bad_triangles"]
    assert len(result["pngs"]) == 2 and all((tmp_path / "png" / p.split("/")[-1]).is_file() for p in result["pngs"])
    text = bench.to_markdown(result)
    assert "| ours |" in text and "| kbuffer | 32² |" in text and "Triangle scoring" in text
    assert set(result["mesh_scoring"]["methods"]) == set(result["methods"])
