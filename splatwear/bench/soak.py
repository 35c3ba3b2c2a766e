"""``splatwear bench soak``: a long try-on session — non-finite values, cloth rollbacks, memory.

A :class:`~splatwear.tryon.Session` (pipelined by default, ``--pipeline off`` for serial steps)
dressed in four sample garments (``--garments``, inner → outer) plays fast clips joined with
``+`` and looping (``--motion``) while the camera orbits, rendering every step with ``ours``, for
``--minutes`` of wall time. Every frame the drawn image and the scene vertices (body and cloth)
are checked for non-finite values; the cloth solver's rollbacks (its health flag: non-finite
positions or a runaway speed) are counted. Every ``--sample-seconds`` the process's resident
memory is read (``VmRSS`` of ``/proc/self/status``).

Memory: the baseline is the first sample at or after the warm-up (``--warmup-fraction`` of the
run: 1 minute of 10); growth = (last sample − baseline) ÷ baseline, against the target ≤ 5 %;
also the maximum sample, the kernel's peak (``VmHWM``, setup included) and the slope of a line
fitted to the samples after the warm-up. With ``--md PATH`` the RSS over time is plotted beside
it (``PATH`` with ``.png``).

Cloth (``--cloth-every N``, serial steps): every N frames the cloth is measured against the body
— the waistband slip of each garment held by the waist (its particles' largest distance along the
body surface from their anchors, :meth:`~splatwear.sim.ClothSolver.waist_slip`; target ≤ 3 cm
over the soak), the tunnel fraction (particles inside a capsule, deeper than the collision
thickness; target ≤ 0.1 % over the soak's samples) and each adjacent garment pair's layer
penetration (outer particles inside the inner garment). ``--render off`` steps the cloth
without drawing (a long soak of the simulation; no image is checked).
"""

from __future__ import annotations

import dataclasses
import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from splatwear.bench.registry import fill_options, machine_summary
from splatwear.parsing import number

DESCRIPTION = "soak: a long session of four garments on fast looping clips — NaN, cloth rollbacks, RSS growth"

RSS_GROWTH_TARGET = 5.0  # issue 32: % growth of resident memory from the warm-up's end to the end of the run
WAIST_SLIP_TARGET = 3.0  # issue 31: cm, the waistband's largest slip along the body surface over the soak
TUNNEL_TARGET = 0.1  # issue 31: % of the cloth particles inside capsules, over the soak's samples
PLOT_SIZE = (720, 360)  # px, the RSS plot


@dataclass
class SoakBenchOptions:
    """What ``splatwear bench soak`` runs (the command-line options; see ``--help``)."""

    device: str | None = None  # None: cuda when available
    minutes: float = 10.0  # wall time of the soak, min
    garments: str = "singlet,bad_books,longsleeve,fur_vest"  # sample garments, inner → outer
    motion: str = "run+torso_twist+wave+arm_raise"  # clips joined with '+', looping
    resolution: tuple[int, int] = (512, 512)  # output width, height, px
    pipeline: str = "on"  # on: pipelined steps (CPU); off: serial
    sample_seconds: float = 5.0  # s between RSS samples
    warmup_fraction: float = 0.1  # the RSS baseline: the first sample after this fraction of the run
    max_frames: int = 0  # stop after this many frames too (0: only --minutes)
    render: str = "on"  # off: the steps only simulate (no drawing)
    cloth_every: int = 0  # measure the cloth against the body every this many frames (0: never; needs --pipeline off)
    md: str | None = None  # the command's --md: the RSS plot is written beside it
    overwrite: bool = False  # the command's --overwrite: replace an existing plot


def add_arguments(parser) -> None:
    d = SoakBenchOptions()
    parser.add_argument("--minutes", type=number(float, 0, low_open=True), default=d.minutes, help="wall time of the soak, minutes (default 10)")
    parser.add_argument("--garments", default=d.garments, help=f"sample garments, inner → outer (default {d.garments})")
    parser.add_argument("--motion", default=d.motion, help=f"clips joined with '+', looping (default {d.motion})")
    parser.add_argument("--resolution", default="x".join(map(str, d.resolution)), metavar="WxH", help="output size (default 512x512)")
    parser.add_argument("--pipeline", choices=["on", "off"], default=d.pipeline, help="pipelined session steps (default) or serial ones")
    parser.add_argument("--sample-seconds", type=number(float, 0, low_open=True), default=d.sample_seconds, help="seconds between RSS samples (default 5)")
    parser.add_argument("--warmup-fraction", type=number(float, 0.0, 0.9), default=d.warmup_fraction,
                        help="RSS baseline: the first sample after this fraction of the run (default 0.1)")  # fmt: skip
    parser.add_argument("--max-frames", type=number(int, 0), default=d.max_frames, help="stop after this many frames too (default 0: only --minutes)")
    parser.add_argument("--render", choices=["on", "off"], default=d.render, help="draw every step (default) or only simulate")
    parser.add_argument("--cloth-every", type=number(int, 0), default=d.cloth_every,
                        help="every N frames measure waistband slip, tunnel and layer penetration (default 0: never; needs --pipeline off)")  # fmt: skip


def options_from_args(args) -> SoakBenchOptions:
    """The parsed command line as :class:`SoakBenchOptions` (``--resolution`` WxH)."""
    from splatwear.parsing import parse_resolution

    return dataclasses.replace(fill_options(SoakBenchOptions, args), resolution=parse_resolution(args.resolution))


def rss_mb(field: str = "VmRSS") -> float:
    """``field`` of ``/proc/self/status`` (VmRSS: resident memory now; VmHWM: its peak), MB."""
    from splatwear.errors import SplatwearError

    try:
        text = Path("/proc/self/status").read_text()
    except OSError as exc:
        raise SplatwearError(f"bench soak reads resident memory from /proc/self/status (Linux): {exc}") from None
    for line in text.splitlines():
        if line.startswith(f"{field}:"):
            return int(line.split()[1]) / 1024.0  # kB
    raise SplatwearError(f"/proc/self/status has no {field} line")


def run(options: SoakBenchOptions, config) -> dict:
    """Build the session ``options`` asks for and :func:`soak` it; a JSON-ready dict (the plot
    written beside ``options.md`` when set)."""
    import copy

    from splatwear.body import Body
    from splatwear.core import torch_threads
    from splatwear.device import resolve_device
    from splatwear.errors import SplatwearError
    from splatwear.tryon import OrbitController, Session

    if options.minutes <= 0 or options.sample_seconds <= 0 or not 0 <= options.warmup_fraction < 1 or options.max_frames < 0:
        raise SplatwearError("--minutes and --sample-seconds must be > 0, --warmup-fraction in [0, 1), --max-frames ≥ 0")
    if options.cloth_every and options.pipeline == "on":
        raise SplatwearError("--cloth-every reads the cloth between steps: it needs --pipeline off (serial steps)")
    plot = Path(options.md).with_suffix(".png") if options.md else None
    if plot is not None and plot.exists() and not options.overwrite:  # before the work, as the command's own outputs
        raise SplatwearError(f"{plot} (the RSS plot beside --md) exists; pass --overwrite to replace it")
    garments = [g.strip() for g in options.garments.split(",") if g.strip()]
    config = copy.deepcopy(config)
    config.session.pipeline = options.pipeline == "on"
    device = resolve_device(options.device)
    body = Body(config.body)
    orbit = OrbitController.from_config(config.session, config.render, *options.resolution)
    session = Session(body, garments, options.motion, config, device, orbit=orbit)
    with torch_threads(config.session.torch_threads):
        result = soak(session, options)
    session.close()
    result.update({"device": device, "machine": machine_summary(device), "load_average_1min_after": round(os.getloadavg()[0], 2)})
    if plot is not None:
        plot.parent.mkdir(parents=True, exist_ok=True)
        write_plot(result, plot)
        result["plot"] = plot.name
    return result


def soak(session, options: SoakBenchOptions) -> dict:
    """Step ``session`` (rendering each step) for ``options.minutes`` (or ``max_frames`` frames),
    counting frames with a non-finite image or scene vertices, sampling RSS every
    ``options.sample_seconds``; the result without the machine fields (see :func:`run`)."""
    import torch

    seconds = 60.0 * options.minutes
    samples = []  # [s since start, RSS MB, frames so far, rollbacks so far]
    bad_images = bad_vertices = frames = 0
    frame_ms = []  # the current sample interval's step wall ms (cleared at each sample)
    interval_ms = []  # median step ms per sample interval
    start = time.perf_counter()
    next_sample = 0.0
    render = options.render == "on"
    cloth = []  # per measured frame: cloth_sample(...)
    while True:
        now = time.perf_counter() - start
        done = now >= seconds or (options.max_frames and frames >= options.max_frames)
        if now >= next_sample or done:
            samples.append([round(now, 2), round(rss_mb(), 2), frames, session.solver.rollbacks if session.solver else 0])
            interval_ms.append(round(float(np.median(frame_ms)), 2) if frame_ms else None)
            frame_ms.clear()
            next_sample = options.sample_seconds * (int(now / options.sample_seconds) + 1)
        if done:
            break
        frame = session.step(render)
        frames += 1
        frame_ms.append(frame.timings["total"])
        bad_images += render and not bool(torch.isfinite(frame.image).all())
        bad_vertices += not bool(torch.isfinite(session.scene_vertices).all())
        if options.cloth_every and session.solver is not None and frames % options.cloth_every == 0:
            cloth.append(cloth_sample(session.solver))
    elapsed = time.perf_counter() - start
    session.wait()  # the frames simulated ahead count too
    rollbacks = session.solver.rollbacks if session.solver else 0
    memory = rss_summary(samples, options.warmup_fraction * elapsed)
    cloth_result = cloth_summary(cloth, session.solver) if cloth else None
    return {
        "minutes": options.minutes,
        "max_frames": options.max_frames,
        "seconds": round(elapsed, 1),
        "garments": session.garment_names,
        "motion": session.clip.name,
        "clip_frames": session.clip.num_frames,
        "clip_loops": round(frames / session.clip.num_frames, 1),
        "resolution": list(options.resolution),
        "pipelined": session.pipelined,
        "method": session.method,
        "gaussians_total": session.num_gaussians,
        "particles": session.solver.num_particles if session.solver else 0,
        "frames": frames,
        "fps": round(frames / elapsed, 2),
        "frame_ms_median_per_interval": interval_ms,
        "non_finite_images": bad_images,
        "non_finite_vertices": bad_vertices,
        "rollbacks": rollbacks,
        "sample_seconds": options.sample_seconds,
        "warmup_fraction": options.warmup_fraction,
        "rss_samples": samples,
        **memory,
        "rss_peak_hwm_mb": round(rss_mb("VmHWM"), 1),
        "rendered": render,
        "cloth_every": options.cloth_every,
        "cloth": cloth_result,
        "passed": {
            "non_finite": bad_images == 0 and bad_vertices == 0,
            "rollbacks": rollbacks == 0,
            "rss_growth": memory["rss_growth_pct"] <= RSS_GROWTH_TARGET,
            **(cloth_result["passed"] if cloth_result else {}),
        },
    }


def cloth_sample(solver) -> dict:
    """The cloth against the body now: per garment held by the waist its waistband's largest
    slip along the body surface (m), per garment its fraction of particles inside a capsule, and
    per adjacent pair (inner, outer) the fraction of the outer garment's particles inside the inner."""
    names, slices = solver.names, solver.garment_slices
    along, _ = solver.waist_slip()
    owner = np.searchsorted([g.start for g in slices], solver.model.waist_particles, side="right") - 1
    inside = solver.capsule_depths(solver.last_joints) < 0.0  # vertex order: garment g's vertices are slices[g] too
    layers = solver.layer_signed_distances() if len(slices) > 1 else np.zeros(0)
    first = slices[1].start if len(slices) > 1 else 0
    return {
        "slip": {names[g]: float(along[owner == g].max()) for g in sorted(set(owner.tolist()))},
        "tunnel": {names[g]: int(inside[s].sum()) for g, s in enumerate(slices)},
        "particles": int(len(inside)),
        "layers": {f"{names[g - 1]} < {names[g]}": float(np.mean(layers[slices[g].start - first : slices[g].stop - first] < 0.0)) for g in range(1, len(slices))},
    }


def cloth_summary(samples: list[dict], solver) -> dict:
    """Over the soak's cloth samples: each waistband's largest slip (cm), the tunnel fraction (mean and
    largest, %, all garments and per garment) and each pair's layer penetration (mean and largest, %)."""
    sizes = {name: s.stop - s.start for name, s in zip(solver.names, solver.garment_slices)}
    slip = {name: round(100.0 * max(s["slip"][name] for s in samples), 2) for name in samples[0]["slip"]}
    total = [100.0 * sum(s["tunnel"].values()) / s["particles"] for s in samples]
    tunnel = {name: {"mean_pct": round(100.0 * float(np.mean([s["tunnel"][name] for s in samples])) / sizes[name], 4),
                     "max_pct": round(100.0 * max(s["tunnel"][name] for s in samples) / sizes[name], 3)} for name in sizes}  # fmt: skip
    layers = {pair: {"mean_pct": round(100.0 * float(np.mean([s["layers"][pair] for s in samples])), 3),
                     "max_pct": round(100.0 * max(s["layers"][pair] for s in samples), 3)} for pair in samples[0]["layers"]}  # fmt: skip
    tunnel_mean = float(np.mean(total))
    return {
        "samples": len(samples),
        "waist_slip_max_cm": slip,
        "tunnel_mean_pct": round(tunnel_mean, 4),
        "tunnel_max_pct": round(max(total), 3),
        "tunnel_by_garment": tunnel,
        "layer_penetration": layers,
        "passed": {
            "waist_slip": all(v <= WAIST_SLIP_TARGET for v in slip.values()),
            "tunnel": tunnel_mean <= TUNNEL_TARGET,
        },
    }


def rss_summary(samples, warmup_s: float) -> dict:
    """Baseline (the first sample at or after ``warmup_s`` s), end, max, growth % and the fitted slope after the baseline (MB/min) of ``samples``
    ``[[s, MB, …], …]``."""
    t = np.array([s[0] for s in samples], dtype=np.float64)
    mb = np.array([s[1] for s in samples], dtype=np.float64)
    first = min(int(np.searchsorted(t, warmup_s)), len(t) - 1)
    base, end = mb[first], mb[-1]
    slope = np.polyfit(t[first:] / 60.0, mb[first:], 1)[0] if len(t) - first >= 3 else 0.0
    return {
        "rss_baseline_mb": round(float(base), 1),
        "rss_baseline_s": round(float(t[first]), 2),
        "rss_end_mb": round(float(end), 1),
        "rss_max_mb": round(float(mb.max()), 1),
        "rss_growth_pct": round(100.0 * float(end - base) / float(base), 2),
        "rss_slope_mb_per_min": round(float(slope), 2),
    }


def write_plot(result: dict, path: Path) -> None:
    """RSS (MB) over time (min) of ``result`` as a PNG at ``path``: the samples, the baseline,
    the target (baseline + 5 %) and the end of the warm-up."""
    from PIL import Image, ImageDraw

    w, h = PLOT_SIZE
    left, right, top, bottom = 70, 20, 30, 40
    t = np.array([s[0] for s in result["rss_samples"]]) / 60.0
    mb = np.array([s[1] for s in result["rss_samples"]])
    base = result["rss_baseline_mb"]
    limit = base * (1.0 + RSS_GROWTH_TARGET / 100.0)
    lo, hi = min(mb.min(), base) * 0.98, max(mb.max(), limit) * 1.01
    t_max = max(float(t.max()), 1e-6)

    def xy(tt, m):
        return left + (w - left - right) * tt / t_max, top + (h - top - bottom) * (hi - m) / (hi - lo)

    image = Image.new("RGB", PLOT_SIZE, "white")
    draw = ImageDraw.Draw(image)
    draw.rectangle([left, top, w - right, h - bottom], outline=(0, 0, 0))
    for k in range(5):  # y ticks
        m = lo + (hi - lo) * k / 4
        _, y = xy(0, m)
        draw.line([left - 4, y, left, y], fill=(0, 0, 0))
        draw.text((4, y - 6), f"{m:.0f} MB", fill=(0, 0, 0))
    for k in range(6):  # x ticks
        tt = t_max * k / 5
        x, _ = xy(tt, lo)
        draw.line([x, h - bottom, x, h - bottom + 4], fill=(0, 0, 0))
        draw.text((x - 12, h - bottom + 8), f"{tt:.1f} min", fill=(0, 0, 0))
    x0, _ = xy(result["rss_baseline_s"] / 60.0, lo)
    draw.line([x0, top, x0, h - bottom], fill=(150, 150, 150))
    for level, colour in ((base, (110, 110, 110)), (limit, (200, 30, 30))):
        _, y = xy(0, level)
        draw.line([left, y, w - right, y], fill=colour)
    draw.line([xy(a, b) for a, b in zip(t, mb)], fill=(20, 70, 200), width=2)
    draw.text((left, 8), f"RSS over the soak: {result['rss_baseline_mb']:.0f} MB after the warm-up (grey) -> {result['rss_end_mb']:.0f} MB "
              f"({result['rss_growth_pct']:+.2f} %); red: baseline + {RSS_GROWTH_TARGET:g} %", fill=(0, 0, 0))  # fmt: skip
    image.save(path)


def _extra_options(result: dict) -> str:
    """The page's command line beyond --minutes: the frame cap, the outfit and motion, the cloth options."""
    parts = [f" --max-frames {result['max_frames']}"] if result.get("max_frames") else []
    if result.get("cloth_every"):
        parts += [f" --garments {','.join(result['garments'])} --motion {result['motion']} --pipeline off", f" --cloth-every {result['cloth_every']}"]
    if not result.get("rendered", True):
        parts.append(" --render off")
    return "".join(parts)


def _cloth_markdown(result: dict, cloth: dict) -> list[str]:
    """The cloth section of the page: targets, then per garment and per pair."""
    passed = result["passed"]
    slips = ", ".join(f"{name} {cm:.2f} cm" for name, cm in cloth["waist_slip_max_cm"].items()) or "no garment held by the waist"
    lines = [
        f"Cloth against the body, every {result['cloth_every']} frames ({cloth['samples']} samples):",
        "",
        "| target | measured | |",
        "|---|---|---|",
        f"| waistband slip along the body surface ≤ {WAIST_SLIP_TARGET:g} cm (max over the soak) | {slips} | {_verdict(passed['waist_slip'])} |",
        f"| tunnel (particles inside capsules) ≤ {TUNNEL_TARGET:g} % (mean over the samples) | {cloth['tunnel_mean_pct']:.4f} % "
        f"(largest in one sample {cloth['tunnel_max_pct']:.3f} %) | {_verdict(passed['tunnel'])} |",
        "",
        "| garment | tunnel mean % | tunnel max % |",
        "|---|---:|---:|",
    ]
    lines += [f"| {name} | {t['mean_pct']:.4f} | {t['max_pct']:.3f} |" for name, t in cloth["tunnel_by_garment"].items()]
    lines += ["", "| layer pair (inner < outer) | penetration mean % | max % |", "|---|---:|---:|"]
    lines += [f"| {pair} | {p['mean_pct']:.3f} | {p['max_pct']:.3f} |" for pair, p in cloth["layer_penetration"].items()]
    return lines


def _verdict(ok: bool) -> str:
    return "**met**" if ok else "**missed**"


def to_markdown(result: dict) -> str:
    """The page of a result of :func:`run`: targets, the run, RSS per minute."""
    w, h = result["resolution"]
    passed = result["passed"]
    lines = [
        "# Soak: a long try-on session",
        "",
        f"`splatwear bench soak --minutes {result['minutes']:g}{_extra_options(result)}` · {result['machine']} · load average (1 min) at the end: "
        f"{result['load_average_1min_after']}",
        "",
        f"{'Pipelined' if result['pipelined'] else 'Serial'} session, inner → outer {' < '.join(result['garments'])} "
        f"({result['particles']:,} cloth particles, {result['gaussians_total']:,} Gaussians with the body), motion "
        f"`{result['motion']}` ({result['clip_frames']} frames, looping: played {result['clip_loops']}×), orbit camera, {w}×{h}, "
        f"method `{result['method']}`, {'every step rendered' if result.get('rendered', True) else 'cloth simulated only (no drawing)'}. {result['frames']:,} frames in {result['seconds'] / 60.0:.1f} min: "
        f"{result['fps']:.2f} fps on this machine.",
        "",
        "| target | measured | |",
        "|---|---|---|",
        f"| no non-finite image or scene vertex | {result['non_finite_images']} frames with a non-finite image, "
        f"{result['non_finite_vertices']} with non-finite vertices | {_verdict(passed['non_finite'])} |",
        f"| no cloth rollback (the solver's health flag) | {result['rollbacks']} | {_verdict(passed['rollbacks'])} |",
        f"| RSS growth after the warm-up ≤ {RSS_GROWTH_TARGET:g} % | {result['rss_growth_pct']:+.2f} % ({result['rss_baseline_mb']:.0f} MB at "
        f"{result['rss_baseline_s'] / 60.0:.1f} min → {result['rss_end_mb']:.0f} MB at the end; max sampled {result['rss_max_mb']:.0f} MB, "
        f"fitted slope {result['rss_slope_mb_per_min']:+.2f} MB/min) | {_verdict(passed['rss_growth'])} |",
        "",
        f"RSS sampled every {result['sample_seconds']:g} s (`VmRSS`); the baseline is the first sample after "
        f"{100 * result['warmup_fraction']:.0f} % of the run. Peak resident memory of the process, setup included (`VmHWM`): "
        f"{result['rss_peak_hwm_mb']:.0f} MB.",
    ]
    cloth = result.get("cloth")
    if cloth:
        lines += [""] + _cloth_markdown(result, cloth)
    if result.get("plot"):
        lines += ["", f"![RSS over the soak]({result['plot']})"]
    lines += ["", "| min | RSS MB | frames | fps in the minute before | rollbacks |", "|---:|---:|---:|---:|---:|"]
    shown, last = [], None
    for s in result["rss_samples"]:  # about one row a minute, and the last sample
        if last is None or s[0] - last[0] >= 60.0 or s is result["rss_samples"][-1]:
            fps = (s[2] - last[2]) / (s[0] - last[0]) if last is not None and s[0] > last[0] else None
            shown.append(f"| {s[0] / 60.0:.1f} | {s[1]:.0f} | {s[2]:,} | {f'{fps:.1f}' if fps is not None else ''} | {s[3]} |")
            last = s
    return "\n".join(lines + shown) + "\n"
