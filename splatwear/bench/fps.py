"""``splatwear bench fps``: the paper's Table 1 on this machine.

Outfits B, B+P, B+P+S ("Bad Books" tee, "Pigeons" tee, "Singlet") and B+P+S+T (the same over the
sample "jeans": a bottom, issue 31), SH on/off, ``ours`` vs
``naive``, each run by a
:class:`splatwear.tryon.Session` playing the walk while the camera orbits, 512² output.
Every row (outfit, SH, pipelined or serial) restarts the session (cloth at rest, empty layer
history) and times ``ours`` and ``naive`` *interleaved*, so that a change of the machine's load
during the row reaches both methods alike:

- serial rows, frame by frame: each frame is simulated once (``step(render=False)``) and drawn
  by every method (``render(method=…)``), the order rotating each frame (ours first, then naive
  first, …); a method's frame time is the shared sim ms + its own render ms;
- pipelined rows, block by block: a pipelined step's worker threads prepare the next frames for
  the method in effect, so the methods cannot share frames; they alternate in blocks of
  ``--block`` timed frames (order ours, naive, naive, ours, …: one pair of blocks, its order
  rotating), each block after ``--block-warmup`` untimed steps (the first steps after a switch
  resolve their layers on the caller, and the switch resets ours' layer history).

``--warmup`` untimed frames per method first, then ≥ ``--frames`` timed frames per method;
medians per stage (sim, layers, skin, splat, total; wall ms between device synchronisations),
fps = 1000 / median total, and the spread of ours/naive over the frames (serial) or block pairs
(pipelined): naive total ÷ ours total of each.

Layer order: the paper lists its garments outer → inner ("B, P, S in this order"), so inner →
outer here is singlet, pigeons, bad_books (the sample "bad_books" tee is cut 4 mm looser than
"pigeons", so the usual order nests at rest).

SH: the sample assets carry degree-0 colours at CPU scale. "SH on" rows pad every Gaussian's
SH to degree ``--sh-degree`` (3, the paper's) with zero higher bands: the image is the same,
the cost is the paper's (a polar rotation per drawn triangle, rest-frame view directions,
degree-3 SH evaluation per drawn Gaussian). "SH off" draws degree 0.
"""

from __future__ import annotations

import copy
import dataclasses
import os
import statistics
import time
from dataclasses import dataclass

import numpy as np

from splatwear.bench.registry import machine_summary
from splatwear.parsing import number

DESCRIPTION = "Table 1: fps and stage ms of the try-on session, outfits B, B+P, B+P+S (+ jeans: B+P+S+T), SH on/off, ours vs naive"

OUTFITS = {"B": ("bad_books",), "B+P": ("pigeons", "bad_books"), "B+P+S": ("singlet", "pigeons", "bad_books"),
           "B+P+S+T": ("singlet", "jeans", "pigeons", "bad_books")}  # inner → outer; T: the jeans (issue 31), the tees over the waistband
# The paper's Table 1 (RTX 4090, paper-scale Gaussians): fps by (outfit, SH, method).
PAPER_FPS = {
    ("B", True, "ours"): 21, ("B", True, "naive"): 31, ("B", False, "ours"): 24, ("B", False, "naive"): 45,
    ("B+P", True, "ours"): 19, ("B+P", True, "naive"): 26, ("B+P", False, "ours"): 21, ("B+P", False, "naive"): 39,
    ("B+P+S", True, "ours"): 18, ("B+P+S", True, "naive"): 24, ("B+P+S", False, "ours"): 20, ("B+P+S", False, "naive"): 34,
}  # fmt: skip
STAGES = ("sim", "layers", "skin", "splat", "total")
METHODS = ("ours", "naive")  # timed interleaved in every row
REFERENCE = "naive"  # the ratios' denominator
WORKER_STAGES = ("sim", "layers", "sim_cpu", "layers_cpu")  # pipelined rows: ms the other threads spent on the frame
RATIO_TARGET = 1.0  # issue 17: ours fps ≥ naive fps on every row (the culling pays for itself)
FPS_TARGET_CPU = 12.0  # issue 17: B+P+S with SH at 512², CPU scale


@dataclass
class FpsBenchOptions:
    """What ``splatwear bench fps`` runs (the command-line options; see ``--help``)."""

    device: str | None = None  # None: cuda when available
    scale: str = "cpu"  # Gaussian counts: cpu | paper
    frames: int = 50  # timed frames per row
    warmup: int = 10  # untimed frames per row first
    resolution: tuple[int, int] = (512, 512)  # output width, height, px
    sh_degree: int = 3  # SH degree of the 'SH on' rows (zero-padded)
    outfits: tuple[str, ...] = tuple(OUTFITS)
    pipeline: str = "both"  # on | off | both
    block: int = 5  # pipelined rows: timed frames per method block (the methods alternate block by block)
    block_warmup: int = 2  # pipelined rows: untimed steps at the start of each block (the pipeline refills after the switch)


def add_arguments(parser) -> None:
    d = FpsBenchOptions()
    parser.add_argument("--scale", choices=["cpu", "paper"], default=d.scale, help="Gaussian counts (paper: Table 2's, and the 512² layer rig)")
    parser.add_argument("--frames", type=number(int, 1), default=d.frames, help="timed frames per row (default 50)")
    parser.add_argument("--warmup", type=number(int, 0), default=d.warmup, help="untimed frames per row first (default 10)")
    parser.add_argument("--resolution", default="x".join(map(str, d.resolution)), metavar="WxH", help="output size (default 512x512)")
    parser.add_argument("--sh-degree", type=number(int, 0, 3), default=d.sh_degree, help="SH degree of the 'SH on' rows (default 3, zero-padded)")
    parser.add_argument("--outfits", default=None, help="outfits to run, e.g. 'B,B+P+S' (default: all four: B, B+P, B+P+S, B+P+S+T)")
    parser.add_argument(
        "--pipeline", choices=["on", "off", "both"], default=d.pipeline,
        help="pipelined session steps (next frame simulated and resolved on a second thread), serial ones, or both (default)",
    )  # fmt: skip
    parser.add_argument("--block", type=number(int, 1), default=d.block, help="pipelined rows: timed frames per method block (default 5)")
    parser.add_argument("--block-warmup", type=number(int, 0), default=d.block_warmup,
                        help="pipelined rows: untimed steps at the start of each block (default 2)")  # fmt: skip


def options_from_args(args) -> FpsBenchOptions:
    """The parsed command line as :class:`FpsBenchOptions` (``--resolution`` WxH, ``--outfits``
    split at commas)."""
    from splatwear.parsing import parse_resolution

    outfits = tuple(o.strip() for o in args.outfits.split(",")) if args.outfits else tuple(OUTFITS)
    return FpsBenchOptions(getattr(args, "device", None), args.scale, args.frames, args.warmup, parse_resolution(args.resolution),
                           args.sh_degree, outfits, args.pipeline, args.block, args.block_warmup)  # fmt: skip


def _pad_sh(gaussians, degree: int):
    import torch

    from splatwear.splat import GaussianSet

    coeffs = (degree + 1) ** 2
    sh = gaussians.sh
    if sh.shape[1] >= coeffs:
        return gaussians
    padded = torch.zeros((sh.shape[0], coeffs, 3), dtype=sh.dtype, device=sh.device)
    padded[:, : sh.shape[1]] = sh
    return GaussianSet(gaussians.means, gaussians.quats, gaussians.log_scales, gaussians.logit_opacities, padded)


def _median(values) -> float:
    return float(statistics.median(values))


def run(options: FpsBenchOptions, config) -> dict:
    """Measure every row ``options`` asks for; a JSON-ready dict (:func:`to_markdown` renders it)."""
    from splatwear.body import Body
    from splatwear.device import resolve_device
    from splatwear.errors import SplatwearError
    from splatwear.garment import body_gaussians, load_garment, sample_wardrobe
    from splatwear.tryon import OrbitController, Session
    from splatwear.core import torch_threads
    from splatwear.tryon import session_clip

    if options.frames < 1 or options.warmup < 0:
        raise SplatwearError("--frames must be ≥ 1 and --warmup ≥ 0")
    if options.block < 1 or options.block_warmup < 0:
        raise SplatwearError("--block must be ≥ 1 and --block-warmup ≥ 0")
    if not 0 <= options.sh_degree <= 3:
        raise SplatwearError(f"--sh-degree must be 0…3, got {options.sh_degree}")
    width, height = options.resolution
    wanted = list(options.outfits)
    unknown = [o for o in wanted if o not in OUTFITS]
    if unknown:
        raise SplatwearError(f"--outfits: unknown {unknown} (known: {', '.join(OUTFITS)})")
    config = copy.deepcopy(config)
    config.session.scale = options.scale
    if options.scale == "paper":
        config.layers.resolution_cpu = config.layers.resolution_paper
    device = resolve_device(options.device)
    body = Body(config.body)
    wardrobe = sample_wardrobe(options.scale, config.garment, config.body)
    sets, binding = body_gaussians(body, options.scale, config.garment, config.body)
    garments = {}
    for name in sorted({n for label in wanted for n in OUTFITS[label]}):
        g = load_garment(wardrobe[name], config.garment)
        garments[name] = dataclasses.replace(g, gaussians=_pad_sh(g.gaussians, options.sh_degree))
    clip = session_clip(config.motion.clip, body, config.motion, 1.0 / config.sim.dt, config.session.transition_seconds)
    orbit = OrbitController.from_config(config.session, config.render, width, height)
    session = Session(body, [], clip, config, device, orbit=orbit, body_gaussians=(_pad_sh(sets, options.sh_degree), binding))
    modes = {"on": (True,), "off": (False,), "both": (True, False)}[options.pipeline]
    if device != "cpu" and True in modes:
        print(f"pipelined rows skipped: a session on {device} never pipelines (the device queue overlaps the host)")
        modes = (False,)
    rows = []
    with torch_threads(config.session.torch_threads):
        for label in wanted:
            session.set_garments([garments[n] for n in OUTFITS[label]])
            for sh in (True, False):
                for pipelined in modes:
                    rows += _measure_rows(session, options, config, label, sh, pipelined)
    session.close()
    return {
        "device": device,
        "machine": machine_summary(device),
        "load_average_1min_after": round(os.getloadavg()[0], 2),
        "scale": options.scale,
        "resolution": [width, height],
        "layer_resolution": session.layer_resolution,
        "layer_views": session.num_virtual_views + 1,  # the rig's virtual views and the user's
        "layer_k": config.layers.layers,
        "sh_degree_on": options.sh_degree,
        "frames": options.frames,
        "warmup": options.warmup,
        "block": options.block,
        "block_warmup": options.block_warmup,
        "motion": clip.name,
        "layer_order": "singlet < pigeons < bad_books",
        "rows": rows,
    }


@dataclass
class _Sample:
    """One timed frame of one method: wall ms per stage, CPU ms, worker-thread ms, Gaussians drawn;
    ``group``: the frame (serial) or block pair (pipelined) it is compared within."""

    timings: dict[str, float]
    cpu_ms: float  # process CPU (all threads) of the frame
    main_cpu_ms: float  # the calling thread's CPU
    worker: dict[str, float]
    drawn: int
    group: int


def _order(methods: tuple[str, ...], k: int) -> tuple[str, ...]:
    """``methods`` in the order of frame or block pair ``k``: rotated by ``k``, so each goes first in turn."""
    i = k % len(methods)
    return methods[i:] + methods[:i]


def _interleave_serial(session, methods: tuple[str, ...], frames: int, warmup: int) -> dict[str, list[_Sample]]:
    """A serial ``session``: ``warmup`` + ``frames`` frames, each simulated once and drawn by every
    method of ``methods`` in :func:`_order`; the timed frames' samples per method (sim shared)."""
    samples = {m: [] for m in methods}
    for k in range(warmup + frames):
        c0, t0 = time.process_time(), time.thread_time()
        sim = session.step(render=False)
        sim_cpu, sim_main = time.process_time() - c0, time.thread_time() - t0
        for method in _order(methods, k):
            c0, t0 = time.process_time(), time.thread_time()
            frame = session.render(method=method)
            cpu, main = time.process_time() - c0 + sim_cpu, time.thread_time() - t0 + sim_main
            if k >= warmup:
                timings = dict(frame.timings, sim=sim.timings["sim"], total=frame.timings["total"] + sim.timings["sim"])
                samples[method].append(_Sample(timings, 1e3 * cpu, 1e3 * main, {}, frame.drawn, k - warmup))
    return samples


def _interleave_pipelined(session, methods: tuple[str, ...], frames: int, warmup: int, block: int, block_warmup: int) -> dict[str, list[_Sample]]:
    """A pipelined ``session``: ``warmup`` steps per method, then pairs of blocks (methods in
    :func:`_order` per pair), each ``block_warmup`` untimed and ``block`` timed steps, until every
    method has ≥ ``frames`` timed frames. A block's CPU ms per frame is its process CPU ÷ ``block``."""
    for method in methods:
        session.method = method
        for _ in range(warmup):
            session.step()
    samples = {m: [] for m in methods}
    for pair in range(-(-frames // block)):
        for method in _order(methods, pair):
            session.method = method
            for _ in range(block_warmup):
                session.step()
            c0 = time.process_time()
            timed = []
            for _ in range(block):
                t0 = time.thread_time()
                frame = session.step()
                timed.append((dict(frame.timings), 1e3 * (time.thread_time() - t0), dict(frame.worker_timings or {}), frame.drawn))
            cpu = 1e3 * (time.process_time() - c0) / block
            samples[method] += [_Sample(t, cpu, main, w, d, pair) for t, main, w, d in timed]
    return samples


def _spread(values) -> dict:
    """Median, 10th and 90th percentile of ``values`` and their count."""
    p10, median, p90 = np.percentile(np.asarray(values, dtype=np.float64), (10, 50, 90))
    return {"median": round(float(median), 3), "p10": round(float(p10), 3), "p90": round(float(p90), 3), "n": len(values)}


def _group_ratios(ours: list[_Sample], naive: list[_Sample]) -> list[float]:
    """naive ÷ ours median total ms (= ours ÷ naive fps) within each group both were timed in."""
    def by_group(samples):
        groups = {}
        for s in samples:
            groups.setdefault(s.group, []).append(s.timings["total"])
        return {g: _median(v) for g, v in groups.items()}

    a, b = by_group(ours), by_group(naive)
    return [b[g] / a[g] for g in sorted(a) if g in b]


def _measure_rows(session, options, config, label: str, sh: bool, pipelined: bool) -> list[dict]:
    """The rows of every method of :data:`METHODS` for ``session`` (dressed in outfit ``label``),
    restarted and timed interleaved (module docstring); medians per stage, CPU times, fps, and for
    the methods other than :data:`REFERENCE` the spread of their fps ratio to it."""
    session.pipelined = pipelined
    session.restart()
    session.orbit.azimuth_deg = config.session.camera_azimuth_deg
    session.method, session.sh = METHODS[0], sh
    start = time.perf_counter()
    if pipelined:
        samples = _interleave_pipelined(session, METHODS, options.frames, options.warmup, options.block, options.block_warmup)
    else:
        samples = _interleave_serial(session, METHODS, options.frames, options.warmup)
    rows = []
    for method in METHODS:
        got = samples[method]
        ms = {key: round(_median([s.timings[key] for s in got]), 2) for key in STAGES}
        worker = {key: round(_median([s.worker.get(key, 0.0) for s in got]), 2) for key in WORKER_STAGES}
        cpu_ms = statistics.fmean(s.cpu_ms for s in got)
        main_cpu = _median([s.main_cpu_ms for s in got])
        idle_ms = max(main_cpu, worker["sim_cpu"], worker["layers_cpu"], cpu_ms / 2.0)  # the busiest thread, or the work shared by 2 cores
        row = {
            "garments": list(OUTFITS[label]),
            "outfit": label,
            "sh": sh,
            "method": method,
            "pipelined": pipelined,
            "interleaved": f"blocks of {options.block}" if pipelined else "frames",
            "timed_frames": len(got),
            "fps": round(1e3 / ms["total"], 2),
            "ms": ms,
            "worker_ms": worker,
            "cpu_ms_per_frame": round(cpu_ms, 2),
            "main_cpu_ms": round(main_cpu, 2),
            "fps_idle_estimate": round(1e3 / idle_ms, 2),
            "gaussians_drawn": int(_median([s.drawn for s in got])),
            "gaussians_total": session.num_gaussians,
            "paper_fps": PAPER_FPS.get((label, sh, method)),  # None: the paper has no such row (B+P+S+T)
        }
        if method != REFERENCE:
            row["ratio_spread"] = dict(_spread(_group_ratios(got, samples[REFERENCE])), over="block pairs" if pipelined else "frames")
        rows.append(row)
        spread = row.get("ratio_spread")
        print(
            f"{label:6} SH {'on ' if sh else 'off'} {method:5} {'pipelined' if pipelined else 'serial   '}: {row['fps']:6.2f} fps  {ms}"
            f"  other threads {row['worker_ms']}  CPU {cpu_ms:.0f} ms/frame, est. {row['fps_idle_estimate']:.2f} fps on 2 idle cores"
            + (f"  ÷ {REFERENCE} per {spread['over']}: {spread['median']:.2f} ({spread['p10']:.2f}–{spread['p90']:.2f})" if spread else "")
            + f"  ({time.perf_counter() - start:.0f} s)"
        )
    return rows


def _key(row) -> tuple:
    return row["outfit"], row["sh"], row.get("pipelined", False)


def _ratios(result, field: str = "fps") -> dict:
    """ours ÷ naive of ``field`` (measured fps, or the idle estimate) per (outfit, SH, pipelined)."""
    by = {(*_key(r), r["method"]): r for r in result["rows"]}
    return {
        k[:3]: by[k][field] / by[(*k[:3], "naive")][field]
        for k in by
        if k[3] == "ours" and (*k[:3], "naive") in by and field in by[k] and by[(*k[:3], "naive")].get(field)
    }


def _label(key) -> str:
    o, sh, piped = key
    return f"{o} SH {'on' if sh else 'off'}{' pipelined' if piped else ''}"


def to_markdown(result: dict) -> str:
    """The page of a result of :func:`run`: the table, the targets, where the time goes."""
    return "\n".join(_table_lines(result) + _target_lines(result) + _time_lines(result)) + "\n"


def _table_lines(result: dict) -> list[str]:
    w, h = result["resolution"]
    lines = [
        "# Try-on fps (the paper's Table 1)",
        "",
        f"`splatwear bench fps --scale {result['scale']} --frames {result['frames']} --warmup {result['warmup']} --block {result['block']} "
        f"--block-warmup {result['block_warmup']}` · {result['machine']} · load average (1 min) at the end: {result['load_average_1min_after']}",
        "",
        f"Session per row (`splatwear.tryon.Session`): motion `{result['motion']}`, orbit camera, {w}×{h} output, "
        f"layer rig {result['layer_resolution']}², B = bad_books, P = pigeons, S = singlet, T = jeans (a bottom, beyond the paper), layered inner → outer "
        f"{result['layer_order']} (the paper's B, P, S read outer → inner; B+P+S+T: singlet < jeans < pigeons < bad_books, the tees over the waistband). Medians of ≥ {result['frames']} timed frames per method ('frames' column) after {result['warmup']} warm-up frames per method; fps = 1000 / median total. "
        f"'SH on' = degree {result['sh_degree_on']} (the CPU-scale assets' colours are degree 0; their SH is zero-padded, so the cost is "
        "the paper's and the image unchanged). The paper's numbers are an RTX 4090 at paper scale (1.2M body + 250k–500k per "
        "garment); compare ratios, not absolute fps.",
        "",
        "'pipelined' rows: `session.pipeline` on — a sim thread keeps two frames ahead and a layer thread resolves the next "
        "frame while this one is skinned and splatted (output bit-identical to the serial path, tested); the stage columns are "
        "then the calling thread's wall ms (sim and layers: its waits for the other threads) and 'sim / layers threads' the ms "
        "those threads spent on the frame. Serial rows: everything on the calling thread (the splat's compositing uses all "
        "cores in both). 'CPU ms/frame': process CPU time of all threads per timed frame — the work, insensitive to other jobs "
        "on the machine. 'fps est. (2 idle cores)': 1000 / max(the calling thread's CPU ms per step, the sim and layer "
        "threads' CPU ms per frame, CPU ms/frame ÷ 2) — the busiest thread or the whole work shared by two cores, whichever "
        "binds: a model from measured CPU times for a machine without other jobs, not a measurement.",
        "",
        "**Interleaved**: ours and naive are timed in the same stretch of each row, so a change of the machine's load reaches both. "
        "Serial rows, frame by frame: every frame is simulated once and drawn by both methods (`render(method=…)`), the one drawn "
        "first alternating; each method's total is the shared sim ms (equal in both rows) + its own render ms. Pipelined rows cannot "
        "share frames — the sim and layer threads prepare the next frames for the method in effect — so the methods alternate in "
        f"blocks of {result['block']} timed steps (ours, naive, naive, ours, …), each block after {result['block_warmup']} untimed "
        "steps (after a switch the first steps resolve their layers on the calling thread and ours' layer history starts afresh); "
        "neighbouring frames of the same motion, not the same frames. 'ours/naive' is the ratio of the fps medians; "
        "'ours/naive spread' the median and 10th–90th percentiles of naive total ÷ ours total per frame (serial) or per block pair "
        "(pipelined, the medians of its two blocks).",
        "",
        "| outfit | SH | pipelined | method | frames | fps | ours/naive | ours/naive spread: median (p10–p90) | paper fps | paper ours/naive | sim ms | layers ms | skin ms | splat ms | total ms | sim / layers threads ms | CPU ms/frame | fps est. (2 idle cores) | est. ours/naive | Gaussians drawn |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    ratios = _ratios(result)
    estimates = _ratios(result, "fps_idle_estimate")
    paper_ratio = {(o, sh): PAPER_FPS[(o, sh, "ours")] / PAPER_FPS[(o, sh, "naive")] for (o, sh, m) in PAPER_FPS if m == "ours"}
    for r in result["rows"]:
        key = _key(r)
        ours = r["method"] == "ours"
        ms = r["ms"]
        worker = r.get("worker_ms") or {}
        piped = r.get("pipelined", False)
        second = f"{worker.get('sim', 0.0):.1f} / {worker.get('layers', 0.0):.1f}" if piped else ""
        cpu = f"{r['cpu_ms_per_frame']:.0f}" if "cpu_ms_per_frame" in r else ""
        est = f"{r['fps_idle_estimate']:.2f}" if "fps_idle_estimate" in r else ""
        est_ratio = f"{estimates[key]:.2f}" if ours and key in estimates else ""
        spread = r.get("ratio_spread")
        spread_text = f"{spread['median']:.2f} ({spread['p10']:.2f}–{spread['p90']:.2f}) over {spread['n']} {spread['over']}" if spread else ""
        lines.append(
            f"| {r['outfit']} | {'Y' if r['sh'] else 'N'} | {'Y' if piped else 'N'} | {r['method']} | {r['timed_frames']} | {r['fps']:.2f} "
            f"| {f'{ratios[key]:.2f}' if ours and key in ratios else ''} | {spread_text} "
            f"| {r['paper_fps'] if r['paper_fps'] is not None else '–'} | {f'{paper_ratio[key[:2]]:.2f}' if ours and key[:2] in paper_ratio else ''} | {ms['sim']:.1f} | {ms['layers']:.1f} | {ms['skin']:.1f} "
            f"| {ms['splat']:.1f} | {ms['total']:.1f} | {second} | {cpu} | {est} | {est_ratio} "
            f"| {r['gaussians_drawn']:,} / {r['gaussians_total']:,} |"
        )
    return lines


def _target_lines(result: dict) -> list[str]:
    w, h = result["resolution"]
    ratios, estimates = _ratios(result), _ratios(result, "fps_idle_estimate")
    spreads_all = {_key(r): r["ratio_spread"] for r in result["rows"] if "ratio_spread" in r}
    lines = ["", "## Targets", ""]
    for piped in sorted({k[2] for k in ratios}, reverse=True):
        subset = {k: v for k, v in ratios.items() if k[2] == piped}
        worst = min(subset.values())
        lines.append(
            f"- {'pipelined' if piped else 'serial'}: ours fps ≥ {RATIO_TARGET:g} × naive on every row: **{'met' if worst >= RATIO_TARGET else 'missed'}** — ratios "
            + ", ".join(f"{_label(k)[:-len(' pipelined')] if piped else _label(k)} {v:.2f}" for k, v in subset.items())
            + " (the paper: 0.53–0.75)."
        )
        spreads = {k: spreads_all[k] for k in subset if k in spreads_all}
        if spreads:
            low = min(s["p10"] for s in spreads.values())
            lines.append(
                f"  Spread over each row's {next(iter(spreads.values()))['over']}, median (p10–p90): "
                + ", ".join(f"{_label(k[:2] + (False,))} {s['median']:.2f} ({s['p10']:.2f}–{s['p90']:.2f})" for k, s in spreads.items())
                + f"; lowest p10 {low:.2f}."
            )
    for piped in sorted({k[2] for k in estimates}, reverse=True):
        subset = {k: v for k, v in estimates.items() if k[2] == piped}
        lines.append(
            f"- the same, estimated for 2 idle cores ({'pipelined' if piped else 'serial'}): "
            f"**{'met' if min(subset.values()) >= RATIO_TARGET else 'missed'}** — "
            + ", ".join(f"{_label(k[:2] + (False,))} {v:.2f}" for k, v in subset.items())
            + "."
        )
    for r in result["rows"]:
        if r["outfit"] in ("B+P+S", "B+P+S+T") and r["sh"] and r["method"] == "ours" and result["scale"] == "cpu":
            ms = r["ms"]
            limit = max(("sim", "layers", "skin", "splat"), key=lambda k: ms[k])
            estimate = f"; estimated for 2 idle cores: {r['fps_idle_estimate']:.2f} fps" if "fps_idle_estimate" in r else ""
            lines.append(
                f"- {r['outfit']} with SH at {w}×{h}, CPU scale, ≥ {FPS_TARGET_CPU:g} fps ({'pipelined' if r.get('pipelined') else 'serial'}): "
                f"**{'met' if r['fps'] >= FPS_TARGET_CPU else 'missed'}** — {r['fps']:.2f} fps measured (largest stage: {limit}, "
                f"{ms[limit]:.1f} of {ms['total']:.1f} ms){estimate}."
            )
    return lines


def _time_lines(result: dict) -> list[str]:
    ratios = _ratios(result)
    lines = []
    by = {(*_key(r), r["method"]): r for r in result["rows"]}
    work = [
        f"{_label(k)} {by[(*k, 'naive')]['cpu_ms_per_frame'] / by[(*k, 'ours')]['cpu_ms_per_frame']:.2f}"
        for k in ratios
        if "cpu_ms_per_frame" in by[(*k, "ours")] and by[(*k, "ours")]["cpu_ms_per_frame"] > 0
    ]
    if work:
        lines.append("- CPU work per frame (all threads), naive ÷ ours (> 1: ours does less work): " + ", ".join(work) + ".")
    trade = []
    for key in ratios:
        if key[2]:
            continue
        ours, naive = by[(*key, "ours")]["ms"], by[(*key, "naive")]["ms"]
        saved = naive["skin"] + naive["splat"] - ours["skin"] - ours["splat"]
        trade.append(f"{_label(key)}: saves {saved:.1f} ms of skin + splat, spends {ours['layers']:.1f} ms on layers")
    if trade:
        lines += [
            "",
            "Where the time goes (serial rows, ours vs naive, median ms): " + "; ".join(trade) + ". On one thread the layer rig "
            f"({result.get('layer_views', 18)} views × k = {result.get('layer_k', 5)} layers) runs before skinning and splatting; "
            "pipelined, it runs on the layer thread beside the previous frame's skinning and splatting.",
        ]
    lines += [
        "",
        "Wall times on a shared machine: absolute fps vary by up to ~20–30 % between runs with the load of other jobs (compare "
        "rows of one run, not across runs); the methods of a row share that load (interleaved), so their ratio does not move "
        "with it, and its spread shows how far single frames or blocks scatter. Both cores are only a gain when the machine has "
        "a core to spare.",
    ]
    return lines
