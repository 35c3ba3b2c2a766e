"""Fit 3D Gaussians to a posed-image dataset (3DGS optimisation on the Warp rasterizer).

Loss per iteration (one training view): (1 − w)·L1 + w·(1 − SSIM) against the image (with
masks: image·mask + background·(1 − mask)), plus the scale regularisers
λ₁·mean‖max S − min S‖ + λ₂·mean‖S − med S‖ (scales in scene extents). Adam; the means'
learning rate decays exponentially; SH degree grows on a schedule; adaptive density control
(clone / split by the mean NDC gradient of the projected centre, prune by opacity and size,
periodic opacity reset) under a Gaussian budget. Details: ``docs/capture.md``.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np
import torch

from splatwear.capture.dataset import PosedImages, View, load_dataset
from splatwear.capture.images import write_image
from splatwear.capture.metrics import psnr, ssim
from splatwear.config import CaptureConfig, FitConfig, RenderConfig
from splatwear.errors import InputError, SplatwearError
from splatwear.outputs import MARKER, atomic_file, check_not_input, check_output_folder, discard_temp, is_ours, mark, replace_folder, temp_folder
from splatwear.core import quat_to_matrix as quat_to_rotmat
from splatwear.splat import GaussianSet, Rasterizer, ScreenStats, num_sh_coeffs, rgb_to_sh0

__all__ = ["GaussianTrainer", "fit", "initial_gaussians", "scene_extent", "inside_masks"]

_PARAMS = ("means", "quats", "log_scales", "logit_opacities", "sh_dc", "sh_rest")


def scene_extent(views: list[View]) -> tuple[torch.Tensor, float]:
    """(centre (3,), radius) of the camera centres, radius × 1.1 (3DGS's "cameras extent")."""
    centres = torch.stack([v.camera.centre.double().cpu() for v in views])
    centre = centres.mean(0)
    return centre.float(), float((centres - centre).norm(dim=1).max()) * 1.1


def _axes_meeting_point(views: list[View]) -> torch.Tensor:
    """Least-squares point closest to every camera's optical axis (what an orbit looks at)."""
    a = torch.zeros(3, 3, dtype=torch.float64)
    b = torch.zeros(3, dtype=torch.float64)
    for v in views:
        d = v.camera.viewmat[2, :3].double().cpu()
        p = torch.eye(3, dtype=torch.float64) - torch.outer(d, d)
        a += p
        b += p @ v.camera.centre.double().cpu()
    return torch.linalg.solve(a, b).float()


def inside_masks(points: torch.Tensor, views: list[View], fraction: float = 0.8) -> torch.Tensor:
    """(N,) bool: the point lands inside the mask (> 0.5) of at least ``fraction`` of the views
    that see it (a visual-hull test); all True for views without masks."""
    votes = torch.zeros(len(points))
    seen = torch.zeros(len(points))
    for v in views:
        if v.mask is None:
            continue
        uv, z = v.camera.project(points)
        col, row = uv[:, 0].floor().long(), uv[:, 1].floor().long()
        ok = (z > 0) & (col >= 0) & (col < v.camera.width) & (row >= 0) & (row < v.camera.height)
        hit = torch.zeros(len(points), dtype=torch.bool)
        hit[ok] = v.mask[row[ok], col[ok]] > 0.5
        votes += hit.float()
        seen += ok.float()
    return (seen == 0) | (votes >= fraction * seen.clamp(min=1))


def initial_gaussians(data: PosedImages, views: list[View], config: FitConfig, extent: float, use_masks: bool) -> GaussianSet:
    """Initial Gaussians: the dataset's SfM points (``init = points``, or ``auto`` when it has
    them), or ``init_gaussians`` uniform samples in a cube around the point the cameras look
    at (half side ½ the mean camera distance), kept inside the masks' visual hull (inside the mask
    in ``init_hull_fraction`` of the views that see them). Scales = mean
    distance to the 3 nearest neighbours, opacity ``init_opacity``, grey or SfM colour."""
    gen = torch.Generator().manual_seed(config.seed)
    mode = config.init
    if mode not in ("auto", "points", "volume"):
        raise SplatwearError(f"fit.init must be auto, points or volume, got {mode!r}")
    if mode == "points" and data.points is None:
        raise SplatwearError("fit.init = points but the dataset has no points (use volume)")
    has_masks = use_masks and all(v.mask is not None for v in views)
    if mode in ("auto", "points") and data.points is not None:
        points, colours = data.points.float(), data.point_colours
        if has_masks:
            keep = inside_masks(points, views, config.init_hull_fraction)
            points, colours = points[keep], None if colours is None else colours[keep]
    else:
        centre = _axes_meeting_point(views)
        half = 0.5 * float(torch.stack([(v.camera.centre.cpu() - centre).norm() for v in views]).mean())
        found = []
        for _ in range(20):  # draw until enough samples fall inside the hull
            cand = centre + (torch.rand(20 * config.init_gaussians, 3, generator=gen) * 2 - 1) * half
            found.append(cand[inside_masks(cand, views, config.init_hull_fraction)] if has_masks else cand)
            if sum(len(f) for f in found) >= config.init_gaussians:
                break
        points, colours = torch.cat(found)[: config.init_gaussians], None
    if len(points) < 4:
        raise SplatwearError(f"initialisation found only {len(points)} points inside the masks: check the cameras and masks")
    n = len(points)
    knn = torch.cat([_knn_distance(points, chunk, min(3, n - 1)) for chunk in torch.arange(n).split(2048)]).clamp(min=1e-4 * extent)
    colours = torch.full((n, 3), 0.5) if colours is None else colours.float()
    sh = torch.zeros(n, num_sh_coeffs(config.sh_degree), 3)
    sh[:, 0] = rgb_to_sh0(colours)
    quats = torch.zeros(n, 4)
    quats[:, 0] = 1.0
    logit = torch.full((n,), math.log(config.init_opacity / (1 - config.init_opacity)))
    return GaussianSet(points, quats, knn.log()[:, None].expand(n, 3).clone(), logit, sh)


def _knn_distance(points: torch.Tensor, rows: torch.Tensor, k: int) -> torch.Tensor:
    """Mean distance of ``points[rows]`` to their k nearest other points."""
    d = torch.cdist(points[rows], points)
    d[torch.arange(len(rows)), rows] = float("inf")
    return d.topk(k, largest=False).values.mean(1)


class GaussianTrainer:
    """Optimises a :class:`GaussianSet` against training views (see the module docstring)."""

    def __init__(self, gaussians: GaussianSet, train: list[View], config: FitConfig, extent: float,
                 render: RenderConfig | None = None, device: str = "cpu", use_masks: bool = True):  # fmt: skip
        self.config, self.extent, self.device = config, extent, device
        self.train = train
        self.use_masks = use_masks and all(v.mask is not None for v in train)
        self.rasterizer = Rasterizer(device, render or RenderConfig())
        self.rng = np.random.default_rng(config.seed)
        self.torch_rng = torch.Generator().manual_seed(config.seed)
        self.iteration = 0
        self._set_params(gaussians)
        self.optimizer = torch.optim.Adam(
            [{"params": [self.params[name]], "lr": self._base_lr(name), "name": name} for name in _PARAMS], eps=1e-15
        )
        self._reset_stats()

    # ------------------------------------------------------------------ parameters
    def _base_lr(self, name: str) -> float:
        c = self.config
        return {"means": c.lr_means * self.extent, "quats": c.lr_quats, "log_scales": c.lr_scales,
                "logit_opacities": c.lr_opacity, "sh_dc": c.lr_sh_dc, "sh_rest": c.lr_sh_rest}[name]  # fmt: skip

    def _set_params(self, g: GaussianSet) -> None:
        values = {"means": g.means, "quats": g.quats, "log_scales": g.log_scales, "logit_opacities": g.logit_opacities,
                  "sh_dc": g.sh[:, :1], "sh_rest": g.sh[:, 1:]}  # fmt: skip
        self.params = {k: v.detach().to(self.device).clone().contiguous().requires_grad_(True) for k, v in values.items()}

    def gaussians(self) -> GaussianSet:
        p = self.params
        sh = torch.cat([p["sh_dc"], p["sh_rest"]], 1)
        quats = torch.nn.functional.normalize(p["quats"].detach(), dim=1)
        return GaussianSet(p["means"].detach(), quats, p["log_scales"].detach(), p["logit_opacities"].detach(), sh.detach())

    @property
    def num_gaussians(self) -> int:
        return int(self.params["means"].shape[0])

    def sh_degree(self) -> int:
        c = self.config
        return min(c.sh_degree, self.iteration // max(1, c.sh_increase_every))

    def _reset_stats(self) -> None:
        n = self.num_gaussians
        self.grad_accum = torch.zeros(n, device=self.device)
        self.grad_count = torch.zeros(n, device=self.device)
        self.max_radii = torch.zeros(n, device=self.device)

    # ------------------------------------------------------------------ rendering
    def opacities(self, view: View) -> torch.Tensor:
        """Opacities (N,) the render of ``view`` uses (a subclass may hide Gaussians per view)."""
        return torch.sigmoid(self.params["logit_opacities"])

    def regularisation(self) -> torch.Tensor | float:
        """Extra loss terms added to every step (none here; a subclass adds its own)."""
        return 0.0

    def render(self, view: View, background=(0.0, 0.0, 0.0), stats: ScreenStats | None = None, sh_degree: int | None = None,
               shown: torch.Tensor | None = None) -> dict:  # fmt: skip
        """Render of ``view``; with ``shown`` ((N,) bool) only those Gaussians are drawn."""
        p = self.params
        sh = torch.cat([p["sh_dc"], p["sh_rest"]], 1)
        opacity = self.opacities(view) if shown is None else self.opacities(view) * shown.to(self.device, torch.float32)
        return self.rasterizer.rasterize(
            p["means"], p["quats"], torch.exp(p["log_scales"]), opacity, sh,
            **view.camera.rasterizer_args(), sh_degree=self.sh_degree() if sh_degree is None else sh_degree,
            background=background, stats=stats,
        )  # fmt: skip

    def target(self, view: View, background: torch.Tensor) -> torch.Tensor:
        """The image the fit should reproduce: masked onto ``background`` when using masks."""
        if not self.use_masks:
            return view.image
        m = view.mask[..., None]
        return view.image * m + background * (1 - m)

    # ------------------------------------------------------------------ one step
    def step(self) -> tuple[float, float]:
        """One Adam step on a random training view; returns (loss, PSNR of that view)."""
        c = self.config
        self._update_lr()
        view = self.train[int(self.rng.integers(len(self.train)))]
        bg = torch.rand(3, generator=self.torch_rng) if c.background == "random" else torch.zeros(3)
        stats = ScreenStats()
        out = self.render(view, bg, stats)
        target = self.target(view, bg)
        l1 = (out["rgb"] - target).abs().mean()
        loss = (1 - c.ssim_weight) * l1 + c.ssim_weight * (1 - ssim(out["rgb"], target))
        scales = torch.exp(self.params["log_scales"]) / self.extent
        if c.scale_spread_weight:
            loss = loss + c.scale_spread_weight * (scales.max(1).values - scales.min(1).values).mean()
        if c.scale_median_weight:
            loss = loss + c.scale_median_weight * (scales - scales.median(1, keepdim=True).values).abs().mean()
        loss = loss + self.regularisation()
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        self.optimizer.step()
        with torch.no_grad():
            self._accumulate(stats, view)
            self.iteration += 1
            self._density_control()
        return float(loss.detach()), psnr(out["rgb"].detach().clamp(0, 1), target)

    def _update_lr(self) -> None:
        c = self.config
        t = min(1.0, self.iteration / max(1, c.iterations))
        lr = math.exp((1 - t) * math.log(c.lr_means * self.extent) + t * math.log(c.lr_means_final * self.extent))
        for group in self.optimizer.param_groups:
            if group["name"] == "means":
                group["lr"] = lr

    def _accumulate(self, stats: ScreenStats, view: View) -> None:
        if stats.means2d_grad is None:
            return
        ndc = stats.means2d_grad * torch.tensor([0.5 * view.camera.width, 0.5 * view.camera.height], device=self.device)
        vis = stats.visible
        self.grad_accum[vis] += ndc[vis].norm(dim=1)
        self.grad_count[vis] += 1
        self.max_radii[vis] = torch.maximum(self.max_radii[vis], stats.radii[vis])

    # ------------------------------------------------------------------ density control
    def _density_control(self) -> None:
        c, it = self.config, self.iteration
        until = int(c.densify_until_fraction * c.iterations)
        if c.densify_from <= it <= until and it % c.densify_every == 0:
            self.densify_and_prune(prune_big=it > c.opacity_reset_every)
        if c.opacity_reset_every and it % c.opacity_reset_every == 0 and it <= until:
            cap = math.log(0.01 / 0.99)
            self._replace(torch.arange(self.num_gaussians), {}, {"logit_opacities": self.params["logit_opacities"].clamp(max=cap)})

    def densify_and_prune(self, prune_big: bool = False) -> None:
        """Clone small Gaussians and split large ones whose mean NDC gradient is at least the
        threshold (the largest gradients first while the budget allows), then prune
        transparent ones and, with ``prune_big``, those too large in the world or on screen."""
        c, p = self.config, self.params
        grads = self.grad_accum / self.grad_count.clamp(min=1)
        big = torch.exp(p["log_scales"]).max(1).values > c.percent_dense * self.extent
        candidates = torch.nonzero(grads >= c.densify_grad_threshold).squeeze(1)
        room = c.max_gaussians - self.num_gaussians
        if len(candidates) and room > 0:
            # Largest gradients first; a clone or a split (two replace one) adds one Gaussian each.
            order = candidates[grads[candidates].argsort(descending=True)][:room]
            clone, split = order[~big[order]], order[big[order]]
            new = {k: v[clone] for k, v in p.items()}
            std = torch.exp(p["log_scales"][split])
            noise = torch.randn(std.shape, generator=self.torch_rng).to(self.device)
            offsets = (quat_to_rotmat(p["quats"][split]) @ (noise * std)[..., None])[..., 0]
            halves = []
            for sign in (1.0, -1.0):
                h = {k: v[split] for k, v in p.items()}
                h["means"] = h["means"] + sign * offsets
                h["log_scales"] = h["log_scales"] - math.log(1.6)
                halves.append(h)
            keep = torch.ones(self.num_gaussians, dtype=torch.bool, device=self.device)
            keep[split] = False
            appended = {k: torch.cat([new[k], halves[0][k], halves[1][k]]) for k in p}
            self._replace(torch.nonzero(keep).squeeze(1), appended)
        opac = torch.sigmoid(self.params["logit_opacities"])
        prune = opac < c.prune_opacity
        if prune_big:
            prune |= torch.exp(self.params["log_scales"]).max(1).values > c.prune_world_scale * self.extent
            prune |= self.max_radii > c.prune_screen_radius
        if prune.any() and (~prune).sum() >= 1:
            self._replace(torch.nonzero(~prune).squeeze(1), {})
        self._reset_stats()

    def _replace(self, keep: torch.Tensor, appended: dict, overwrite: dict | None = None) -> None:
        """New parameters = old[keep] ++ appended (or ``overwrite`` values, same count), with
        Adam's moments carried over for kept entries and zero for new or overwritten ones."""
        old_stats = (self.grad_accum, self.grad_count, self.max_radii)
        for group in self.optimizer.param_groups:
            name = group["name"]
            old = group["params"][0]
            state = self.optimizer.state.pop(old, None)
            if overwrite and name in overwrite:
                value = overwrite[name].detach().clone()
                if state:
                    state["exp_avg"].zero_()
                    state["exp_avg_sq"].zero_()
            else:
                extra = appended.get(name)
                value = old.detach()[keep]
                if extra is not None and len(extra):
                    value = torch.cat([value, extra.detach()])
                if state:
                    pad = 0 if extra is None else len(extra)
                    for key in ("exp_avg", "exp_avg_sq"):
                        moment = state[key][keep]
                        state[key] = torch.cat([moment, torch.zeros(pad, *moment.shape[1:], device=moment.device)])
            param = value.contiguous().requires_grad_(True)
            group["params"][0] = param
            if state:
                self.optimizer.state[param] = state
            self.params[name] = param
        if not overwrite:
            pad = self.num_gaussians - len(keep)
            grow = [torch.cat([s[keep], torch.zeros(pad, device=self.device)]) for s in old_stats]
            self.grad_accum, self.grad_count, self.max_radii = grow

    # ------------------------------------------------------------------ evaluation and state
    @torch.no_grad()
    def evaluate(self, views: list[View]) -> tuple[float, float, float]:
        """Mean PSNR (dB) and SSIM over ``views`` on a black background (masked targets), and the
        PSNR over the garment's pixels only (mask > 0; NaN without masks)."""
        if not views:
            return float("nan"), float("nan"), float("nan")
        bg = torch.zeros(3)
        scores = []
        for v in views:
            image, target = self.render(v, bg)["rgb"].clamp(0, 1), self.target(v, bg)
            inside = float("nan")
            if self.use_masks and bool((v.mask > 0).any()):
                inside = psnr(image[v.mask > 0], target[v.mask > 0])
            scores.append((psnr(image, target), float(ssim(image, target)), inside))
        return tuple(float(np.mean([s[i] for s in scores])) for i in range(3))

    def state_dict(self) -> dict:
        return {"iteration": self.iteration, "params": {k: v.detach() for k, v in self.params.items()},
                "optimizer": self.optimizer.state_dict(), "stats": (self.grad_accum, self.grad_count, self.max_radii),
                "rng": self.rng.bit_generator.state, "torch_rng": self.torch_rng.get_state()}  # fmt: skip

    def load_state_dict(self, state: dict) -> None:
        self.iteration = int(state["iteration"])
        for group in self.optimizer.param_groups:
            self.optimizer.state.pop(group["params"][0], None)
        p = state["params"]
        self.params = {k: p[k].to(self.device).clone().requires_grad_(True) for k in _PARAMS}
        for group in self.optimizer.param_groups:
            group["params"][0] = self.params[group["name"]]
        self.optimizer.load_state_dict(state["optimizer"])
        self.grad_accum, self.grad_count, self.max_radii = state["stats"]
        self.rng.bit_generator.state = state["rng"]
        self.torch_rng.set_state(state["torch_rng"])


def _atomic_save(obj, path: Path) -> None:
    with atomic_file(path) as tmp:
        torch.save(obj, tmp)


def _check_fit_output(out: Path, data, resume: bool, overwrite: bool) -> None:
    """The rule of :mod:`splatwear.outputs` for a fit folder, before anything is loaded."""
    inputs = [] if isinstance(data, PosedImages) else [data]
    if resume and overwrite:
        raise SplatwearError("give --resume or --overwrite, not both")
    if resume:
        if not (out / "checkpoint.pt").is_file():
            raise InputError(out / "checkpoint.pt", "no checkpoint to resume from")
        if not is_ours(out, "fit"):
            raise SplatwearError(f"{out} was not made by splatwear fit (no {MARKER} of a fit in it): cannot resume there")
        check_not_input(out, inputs)
        return
    if out.is_dir() and any(out.iterdir()) and not overwrite:
        raise SplatwearError(f"--out {out} exists and is not empty: pass --resume to continue its fit or --overwrite to replace it")
    check_output_folder(out, "fit", overwrite, inputs)


def _resume_state(out: Path, key: str) -> dict:
    """The checkpoint of the fit in ``out``, refused when it was trained on another dataset."""
    state = torch.load(out / "checkpoint.pt", weights_only=False)
    if state.get("key") != key:
        raise SplatwearError(f"{out / 'checkpoint.pt'} was trained on another dataset (or the same one changed): "
                             "resume with the dataset it was made from, or pass --overwrite to start over")  # fmt: skip
    return state


def fit(data: str | Path | PosedImages, out: str | Path, config: FitConfig | None = None, capture: CaptureConfig | None = None,
        render: RenderConfig | None = None, device: str = "cpu", resume: bool = False, overwrite: bool = False,
        stop_after: int | None = None, show_progress: bool | None = None, key: str | None = None) -> dict:  # fmt: skip
    """Train on ``data`` (a path or a loaded dataset) and write into ``out``: ``gaussians.ply``,
    ``curve.png`` (loss and held-out PSNR), ``heldout.png`` (ground truth above renders),
    ``fit.json`` (the summary returned) and ``checkpoint.pt`` (for ``resume``), marked as a
    splatwear ``fit`` with ``key`` (default: the dataset's :meth:`~PosedImages.digest`); a resumed
    checkpoint must carry the same key. An existing ``out`` is replaced only with ``overwrite``
    (trained beside it and swapped in at the end, see :mod:`splatwear.outputs`).
    ``stop_after`` pauses at that iteration (the schedules still follow ``config.iterations``)."""
    config, capture = config or FitConfig(), capture or CaptureConfig()
    render = render or RenderConfig(background=(0.0, 0.0, 0.0))
    out = Path(out)
    _check_fit_output(out, data, resume, overwrite)
    if config.background not in ("black", "random"):
        raise SplatwearError(f"fit.background must be black or random, got {config.background!r}")
    if config.iterations < 1 or config.max_minutes < 0:
        raise SplatwearError(f"fit.iterations must be ≥ 1 and fit.max_minutes ≥ 0, got {config.iterations} and {config.max_minutes}")
    if config.torch_threads:
        torch.set_num_threads(config.torch_threads)
    dataset = data if isinstance(data, PosedImages) else load_dataset(data, capture)
    key = key or dataset.digest()
    state = _resume_state(out, key) if resume else None
    replacing = out.is_dir() and any(out.iterdir()) and not resume
    target = temp_folder(out) if replacing else out
    try:
        target.mkdir(parents=True, exist_ok=True)
        mark(target, "fit", key)
        summary = _train_and_write(dataset, target, config, capture, render, device, state, stop_after, show_progress, key)
        if replacing:
            replace_folder(target, out)
    finally:
        if replacing:
            discard_temp(target)
    return summary


def _train_and_write(dataset: PosedImages, out: Path, config: FitConfig, capture: CaptureConfig, render: RenderConfig, device: str,
                     state: dict | None, stop_after: int | None, show_progress: bool | None, key: str) -> dict:  # fmt: skip
    """The training loop of :func:`fit` (from ``state`` when resuming), then its files in ``out``."""
    from splatwear.progress import progress_bar
    from splatwear.splat import write_ply

    views = [View(v.name, v.image.to(device), v.camera.to(device), None if v.mask is None else v.mask.to(device)) for v in dataset.views]
    train, test = PosedImages(views).split(capture.holdout_every)
    if not train:
        raise SplatwearError("no training views left after the held-out split")
    _, extent = scene_extent(train)
    use_masks = config.use_masks and all(v.mask is not None for v in views)
    trainer = GaussianTrainer(initial_gaussians(dataset, train, config, extent, use_masks), train, config, extent, render,
                              device, use_masks)  # fmt: skip
    curve, elapsed, cpu_before = [], 0.0, 0.0
    if state is not None:
        trainer.load_state_dict(state["trainer"])
        curve, elapsed, cpu_before = state["curve"], state["elapsed"], state.get("cpu_seconds", 0.0)
    start, cpu_start = time.perf_counter() - elapsed, time.process_time() - cpu_before

    def checkpoint() -> None:
        _atomic_save({"trainer": trainer.state_dict(), "curve": curve, "elapsed": time.perf_counter() - start,
                      "cpu_seconds": time.process_time() - cpu_start, "key": key}, out / "checkpoint.pt")  # fmt: skip

    def point(losses: list[float], held: tuple) -> dict:
        return {"iteration": trainer.iteration, "minutes": (time.perf_counter() - start) / 60,
                "loss": float(np.mean(losses)) if losses else float("nan"), "psnr_heldout": held[0], "ssim_heldout": held[1],
                "psnr_garment_heldout": held[2], "gaussians": trainer.num_gaussians}  # fmt: skip

    losses: list[float] = []
    last = config.iterations if stop_after is None else min(stop_after, config.iterations)
    with progress_bar(config.iterations, "fit", initial=trainer.iteration, enabled=show_progress) as bar:
        while trainer.iteration < last:
            if config.max_minutes and time.perf_counter() - start > 60 * config.max_minutes:
                break
            loss, train_psnr = trainer.step()
            losses.append(loss)
            bar.update(1)
            bar.set_postfix(loss=f"{loss:.4f}", psnr=f"{train_psnr:.1f}", n=trainer.num_gaussians)
            if trainer.iteration % config.eval_every == 0 or trainer.iteration == last:
                curve.append(point(losses, trainer.evaluate(test)))
                losses = []
            if config.checkpoint_every and trainer.iteration % config.checkpoint_every == 0:
                checkpoint()
    held = trainer.evaluate(test)
    if not curve or curve[-1]["iteration"] != trainer.iteration:
        curve.append(point(losses, held))
    minutes, cpu_minutes = (time.perf_counter() - start) / 60, (time.process_time() - cpu_start) / 60
    checkpoint()
    write_ply(out / "gaussians.ply", trainer.gaussians().to("cpu"), comment=f"splatwear fit of {dataset.source or 'a dataset'}")
    write_curve_png(out / "curve.png", curve)
    _heldout_png(out / "heldout.png", trainer, test[: config.heldout_renders] or train[:1])
    summary = {"dataset": str(dataset.source), "key": key, "iterations": trainer.iteration, "minutes": minutes,
               "cpu_minutes": cpu_minutes, "psnr_heldout": held[0], "ssim_heldout": held[1], "psnr_garment_heldout": held[2],
               "gaussians": trainer.num_gaussians, "heldout_views": len(test), "train_views": len(train), "curve": curve}  # fmt: skip
    with atomic_file(out / "fit.json") as tmp:
        tmp.write_text(json.dumps(summary, indent=1))
    return summary


def _heldout_png(path: Path, trainer: GaussianTrainer, views: list[View]) -> None:
    bg = torch.zeros(3)
    with torch.no_grad():
        cols = [torch.cat([trainer.target(v, bg), trainer.render(v, bg)["rgb"].clamp(0, 1)], 0).cpu() for v in views]
    write_image(path, torch.cat(cols, 1))


def write_curve_png(path: Path, curve: list[dict], size: tuple[int, int] = (640, 320)) -> None:
    """Held-out PSNR (blue, left axis) and training loss (red, right axis) against iterations."""
    from PIL import Image, ImageDraw

    w, h = size
    img = Image.new("RGB", size, "white")
    draw = ImageDraw.Draw(img)
    x0, y0, x1, y1 = 50, 20, w - 50, h - 30
    draw.rectangle([x0, y0, x1, y1], outline="black")
    its = [c["iteration"] for c in curve]
    if its:
        top = max(its) or 1

        def series(values, colour, label, side):
            vals = [v for v in values if v == v and abs(v) != float("inf")]
            if not vals:
                return
            lo, hi = min(vals), max(vals)
            hi = hi if hi > lo else lo + 1
            pts = [(x0 + (x1 - x0) * i / top, y1 - (y1 - y0) * (v - lo) / (hi - lo)) for i, v in zip(its, values) if v == v]
            if len(pts) > 1:
                draw.line(pts, fill=colour, width=2)
            for px, py in pts:
                draw.ellipse([px - 2, py - 2, px + 2, py + 2], fill=colour)
            tx = 4 if side == "left" else x1 + 4
            draw.text((tx, y0), f"{hi:.3g}", fill=colour)
            draw.text((tx, y1 - 10), f"{lo:.3g}", fill=colour)
            draw.text((x0 + 10 if side == "left" else x1 - 150, y0 + 4), label, fill=colour)

        series([c["psnr_heldout"] for c in curve], (30, 60, 200), "held-out PSNR (dB)", "left")
        series([c["loss"] for c in curve], (200, 40, 40), "training loss", "right")
        draw.text((x0, y1 + 8), "0", fill="black")
        draw.text((x1 - 40, y1 + 8), f"{top} it", fill="black")
    with atomic_file(path) as tmp:
        img.save(tmp)
