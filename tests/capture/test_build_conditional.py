"""Conditional rendering: visible triangles from the id map, hidden Gaussians not drawn."""

from __future__ import annotations

import numpy as np
import torch

from splatwear.capture.conditional import ConditionalTrainer, fit2_config, seed_on_mesh, visible_triangles
from splatwear.capture.dataset import View
from splatwear.config import CaptureBuildConfig, FitConfig
from splatwear.core import Camera


def _two_sheets():
    """Two squares 1 m wide facing +z, at z = 0.5 (front) and z = 0 (back)."""
    v = torch.tensor([[-0.5, -0.5, 0.5], [0.5, -0.5, 0.5], [0.5, 0.5, 0.5], [-0.5, 0.5, 0.5],
                      [-0.5, -0.5, 0.0], [0.5, -0.5, 0.0], [0.5, 0.5, 0.0], [-0.5, 0.5, 0.0]])  # fmt: skip
    f = torch.tensor([[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7]])
    return v, f


def test_visible_triangles_with_and_without_an_occluder():
    v, f = _two_sheets()
    front = Camera.look_at((0, 0, 2.5), (0, 0, 0), 32, 32, fov_y_deg=20.0)
    back = Camera.look_at((0, 0, -2.5), (0, 0, 0), 32, 32, fov_y_deg=20.0)
    assert visible_triangles(v, f, None, front).tolist() == [True, True, False, False]
    assert visible_triangles(v, f, None, back).tolist() == [False, False, True, True]
    wall = (v[:4] + torch.tensor([0, 0, 0.3]), torch.tensor([[0, 1, 2], [0, 2, 3]]))
    assert not visible_triangles(v, f, wall, front).any()


def test_hidden_gaussians_are_not_drawn_and_get_no_gradient():
    v, f = _two_sheets()
    cam = Camera.look_at((0, 0, 2.5), (0, 0, 0), 24, 24, fov_y_deg=20.0)
    build = CaptureBuildConfig(fit2_spacing=0.05, fit2_iterations=2)
    from splatwear.splat import GaussianSet
    from splatwear.splat.sh import rgb_to_sh0

    source = GaussianSet(torch.zeros(1, 3), torch.tensor([[1.0, 0, 0, 0]]), torch.full((1, 3), -3.0), torch.zeros(1),
                         rgb_to_sh0(torch.tensor([[0.8, 0.2, 0.1]]))[:, None, :].repeat(1, 16, 1))  # fmt: skip
    seeds = seed_on_mesh(v.numpy().astype(np.float64), f.numpy(), source, build)
    assert 400 <= len(seeds) <= round(2.0 / 0.05**2)  # area / spacing² asked; Poisson-disc packing stops earlier
    view = View("v0", torch.full((24, 24, 3), 0.5), cam, torch.ones(24, 24))
    trainer = ConditionalTrainer(seeds, [view], fit2_config(FitConfig(), build), 2.0, v, f, None, build)
    shown = trainer.opacities(view) > 0
    on_back = seeds.means[:, 2] < 0.25
    assert 0 < int(on_back.sum()) < len(seeds)
    assert bool(shown[~on_back].all()) and not bool(shown[on_back].any())
    trainer.step()
    assert float(trainer.params["sh_dc"].grad[on_back].abs().max()) == 0.0
    assert float(trainer.params["sh_dc"].grad[~on_back].abs().max()) > 0.0
    plain = ConditionalTrainer(seeds, [view], fit2_config(FitConfig(), build), 2.0, v, f, None, build, conditional=False)
    assert bool((plain.opacities(view) > 0).all())


def _sheet_fit(v, f, view, build, colour, front_opacity: float, back_opacity: float, widen: float = 1.0) -> ConditionalTrainer:
    """Gaussians seeded on both sheets in ``colour``, their scales × e^``widen``, the front and
    back sheets' at the given opacities, as a trainer that draws them."""
    from splatwear.splat import GaussianSet
    from splatwear.splat.sh import rgb_to_sh0

    source = GaussianSet(torch.zeros(1, 3), torch.tensor([[1.0, 0, 0, 0]]), torch.full((1, 3), -3.0), torch.zeros(1),
                         rgb_to_sh0(colour[None])[:, None, :].repeat(1, 16, 1))  # fmt: skip
    seeds = seed_on_mesh(v.numpy().astype(np.float64), f.numpy(), source, build)
    on_back = seeds.means[:, 2] < 0.25
    logit = torch.where(on_back, torch.logit(torch.tensor(back_opacity)), torch.logit(torch.tensor(front_opacity)))
    scaled = GaussianSet(seeds.means, seeds.quats, seeds.log_scales + widen, logit, seeds.sh)
    return ConditionalTrainer(scaled, [view], fit2_config(FitConfig(), build), 2.0, v, f, None, build, conditional=False)


def test_scene_scores_draw_only_the_gaussians_of_visible_triangles():
    """The Fig. 11 failure: a front sheet left transparent while the back sheet's Gaussians paint
    what the front camera sees looks right when every Gaussian is drawn, and shows the backdrop
    once only the visible triangles' Gaussians are (as the try-on draws them)."""
    from splatwear.capture.conditional import scene_scores

    v, f = _two_sheets()
    cam = Camera.look_at((0, 0, 2.5), (0, 0, 0), 24, 24, fov_y_deg=20.0)
    build = CaptureBuildConfig(fit2_spacing=0.08)
    colour = torch.tensor([0.8, 0.2, 0.1])
    view = View("held", colour.expand(24, 24, 3).clone(), cam, torch.ones(24, 24))
    leaning = _sheet_fit(v, f, view, build, colour, 1e-4, 0.999)  # the front leans on the back (wide: each sheet covers)
    covering = _sheet_fit(v, f, view, build, colour, 0.999, 0.999)  # the front covers its triangles
    assert leaning.evaluate([view])[0] > 25.0 and covering.evaluate([view])[0] > 25.0  # every Gaussian drawn: both look right
    assert scene_scores(covering, [view], v, f, None)["psnr_visible"] > 25.0
    assert scene_scores(leaning, [view], v, f, None)["psnr_visible"] < 10.0
    assert scene_scores(leaning, [view], v, f, None)["psnr"] < 10.0  # the whole image is the sheet here


def test_scene_scores_keep_the_mannequin_in_the_held_out_view():
    """Where the mannequin hides the garment the masked target is black; a fit that draws only
    the triangles a camera sees (as fit #2 trains) is scored with the mannequin in its place, so
    garment painted behind it does not count against it, and the visible pixels score as before."""
    from splatwear.capture.conditional import scene_scores, triangle_ids

    v, f = _two_sheets()
    cam = Camera.look_at((0, 0, 2.5), (0, 0, 0), 24, 24, fov_y_deg=20.0)
    build = CaptureBuildConfig(fit2_spacing=0.04)
    colour = torch.tensor([0.8, 0.2, 0.1])
    occluder = (torch.tensor([[-0.6, -0.62, 0.51], [0.62, 0.6, 0.51], [-0.6, 0.6, 0.51]]), torch.tensor([[0, 1, 2]]))  # hides triangle 1
    seen = triangle_ids(v, f, occluder, cam) >= 0
    assert 0.2 < float(seen.float().mean()) < 0.6
    view = View("held", colour * seen[..., None].float(), cam, seen.float())
    fit = _sheet_fit(v, f, view, build, colour, 0.999, 0.999, widen=0.0)  # garment everywhere, behind the mannequin too
    everything = fit.evaluate([view])[0]
    scene = scene_scores(fit, [view], v, f, occluder)
    assert everything < 12.0, everything
    assert scene["psnr"] > everything + 5.0, (scene, everything)  # 15.8 vs 9.2 dB: what is left spills over the diagonal
    assert scene["psnr_visible"] > 25.0, scene
