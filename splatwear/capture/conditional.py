"""Fit #2 (paper §3.2): Gaussians seeded on the fitted garment mesh and optimised with
conditional rendering.

Seeds: Poisson-disc samples of the mesh (:func:`~splatwear.garment.seeding.surface_gaussians`),
as many as area / ``fit2_spacing``², each taking the colour (all SH bands) of the nearest
fit-#1 Gaussian. Loss = the fit's photometric loss and scale regularisers
(:class:`~splatwear.capture.trainer.GaussianTrainer`) plus

- **surface**: mean (max(0, d − ``fit2_surface_margin``) / spacing)², d the distance of a mean
  to its nearest triangle (fur may stand off the mesh up to the margin for free; the Gaussians
  are not forced flat onto it);
- **opacity**: mean o (1 − o), towards opaque or gone;
- **size**: mean max(0, largest scale / (2 · spacing) − 1)².

**Conditional rendering**: for each training camera the triangle-id map of the garment mesh
with the avatar's mannequin as occluder (:func:`~splatwear.capture.mesh_render.rasterize_triangles`,
an exact z-buffer) gives the garment triangles visible from it; a Gaussian is drawn in that
view only when its nearest triangle (recomputed every ``fit2_rebind_every`` iterations) is
visible. So a Gaussian on the back of a tee never learns what the front views see through the
front layer, and the front must cover its triangles by itself — what the try-on needs, whose
layer resolution draws only the Gaussians of visible triangles. Held-out views are scored by the
same rule (:func:`scene_scores`): the mannequin stays in the scene as the occluder it was in the
capture, where the masked target is black. The final garment keeps every Gaussian. No density
control.
"""

from __future__ import annotations

import copy

import numpy as np
import torch
from scipy.spatial import cKDTree

from splatwear.capture.dataset import View
from splatwear.capture.mesh_render import rasterize_triangles
from splatwear.capture.metrics import psnr, ssim
from splatwear.capture.trainer import GaussianTrainer
from splatwear.config import CaptureBuildConfig, FitConfig, GarmentConfig, RenderConfig
from splatwear.core import Camera, closest_points_on_triangles
from splatwear.garment import bind_gaussians
from splatwear.garment.geometry import triangle_areas
from splatwear.splat import GaussianSet

__all__ = ["triangle_ids", "visible_triangles", "seed_on_mesh", "ConditionalTrainer", "fit2_config", "scene_scores"]


def triangle_ids(vertices: torch.Tensor, triangles: torch.Tensor, occluder: tuple[torch.Tensor, torch.Tensor] | None,
                 camera: Camera) -> torch.Tensor:  # fmt: skip
    """Triangle-id map (H, W) int64 of the garment mesh (V, 3) / (F, 3) seen by ``camera`` with
    the ``occluder`` mesh (vertices, triangles) in front of or behind it: a garment triangle id
    in [0, F), −1 for the occluder or nothing."""
    v, f = vertices.double().cpu(), triangles.long().cpu()
    n = len(f)
    if occluder is not None:
        ov, of = occluder
        v = torch.cat([v, ov.double().cpu()])
        f = torch.cat([f, of.long().cpu() + len(vertices)])
    ids = rasterize_triangles(v, f, camera.to("cpu"))
    return torch.where(ids < n, ids, torch.full_like(ids, -1))


def visible_triangles(vertices: torch.Tensor, triangles: torch.Tensor, occluder, camera: Camera) -> torch.Tensor:
    """(F,) bool: the garment triangle covers at least one pixel of ``camera`` (see :func:`triangle_ids`)."""
    return _drawn(triangle_ids(vertices, triangles, occluder, camera), len(triangles))


def _drawn(ids: torch.Tensor, count: int) -> torch.Tensor:
    """(count,) bool: the triangles whose id appears in the id map ``ids``."""
    seen = torch.zeros(count, dtype=torch.bool)
    seen[ids[ids >= 0].unique()] = True
    return seen


def seed_on_mesh(vertices: np.ndarray, triangles: np.ndarray, source: GaussianSet, config: CaptureBuildConfig,
                 garment: GarmentConfig | None = None) -> GaussianSet:  # fmt: skip
    """Poisson-disc Gaussians on the mesh (count = area / ``fit2_spacing``²) with the SH
    coefficients of the nearest ``source`` Gaussian (the fit-#1 result, same frame)."""
    from splatwear.garment.seeding import surface_gaussians

    garment = garment or GarmentConfig()
    area = float(triangle_areas(np.asarray(vertices, np.float64), np.asarray(triangles, np.int64)).sum())
    count = max(100, int(round(area / config.fit2_spacing**2)))
    grey = lambda p, n: np.full((len(p), 3), 0.5)  # noqa: E731 - colours come from the source below
    seeds, _ = surface_gaussians(vertices, triangles, count, grey, garment, seed=config.seed)
    _, nearest = cKDTree(source.means.double().cpu().numpy()).query(seeds.means.double().numpy())
    sh = source.sh.detach().cpu()[torch.from_numpy(nearest)].clone()
    logit = torch.full((len(seeds),), float(np.log(0.8 / 0.2)))
    return GaussianSet(seeds.means, seeds.quats, seeds.log_scales, logit, sh)


def fit2_config(fit: FitConfig, config: CaptureBuildConfig) -> FitConfig:
    """Fit #2's trainer settings: the fit's, with ``fit2_iterations``, no density control or
    opacity resets, and every SH band from the start (the seeds carry fit #1's)."""
    out = copy.deepcopy(fit)
    out.iterations = config.fit2_iterations
    out.densify_until_fraction = 0.0
    out.opacity_reset_every = 0
    out.sh_increase_every = 1
    out.seed = config.seed
    return out


class ConditionalTrainer(GaussianTrainer):
    """A :class:`GaussianTrainer` for fit #2 on the mesh (V, 3) / (F, 3) with the mannequin
    ``occluder`` (see the module docstring); ``conditional=False`` is the plain baseline."""

    def __init__(self, gaussians: GaussianSet, train: list[View], fit: FitConfig, extent: float, vertices: torch.Tensor,
                 triangles: torch.Tensor, occluder, config: CaptureBuildConfig, conditional: bool = True,
                 render: RenderConfig | None = None, device: str = "cpu", use_masks: bool = True):  # fmt: skip
        super().__init__(gaussians, train, fit, extent, render, device, use_masks)
        self.build = config
        self.conditional = conditional
        self.mesh_vertices = vertices.float().cpu()
        self.mesh_triangles = triangles.long().cpu()
        self.visible = {}
        if conditional:
            self.visible = {v.name: visible_triangles(self.mesh_vertices, self.mesh_triangles, occluder, v.camera).to(device) for v in train}
        self._rebind()

    def _rebind(self) -> None:
        self.nearest = bind_gaussians(self.mesh_vertices, self.mesh_triangles, self.params["means"].detach().cpu()).triangle.to(self.device)
        self._bound_at = self.iteration

    def opacities(self, view: View) -> torch.Tensor:
        opacity = torch.sigmoid(self.params["logit_opacities"])
        shown = self.visible.get(view.name)
        return opacity if shown is None else opacity * shown[self.nearest].to(opacity.dtype)

    def regularisation(self) -> torch.Tensor:
        c = self.build
        if self.iteration - self._bound_at >= c.fit2_rebind_every:
            self._rebind()
        p = self.params
        corners = self.mesh_vertices.to(self.device)[self.mesh_triangles.to(self.device)[self.nearest]]
        q, _ = closest_points_on_triangles(p["means"].detach(), corners[:, 0], corners[:, 1], corners[:, 2])
        d = (p["means"] - q).norm(dim=1)
        surface = (torch.relu(d - c.fit2_surface_margin) / c.fit2_spacing).pow(2).mean()
        o = torch.sigmoid(p["logit_opacities"])
        largest = torch.exp(p["log_scales"]).max(1).values
        size = torch.relu(largest / (2 * c.fit2_spacing) - 1).pow(2).mean()
        return c.weight_surface * surface + c.weight_opacity * (o * (1 - o)).mean() + c.weight_size * size


@torch.no_grad()
def scene_scores(trainer: "ConditionalTrainer", views: list[View], vertices: torch.Tensor, triangles: torch.Tensor,
                 occluder) -> dict:  # fmt: skip
    """Fit #2 scored on held-out ``views`` as the capture scene shows the garment: per view only
    the Gaussians whose nearest triangle (bound anew) is visible from it with the mannequin
    ``occluder`` in place are drawn (the rule fit #2 trains by and the try-on's layer resolution
    draws a garment by), on black, against the masked target. Returns

    - ``psnr`` (dB) and ``ssim``: whole image, mean over the views (as
      :meth:`GaussianTrainer.evaluate` averages them);
    - ``psnr_visible`` (dB): the pixels where a garment triangle is visible, pooled over the views
      (the paper's Fig. 11): a fit whose front leans on Gaussians of the back shows the backdrop
      through the front here.
    """
    if not views:
        return {"psnr": float("nan"), "ssim": float("nan"), "psnr_visible": float("nan")}
    trainer._rebind()
    bg = torch.zeros(3)
    whole, rendered, target = [], [], []
    for v in views:
        ids = triangle_ids(vertices, triangles, occluder, v.camera)
        shown = _drawn(ids, len(triangles)).to(trainer.nearest.device)[trainer.nearest]
        image, goal = trainer.render(v, bg, shown=shown)["rgb"].clamp(0, 1), trainer.target(v, bg)
        whole.append((psnr(image, goal), float(ssim(image, goal))))
        seen = (ids >= 0).to(image.device)
        rendered.append(image[seen])
        target.append(goal[seen])
    pixels = torch.cat(rendered)
    return {"psnr": float(np.mean([w[0] for w in whole])), "ssim": float(np.mean([w[1] for w in whole])),
            "psnr_visible": psnr(pixels, torch.cat(target)) if len(pixels) else float("nan")}  # fmt: skip
