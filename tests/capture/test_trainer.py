"""The Gaussian trainer on a tiny dataset rendered from known Gaussians (fast), density control,
checkpoint/resume and the outputs of ``fit``."""

from __future__ import annotations

import json
import math

import pytest
import torch

from splatwear.capture import PosedImages, View
from splatwear.capture.trainer import GaussianTrainer, fit, initial_gaussians, scene_extent
from splatwear.config import CaptureConfig, FitConfig
from splatwear.core import Camera
from splatwear.errors import InputError, SplatwearError
from splatwear.splat import rasterize, read_ply

W, H = 32, 24


@pytest.fixture(scope="module")
def tiny_dataset() -> PosedImages:
    gen = torch.Generator().manual_seed(0)
    n = 40
    means = torch.randn(n, 3, generator=gen) * 0.15
    quats = torch.randn(n, 4, generator=gen)
    scales = 0.03 + 0.04 * torch.rand(n, 3, generator=gen)
    opac = 0.6 + 0.4 * torch.rand(n, generator=gen)
    sh = torch.zeros(n, 1, 3)
    sh[:, 0] = (torch.rand(n, 3, generator=gen) - 0.5) / 0.2821
    views = []
    for i in range(12):
        a = 2 * math.pi * i / 12
        cam = Camera.look_at((1.2 * math.sin(a), 0.3 * math.cos(3 * a), 1.2 * math.cos(a)), (0, 0, 0), W, H, fov_y_deg=45)
        out = rasterize(means, quats, scales, opac, sh, **cam.rasterizer_args())
        views.append(View(f"v{i}", out["rgb"], cam, out["alpha"]))
    points = means + 0.02 * torch.randn(n, 3, generator=gen)
    return PosedImages(views, points, torch.full((n, 3), 0.5), "tiny")


def small_config(**kw) -> FitConfig:
    base = dict(iterations=120, densify_from=30, densify_every=30, eval_every=40, checkpoint_every=0, sh_degree=1,
                sh_increase_every=60, opacity_reset_every=100000, max_gaussians=400, densify_grad_threshold=1e-5)  # fmt: skip
    base.update(kw)
    return FitConfig(**base)


def test_fit_improves_heldout_psnr_and_writes_its_outputs(tiny_dataset, tmp_path):
    config = small_config(iterations=200, eval_every=50)
    train, test = tiny_dataset.split(8)
    _, extent = scene_extent(train)
    start = GaussianTrainer(initial_gaussians(tiny_dataset, train, config, extent, True), train, config, extent)
    before = start.evaluate(test)[0]
    result = fit(tiny_dataset, tmp_path / "fit", config, CaptureConfig(holdout_every=8), show_progress=False)
    assert result["psnr_garment_heldout"] < result["psnr_heldout"]  # the empty background is the easy part
    assert result["iterations"] == 200 and result["heldout_views"] == 2
    assert result["psnr_heldout"] > before + 3.0, (before, result["psnr_heldout"])
    assert result["gaussians"] > len(tiny_dataset.points)  # density control added Gaussians
    assert result["gaussians"] <= config.max_gaussians
    for name in ("gaussians.ply", "curve.png", "heldout.png", "fit.json", "checkpoint.pt"):
        assert (tmp_path / "fit" / name).is_file(), name
    assert len(read_ply(tmp_path / "fit" / "gaussians.ply")) == result["gaussians"]
    curve = json.loads((tmp_path / "fit" / "fit.json").read_text())["curve"]
    assert [c["iteration"] for c in curve] == [50, 100, 150, 200]
    with pytest.raises(SplatwearError, match="not empty: pass --resume .* or --overwrite"):
        fit(tiny_dataset, tmp_path / "fit", config, show_progress=False)


def test_resume_continues_exactly(tiny_dataset, tmp_path):
    straight = fit(tiny_dataset, tmp_path / "a", small_config(iterations=90), show_progress=False)
    paused = fit(tiny_dataset, tmp_path / "b", small_config(iterations=90), stop_after=45, show_progress=False)
    assert paused["iterations"] == 45
    resumed = fit(tiny_dataset, tmp_path / "b", small_config(iterations=90), resume=True, show_progress=False)
    assert resumed["iterations"] == 90 and resumed["gaussians"] == straight["gaussians"]
    a, b = read_ply(tmp_path / "a" / "gaussians.ply"), read_ply(tmp_path / "b" / "gaussians.ply")
    assert torch.allclose(a.means, b.means, atol=1e-6) and torch.allclose(a.sh, b.sh, atol=1e-6)
    with pytest.raises(InputError, match="no checkpoint"):
        fit(tiny_dataset, tmp_path / "c", small_config(), resume=True, show_progress=False)


def test_resume_refuses_another_datasets_checkpoint_and_overwrite_replaces_it(tiny_dataset, tmp_path):
    first = fit(tiny_dataset, tmp_path / "f", small_config(iterations=20), stop_after=10, show_progress=False)
    other = PosedImages([View(v.name, v.image.flip(1), v.camera, v.mask.flip(1)) for v in tiny_dataset.views], tiny_dataset.points,
                        tiny_dataset.point_colours)  # fmt: skip
    with pytest.raises(SplatwearError, match="trained on another dataset"):
        fit(other, tmp_path / "f", small_config(iterations=20), resume=True, show_progress=False)
    assert json.loads((tmp_path / "f" / "fit.json").read_text())["key"] == first["key"] == tiny_dataset.digest()
    replaced = fit(other, tmp_path / "f", small_config(iterations=20), overwrite=True, show_progress=False)
    assert replaced["key"] == other.digest() != first["key"] and replaced["iterations"] == 20
    assert json.loads((tmp_path / "f" / "fit.json").read_text())["key"] == other.digest()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f"]  # trained beside it, swapped in, nothing left over
    user = tmp_path / "photos"
    user.mkdir()
    (user / "holiday.jpg").write_bytes(b"mine")
    with pytest.raises(SplatwearError, match="not made by splatwear"):
        fit(other, user, small_config(iterations=20), overwrite=True, show_progress=False)
    assert [p.name for p in user.iterdir()] == ["holiday.jpg"]


def test_density_control_clones_splits_prunes_within_budget(tiny_dataset):
    config = small_config(max_gaussians=60)
    train = tiny_dataset.views
    _, extent = scene_extent(train)
    g = initial_gaussians(tiny_dataset, train, config, extent, False)
    trainer = GaussianTrainer(g, train, config, extent)
    for _ in range(3):
        trainer.step()  # Adam has state to carry over
    n = trainer.num_gaussians
    scales = torch.exp(trainer.params["log_scales"].detach()).max(1).values
    order = scales.argsort()
    trainer.config.percent_dense = float(scales[order[n // 2]]) / extent  # half clone, half split
    trainer.grad_accum[:] = 0
    trainer.grad_count[:] = 1
    small, large = order[:4], order[-2:]
    trainer.grad_accum[small[:3]] = 1.0
    trainer.grad_accum[large[:2]] = 1.0
    with torch.no_grad():
        trainer.params["logit_opacities"][small[3]] = -10.0  # to be pruned
    trainer.densify_and_prune()
    assert trainer.num_gaussians == n + 3 + 2 - 1
    for group in trainer.optimizer.param_groups:
        param = group["params"][0]
        assert param is trainer.params[group["name"]] and len(param) == trainer.num_gaussians
        assert trainer.optimizer.state[param]["exp_avg"].shape == param.shape
    trainer.grad_accum[:] = 1.0
    trainer.grad_count[:] = 1
    trainer.densify_and_prune()
    assert trainer.num_gaussians == config.max_gaussians  # the budget caps growth
    trainer.grad_accum[:] = 0
    trainer.max_radii[:2] = config.prune_screen_radius + 1  # too large on screen
    trainer.config.prune_world_scale = 1e9  # (this check is about the screen radius only)
    trainer.densify_and_prune(prune_big=True)
    assert trainer.num_gaussians == config.max_gaussians - 2
    trainer.step()  # still trains after the surgery


def test_volume_initialisation_fills_the_visual_hull(tiny_dataset):
    from splatwear.capture.trainer import inside_masks
    from splatwear.errors import SplatwearError

    views = tiny_dataset.views
    _, extent = scene_extent(views)
    g = initial_gaussians(tiny_dataset, views, small_config(init="volume", init_gaussians=300), extent, True)
    assert len(g) == 300 and bool(inside_masks(g.means, views).all())
    assert float(g.means.norm(dim=1).max()) < 0.8  # around the scene (|means| ~ 0.15 m), not the cameras (1.2 m)
    bare = PosedImages(views)
    with pytest.raises(SplatwearError, match="no points"):
        initial_gaussians(bare, views, small_config(init="points"), extent, True)
