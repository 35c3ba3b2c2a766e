"""``splatwear bench capture-batch``: ``capture batch`` on this machine — N test-sized synthetic
garments with 1 and with 2 local Ray workers.

- ``wall_seconds`` per worker count (a fresh wardrobe each; the captures are made once, not
  timed) and their ratio; per stage the mean task seconds (``seconds``: wall inside the task,
  ``work_seconds``: the stage's own part — the rest is loading the dataset and the body and
  checking the earlier stages' keys);
- Ray's overhead, measured on its own: ``ray.init`` of a local Ray, the first task (a worker
  process started), and the mean round trip of a warm no-op task and of a 6-task chain of them
  (the shape of one garment);
- an estimate, stated as such, of garments per hour on 10 and 100 nodes: nodes × one garment at
  a time per node × 3600 / the per-garment sum of the stages' mean seconds — from this machine's
  CPU stage times (no GPU stage times exist yet: no GPU was lent).

Each garment is test-sized (:func:`small_stages`: a 48-px capture of 8 views, a few dozen
iterations per fit), so the numbers measure the batch machinery, not a paper-size capture.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path

from splatwear.bench.registry import fill_options, machine_summary
from splatwear.config import Config, SynthCaptureConfig
from splatwear.errors import SplatwearError
from splatwear.parsing import number

DESCRIPTION = "capture batch on Ray: N test-sized synthetic garments with 1 and 2 workers, per-stage times, Ray overhead"

__all__ = ["DESCRIPTION", "CaptureBatchBenchOptions", "add_arguments", "options_from_args", "run", "to_markdown", "small_stages"]

GARMENTS = (("singlet", "singlet"), ("bad_books", "tee"), ("pigeons", "tee"), ("longsleeve", "longsleeve"))  # sample, kind


@dataclass
class CaptureBatchBenchOptions:
    """What ``splatwear bench capture-batch`` runs (the command-line options)."""

    device: str = "cpu"  # named in the report; the fits run on CUDA only where the local Ray sees a GPU
    garments: int = 4  # synthetic garments in the manifest (the samples of GARMENTS in turn)
    workers: str = "1,2"  # local Ray worker counts to compare (comma-separated)
    work: str = "bench-capture-batch"  # folder for the captures, the manifest and the wardrobes (wardrobes remade each run)


def add_arguments(parser) -> None:
    d = CaptureBatchBenchOptions()
    parser.add_argument("--garments", type=number(int, 1), default=d.garments, help=f"synthetic garments (default {d.garments})")
    parser.add_argument("--workers", default=d.workers, help=f"local Ray worker counts, comma-separated (default {d.workers})")
    parser.add_argument("--work", default=d.work, help="folder for the captures, manifest and wardrobes")


def options_from_args(args) -> CaptureBatchBenchOptions:
    """The parsed command line as :class:`CaptureBatchBenchOptions`."""
    return fill_options(CaptureBatchBenchOptions, args)


def small_stages(config: Config) -> Config:
    """``config`` with the capture stages test-sized (as tests/capture/test_batch.py): a few
    dozen iterations per fit, a coarse template, a short placement search."""
    b = config.capture_build
    b.fit1_iterations, b.template_iterations, b.fit2_iterations = 60, 15, 20
    b.template_vertices, b.template_samples, b.fit2_spacing = 1000, 1000, 0.02
    b.turntable_size, b.template_min_opacity = 64, 0.0
    b.world_iterations, b.world_yaw_starts, b.world_scale_steps, b.world_scale_refinements = 10, 4, 5, 1
    config.fit.eval_every = 1000
    return config


def _captures(work: Path, count: int) -> Path:
    """Synthetic captures (made once, reused) and the manifest naming them; returns the manifest."""
    from splatwear.capture.synth import synth_capture

    synth = SynthCaptureConfig(long_side=48, views_per_ring=4, rings=(-0.1, 0.2), supersample=1, points=400, seed=1)
    lines = ["source,kind,name"]
    for i in range(count):
        sample, kind = GARMENTS[i % len(GARMENTS)]
        name = f"{sample}_{i}"
        if not (work / "captures" / name / "dataset.json").is_file():
            synth_capture(sample, work / "captures" / name, synth, show_progress=False, overwrite=True)
        lines.append(f"captures/{name},{kind},{name}")
    manifest = work / "manifest.csv"
    manifest.write_text("\n".join(lines) + "\n")
    return manifest


def _noop(_previous=None) -> int:
    return os.getpid()


def ray_overhead(samples: int = 30) -> dict:
    """Seconds of a local 1-CPU Ray's start-up, its first task (a worker process started) and the
    mean round trip (ms) of a warm no-op task and of a 6-task chain of them."""
    from splatwear.capture.batch import STAGES, import_ray, start_ray

    ray = import_ray()
    info = start_ray(ray, None, 1)
    try:
        task = ray.remote(_noop)
        t0 = time.perf_counter()
        ray.get(task.remote())
        first = time.perf_counter() - t0
        t0 = time.perf_counter()
        for _ in range(samples):
            ray.get(task.remote())
        single = (time.perf_counter() - t0) / samples
        t0 = time.perf_counter()
        for _ in range(samples):
            ref = None
            for _stage in STAGES:
                ref = task.remote(ref)
            ray.get(ref)
        chain = (time.perf_counter() - t0) / samples
    finally:
        ray.shutdown()
    return {"init_seconds": round(info["init_seconds"], 2), "first_task_seconds": round(first, 2), "task_ms": round(1e3 * single, 1),
            "chain_of_6_ms": round(1e3 * chain, 1), "samples": samples}  # fmt: skip


def _load() -> str:
    with open("/proc/loadavg") as fh:
        return " ".join(fh.read().split()[:3])


def run(options: CaptureBatchBenchOptions, config: Config) -> dict:
    from splatwear.capture.batch import STAGES, run_batch
    from splatwear.outputs import is_ours, remove_ours

    try:
        counts = [int(w) for w in options.workers.split(",") if w.strip()]
    except ValueError:
        raise SplatwearError(f"--workers: comma-separated integers, got {options.workers!r}") from None
    if not counts or min(counts) < 1:
        raise SplatwearError(f"--workers: at least one count ≥ 1, got {options.workers!r}")
    work = Path(options.work)
    work.mkdir(parents=True, exist_ok=True)
    config = small_stages(config)
    manifest = _captures(work, options.garments)
    overhead = ray_overhead()
    runs = []
    for workers in counts:
        wardrobe = work / f"wardrobe_{workers}"
        if is_ours(wardrobe, "wardrobe"):
            remove_ours(wardrobe)
        load_before = _load()
        t0 = time.perf_counter()
        summary = run_batch(manifest, wardrobe, config, workers=workers, show_progress=False)
        wall = time.perf_counter() - t0
        done = [r for r in summary["garments"] if r["status"] == "done"]
        stages = {}
        for stage in STAGES:
            seconds = [r["stages"][stage]["seconds"] for r in done]
            work_seconds = [r["stages"][stage].get("work_seconds", 0.0) for r in done]
            stages[stage] = {"seconds": round(sum(seconds) / len(seconds), 2) if seconds else None,
                             "work_seconds": round(sum(work_seconds) / len(work_seconds), 2) if work_seconds else None}  # fmt: skip
        runs.append({"workers": workers, "wall_seconds": round(wall, 1), "done": len(done), "failed": summary["failed"],
                     "ray_init_seconds": round(summary["ray"]["init_seconds"], 2), "stages": stages,
                     "retried": sum(s.get("attempt", 1) > 1 for r in done for s in r["stages"].values()),
                     "load_before": load_before, "load_after": _load(),
                     "psnr_heldout": [round(r["quality"]["psnr_heldout"], 2) for r in done],
                     "chamfer_mm": [round(r["quality"]["chamfer_mm"], 1) for r in done if "chamfer_mm" in r["quality"]]})  # fmt: skip
    base = runs[0]
    per_garment = sum(s["seconds"] or 0.0 for s in base["stages"].values())
    return {
        "device": machine_summary(options.device), "garments": options.garments, "ray_overhead": overhead, "runs": runs,
        "wall_ratio": {f"{r['workers']}/{base['workers']}": round(r["wall_seconds"] / base["wall_seconds"], 3) for r in runs[1:]},
        "estimate": {"per_garment_seconds": round(per_garment, 1), "source": "this machine's CPU stage times at test size; no GPU stage times exist",
                     "garments_per_hour": {str(n): round(n * 3600 / per_garment) for n in (10, 100)} if per_garment else None},
    }  # fmt: skip


def to_markdown(result: dict) -> str:
    from splatwear.capture.batch import LABELS, STAGES

    o = result["ray_overhead"]
    lines = [
        "# Capture batch on Ray (`splatwear bench capture-batch`)",
        "",
        f"Machine: {result['device']}. {result['garments']} test-sized synthetic garments (48-px captures of 8 views, "
        "a few dozen iterations per fit: the batch machinery, not paper-size captures).",
        "",
        "| workers | wall s | done | failed | Ray start s | load avg before → after | held-out PSNR dB | Chamfer mm |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in result["runs"]:
        lines.append(f"| {r['workers']} | {r['wall_seconds']:.1f} | {r['done']} | {r['failed']} | {r['ray_init_seconds']:.1f} | "
                     f"{r['load_before']} → {r['load_after']} | {', '.join(map(str, r['psnr_heldout']))} | "
                     f"{', '.join(map(str, r['chamfer_mm']))} |")  # fmt: skip
    ratios = ", ".join(f"{k} workers: {v:.3f}" for k, v in result["wall_ratio"].items())
    lines += ["", f"Wall-time ratio {ratios} (1.0 = no gain; 0.5 = ideal on 2 cores).", "",
              "Per stage, mean over garments: task seconds (the stage's own work seconds).", "",
              "| workers | " + " | ".join(LABELS[s] for s in STAGES) + " |", "| --- |" + " --- |" * len(STAGES)]  # fmt: skip
    for r in result["runs"]:
        cells = [f"{r['stages'][s]['seconds']:.1f} ({r['stages'][s]['work_seconds']:.1f})" if r["stages"][s]["seconds"] is not None
                 else "—" for s in STAGES]  # fmt: skip
        lines.append(f"| {r['workers']} | " + " | ".join(cells) + " |")
    e = result["estimate"]
    lines += ["", f"Ray overhead (local, 1 CPU, on its own): start-up {o['init_seconds']:.1f} s, first task {o['first_task_seconds']:.1f} s "
              f"(Ray starts its worker processes during start-up), a warm no-op task {o['task_ms']:.1f} ms, a chain of 6 (one garment's shape) "
              f"{o['chain_of_6_ms']:.1f} ms (means of {o['samples']}).", ""]  # fmt: skip
    if e["garments_per_hour"]:
        lines.append(f"Estimate, not a measurement: {e['per_garment_seconds']:.0f} s of stages per garment ({e['source']}) → "
                     f"{e['garments_per_hour']['10']} garments/hour on 10 nodes and {e['garments_per_hour']['100']} on 100, "
                     "one garment at a time per node, scheduling overhead and storage ignored. A paper-size capture's stages "
                     "take minutes to hours each, so the real rate is that much lower; GPU stage times would replace these "
                     "once a GPU is lent.")  # fmt: skip
    return "\n".join(lines) + "\n"
