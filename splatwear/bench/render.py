"""``splatwear bench render``: rasterizer ms per frame on a synthetic garment-like scene.

The scene: three nested layers (body, shirt, jacket), each a torso (elliptic cylinder) and
two arms (cylinders), covered by surface-aligned flat Gaussians whose size follows the point
spacing (σ ≈ spacing, like a trained splat: a few tiles each), degree-3 SH, random
opacity in [0.5, 1]. Timings are medians of repeated frames after one warm-up frame, with a
per-stage profile (see :data:`splatwear.splat.rasterize.STAGES`).
"""

from __future__ import annotations

import dataclasses
import math
import statistics
import time
from dataclasses import dataclass
from pathlib import Path

import torch

from splatwear.bench.registry import fill_options, machine_summary
from splatwear.parsing import number

DESCRIPTION = "rasterizer ms/frame for 100k/300k/1M Gaussians at 512² and 1024², per-stage profile, skinning"

SIZES = (100_000, 300_000, 1_000_000)
RESOLUTIONS = (512, 1024)

# (centre x, centre z, radius x, radius z, y0, y1, base colour) per surface of one layer; the
# layer offset is added to both radii.
_SURFACES = (
    (0.0, 0.0, 0.15, 0.10, 0.90, 1.50, (0.85, 0.65, 0.55)),
    (-0.27, 0.0, 0.045, 0.045, 0.85, 1.45, (0.85, 0.65, 0.55)),
    (0.27, 0.0, 0.045, 0.045, 0.85, 1.45, (0.85, 0.65, 0.55)),
)
_LAYERS = ((0.0, (0.85, 0.65, 0.55)), (0.015, (0.15, 0.35, 0.75)), (0.03, (0.75, 0.25, 0.15)))


@dataclass
class RenderBenchOptions:
    """What ``splatwear bench render`` times and writes (the command-line options; see ``--help``)."""

    device: str = "cpu"
    sizes: tuple[int, ...] = SIZES  # Gaussian counts
    resolutions: tuple[int, ...] = RESOLUTIONS  # square image sizes, px
    repeats: int = 5  # timed frames per case (fewer for ≥1M Gaussians × ≥1024²)
    png: str | None = None  # sample render PNG (None: beside json, else none)
    skip_skinning: bool = False  # leave out the 1M-Gaussian skinning timing
    garment: str | None = None  # also write front/back renders of this garment
    json: str | None = None  # where the result JSON goes (the default PNG lies beside it)
    md: str | None = None  # where the markdown goes (its image links are relative to it)


def add_arguments(parser) -> None:
    d = RenderBenchOptions()
    parser.add_argument("--sizes", type=number(int, 1), nargs="+", default=list(d.sizes), help="Gaussian counts")
    parser.add_argument("--resolutions", type=number(int, 16, 8192), nargs="+", default=list(d.resolutions), help="square image sizes")
    parser.add_argument("--repeats", type=number(int, 1), default=d.repeats, help="timed frames per case (fewer for ≥1M Gaussians × ≥1024²)")
    parser.add_argument("--png", default=d.png, help="sample render PNG (default: beside --json, else none)")
    parser.add_argument("--skip-skinning", action="store_true", help="leave out the 1M-Gaussian skinning timing")
    parser.add_argument(
        "--garment", default=d.garment, metavar="NAME_OR_PATH",
        help="also write front/back renders of this garment (sample name or .garment) beside the PNG",
    )  # fmt: skip


def options_from_args(args) -> RenderBenchOptions:
    """The parsed command line as :class:`RenderBenchOptions`."""
    options = fill_options(RenderBenchOptions, args)
    return dataclasses.replace(options, sizes=tuple(options.sizes), resolutions=tuple(options.resolutions))



def garment_scene(n: int, seed: int = 0, device: str = "cpu") -> dict[str, torch.Tensor]:
    """``n`` Gaussians on the nested garment-like surfaces: means (n,3), quats (n,4) wxyz,
    scales (n,3) linear metres, opacities (n,), sh (n,16,3)."""
    gen = torch.Generator().manual_seed(seed)
    shapes = [(cx, cz, rx + off, rz + off, y0, y1, colour) for off, colour in _LAYERS for cx, cz, rx, rz, y0, y1, _ in _SURFACES]
    # Ellipse perimeter (Ramanujan) × height: the area of each surface.
    areas = torch.tensor(
        [math.pi * (3 * (rx + rz) - math.sqrt((3 * rx + rz) * (rx + 3 * rz))) * (y1 - y0) for _, _, rx, rz, y0, y1, _ in shapes]
    )
    counts = torch.floor(areas / areas.sum() * n).long()
    counts[0] += n - int(counts.sum())
    spacing = math.sqrt(float(areas.sum()) / max(n, 1))
    parts = []
    for (cx, cz, rx, rz, y0, y1, colour), count in zip(shapes, counts.tolist()):
        theta = torch.rand(count, generator=gen) * 2 * math.pi
        y = y0 + torch.rand(count, generator=gen) * (y1 - y0)
        means = torch.stack([cx + rx * torch.cos(theta), y, cz + rz * torch.sin(theta)], -1)
        tangent = torch.stack([-rx * torch.sin(theta), rz * torch.cos(theta)], -1)  # (x, z) of d/dθ
        phi = torch.atan2(-tangent[:, 1], tangent[:, 0])  # R_y(φ) maps local x onto the tangent
        quats = torch.stack([torch.cos(phi / 2), torch.zeros_like(phi), torch.sin(phi / 2), torch.zeros_like(phi)], -1)
        sigma = spacing * (0.6 + 0.8 * torch.rand(count, 2, generator=gen))
        scales = torch.cat([sigma, 0.1 * sigma[:, :1]], -1)
        stripes = 0.5 + 0.5 * torch.sin(40.0 * y + 3.0 * theta)
        rgb = torch.tensor(colour) * (0.7 + 0.3 * stripes[:, None]) + 0.03 * torch.randn(count, 3, generator=gen)
        sh = 0.03 * torch.randn(count, 16, 3, generator=gen)
        sh[:, 0] = (rgb.clamp(0, 1) - 0.5) / 0.28209479177387814
        opacities = 0.5 + 0.5 * torch.rand(count, generator=gen)
        parts.append((means, quats, scales, opacities, sh))
    names = ("means", "quats", "scales", "opacities", "sh")
    return {name: torch.cat([p[i] for p in parts]).to(device) for i, name in enumerate(names)}


def scene_camera(size: int):
    """(viewmat, K) of a size² front camera (on +Z, looking at the torso), 40° vertical field of view."""
    from splatwear.core import Camera

    camera = Camera.look_at((0.35, 1.35, 1.45), (0.0, 1.17, 0.0), size, size, 40.0)
    return camera.viewmat, camera.K


def _time_case(rasterizers: dict, scene, size: int, repeats: int, device: str) -> dict:
    """Median wall ms per frame for each configuration in ``rasterizers`` (the first one is our
    Warp path, profiled per stage and also timed as CPU time of the calling thread, where a
    one-thread Warp CPU launch runs: steadier than wall time on a shared machine)."""
    from splatwear.device import synchronize
    from splatwear.splat.rasterize import STAGES

    viewmat, K = scene_camera(size)
    args = (scene["means"], scene["quats"], scene["scales"], scene["opacities"], scene["sh"], viewmat, K, size, size)
    result = {}
    for index, (threads, rasterizer) in enumerate(rasterizers.items()):
        rasterizer.render(*args)  # warm-up: kernel load, buffer growth
        wall, cpu, stages, cpu_stages = [], [], {s: [] for s in STAGES}, {s: [] for s in STAGES}
        for _ in range(repeats):
            synchronize(device)
            start, start_cpu = time.perf_counter(), time.thread_time()
            rasterizer.render(*args)
            synchronize(device)
            wall.append((time.perf_counter() - start) * 1e3)
            cpu.append((time.thread_time() - start_cpu) * 1e3)
            for s in STAGES:
                stages[s].append(rasterizer.timings.get(s, 0.0))
                cpu_stages[s].append(rasterizer.cpu_timings.get(s, 0.0))
        result[f"ms_{threads}"] = statistics.median(wall)
        if index == 0:
            result["thread_cpu_ms"] = statistics.median(cpu)
            result["stages_ms"] = {s: statistics.median(v) for s, v in stages.items()}
            result["stages_cpu_ms"] = {s: statistics.median(v) for s, v in cpu_stages.items()}
            result["intersections"] = rasterizer.num_intersections
    result["repeats"] = repeats
    return result


def run(options: RenderBenchOptions, config) -> dict:
    import dataclasses
    import os

    from splatwear.splat import Rasterizer

    from splatwear.splat.gsplat_backend import gsplat_available

    device = options.device
    cores = os.cpu_count() or 1
    if device == "cpu":
        one = dataclasses.replace(config.render, cpu_threads=1)
        rasterizers = {"1_thread": Rasterizer(device, one, profile=True)}
        if cores > 1:
            rasterizers[f"{cores}_threads"] = Rasterizer(device, dataclasses.replace(config.render, cpu_threads=cores))
    else:  # CUDA: our kernels, and gsplat side by side when it imports
        rasterizers = {"warp": Rasterizer(device, dataclasses.replace(config.render, backend="warp"), profile=True)}
        if gsplat_available():
            rasterizers["gsplat"] = Rasterizer(device, dataclasses.replace(config.render, backend="gsplat"))
    load_before = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    cases = []
    for n in options.sizes:
        scene = garment_scene(n, device=device)
        for size in options.resolutions:
            repeats = options.repeats if n * size < 1_000_000 * 1024 else max(1, min(options.repeats, 3))
            case = {"gaussians": n, "resolution": size, **_time_case(rasterizers, scene, size, repeats, device)}
            print(f"{n:>9} Gaussians {size}²: {case}", flush=True)
            cases.append(case)
        del scene
    result = {
        "machine": machine_summary(device),
        "device": device,
        "backend": config.render.backend,
        "threads": list(rasterizers),
        "cases": cases,
        "load_average": [load_before, os.getloadavg()[0] if load_before is not None else None],
    }
    if not options.skip_skinning:
        result["skinning"] = _skinning(device)
    png = options.png or (str(Path(options.json).with_name("render_sample.png")) if options.json else None)
    if png:
        result["png"] = _write_sample(next(iter(rasterizers.values())), png, device)
        if options.garment:
            result["garment_png"] = _write_garment(options.garment, str(Path(png).with_name("render_garment.png")), device)
        if options.md:  # image links in the markdown, relative to it
            md_dir = Path(options.md).resolve().parent
            result["images_relative_to_md"] = [
                os.path.relpath(Path(result[key]).resolve(), md_dir) for key in ("png", "garment_png") if key in result
            ]
    return result


def _skinning(device: str) -> dict:
    """Skinning of 1M Gaussians on 30k triangles, timed by :func:`splatwear.bench.skinning.time_skinning`."""
    from splatwear.bench.skinning import time_skinning

    result = time_skinning(1_000_000, 30_000, device=device, repeats=5)
    print(f"skinning: {result}", flush=True)
    return result


def _write_sample(rasterizer, path: str, device: str) -> str:
    import imageio.v3 as iio

    scene = garment_scene(300_000, seed=1, device=device)
    viewmat, K = scene_camera(512)
    out = rasterizer.render(
        scene["means"], scene["quats"], scene["scales"], scene["opacities"], scene["sh"], viewmat, K, 512, 512,
        background=(1.0, 1.0, 1.0),
    )  # fmt: skip
    image = (out["rgb"].clamp(0, 1) * 255).round().to(torch.uint8).cpu().numpy()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    iio.imwrite(path, image)
    print(f"wrote {path}")
    return path


def _write_garment(name_or_path: str, path: str, device: str, size: int = 384) -> str:
    """Front and back views (side by side, white background) of a garment's rest Gaussians."""
    import imageio.v3 as iio

    from splatwear.core import Camera
    from splatwear.garment import load_garment, resolve_garment
    from splatwear.splat import rasterize

    garment = load_garment(resolve_garment(name_or_path))
    gs = garment.gaussians.to(device)
    lo, hi = garment.vertices.min(0).values, garment.vertices.max(0).values
    centre, extent = (lo + hi) / 2, float((hi - lo).max())
    dist = 1.15 * extent / (2 * math.tan(math.radians(20.0)))
    views = []
    for sign in (1.0, -1.0):  # the avatar faces +Z: front, then back
        camera = Camera.look_at((centre + torch.tensor([0.0, 0.0, sign * dist])).tolist(), centre.tolist(), size, size, 40.0)
        out = rasterize(gs.means, gs.quats, gs.scales, gs.opacities, gs.sh, **camera.rasterizer_args(), background=(1.0, 1.0, 1.0))
        views.append((out["rgb"].clamp(0, 1) * 255).round().to(torch.uint8).cpu())
    iio.imwrite(path, torch.cat(views, dim=1).numpy())
    print(f"wrote {path}")
    return path


def to_markdown(result: dict) -> str:
    from splatwear.splat.rasterize import STAGES

    threads = result["threads"]
    groups = {"projection + SH": ("project",), "binning + sorts": ("sort_depth", "bin", "sort_tiles", "ranges"), "compositing": ("composite",)}
    lines = [
        "# Rasterizer benchmark (`splatwear bench render`)",
        "",
        f"{result['machine']} · backend {result['backend']}"
        + (" · 1-min load average {:.1f} → {:.1f} (other jobs on the machine)".format(*result["load_average"])
           if result.get("load_average") and None not in result["load_average"] else ""),
        "",
        "Synthetic garment-like scene: 3 nested layers (body, shirt, jacket) of torso + arms,",
        "surface-aligned flat Gaussians sized to the point spacing (a few tiles each), SH degree 3,",
        "front camera, 40° field of view. `ms (…)`: median wall time per frame of each",
        "configuration (CPU: compositing threads; CUDA: ours and gsplat). `cpu ms` and the",
        "per-stage columns: CPU time of the calling thread in the first configuration, where a",
        "one-thread Warp CPU launch does all its work (steadier than wall time on a shared",
        "machine; meaningless on CUDA, where per-stage wall ms in the JSON count).",
        "",
        "| Gaussians | image | " + " | ".join(f"ms ({t.replace('_', ' ')})" for t in threads) + " | cpu ms | "
        + " | ".join(STAGES) + " | tile entries | repeats |",
        "|---:|---:|" + "---:|" * (len(threads) + 1 + len(STAGES)) + "---:|---:|",
    ]
    shares = {name: [] for name in groups}
    for c in result["cases"]:
        times = " | ".join(f"{c['ms_' + t]:.1f}" for t in threads)
        stages = " | ".join(f"{c['stages_cpu_ms'][s]:.1f}" for s in STAGES)
        lines.append(
            f"| {c['gaussians']:,} | {c['resolution']}² | {times} | {c['thread_cpu_ms']:.1f} | {stages} "
            f"| {c['intersections']:,} | {c['repeats']} |"
        )
        total = sum(c["stages_cpu_ms"].values()) or 1.0
        for name, members in groups.items():
            shares[name].append(100.0 * sum(c["stages_cpu_ms"][m] for m in members) / total)
    if result["cases"]:
        lines += ["", "Share of the per-stage CPU time over these cases (min–max):", ""]
        lines += [f"- {name}: {min(v):.0f}–{max(v):.0f} %" for name, v in shares.items()]
    skin = result.get("skinning")
    if skin:
        lines += [
            "",
            f"Skinning: {skin['gaussians']:,} Gaussians on {skin['triangles']:,} triangles "
            f"(`splatwear.bench.skinning.time_skinning`, median of {skin['repeats']}; wall ms, CPU ms of the calling thread):",
            "",
            "| | all | all, no rotations | triangles only | subset ({:.0%} of triangles, {:,} Gaussians) |".format(
                skin["subset_fraction"], skin["subset_gaussians"]
            ),
            "|---|---:|---:|---:|---:|",
            f"| wall ms | {skin['all_ms']:.1f} | {skin['all_without_rotations_ms']:.1f} | {skin['triangles_only_ms']:.1f} "
            f"| {skin['subset_ms']:.1f} |",
            f"| cpu ms | {skin['all_thread_cpu_ms']:.1f} | {skin['all_without_rotations_thread_cpu_ms']:.1f} "
            f"| {skin['triangles_only_thread_cpu_ms']:.1f} | {skin['subset_thread_cpu_ms']:.1f} |",
        ]
    else:
        lines += ["", "Skinning: not measured in this run."]
    images = result.get("images_relative_to_md", [])
    if images:
        lines += ["", "Renders of this run (the synthetic scene at 300k Gaussians, 512²; a sample garment front/back):", ""]
        lines += [f"![{Path(image).stem}]({image})" for image in images]
    return "\n".join(lines) + "\n"
