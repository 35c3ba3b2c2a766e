"""``splatwear bench fit``: differentiable-rasterizer speed and a fit on a synthetic capture.

Cases: the sample wardrobe's Gaussians (the first N of its garments, layered as worn) rendered
at W×H from the front, forward and backward timed separately on one CPU thread (Warp's
compositing on one thread, torch on one thread); medians of ``--repeats`` after a warm-up, wall
and thread-CPU milliseconds. Fit: ``splatwear fit`` on a synthetic capture (generated with the
default ``capture synth`` settings when ``--dataset`` is not given) with a wall-time limit;
held-out PSNR/SSIM and the curve.
"""

from __future__ import annotations

import statistics
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import torch

from splatwear.bench.registry import fill_options, machine_summary
from splatwear.parsing import number

DESCRIPTION = "differentiable rasterizer fwd/bwd ms and a fit on a synthetic capture"

__all__ = ["DESCRIPTION", "add_arguments", "run", "to_markdown", "time_case", "FitBenchOptions", "options_from_args"]


@dataclass
class FitBenchOptions:
    """What ``splatwear bench fit`` times and fits (the command-line options; see ``--help``)."""

    device: str = "cpu"
    cases: str = "256x256x30000,512x512x100000"  # WxHxN,... rasterizer cases
    repeats: int = 7
    dataset: str | None = None  # capture to fit (None: synthesise the sample tee 'pigeons')
    garment: str = "pigeons"  # garment of the synthesised capture
    minutes: float = 10.0  # wall-time budget of the fit
    skip_fit: bool = False  # time the rasterizer only


def add_arguments(parser) -> None:
    d = FitBenchOptions()
    parser.add_argument("--cases", default=d.cases, help="WxHxN,... rasterizer cases")
    parser.add_argument("--repeats", type=number(int, 1), default=d.repeats)
    parser.add_argument("--dataset", default=d.dataset, help="capture to fit (default: synthesise the sample tee 'pigeons')")
    parser.add_argument("--garment", default=d.garment, help="garment of the synthesised capture")
    parser.add_argument("--minutes", type=number(float, 0, low_open=True), default=d.minutes, help="wall-time budget of the fit")
    parser.add_argument("--skip-fit", action="store_true", help="time the rasterizer only")


def options_from_args(args) -> FitBenchOptions:
    """The parsed command line as :class:`FitBenchOptions`."""
    return fill_options(FitBenchOptions, args)



def _wardrobe_gaussians(n: int):
    from splatwear.garment import WARDROBE, load_garment, resolve_garment
    from splatwear.splat import GaussianSet

    sets, total = [], 0
    for item in WARDROBE:
        g = load_garment(resolve_garment(item.name)).gaussians
        sets.append(g)
        total += len(g)
        if total >= n:
            break
    g = GaussianSet.cat(sets)
    if len(g) < n:
        raise ValueError(f"the sample wardrobe has only {len(g)} Gaussians, {n} asked")
    return g[torch.randperm(len(g), generator=torch.Generator().manual_seed(0))[:n]].with_sh_degree(3)


def time_case(width: int, height: int, n: int, repeats: int, device: str = "cpu") -> dict:
    """Median forward and backward ms (wall and thread CPU) of one view of n wardrobe Gaussians."""
    from splatwear.config import RenderConfig
    from splatwear.core import Camera
    from splatwear.splat import Rasterizer

    g = _wardrobe_gaussians(n).to(device)
    lo, hi = g.means.min(0).values, g.means.max(0).values
    centre = (lo + hi) / 2
    span = float((hi - lo)[:2].max())
    cam = Camera.look_at((float(centre[0]), float(centre[1]), float(centre[2]) + 1.4 * span), centre.tolist(), width, height,
                         fov_y_deg=45.0).to(device)  # fmt: skip
    rast = Rasterizer(device, RenderConfig(cpu_threads=1))
    params = [t.clone().requires_grad_(True) for t in (g.means, g.quats, g.log_scales, g.logit_opacities, g.sh)]
    weights = torch.rand(height, width, 3, generator=torch.Generator().manual_seed(1)).to(device)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    fwd, bwd, fwd_cpu, bwd_cpu = [], [], [], []
    try:
        for i in range(repeats + 1):
            t0, c0 = time.perf_counter(), time.thread_time()
            out = rast.rasterize(params[0], params[1], params[2].exp(), torch.sigmoid(params[3]), params[4], **cam.rasterizer_args())
            _sync(device)
            t1, c1 = time.perf_counter(), time.thread_time()
            (out["rgb"] * weights).sum().backward()
            _sync(device)
            t2, c2 = time.perf_counter(), time.thread_time()
            if i:  # the first is a warm-up (kernel loading, buffers)
                fwd.append((t1 - t0) * 1e3)
                bwd.append((t2 - t1) * 1e3)
                fwd_cpu.append((c1 - c0) * 1e3)
                bwd_cpu.append((c2 - c1) * 1e3)
            for p in params:
                p.grad = None
    finally:
        torch.set_num_threads(threads)
    return {"width": width, "height": height, "gaussians": n, "ms_forward": statistics.median(fwd),
            "ms_backward": statistics.median(bwd), "cpu_ms_forward": statistics.median(fwd_cpu),
            "cpu_ms_backward": statistics.median(bwd_cpu), "intersections": rast.num_intersections,
            "coverage": float(out["alpha"].gt(0.5).float().mean())}  # fmt: skip


def _sync(device: str) -> None:
    if device.startswith("cuda"):
        torch.cuda.synchronize()


def run(options: FitBenchOptions, config) -> dict:
    cases = []
    for spec in options.cases.split(","):
        w, h, n = (int(v) for v in spec.lower().split("x"))
        cases.append(time_case(w, h, n, options.repeats, options.device))
    result = {"device": machine_summary(options.device), "cases": cases}
    if not options.skip_fit:
        result["fit"] = _run_fit(options, config)
    return result


def _run_fit(options, config) -> dict:
    from splatwear.capture.synth import synth_capture
    from splatwear.capture.trainer import fit

    work = Path(tempfile.mkdtemp(prefix="splatwear-bench-fit-"))
    dataset, label = options.dataset, str(options.dataset)
    if dataset is None:
        label = f"a synthetic capture of {options.garment} (capture synth defaults)"
        start = time.perf_counter()
        dataset = synth_capture(options.garment, work / "capture", config.synth)
        print(f"synthesised {dataset} in {time.perf_counter() - start:.0f} s")
    fit_config = config.fit
    fit_config.max_minutes = options.minutes
    summary = fit(dataset, work / "fit", fit_config, config.capture, device=options.device)
    reached = next((c for c in summary["curve"] if c["psnr_heldout"] >= 30.0), None)
    return {"dataset": label, "dataset_path": str(dataset), "iterations": summary["iterations"], "minutes": summary["minutes"],
            "cpu_minutes": summary["cpu_minutes"],
            "psnr_heldout": summary["psnr_heldout"], "ssim_heldout": summary["ssim_heldout"],
            "psnr_garment_heldout": summary["psnr_garment_heldout"],
            "gaussians": summary["gaussians"], "minutes_to_30db": None if reached is None else reached["minutes"],
            "heldout_views": summary["heldout_views"], "train_views": summary["train_views"],
            "curve": summary["curve"], "outputs": str(work / "fit")}  # fmt: skip


def to_markdown(result: dict) -> str:
    lines = ["# Fit benchmark (`splatwear bench fit`)", "", f"Machine: {result['device']}", "",
             "Differentiable rasterizer, one view of the sample wardrobe's Gaussians, one CPU thread; medians, wall ms "
             "(thread-CPU ms in brackets):", "",
             "| W×H | Gaussians | intersections | forward ms | backward ms | fwd+bwd ms |", "|---|---|---|---|---|---|"]  # fmt: skip
    for c in result["cases"]:
        lines.append(f"| {c['width']}×{c['height']} | {c['gaussians']} | {c['intersections']} | {c['ms_forward']:.1f} ({c['cpu_ms_forward']:.1f}) | "
                     f"{c['ms_backward']:.1f} ({c['cpu_ms_backward']:.1f}) | {c['ms_forward'] + c['ms_backward']:.1f} "
                     f"({c['cpu_ms_forward'] + c['cpu_ms_backward']:.1f}) |")  # fmt: skip
    f = result.get("fit")
    if f:
        lines += ["", f"Fit of {f['dataset']} ({f['train_views']} training / {f['heldout_views']} held-out views): "
                  f"{f['iterations']} iterations in {f['minutes']:.1f} min wall ({f['cpu_minutes']:.1f} CPU-min), held-out PSNR **{f['psnr_heldout']:.2f} dB**, "
                  f"SSIM {f['ssim_heldout']:.4f} (PSNR over the garment's pixels only: {f['psnr_garment_heldout']:.2f} dB), "
                  f"{f['gaussians']} Gaussians; 30 dB first reached at "
                  + ("never" if f["minutes_to_30db"] is None else f"{f['minutes_to_30db']:.1f} min") + ".", "",
                  "| iteration | minutes | loss | held-out PSNR | SSIM | garment-pixel PSNR | Gaussians |",
                  "|---|---|---|---|---|---|---|"]  # fmt: skip
        for c in f["curve"]:
            lines.append(f"| {c['iteration']} | {c['minutes']:.2f} | {c['loss']:.4f} | {c['psnr_heldout']:.2f} | {c['ssim_heldout']:.4f} | "
                         f"{c['psnr_garment_heldout']:.2f} | {c['gaussians']} |")  # fmt: skip
        lines += ["", "PSNR is over the whole image with a black background on both sides (the paper's evaluation); the "
                  "garment-pixel PSNR counts only pixels inside the held-out masks. Wall minutes depend on what else runs "
                  "on the machine; CPU minutes are this process's."]  # fmt: skip
    return "\n".join(lines) + "\n"
